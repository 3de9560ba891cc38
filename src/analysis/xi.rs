//! The pair distribution of a polydisperse packing in the reduced distance
//! ξ = |r_ij| / (r_i + r_j), which puts every contact at ξ = 1 whatever the two sizes, overall
//! and per pair of size classes (partial g), with contact numbers per class pair.
//!
//! g(ξ_k) = H_k / E_k, H_k the ordered (centre, neighbour) pairs with ξ in bin k and E_k their
//! ideal-gas expectation: a neighbour j of radius r_j lies in the bin when |r_ij| lies in
//! [ξ_lo σ_ij, ξ_hi σ_ij), σ_ij = r_i + r_j, a shell of volume (4π/3)(ξ_hi³ − ξ_lo³) σ_ij³. Summed
//! over the neighbours of class b (number fraction x_b of the density ρ_nb of g(r)):
//! E_k = ρ_nb x_b (4π/3)(ξ_hi³ − ξ_lo³) Σ_{centres i} ⟨(r_i + r)³⟩_b, and
//! ⟨(r_i + r)³⟩_b = r_i³ + 3 r_i² ⟨r⟩_b + 3 r_i ⟨r²⟩_b + ⟨r³⟩_b from the moments of class b —
//! exact, no pair sum. For equal radii ξ = r/d and g(ξ) is g(r). Centres are chosen as for g(r),
//! at least ξ_max · 2 r_max inside the walls or the region.
//!
//! The peak, first minimum and CN are read off each g(ξ) with the rules of g(r)
//! ([`super::rdf::RdfMetrics`], smoothing over 0.05 in ξ).

use super::edge::EdgeCorrection;
use super::rdf::{CentreRegion, CentreSelection, Rdf, RdfMetrics, RegionCentres};
use crate::frame::Frame;
use crate::neighbours::Neighbours;
use crate::setting::Setting;
use rayon::prelude::*;
use serde::Serialize;

/// How particles are put into size classes.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum SizeClasses {
    /// Each distinct radius when there are at most [`AUTO_DISTINCT`]; otherwise the quartiles.
    Auto,
    /// Radius edges (file units), ascending: class k holds edges[k−1] ≤ r < edges[k].
    Edges(Vec<f64>),
}

/// The most distinct radii `auto` gives a class each.
pub const AUTO_DISTINCT: usize = 6;

impl std::str::FromStr for SizeClasses {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if s.trim() == "auto" {
            return Ok(SizeClasses::Auto);
        }
        let edges = s
            .split(',')
            .map(|t| {
                t.trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite() && *v > 0.0)
                    .ok_or_else(|| {
                        format!("size classes '{s}': '{t}' is not a positive radius; expected auto or radius edges in file units, e.g. 0.4,0.6")
                    })
            })
            .collect::<Result<Vec<f64>, String>>()?;
        if edges.windows(2).any(|w| w[1] <= w[0]) {
            return Err(format!("size classes '{s}': the edges must increase"));
        }
        Ok(SizeClasses::Edges(edges))
    }
}

impl std::fmt::Display for SizeClasses {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SizeClasses::Auto => f.write_str("auto"),
            SizeClasses::Edges(e) => {
                let t: Vec<String> = e.iter().map(|x| x.to_string()).collect();
                f.write_str(&t.join(","))
            }
        }
    }
}

/// g(ξ) settings.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct XiSettings {
    /// Upper end of the ξ range [0, ξ_max) (at least 1.5, so that contacts are inside).
    pub xi_max: f64,
    /// Bin width in ξ.
    pub dxi: f64,
    /// Partial g(ξ) and contact numbers per pair of size classes, when given.
    pub classes: Option<SizeClasses>,
}

impl Default for XiSettings {
    fn default() -> Self {
        XiSettings {
            xi_max: 2.5,
            dxi: 0.01,
            classes: None,
        }
    }
}

impl XiSettings {
    fn bins(&self) -> usize {
        (self.xi_max / self.dxi).round().max(1.0) as usize
    }
}

/// One size class.
#[derive(Clone, Debug, Serialize)]
pub struct SizeClass {
    /// Radius range [r_lo, r_hi) (file units); open ends are null.
    pub r_lo: Option<f64>,
    pub r_hi: Option<f64>,
    /// Particles of the class among the analysed ones.
    pub particles: usize,
    pub mean_radius: f64,
    /// Mean contact number of its particles (contacts with any class).
    pub z_mean: f64,
    /// Mean local φ of its unclipped Voronoi cells (with `--voronoi`).
    pub local_phi_mean: Option<f64>,
    /// The k-Gamma shape of those cells' reduced volumes (with `--voronoi`).
    pub k_gamma: Option<f64>,
}

/// g(ξ) overall and per ordered class pair (a = centre class, b = neighbour class).
#[derive(Clone, Debug)]
pub struct XiRdf {
    pub all: Rdf,
    pub classes: Vec<SizeClass>,
    /// (a, b, g(ξ) of centres of class a and neighbours of class b, contacts per particle of
    /// class a with particles of class b).
    pub pairs: Vec<(usize, usize, Rdf, f64)>,
    /// Class of each particle, in file order.
    pub class_of: Vec<u16>,
    /// The frame's radii span more than 1.05:1, so that its summary leads with g(ξ)'s peak,
    /// minimum and CN (g(r)'s first minimum can fall between the size pairs' contact peaks).
    pub leads: bool,
}

/// Numbers read off a g(ξ), in ξ.
#[derive(Clone, Debug, Serialize)]
pub struct XiMetrics {
    pub peak_g: f64,
    pub peak_xi: f64,
    pub first_min_g: f64,
    pub first_min_xi: f64,
    pub cn_first_min: f64,
}

impl From<RdfMetrics> for XiMetrics {
    fn from(m: RdfMetrics) -> Self {
        XiMetrics {
            peak_g: m.peak_g,
            peak_xi: m.peak_r,
            first_min_g: m.first_min_g,
            first_min_xi: m.first_min_r,
            cn_first_min: m.cn_first_min,
        }
    }
}

/// The class edges for these radii.
fn class_edges(classes: &SizeClasses, radii: &[f64]) -> Vec<f64> {
    match classes {
        SizeClasses::Edges(e) => e.clone(),
        SizeClasses::Auto => {
            let mut sorted: Vec<f64> = radii.to_vec();
            sorted.sort_by(f64::total_cmp);
            let mut distinct = sorted.clone();
            distinct.dedup();
            if distinct.len() <= AUTO_DISTINCT {
                distinct.windows(2).map(|w| (w[0] + w[1]) / 2.0).collect()
            } else {
                let q = |f: f64| sorted[((sorted.len() - 1) as f64 * f).round() as usize];
                let mut e = vec![q(0.25), q(0.5), q(0.75)];
                e.dedup();
                e
            }
        }
    }
}

impl XiRdf {
    /// Counts on the layer `nb` (margin at least ξ_max · 2 r_max); `inside` marks, in file
    /// order, the analysed particles (a region's), `tolerance` the contact tolerance, `edge`
    /// how the faces of a region or a walled box are handled (as for g(r)).
    pub fn compute(
        frame: &Frame,
        nb: &Neighbours,
        settings: &XiSettings,
        (region, inside): (Option<&RegionCentres>, Option<&[bool]>),
        tolerance: f64,
        edge: EdgeCorrection,
    ) -> Result<XiRdf, String> {
        let edges = match &settings.classes {
            Some(c) => class_edges(c, &frame.radii),
            None => Vec::new(),
        };
        let class = |r: f64| edges.iter().filter(|&&e| e <= r).count() as u16;
        let class_of: Vec<u16> = frame.radii.iter().map(|&r| class(r)).collect();
        let window = region.map(|r| (r.region, r.name.as_str()));
        if let Some(w) = super::edge::edge_window(frame, edge, false, window) {
            let classes = Classes {
                edges: &edges,
                class_of,
            };
            return Self::compute_in_window(frame, nb, settings, inside, tolerance, classes, w);
        }
        let n = frame.len();
        let reach = settings.xi_max * 2.0 * frame.max_radius();
        let sel = CentreSelection::new(frame, reach, region)?;
        let bins = settings.bins();
        let sweep = Sweep {
            nb,
            settings,
            sel: &sel,
            inside,
            moments: class_moments(&frame.radii, &class_of, edges.len() + 1, inside),
            class_of: &class_of,
            n,
            max_r: frame.max_radius(),
            bins,
            dxi: settings.xi_max / bins as f64,
            contact_factor: 1.0 + tolerance,
        };
        let acc = sweep.run();
        let total_centres: u64 = acc.centres.iter().sum();
        if total_centres == 0 {
            return Err(format!(
                "no particle lies {reach:.6e} (ξ_max · 2 r_max) inside the walls or region for g(ξ); lower {}",
                Setting::XiMax
            ));
        }
        let rho = sel.rho_nb(total_centres, n);
        let (pairs, all_counts, all_ideal) = sweep.pair_histograms(&acc, rho);
        let classes = sweep.classes(&acc, &edges);
        let all = sweep.histogram(
            (all_counts, all_ideal, None),
            total_centres,
            sel.description.clone(),
        );
        Ok(XiRdf::of(settings, all, classes, pairs, class_of))
    }

    /// The result, with the class pairs' partials when size classes were asked for.
    fn of(
        settings: &XiSettings,
        all: Rdf,
        classes: Vec<SizeClass>,
        pairs: Vec<(usize, usize, Rdf, f64)>,
        class_of: Vec<u16>,
    ) -> XiRdf {
        XiRdf {
            all,
            classes,
            pairs: if settings.classes.is_some() {
                pairs
            } else {
                Vec::new()
            },
            class_of,
            leads: false,
        }
    }

    /// The edge-corrected g(ξ) of the window `w`: every ordered pair of its particles counted,
    /// each bin normalised by the window's expectation ([`super::xi_window`]). The contacts
    /// per class pair are counted on the frame's layer, with neighbours outside the window.
    fn compute_in_window(
        frame: &Frame,
        nb: &Neighbours,
        settings: &XiSettings,
        inside: Option<&[bool]>,
        tolerance: f64,
        classes: Classes,
        w: super::edge::EdgeWindow,
    ) -> Result<XiRdf, String> {
        let Classes { edges, class_of } = classes;
        let class = |r: f64| edges.iter().filter(|&&e| e <= r).count() as u16;
        let k = edges.len() + 1;
        let bins = settings.bins();
        let selection = |all: bool| CentreSelection {
            inside: Box::new(move |_: &[f64; 3]| all),
            volume: w.window.volume(),
            description: w.description.clone(),
            lo: w.lo,
            hi: w.hi,
            density: None,
        };
        let sweep = |nb, sel, inside, class_of, members: &Frame| Sweep {
            nb,
            settings,
            sel,
            inside,
            moments: class_moments(&members.radii, class_of, k, inside),
            class_of,
            n: members.len(),
            max_r: members.max_radius(),
            bins,
            dxi: settings.xi_max / bins as f64,
            contact_factor: 1.0 + tolerance,
        };
        let (no_centres, every_member) = (selection(false), selection(true));
        let touching = sweep(nb, &no_centres, inside, &class_of, frame);
        let contacts = touching.run();
        let own;
        let (layer, members) = match &w.members {
            Some(f) => {
                let reach = settings.xi_max * 2.0 * f.max_radius() * (1.0 + 1e-9);
                own = Neighbours::build(f, reach).map_err(|e| e.to_string())?;
                (&own, f)
            }
            None => (nb, frame),
        };
        let member_class: Vec<u16> = members.radii.iter().map(|&r| class(r)).collect();
        let counting = sweep(layer, &every_member, None, &member_class, members);
        let counted = counting.run();
        let groups = super::xi_window::RadiusGroups::of(&members.radii, class);
        let table = w
            .window
            .shared_shell_table(settings.xi_max * 2.0 * members.max_radius());
        let mut pairs = Vec::new();
        let mut all = (vec![0u64; bins], vec![0.0; bins], vec![0.0; bins]);
        for (a, b) in (0..k).flat_map(|a| (0..k).map(move |b| (a, b))) {
            let counts = counted.counts[(a * k + b) * bins..(a * k + b + 1) * bins].to_vec();
            let (ideal, bulk) = groups.expectations(
                (a as u16, b as u16),
                (bins, counting.dxi),
                &table,
                w.window.volume(),
            );
            // Without the correction the window is normalised as if it had no faces.
            let ideal = if w.corrected { ideal } else { bulk.clone() };
            for bin in 0..bins {
                all.0[bin] += counts[bin];
                all.1[bin] += ideal[bin];
                all.2[bin] += bulk[bin];
            }
            let z = contacts.contacts[a * k + b] as f64 / touching.moments[a][0];
            let what = format!("class {a} with class {b}");
            let h = counting.histogram((counts, ideal, Some(bulk)), counted.centres[a], what);
            pairs.push((a, b, h, z));
        }
        if w.particles == 0 {
            return Err(format!(
                "no particle lies in the window of g(ξ) ({})",
                w.description
            ));
        }
        let centres = w.particles as u64;
        let all = counting.histogram((all.0, all.1, Some(all.2)), centres, w.description.clone());
        let classes = touching.classes(&contacts, edges);
        Ok(XiRdf::of(settings, all, classes, pairs, class_of))
    }
}

/// The class edges (radii, file units) and each particle's class, in file order.
struct Classes<'a> {
    edges: &'a [f64],
    class_of: Vec<u16>,
}

/// Count, Σr, Σr², Σr³ of each size class over the analysed particles (`inside`, or all):
/// the neighbour population whose radius moments make g(ξ)'s ideal-gas expectation exact.
fn class_moments(
    radii: &[f64],
    class_of: &[u16],
    k: usize,
    inside: Option<&[bool]>,
) -> Vec<[f64; 4]> {
    let mut moments = vec![[0.0f64; 4]; k];
    for i in (0..radii.len()).filter(|&i| inside.is_none_or(|m| m[i])) {
        let r = radii[i];
        let m = &mut moments[class_of[i] as usize];
        m[0] += 1.0;
        m[1] += r;
        m[2] += r * r;
        m[3] += r * r * r;
    }
    moments
}

/// The pair counts of g(ξ) by class pair (a centre of class a, a neighbour of class b).
struct XiCounts {
    /// Per (a, b, bin).
    counts: Vec<u64>,
    /// Contacts per (a, b).
    contacts: Vec<u64>,
    /// Centres per class.
    centres: Vec<u64>,
    /// Σ over centres of class a of ⟨(r_i + r)³⟩_b, per (a, b).
    sigma3: Vec<f64>,
}

impl XiCounts {
    fn zero(k: usize, bins: usize) -> XiCounts {
        XiCounts {
            counts: vec![0; k * k * bins],
            contacts: vec![0; k * k],
            centres: vec![0; k],
            sigma3: vec![0.0; k * k],
        }
    }

    fn add(&mut self, b: &XiCounts) {
        fn add_to<T: Copy + std::ops::AddAssign>(to: &mut [T], from: &[T]) {
            to.iter_mut().zip(from).for_each(|(x, &y)| *x += y);
        }
        add_to(&mut self.counts, &b.counts);
        add_to(&mut self.contacts, &b.contacts);
        add_to(&mut self.centres, &b.centres);
        add_to(&mut self.sigma3, &b.sigma3);
    }
}

/// One frame's g(ξ) sweep: what it reads, with the constants of its inner loop worked out once.
struct Sweep<'a> {
    nb: &'a Neighbours,
    settings: &'a XiSettings,
    sel: &'a CentreSelection,
    inside: Option<&'a [bool]>,
    moments: Vec<[f64; 4]>,
    class_of: &'a [u16],
    /// The particles, the largest radius, the bins and their width in ξ.
    n: usize,
    max_r: f64,
    bins: usize,
    dxi: f64,
    /// 1 + the contact tolerance.
    contact_factor: f64,
}

impl Sweep<'_> {
    /// Every analysed particle's pairs within ξ_max, binned by class pair. Blocks of ranks in
    /// order, each summed alone and the blocks added in order: the floating-point sums do not
    /// depend on the thread count.
    fn run(&self) -> XiCounts {
        const BLOCK: usize = 4096;
        let (n, k, bins) = (self.n, self.moments.len(), self.bins);
        let blocks: Vec<XiCounts> = (0..n.div_ceil(BLOCK))
            .into_par_iter()
            .map(|blk| {
                let mut acc = XiCounts::zero(k, bins);
                for rank in blk * BLOCK..((blk + 1) * BLOCK).min(n) {
                    self.rank(rank, &mut acc);
                }
                acc
            })
            .collect();
        let mut acc = XiCounts::zero(k, bins);
        for b in &blocks {
            acc.add(b);
        }
        acc
    }

    /// One rank's centre moments and pairs, added to `acc`.
    fn rank(&self, rank: usize, acc: &mut XiCounts) {
        let (nb, k, moments) = (self.nb, self.moments.len(), &self.moments);
        let (bins, dxi, f) = (self.bins, self.dxi, self.contact_factor);
        let p = nb.point_of_rank(rank);
        let i = nb.origin(p);
        if !self.inside.is_none_or(|m| m[i]) {
            return;
        }
        let x = nb.points()[p];
        let ri = nb.radius(p);
        let a = self.class_of[i] as usize;
        let centre = (self.sel.inside)(&x);
        if centre {
            acc.centres[a] += 1;
            for (b, m) in moments.iter().enumerate() {
                if m[0] > 0.0 {
                    acc.sigma3[a * k + b] += ri * ri * ri
                        + 3.0 * ri * ri * m[1] / m[0]
                        + 3.0 * ri * m[2] / m[0]
                        + m[3] / m[0];
                }
            }
        }
        // A particle that is no centre is swept for its contacts alone.
        let range = if centre {
            self.settings.xi_max * (ri + self.max_r)
        } else {
            f * (ri + self.max_r)
        };
        nb.for_each_within(p, range, |q, d2| {
            let j = nb.origin(q);
            let sigma = ri + nb.radius(q);
            let b = self.class_of[j] as usize;
            if d2 <= sigma * sigma * f * f {
                acc.contacts[a * k + b] += 1;
            }
            if centre {
                let xi = d2.sqrt() / sigma;
                let bin = (xi / dxi) as usize;
                if bin < bins {
                    acc.counts[(a * k + b) * bins + bin] += 1;
                }
            }
        })
        .map_err(|e| e.to_string())
        .expect("layer built for the ξ range");
    }

    /// The size classes of the analysed particles, with their contacts in `acc`.
    fn classes(&self, acc: &XiCounts, edges: &[f64]) -> Vec<SizeClass> {
        let (k, moments) = (self.moments.len(), &self.moments);
        (0..k)
            .map(|c| SizeClass {
                r_lo: (c > 0).then(|| edges[c - 1]),
                r_hi: (c < edges.len()).then(|| edges[c]),
                particles: moments[c][0] as usize,
                mean_radius: moments[c][1] / moments[c][0],
                z_mean: (0..k).map(|b| acc.contacts[c * k + b]).sum::<u64>() as f64 / moments[c][0],
                local_phi_mean: None,
                k_gamma: None,
            })
            .collect()
    }

    /// A g(ξ) histogram of these counts, expectations (and bulk expectations, with the edge
    /// correction) over `centres` centres.
    fn histogram(
        &self,
        (counts, ideal, shells): (Vec<u64>, Vec<f64>, Option<Vec<f64>>),
        centres: u64,
        what: String,
    ) -> Rdf {
        Rdf {
            r_max: self.settings.xi_max,
            dr: self.dxi,
            // ξ is already reduced: "r/d" of these histograms is ξ itself.
            mean_diameter: 1.0,
            counts,
            ideal,
            shells,
            centres,
            frames: 1,
            region: CentreRegion {
                lo: self.sel.lo,
                hi: self.sel.hi,
                volume: self.sel.volume,
                description: what,
            },
            sample: None,
            rounding: None,
        }
    }

    /// The histogram and contact number Z of each class pair (a, b), and the counts and
    /// expectations summed over the pairs (g(ξ) of all pairs).
    #[allow(clippy::type_complexity)]
    fn pair_histograms(
        &self,
        acc: &XiCounts,
        rho: f64,
    ) -> (Vec<(usize, usize, Rdf, f64)>, Vec<u64>, Vec<f64>) {
        let (k, moments) = (self.moments.len(), &self.moments);
        let (bins, dxi) = (self.bins, self.dxi);
        let population: f64 = moments.iter().map(|m| m[0]).sum();
        let shell = |bin: usize| {
            let (x0, x1) = (bin as f64 * dxi, (bin + 1) as f64 * dxi);
            4.0 / 3.0 * std::f64::consts::PI * (x1.powi(3) - x0.powi(3))
        };
        let mut pairs = Vec::new();
        let mut all_counts = vec![0u64; bins];
        let mut all_ideal = vec![0.0f64; bins];
        for a in 0..k {
            for b in 0..k {
                let x_b = moments[b][0] / population;
                let counts: Vec<u64> =
                    acc.counts[(a * k + b) * bins..(a * k + b + 1) * bins].to_vec();
                let ideal: Vec<f64> = (0..bins)
                    .map(|bin| rho * x_b * shell(bin) * acc.sigma3[a * k + b])
                    .collect();
                for bin in 0..bins {
                    all_counts[bin] += counts[bin];
                    all_ideal[bin] += ideal[bin];
                }
                let z = acc.contacts[a * k + b] as f64 / moments[a][0];
                let what = format!("class {a} with class {b}");
                let h = self.histogram((counts, ideal, None), acc.centres[a], what);
                pairs.push((a, b, h, z));
            }
        }
        (pairs, all_counts, all_ideal)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classes_parse_and_auto_splits_distinct_radii() {
        assert_eq!("auto".parse::<SizeClasses>().unwrap(), SizeClasses::Auto);
        assert_eq!(
            "0.4,0.6".parse::<SizeClasses>().unwrap(),
            SizeClasses::Edges(vec![0.4, 0.6])
        );
        assert!("0.6,0.4".parse::<SizeClasses>().is_err());
        assert!("x".parse::<SizeClasses>().is_err());
        assert_eq!(
            class_edges(&SizeClasses::Auto, &[0.5, 0.3, 0.5, 0.3]),
            vec![0.4]
        );
        let many: Vec<f64> = (0..100).map(|i| 1.0 + i as f64).collect();
        assert_eq!(class_edges(&SizeClasses::Auto, &many).len(), 3);
    }
}
