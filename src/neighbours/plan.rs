//! Which neighbours are bonds, decided once per frame: the rule ([`NeighbourRule`]), how far
//! the neighbour layer must reach for it and for every other range the caller needs, the
//! layer grown until the rule is served, and the bond list taken from the source the rule
//! names. This is the part of freud's query arguments that says "which neighbours": the
//! analyses ask the plan instead of matching on the rule themselves.

use super::{NeighbourError, NeighbourList, Neighbours};
use crate::frame::{Frame, Length};
use crate::setting::Setting;
use serde::Serialize;
use std::fmt;

/// Which particles count as neighbours for the bond order.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum NeighbourRule {
    /// `cutoff:1.2d` on a frame of one size, `cutoff:1.2xi` on a frame of several
    /// ([`Frame::has_several_sizes`]): the default, resolved on each frame.
    Auto,
    /// Every particle with centre within the distance (inclusive).
    Cutoff(Length),
    /// Every particle j with |r_ij| ≤ F (r_i + r_j): a cutoff that scales with the pair, so
    /// that the largest spheres of a wide size distribution keep their first shell (`cutoff:Fxi`).
    PairCutoff(f64),
    /// The k nearest.
    Nearest(usize),
    /// Particles in contact (see `contacts`).
    Contacts,
    /// Cutoff at this frame's first minimum of g(r) (upper edge of that bin).
    FirstMin,
    /// Particles whose radical Voronoi cell shares a face with the particle's, leaving out
    /// faces smaller than `min_area` (a fraction) of the cell's surface; with `weighted`, each
    /// bond counts by the area of its face (Mickel et al., J. Chem. Phys. 138, 044501 (2013)).
    Voronoi { min_area: f64, weighted: bool },
}

impl Default for NeighbourRule {
    fn default() -> Self {
        NeighbourRule::Auto
    }
}

/// The cutoff of the default rule, in mean diameters or in sums of the pair's radii.
const DEFAULT_CUTOFF: f64 = 1.2;

impl fmt::Display for NeighbourRule {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            NeighbourRule::Auto => f.write_str("auto"),
            NeighbourRule::Cutoff(l) => write!(f, "cutoff:{l}"),
            NeighbourRule::PairCutoff(x) => write!(f, "cutoff:{x}xi"),
            NeighbourRule::Nearest(k) => write!(f, "knn:{k}"),
            NeighbourRule::Contacts => write!(f, "contacts"),
            NeighbourRule::FirstMin => write!(f, "first-min"),
            NeighbourRule::Voronoi { min_area, weighted } => {
                f.write_str("voronoi")?;
                let mut sep = ':';
                if *min_area != 0.0 {
                    write!(f, "{sep}min_area={min_area}")?;
                    sep = ',';
                }
                if *weighted {
                    write!(f, "{sep}weighted")?;
                }
                Ok(())
            }
        }
    }
}

impl std::str::FromStr for NeighbourRule {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let t = s.trim();
        if t == "contacts" {
            return Ok(NeighbourRule::Contacts);
        }
        if t == "auto" {
            return Ok(NeighbourRule::Auto);
        }
        if t == "first-min" {
            return Ok(NeighbourRule::FirstMin);
        }
        if t == "voronoi" {
            return Ok(NeighbourRule::Voronoi {
                min_area: 0.0,
                weighted: false,
            });
        }
        if let Some(opts) = t.strip_prefix("voronoi:") {
            let (mut min_area, mut weighted) = (0.0, false);
            for opt in opts.split(',').map(str::trim) {
                if opt == "weighted" {
                    weighted = true;
                } else if let Some(v) = opt.strip_prefix("min_area=") {
                    min_area = v
                        .parse()
                        .ok()
                        .filter(|f: &f64| (0.0..1.0).contains(f))
                        .ok_or_else(|| {
                            format!(
                                "'{v}' in '{s}': min_area is a fraction of the cell's surface, in [0, 1)"
                            )
                        })?;
                } else {
                    return Err(format!(
                        "'{opt}' in '{s}': the voronoi rule takes min_area=<F> and weighted, separated by commas"
                    ));
                }
            }
            return Ok(NeighbourRule::Voronoi { min_area, weighted });
        }
        if let Some(v) = t.strip_prefix("cutoff:") {
            if let Some(x) = v.trim().strip_suffix("xi") {
                return x
                    .trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite() && *x > 0.0)
                    .map(NeighbourRule::PairCutoff)
                    .ok_or_else(|| {
                        format!("'{v}' in '{s}': a pair-scaled cutoff is a positive number of radius sums, e.g. cutoff:1.2xi")
                    });
            }
            return Ok(NeighbourRule::Cutoff(v.parse()?));
        }
        if let Some(v) = t.strip_prefix("knn:") {
            let k: usize = v
                .parse()
                .map_err(|_| format!("'{v}' in '{s}' is not a whole number"))?;
            if k == 0 {
                return Err("knn:K needs K >= 1".into());
            }
            return Ok(NeighbourRule::Nearest(k));
        }
        Err(format!("'{s}' is not a neighbour rule: expected auto, cutoff:<LEN> (e.g. cutoff:1.2d), cutoff:<F>xi (|r_ij| <= F (r_i + r_j)), knn:<K>, contacts, first-min, voronoi or voronoi:[min_area=<F>][,weighted]"))
    }
}

impl NeighbourRule {
    /// Whether j is among i's bonds exactly when i is among j's. Not for k-nearest lists, nor
    /// for Voronoi faces: face-sharing is symmetric, but a face can fall below `min_area` on
    /// one side only, and a face within rounding of a vertex can exist in one cell only.
    pub fn symmetric(self) -> bool {
        !matches!(
            self,
            NeighbourRule::Nearest(_) | NeighbourRule::Voronoi { .. }
        )
    }
}

/// A range the neighbour layer must cover, and what the reader can change when it is too long.
pub struct Need {
    pub length: f64,
    /// Why the layer reaches this far, and what to lower ("the range is r_max: lower …").
    pub cause: String,
}

/// The bond rule resolved on one frame, and the layer's reach.
pub struct NeighbourPlan {
    pub rule: NeighbourRule,
    /// The cutoff of a cutoff rule in file units (0 for the other rules).
    pub rule_cutoff: f64,
    /// The widest range asked for: what the neighbour layer must reach.
    pub reach: f64,
    /// What sets `reach`, for the message of a layer that cannot be built.
    pub cause: String,
}

/// Where each rule's bonds can come from; the plan takes the one its rule names.
#[derive(Default)]
pub struct BondSources<'a> {
    /// A distance rule's list (cutoff or first-min).
    pub distance: Option<NeighbourList>,
    /// The contacts' own list.
    pub contacts: Option<NeighbourList>,
    /// The k-nearest list, built with the layer.
    pub nearest: Option<NeighbourList>,
    /// The Voronoi rule's list, and each bond's face area.
    pub cells: Option<NeighbourList>,
    pub face_areas: Option<&'a [f64]>,
}

/// The bonds the bond order is computed over.
pub struct Bonds<'a> {
    pub list: NeighbourList,
    /// Per bond, its weight (the face area under `voronoi:…,weighted`); None: all equal.
    pub weights: Option<&'a [f64]>,
    /// The cutoff of a distance rule in file units.
    pub cutoff: Option<f64>,
}

impl NeighbourPlan {
    /// The plan for `rule` on `frame` (mean diameter `d`; `auto` resolved on it), its layer
    /// reaching the widest of `needs` and the rule's own cutoff. Refuses a range that is not
    /// finite and a k-nearest rule with more neighbours than the frame has particles.
    pub fn new(
        frame: &Frame,
        rule: NeighbourRule,
        d: f64,
        needs: Vec<Need>,
    ) -> Result<Self, NeighbourError> {
        let rule = match rule {
            NeighbourRule::Auto if frame.has_several_sizes() => {
                NeighbourRule::PairCutoff(DEFAULT_CUTOFF)
            }
            NeighbourRule::Auto => NeighbourRule::Cutoff(Length::Diameters(DEFAULT_CUTOFF)),
            given => given,
        };
        let rule_cutoff = match rule {
            NeighbourRule::Cutoff(l) => l.resolve(d),
            // The candidates of a pair-scaled cutoff: within F times the widest pair.
            NeighbourRule::PairCutoff(x) => x * 2.0 * frame.max_radius(),
            _ => 0.0,
        };
        let own = Need {
            length: rule_cutoff,
            cause: format!(
                "the range is the bond cutoff: lower the cutoff of {}",
                Setting::Neighbours
            ),
        };
        // The first of the widest: the order of `needs` says which cause is named on a tie.
        let mut widest: Option<Need> = None;
        for n in needs.into_iter().chain([own]) {
            if widest.as_ref().is_none_or(|w| n.length > w.length) {
                widest = Some(n);
            }
        }
        let Need {
            length: reach,
            cause,
        } = widest.expect("the rule's own need is there");
        if !reach.is_finite() {
            return Err(NeighbourError(format!(
                "the analysis range {reach:e} is not finite: the particle sizes overflow"
            )));
        }
        if let NeighbourRule::Nearest(k) = rule {
            if k + 1 > frame.len() {
                return Err(NeighbourError(format!(
                    "{} asks for {k} neighbours per particle, but the frame has {} particles: k must be at most {}",
                    Setting::Neighbours.with(format_args!("knn:{k}")),
                    frame.len(),
                    frame.len().saturating_sub(1)
                )));
            }
        }
        Ok(NeighbourPlan {
            rule,
            rule_cutoff,
            reach,
            cause,
        })
    }

    /// The neighbour layer at the plan's reach, widened until a k-nearest rule finds its k
    /// neighbours in it, and that rule's list.
    pub fn layer(
        &self,
        frame: &Frame,
    ) -> Result<(Neighbours, Option<NeighbourList>), NeighbourError> {
        let nb = layer_at(frame, self.reach)
            .map_err(|e| NeighbourError(format!("{e}; {}", self.cause)))?;
        self.with_nearest(frame, nb)
    }

    /// `nb` (a layer just built or rebuilt wider) with the k-nearest list of a `knn` rule,
    /// the layer doubled while some particle's k nearest lie beyond it.
    pub fn with_nearest(
        &self,
        frame: &Frame,
        mut nb: Neighbours,
    ) -> Result<(Neighbours, Option<NeighbourList>), NeighbourError> {
        let NeighbourRule::Nearest(k) = self.rule else {
            return Ok((nb, None));
        };
        loop {
            match NeighbourList::nearest(&nb, k) {
                Ok(l) => return Ok((nb, Some(l))),
                Err(e) => {
                    nb = Neighbours::build(frame, 2.0 * nb.margin()).map_err(|m| {
                        NeighbourError(format!("{e}; {m}: the {k} nearest neighbours of some particle lie that far in this box; use a smaller k or a cutoff rule"))
                    })?;
                }
            }
        }
    }

    /// The smallest face a Voronoi rule keeps (a fraction of the cell's surface); None for
    /// the other rules, which need no cells.
    pub fn voronoi_min_area(&self) -> Option<f64> {
        match self.rule {
            NeighbourRule::Voronoi { min_area, .. } => Some(min_area),
            _ => None,
        }
    }

    /// The cutoff of a cutoff rule that lies within `swept` (the range of a pair sweep that
    /// runs anyway, g(r)'s): its bonds are then that sweep's pairs, collected on the way.
    pub fn swept_cutoff(&self, swept: f64) -> Option<f64> {
        match self.rule {
            NeighbourRule::Cutoff(_) | NeighbourRule::PairCutoff(_)
                if self.rule_cutoff <= swept =>
            {
                Some(self.rule_cutoff)
            }
            _ => None,
        }
    }

    /// The range of a distance rule: its cutoff, or for `first-min` the frame's first minimum
    /// of g(r) (`first_min`, file units); None for the other rules.
    pub fn distance_range(&self, first_min: f64) -> Result<Option<f64>, NeighbourError> {
        match self.rule {
            NeighbourRule::Cutoff(_) | NeighbourRule::PairCutoff(_) => Ok(Some(self.rule_cutoff)),
            NeighbourRule::FirstMin if first_min.is_finite() => Ok(Some(first_min)),
            NeighbourRule::FirstMin => Err(NeighbourError(format!(
                "{} needs a first minimum of g(r), and this frame has too few particles for one",
                Setting::Neighbours.with("first-min")
            ))),
            _ => Ok(None),
        }
    }

    /// The bonds of the rule, taken from the source it names (which the caller built on the
    /// layer `nb`), weighted by face area under `voronoi:…,weighted`; `range` is the distance
    /// rule's.
    pub fn bonds<'a>(
        &self,
        nb: &Neighbours,
        from: BondSources<'a>,
        range: Option<f64>,
    ) -> Bonds<'a> {
        let (list, weights, cutoff) = match self.rule {
            NeighbourRule::PairCutoff(x) => (
                from.distance
                    .expect("a distance rule builds its list")
                    .within_pair_scale(nb, x),
                None,
                None,
            ),
            NeighbourRule::Auto => unreachable!("resolved when the plan is made"),
            NeighbourRule::Cutoff(_) | NeighbourRule::FirstMin => (
                from.distance.expect("a distance rule builds its list"),
                None,
                range,
            ),
            NeighbourRule::Contacts => (
                from.contacts.expect("the contacts rule builds its list"),
                None,
                None,
            ),
            NeighbourRule::Nearest(_) => (
                from.nearest.expect("knn list built with the layer"),
                None,
                None,
            ),
            NeighbourRule::Voronoi { weighted, .. } => (
                from.cells
                    .expect("the Voronoi rule builds its list with the cells"),
                from.face_areas.filter(|_| weighted),
                None,
            ),
        };
        Bonds {
            list,
            weights,
            cutoff,
        }
    }
}

/// The neighbour layer for range `reach`, after the crowding check: before anything allocates
/// per pair, a crowd of coincident particles would need N² pairs.
pub fn layer_at(frame: &Frame, reach: f64) -> Result<Neighbours, NeighbourError> {
    super::check_crowding(frame, reach, frame.mean_diameter())?;
    Neighbours::build(frame, reach)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rules_parse_and_print() {
        for s in [
            "cutoff:1.2d",
            "knn:12",
            "contacts",
            "first-min",
            "cutoff:3e-05",
        ] {
            let r: NeighbourRule = s.parse().unwrap();
            assert_eq!(r.to_string().parse::<NeighbourRule>().unwrap(), r);
        }
        assert!("knn:0".parse::<NeighbourRule>().is_err());
        assert!("near:3".parse::<NeighbourRule>().is_err());
    }

    /// The reach is the widest need, named by its cause; the rule's cutoff counts as one.
    #[test]
    fn the_reach_is_the_widest_need_and_names_its_cause() {
        let points: Vec<[f64; 3]> = (0..27)
            .map(|i| {
                [
                    (i % 3) as f64 + 0.5,
                    (i / 3 % 3) as f64 + 0.5,
                    (i / 9) as f64 + 0.5,
                ]
            })
            .collect();
        let frame = Frame::new(crate::SimBox::periodic_cube(3.0), points, vec![0.5; 27]);
        let need = |length: f64, cause: &str| Need {
            length,
            cause: cause.into(),
        };
        let rule: NeighbourRule = "cutoff:2.5d".parse().unwrap();
        let p = NeighbourPlan::new(
            &frame,
            rule,
            1.0,
            vec![need(2.0, "r_max"), need(1.1, "contacts")],
        )
        .unwrap();
        assert_eq!((p.reach, p.rule_cutoff), (2.5, 2.5));
        assert!(p.cause.contains("bond cutoff"), "{}", p.cause);
        assert_eq!(p.swept_cutoff(3.0), Some(2.5));
        assert_eq!(p.swept_cutoff(2.0), None);
        let p = NeighbourPlan::new(
            &frame,
            NeighbourRule::Contacts,
            1.0,
            vec![need(3.0, "r_max")],
        )
        .unwrap();
        assert_eq!((p.reach, p.cause.as_str()), (3.0, "r_max"));
        assert_eq!(p.distance_range(1.3).unwrap(), None);
        let first_min = NeighbourPlan::new(&frame, NeighbourRule::FirstMin, 1.0, vec![]).unwrap();
        assert_eq!(first_min.distance_range(1.3).unwrap(), Some(1.3));
        assert!(first_min.distance_range(f64::NAN).is_err());
        assert!(NeighbourPlan::new(&frame, NeighbourRule::Nearest(27), 1.0, vec![]).is_err());
        assert!(NeighbourPlan::new(&frame, rule, 1.0, vec![need(f64::INFINITY, "x")]).is_err());
    }
}
