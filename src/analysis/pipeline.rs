//! One frame's analysis as named stages on one neighbour layer:
//! scope → neighbours → voronoi → rdf → bonds → contacts (and rattlers) → steinhardt (and ξ)
//! → gather.
//!
//! Each stage is a function of the frame, the settings and what the stages before it made,
//! and returns what it made. [`run`] sequences them. It is the one place that times them and
//! asks for cancellation between them (the long kernels poll the same request inside).
//!
//! The order has reasons:
//! - the cells come before g(r): when they need a wider layer than g(r) and the bonds, that
//!   layer then serves every stage;
//! - g(r) comes before the bonds: its sweep collects the pairs of a cutoff rule within r_max,
//!   and `first-min` needs its first minimum;
//! - the contacts come after the bonds: they are read off a wider bond list when there is one.

use super::checks::{check_scales, rdf_tail_warning, Window};
use super::contacts::Contacts;
use super::fabric::End;
use super::frame::{FrameAnalysis, RattlerSummary, StageTimes};
use super::lone::region_members;
use super::made::{Candidates, Cells, Layer, Made, Order, Pairs, Scope, Touching};
use super::rdf::Rdf;
use super::region::Resolved;
use super::settings::{AnalysisError, AnalysisSettings, Cancel};
use super::steinhardt::Steinhardt;
use super::voronoi::{NeedsMargin, Tessellation};
use super::xi::XiRdf;
use crate::frame::Frame;
use crate::neighbours::plan::{layer_at, BondSources, Bonds, Need, NeighbourPlan};
use crate::neighbours::{NeighbourList, Neighbours};
use crate::setting::Setting;
use rayon::prelude::*;
use std::time::Instant;

/// Times each stage into its slot of [`StageTimes`] and asks for cancellation after it.
struct Clock<'c> {
    times: StageTimes,
    started: Instant,
    cancel: &'c dyn Cancel,
}

impl Clock<'_> {
    fn stage<T>(
        &mut self,
        slot: fn(&mut StageTimes) -> &mut f64,
        work: impl FnOnce() -> Result<T, AnalysisError>,
    ) -> Result<T, AnalysisError> {
        let made = work()?;
        *slot(&mut self.times) += self.started.elapsed().as_secs_f64();
        self.started = Instant::now();
        stop(self.cancel)?;
        Ok(made)
    }

    /// The last stage, timed, and every stage's time.
    fn last<T>(
        mut self,
        slot: fn(&mut StageTimes) -> &mut f64,
        work: impl FnOnce() -> T,
    ) -> (T, StageTimes) {
        let made = work();
        *slot(&mut self.times) += self.started.elapsed().as_secs_f64();
        (made, self.times)
    }
}

fn stop(cancel: &dyn Cancel) -> Result<(), AnalysisError> {
    if cancel.cancelled() {
        Err(AnalysisError::Cancelled)
    } else {
        Ok(())
    }
}

/// Every stage of the analysis of `frame`, in order (see the module's documentation).
pub(super) fn run(
    frame: &Frame,
    settings: &AnalysisSettings,
    cancel: &dyn Cancel,
) -> Result<FrameAnalysis, AnalysisError> {
    let mut warnings = Vec::new();
    let scope = scope(frame, settings, &mut warnings)?;
    let mut clock = Clock {
        times: StageTimes::default(),
        started: Instant::now(),
        cancel,
    };
    let mut layer = clock.stage(|t| &mut t.neighbours, || neighbours(frame, &scope))?;
    let cells = clock.stage(
        |t| &mut t.voronoi,
        || voronoi(frame, settings, &scope, &mut layer, cancel),
    )?;
    let nb = &layer.nb;
    let (pairs, swept) = clock.stage(
        |t| &mut t.rdf,
        || rdf(frame, settings, &scope, nb, &mut warnings),
    )?;
    let mut candidates = clock.stage(|t| &mut t.bond_list, || bonds(&scope, nb, &pairs, swept))?;
    let mut touching = clock.stage(
        |t| &mut t.contacts,
        || contacts(frame, settings, &scope, nb, &pairs, &candidates),
    )?;
    let removed = touching.rattlers.as_ref().map(|(_, s)| s);
    warnings.extend(super::checks::rattler_warning(removed, settings));
    let order = clock.stage(
        |t| &mut t.steinhardt,
        || {
            let sources = BondSources {
                distance: candidates.list.take(),
                contacts: touching.contacts.list.take(),
                nearest: layer.knn.take(),
                cells: cells.list,
                face_areas: cells.face_areas.as_deref(),
            };
            let bonds = scope.plan.bonds(nb, sources, candidates.range);
            steinhardt(frame, settings, &scope, nb, bonds, &pairs)
        },
    )?;
    let made = Made {
        tess: cells.tess,
        pairs,
        touching,
        order,
        warnings,
    };
    // The last stage: what it returns is the result, cancelled or not.
    let (mut analysis, times) = clock.last(
        |t| &mut t.gather,
        || super::gather::gather(frame, settings, &scope, nb, made),
    );
    analysis.times = times;
    Ok(analysis)
}

/// The scales checked, the region's members found (and its filling judged), and the range
/// each analysis needs, before anything is built.
fn scope(
    frame: &Frame,
    settings: &AnalysisSettings,
    warnings: &mut Vec<String>,
) -> Result<Scope, AnalysisError> {
    check_scales(frame)?;
    let d = frame.mean_diameter();
    let (r_max, _, _) = Rdf::bins_for(&settings.rdf, d)?;
    let max_r = frame.max_radius();
    let region = region_members(frame, settings.region.as_ref(), d)?;
    warnings.extend(fill_warning(frame, settings, region.as_ref()));
    let contact_reach = 2.0 * max_r * (1.0 + settings.contacts.tolerance) * (1.0 + 1e-9);
    let (xi, spread_warning) = super::checks::xi_for(frame, settings, r_max);
    warnings.extend(spread_warning);
    let xi_reach = xi
        .as_ref()
        .map_or(0.0, |x| x.xi_max * 2.0 * max_r * (1.0 + 1e-9));
    // In this order the first of the widest names the cause of a layer too wide to build.
    let needs = vec![
        Need {
            length: r_max,
            cause: format!("the range is r_max: lower {}", Setting::Rmax),
        },
        Need {
            length: xi_reach,
            cause: format!(
                "the range is the g(ξ) range, ξ_max sums of the largest radii: lower {}",
                Setting::XiMax
            ),
        },
        Need {
            length: contact_reach,
            cause: "the range is the contact range of the largest sphere: check the particle sizes"
                .into(),
        },
    ];
    let plan = NeighbourPlan::new(frame, settings.steinhardt.rule, d, needs)
        .map_err(|e| AnalysisError::Refused(e.to_string()))?;
    Ok(Scope {
        d,
        r_max,
        max_r,
        region,
        contact_reach,
        plan,
        xi,
        surface_reach: surface_reach(frame, settings, d),
    })
}

/// The reach of a surface cell: the setting where a free surface can face empty space (a box
/// with a non-periodic axis, or a region), and none in a wholly periodic box, whose cells are
/// all closed however dilute it is (a gas at φ 0.1 has cells reaching past 2 d).
fn surface_reach(frame: &Frame, settings: &AnalysisSettings, d: f64) -> f64 {
    let open = settings.region.is_some() || frame.simbox.periodic.iter().any(|&p| !p);
    if open {
        settings.surface_reach.resolve(d)
    } else {
        f64::INFINITY
    }
}

/// Whether the region (or the whole box) is filled unevenly, as [`super::region::fill_warning`]
/// judges it.
fn fill_warning(
    frame: &Frame,
    settings: &AnalysisSettings,
    region: Option<&(Resolved, Vec<bool>, usize)>,
) -> Option<String> {
    let whole = Resolved::whole_box(&frame.simbox);
    let all;
    let (reg, inside) = match region {
        Some((r, k, _)) => (r, k.as_slice()),
        None => {
            all = vec![true; frame.len()];
            (&whole, all.as_slice())
        }
    };
    super::region::fill_warning(reg, &frame.positions, inside, settings.region.as_ref())
}

/// The neighbour layer the plan asks for (the crowding check timed with it), with the
/// k-nearest list of a `knn` rule.
fn neighbours(frame: &Frame, scope: &Scope) -> Result<Layer, AnalysisError> {
    let (nb, knn) = scope.plan.layer(frame).map_err(|e| e.to_string())?;
    Ok(Layer { nb, knn })
}

/// The radical Voronoi cells (with `--voronoi` or a `voronoi` rule). A cell that reaches past
/// the layer asks for a wider one, which then replaces the layer for every later stage.
fn voronoi(
    frame: &Frame,
    settings: &AnalysisSettings,
    scope: &Scope,
    layer: &mut Layer,
    cancel: &dyn Cancel,
) -> Result<Cells, AnalysisError> {
    let rule_min_area = scope.plan.voronoi_min_area();
    if !settings.voronoi && rule_min_area.is_none() {
        return Ok(Cells {
            tess: None,
            list: None,
            face_areas: None,
        });
    }
    let eps = Tessellation::default_eps(scope.d);
    let tess = loop {
        let cells = Tessellation::compute(
            &layer.nb,
            &frame.simbox,
            scope.max_r,
            eps,
            rule_min_area.is_some(),
        );
        // A stopped tessellation is missing cells: not to be looked at.
        stop(cancel)?;
        match cells {
            Ok(t) => break t,
            Err(NeedsMargin(m)) => {
                if !m.is_finite() {
                    return Err(AnalysisError::Refused(
                        "the Voronoi cells need an unbounded neighbour range".into(),
                    ));
                }
                let margin = (m * 1.01).min(2.0 * layer.nb.margin());
                let nb = layer_at(frame, margin).map_err(|e| {
                    format!("{e}: the radical Voronoi cells of these {} particles reach that far from their centres (cells about the size of the box: too few particles for the periodic images the neighbour layer keeps); analyse a frame with more particles, or leave out the Voronoi analysis", frame.len())
                })?;
                (layer.nb, layer.knn) = scope
                    .plan
                    .with_nearest(frame, nb)
                    .map_err(|e| e.to_string())?;
            }
        }
    };
    let (list, face_areas) = match rule_min_area {
        Some(min_area) => {
            let (list, areas) = tess.neighbour_list(min_area);
            (Some(list), Some(areas))
        }
        None => (None, None),
    };
    Ok(Cells {
        tess: Some(tess),
        list,
        face_areas,
    })
}

/// g(r) over the region's centres or a sample of them, and the ranks every per-particle
/// metric is over. With `--centres` the sweep collects the sampled particles' bonds (complete
/// lists for them alone).
fn rdf(
    frame: &Frame,
    settings: &AnalysisSettings,
    scope: &Scope,
    nb: &Neighbours,
    warnings: &mut Vec<String>,
) -> Result<(Pairs, Vec<[u32; 2]>), AnalysisError> {
    let in_region = scope.in_region();
    let sample = settings.rdf.centres.map(|cs| {
        super::rdf::sample_members(nb, cs, frame.len(), |i| in_region.is_none_or(|k| k[i]))
    });
    let mask: Option<Vec<bool>> = match (&sample, in_region) {
        (Some((flags, _, _)), _) => Some(
            (0..nb.len())
                .into_par_iter()
                .map(|r| flags[nb.point_of_rank(r)] > 0)
                .collect(),
        ),
        (None, Some(k)) => Some(
            (0..nb.len())
                .into_par_iter()
                .map(|r| k[nb.origin(nb.point_of_rank(r))])
                .collect(),
        ),
        (None, None) => None,
    };
    let centres = scope.centres(settings);
    let (rdf, swept) = Rdf::compute_with_pairs(
        frame,
        nb,
        &settings.rdf,
        scope.plan.swept_cutoff(scope.r_max),
        sample.as_ref().map(|(flags, _, _)| flags.as_slice()),
        centres.as_ref(),
    )?;
    let metrics = rdf.metrics();
    let window = match (&settings.region, &scope.region) {
        (Some(given), Some((resolved, _, _))) if !resolved.is_whole_cell() => Window::Region(given),
        _ if frame.simbox.periodic.iter().all(|&p| p) => Window::PeriodicCell,
        _ => Window::WalledBox,
    };
    warnings.extend(rdf_tail_warning(&rdf, &metrics, window));
    let pairs = Pairs {
        rdf,
        metrics,
        sample,
        mask,
    };
    Ok((pairs, swept))
}

/// The bond list of a distance rule, which also serves as the contacts' candidates: from the
/// pairs the g(r) sweep collected (`swept`, dropped here), or by a query of its own.
fn bonds(
    scope: &Scope,
    nb: &Neighbours,
    pairs: &Pairs,
    swept: Vec<[u32; 2]>,
) -> Result<Candidates, AnalysisError> {
    let range = scope
        .plan
        .distance_range(pairs.metrics.cn_cutoff_r)
        .map_err(|e| AnalysisError::Refused(e.to_string()))?;
    let list = match (scope.plan.swept_cutoff(scope.r_max), range) {
        (Some(_), _) => Some(NeighbourList::from_pairs(nb, &swept)),
        (None, Some(r)) => Some(NeighbourList::within(nb, r).map_err(|e| e.to_string())?),
        (None, None) => None,
    };
    Ok(Candidates { list, range })
}

/// The contacts, read off the bond list when it reaches past the contact range, and their
/// summary over the ranks that count, with the wall contacts; then the rattlers, with
/// `--rattlers`, the walls holding the particles that touch them.
fn contacts(
    frame: &Frame,
    settings: &AnalysisSettings,
    scope: &Scope,
    nb: &Neighbours,
    pairs: &Pairs,
    candidates: &Candidates,
) -> Result<Touching, AnalysisError> {
    let mut contacts = match (&candidates.list, candidates.range) {
        (Some(list), Some(r)) if r >= scope.contact_reach => {
            Contacts::from_candidates(nb, list, &settings.contacts)
        }
        _ => Contacts::compute(nb, scope.max_r, &settings.contacts).map_err(|e| e.to_string())?,
    };
    if let Some(m) = &pairs.mask {
        contacts.summary = contacts.summary_over(m, settings.contacts.tolerance);
    }
    let walls = wall_contacts_by_rank(frame, settings, nb);
    if let Some(w) = &walls {
        let counted = (0..nb.len()).filter(|&r| pairs.mask.as_ref().is_none_or(|m| m[r]));
        let (sum, n) = counted.fold((0usize, 0usize), |(s, n), r| (s + w[r] as usize, n + 1));
        contacts.summary.wall_contacts = Some(sum);
        contacts.summary.z_wall_mean = Some(sum as f64 / n as f64);
    }
    let rattlers = settings.rattlers.map(|z_min| {
        rattlers(
            z_min,
            settings,
            nb,
            &contacts,
            candidates,
            (pairs.mask.as_deref(), walls.as_deref()),
        )
    });
    let fabric = settings.fabric.then(|| {
        let (source, exact) = contact_source(&contacts, candidates);
        let tol = settings.contacts.tolerance;
        let points = nb.points();
        super::fabric::fabric(nb.len(), |r, visit| {
            if pairs.mask.as_ref().is_some_and(|m| !m[r]) {
                return;
            }
            let p = nb.point_of_rank(r);
            for &q in source.of(r) {
                let q = q as usize;
                if exact || NeighbourList::touching(nb, p, q, tol) {
                    let (a, b) = (points[p], points[q]);
                    visit(End::geometric([a[0] - b[0], a[1] - b[1], a[2] - b[2]]), 1.0);
                }
            }
        })
    });
    Ok(Touching {
        contacts,
        rattlers,
        fabric,
    })
}

/// The list the contacts were found in, and whether every entry is a contact: their own, or a
/// wider one whose entries must be tested.
fn contact_source<'a>(
    contacts: &'a Contacts,
    candidates: &'a Candidates,
) -> (&'a NeighbourList, bool) {
    match &contacts.list {
        Some(own) => (own, true),
        None => (
            candidates
                .list
                .as_ref()
                .expect("contacts come from their own list or a wider one"),
            false,
        ),
    }
}

/// Each rank's contacts with the walls, when walls are given.
fn wall_contacts_by_rank(
    frame: &Frame,
    settings: &AnalysisSettings,
    nb: &Neighbours,
) -> Option<Vec<u32>> {
    if settings.walls.is_empty() {
        return None;
    }
    let by_particle =
        super::walls::wall_contacts(frame, &settings.walls, settings.contacts.tolerance);
    Some(
        (0..nb.len())
            .into_par_iter()
            .map(|r| by_particle[nb.origin(nb.point_of_rank(r))])
            .collect(),
    )
}

/// The recursive rattler removal ([`super::rattlers`]) on the contact graph by rank, and Z
/// over the non-rattlers among the ranks that count.
fn rattlers(
    z_min: u32,
    settings: &AnalysisSettings,
    nb: &Neighbours,
    contacts: &Contacts,
    candidates: &Candidates,
    (mask, walls): (Option<&[bool]>, Option<&[u32]>),
) -> (Vec<bool>, RattlerSummary) {
    let tol = settings.contacts.tolerance;
    let (source, exact) = contact_source(contacts, candidates);
    let partners: Vec<Vec<u32>> = (0..nb.len())
        .into_par_iter()
        .map(|r| {
            let p = nb.point_of_rank(r);
            source
                .of(r)
                .iter()
                .filter(|&&q| exact || NeighbourList::touching(nb, p, q as usize, tol))
                .map(|&q| nb.rank_of_point(q as usize) as u32)
                .collect()
        })
        .collect();
    let anchored = |r: usize| walls.map_or(0, |w| w[r]);
    let rattler = super::rattlers::rattlers(nb.len(), |r| &partners[r], anchored, z_min);
    let (mut members, mut rattlers, mut bonds) = (0usize, 0usize, 0usize);
    for r in (0..nb.len()).filter(|&r| mask.is_none_or(|m| m[r])) {
        members += 1;
        if rattler[r] {
            rattlers += 1;
        } else {
            bonds += partners[r]
                .iter()
                .filter(|&&q| !rattler[q as usize])
                .count();
        }
    }
    let z = bonds as f64 / (members - rattlers) as f64;
    let z_isostatic = super::rattlers::isostatic_z(z_min);
    let summary = RattlerSummary {
        z_min,
        rattler_fraction: rattlers as f64 / members as f64,
        z_non_rattler: z,
        z_isostatic,
        delta_z: z - z_isostatic,
    };
    (rattler, summary)
}

/// The bond order over the chosen bonds (weighted by face area under `voronoi:…,weighted`),
/// with g(ξ) in the same stage.
fn steinhardt(
    frame: &Frame,
    settings: &AnalysisSettings,
    scope: &Scope,
    nb: &Neighbours,
    bonds: Bonds<'_>,
    pairs: &Pairs,
) -> Result<Order, AnalysisError> {
    let xi = xi(frame, settings, scope, nb)?;
    // The averaged q̄_l needs each neighbour's complete bonds, which a sample lacks.
    let stein = Steinhardt::compute_weighted(
        nb,
        &bonds.list,
        bonds.weights,
        &settings.steinhardt,
        pairs.mask.as_deref(),
        pairs.sample.is_none(),
    );
    Ok(Order {
        stein,
        cutoff: bonds.cutoff,
        xi,
    })
}

/// g(ξ) and the size classes, with `--rdf-variable xi` or `--size-classes`.
fn xi(
    frame: &Frame,
    settings: &AnalysisSettings,
    scope: &Scope,
    nb: &Neighbours,
) -> Result<Option<XiRdf>, AnalysisError> {
    let Some(x) = &scope.xi else {
        return Ok(None);
    };
    let centres = scope.centres(settings);
    let mut xi = XiRdf::compute(
        frame,
        nb,
        x,
        (centres.as_ref(), scope.in_region()),
        settings.contacts.tolerance,
        settings.rdf.edge,
    )?;
    xi.leads = frame.has_several_sizes();
    Ok(Some(xi))
}
