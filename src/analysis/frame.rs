//! All analyses of one frame on one neighbour layer: g(r), contacts, Steinhardt order.

use super::contacts::{ContactSettings, ContactSummary, Contacts};
use super::rdf::{Rdf, RdfMetrics, RdfSettings};
use super::steinhardt::{NeighbourRule, OrderSummary, Steinhardt, SteinhardtSettings};
use crate::frame::Frame;
use crate::neighbours::{NeighbourList, Neighbours};
use rayon::prelude::*;
use serde::Serialize;

#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct AnalysisSettings {
    pub rdf: RdfSettings,
    pub contacts: ContactSettings,
    pub steinhardt: SteinhardtSettings,
}

/// A setting out of its range; the command line and the Python package name the flag or
/// argument it came from.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SettingsError {
    #[error("Steinhardt orders must be between 0 and 32 (at least one)")]
    Orders,
    #[error("the contact tolerance must be in [0, 1)")]
    ContactTolerance,
    #[error("the number of g(r) bins must be at least 1")]
    Bins,
}

impl AnalysisSettings {
    /// Checks every setting once, where it is configured (lengths are checked by their parser).
    pub fn validate(&self) -> Result<(), SettingsError> {
        let ls = &self.steinhardt.ls;
        if ls.is_empty() || ls.iter().any(|&l| l > 32) {
            return Err(SettingsError::Orders);
        }
        let t = self.contacts.tolerance;
        if !(0.0..1.0).contains(&t) {
            return Err(SettingsError::ContactTolerance);
        }
        if self.rdf.bins == crate::analysis::rdf::Bins::Count(0) {
            return Err(SettingsError::Bins);
        }
        Ok(())
    }
}

/// Asked between the stages of an analysis whether to stop (Ctrl-C in the Python package).
pub trait Cancel: Sync {
    fn cancelled(&self) -> bool;
}

/// Never stops.
pub struct NoCancel;

impl Cancel for NoCancel {
    fn cancelled(&self) -> bool {
        false
    }
}

impl Cancel for std::sync::atomic::AtomicBool {
    fn cancelled(&self) -> bool {
        self.load(std::sync::atomic::Ordering::Relaxed)
    }
}

/// Why an analysis of a frame stopped.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum AnalysisError {
    /// Its [`Cancel`] asked it to stop (between two stages).
    #[error("cancelled")]
    Cancelled,
    /// The frame cannot be analysed with these settings; the message says why.
    #[error("{0}")]
    Refused(String),
}

impl From<String> for AnalysisError {
    fn from(message: String) -> Self {
        AnalysisError::Refused(message)
    }
}

/// The neighbour layer for range `reach`, after the crowding check: before anything allocates
/// per pair, a crowd of coincident particles would need N² pairs.
fn neighbour_layer(frame: &Frame, reach: f64) -> Result<Neighbours, String> {
    crate::neighbours::check_crowding(frame, reach, frame.mean_diameter())
        .map_err(|e| e.to_string())?;
    Neighbours::build(frame, reach).map_err(|e| e.to_string())
}

/// The checks a lone g(r) or contact analysis starts with, and its neighbour layer.
fn prepare(frame: &Frame, reach: f64) -> Result<Neighbours, String> {
    check_scales(frame)?;
    if !reach.is_finite() {
        return Err(format!(
            "the analysis range {reach:e} is not finite: the particle sizes overflow"
        ));
    }
    neighbour_layer(frame, reach)
}

/// g(r) of one frame alone (the same counts as [`FrameAnalysis::compute`]'s).
pub fn rdf_of(frame: &Frame, settings: &RdfSettings) -> Result<Rdf, String> {
    let d = if frame.is_empty() {
        0.0
    } else {
        frame.mean_diameter()
    };
    let (r_max, _, _) = Rdf::bins_for(settings, d)?;
    let nb = prepare(frame, r_max)?;
    Rdf::compute(frame, &nb, settings)
}

/// Contacts of one frame alone, with the per-particle counts in file order.
pub fn contacts_of(
    frame: &Frame,
    settings: &ContactSettings,
) -> Result<(ContactSummary, Vec<u32>), String> {
    let max_r = frame.max_radius();
    let reach = 2.0 * max_r * (1.0 + settings.tolerance) * (1.0 + 1e-9);
    let nb = prepare(frame, reach)?;
    let c = Contacts::compute(&nb, max_r, settings).map_err(|e| e.to_string())?;
    let counts = (0..frame.len())
        .into_par_iter()
        .map(|i| c.count(nb.rank_of_particle(i)) as u32)
        .collect();
    Ok((c.summary, counts))
}

/// What a frame is, with the derived quantities every metric depends on.
#[derive(Clone, Debug, Serialize)]
pub struct FrameInfo {
    pub file: String,
    pub frame_in_file: usize,
    pub timestep: u64,
    pub n: usize,
    pub boundary: String,
    pub box_lo: [f64; 3],
    pub box_hi: [f64; 3],
    /// Tilt factors (xy, xz, yz); zero for an orthogonal box.
    pub box_tilt: [f64; 3],
    pub volume: f64,
    /// N / V (file length units⁻³).
    pub number_density: f64,
    /// d = 2 ⟨r⟩, twice the mean radius (file length units).
    pub mean_diameter: f64,
    /// Σ (4/3) π r³ / V; overlaps are counted twice, so a compressed packing reads high.
    pub phi_nominal: f64,
    /// Pairs at distance 0 (their bonds are left out of the bond order).
    pub coincident_pairs: usize,
}

#[derive(Clone, Debug, Serialize)]
pub struct SteinhardtReport {
    /// The neighbour rule as given, e.g. `cutoff:1.2d`.
    pub neighbours: String,
    /// The cutoff it resolved to in file units and in d, for distance rules.
    pub cutoff: Option<f64>,
    pub cutoff_over_d: Option<f64>,
    pub normalisation: &'static str,
    pub mean_neighbours: f64,
    pub bonds: usize,
    pub zero_length_bonds: usize,
    pub orders: Vec<OrderSummary>,
}

/// One row per particle, in the frame's (file) order.
#[derive(Clone, Debug, Default)]
pub struct ParticleTable {
    pub ids: Vec<u64>,
    pub types: Option<Vec<i64>>,
    pub radii: Vec<f64>,
    /// Centres as analysed (wrapped into the box along periodic axes).
    pub positions: Vec<[f64; 3]>,
    pub contacts: Vec<u32>,
    pub neighbours: Vec<u32>,
    /// (l, q_l, q̄_l, ŵ_l) per l; NaN where undefined.
    pub orders: Vec<(usize, Vec<f64>, Vec<f64>, Option<Vec<f64>>)>,
}

/// Wall time of each stage of one frame's analysis (seconds), for `--timings`.
#[derive(Clone, Debug, Default, Serialize)]
pub struct StageTimes {
    pub neighbours: f64,
    /// The g(r) sweep, including the collection of the bond-order pairs.
    pub rdf: f64,
    pub contacts: f64,
    /// Assembling the bond-order list (also the contact candidates): from the pairs the g(r)
    /// sweep collected, or by k-d tree queries for rules it cannot serve.
    pub bond_list: f64,
    pub steinhardt: f64,
    pub gather: f64,
}

pub struct FrameAnalysis {
    pub times: StageTimes,
    pub info: FrameInfo,
    pub rdf: Rdf,
    pub rdf_metrics: RdfMetrics,
    pub contacts: ContactSummary,
    pub steinhardt: SteinhardtReport,
    pub particles: ParticleTable,
}

impl FrameAnalysis {
    pub fn compute(frame: &Frame, settings: &AnalysisSettings) -> Result<FrameAnalysis, String> {
        Self::compute_cancellable(frame, settings, &NoCancel).map_err(|e| e.to_string())
    }

    /// [`FrameAnalysis::compute`], asking `cancel` between stages.
    pub fn compute_cancellable(
        frame: &Frame,
        settings: &AnalysisSettings,
        cancel: &dyn Cancel,
    ) -> Result<FrameAnalysis, AnalysisError> {
        let stop = || {
            if cancel.cancelled() {
                Err(AnalysisError::Cancelled)
            } else {
                Ok(())
            }
        };
        check_scales(frame)?;
        let d = frame.mean_diameter();
        let (r_max, _, _) = Rdf::bins_for(&settings.rdf, d)?;
        let max_r = frame.max_radius();
        let contact_reach = 2.0 * max_r * (1.0 + settings.contacts.tolerance) * (1.0 + 1e-9);
        let rule_cutoff = match settings.steinhardt.rule {
            NeighbourRule::Cutoff(l) => l.resolve(d),
            _ => 0.0,
        };
        let reach = r_max.max(contact_reach).max(rule_cutoff);
        if !reach.is_finite() {
            return Err(format!(
                "the analysis range (r_max {r_max:e}, contact reach {contact_reach:e}, bond cutoff {rule_cutoff:e}) is not finite: the particle sizes overflow"
            ).into());
        }
        let mut times = StageTimes::default();
        let mut clock = std::time::Instant::now();
        let mut lap = |slot: &mut f64| {
            *slot += clock.elapsed().as_secs_f64();
            clock = std::time::Instant::now();
        };
        // The crowding check is timed with the neighbour layer.
        let mut margin = reach;
        let mut nb = neighbour_layer(frame, margin)?;
        // knn has no range of its own: grow the margin until every k-th neighbour is inside it.
        let knn_list = match settings.steinhardt.rule {
            NeighbourRule::Nearest(k) => Some(loop {
                match NeighbourList::nearest(&nb, k) {
                    Ok(l) => break l,
                    Err(e) => {
                        margin *= 2.0;
                        nb = Neighbours::build(frame, margin).map_err(|m| format!("{e}; {m}"))?;
                    }
                }
            }),
            _ => None,
        };
        lap(&mut times.neighbours);
        stop()?;
        // A cutoff rule inside the g(r) range takes its bonds from the g(r) sweep itself.
        let swept_cutoff = match settings.steinhardt.rule {
            NeighbourRule::Cutoff(_) if rule_cutoff <= r_max => Some(rule_cutoff),
            _ => None,
        };
        let (rdf, swept_pairs) = Rdf::compute_with_pairs(frame, &nb, &settings.rdf, swept_cutoff)?;
        let rdf_metrics = rdf.metrics();
        lap(&mut times.rdf);
        stop()?;
        // One list serves both the contacts and a cutoff rule that reaches past them.
        let list_range = match settings.steinhardt.rule {
            NeighbourRule::Cutoff(_) => Some(rule_cutoff),
            NeighbourRule::FirstMin => Some(rdf_metrics.cn_cutoff_r),
            _ => None,
        };
        if list_range.is_some_and(|r| !r.is_finite()) {
            return Err(AnalysisError::Refused("--neighbours first-min needs a first minimum of g(r), and this frame has too few particles for one".into()));
        }
        let cutoff_list = match (swept_cutoff, list_range) {
            (Some(_), _) => Some(NeighbourList::from_pairs(&nb, &swept_pairs)),
            (None, Some(r)) => Some(NeighbourList::within(&nb, r).map_err(|e| e.to_string())?),
            (None, None) => None,
        };
        drop(swept_pairs);
        lap(&mut times.bond_list);
        stop()?;
        let mut contacts = match (&cutoff_list, list_range) {
            (Some(list), Some(r)) if r >= contact_reach => {
                Contacts::from_candidates(&nb, list, &settings.contacts)
            }
            _ => Contacts::compute(&nb, max_r, &settings.contacts).map_err(|e| e.to_string())?,
        };
        lap(&mut times.contacts);
        stop()?;
        let (bond_list, cutoff) = match settings.steinhardt.rule {
            NeighbourRule::Cutoff(_) | NeighbourRule::FirstMin => {
                (cutoff_list.expect("cutoff list"), list_range)
            }
            NeighbourRule::Contacts => (
                contacts.list.take().expect("contacts rule builds its list"),
                None,
            ),
            NeighbourRule::Nearest(_) => (knn_list.expect("knn list built above"), None),
        };
        let stein = Steinhardt::compute(&nb, &bond_list, &settings.steinhardt);
        lap(&mut times.steinhardt);
        stop()?;

        let n = frame.len();
        let rank = |i: usize| nb.rank_of_particle(i);
        let mut particles = ParticleTable {
            ids: frame.ids.clone(),
            types: frame.types.clone(),
            radii: frame.radii.to_vec(),
            positions: frame.positions.to_vec(),
            contacts: (0..n)
                .into_par_iter()
                .map(|i| contacts.count(rank(i)) as u32)
                .collect(),
            neighbours: (0..n)
                .into_par_iter()
                .map(|i| stein.neighbour_count[rank(i)])
                .collect(),
            orders: Vec::new(),
        };
        for o in &stein.per_l {
            // Rank order to file order: random reads, so both cores share them.
            let by_particle = |v: &Vec<f64>| {
                (0..n)
                    .into_par_iter()
                    .map(|i| v[rank(i)])
                    .collect::<Vec<f64>>()
            };
            particles.orders.push((
                o.l,
                by_particle(&o.q),
                by_particle(&o.q_avg),
                o.w.as_ref().map(by_particle),
            ));
        }
        let b = &frame.simbox;
        let info = FrameInfo {
            file: frame.source.clone(),
            frame_in_file: frame.index_in_file,
            timestep: frame.timestep,
            n,
            boundary: b.flags_string(),
            box_lo: b.lo,
            box_hi: b.hi,
            box_tilt: b.tilt,
            volume: b.volume(),
            number_density: frame.number_density(),
            mean_diameter: d,
            phi_nominal: frame.phi_nominal(),
            coincident_pairs: contacts.coincident,
        };
        let steinhardt = SteinhardtReport {
            neighbours: settings.steinhardt.rule.to_string(),
            cutoff,
            cutoff_over_d: cutoff.map(|c| c / d),
            normalisation: "q_l = sqrt(4π/(2l+1) Σ_m |q_lm|²), q_lm averaged over the N_b neighbours; averaged = Lechner–Dellago over the particle and the same neighbours (divisor N_b+1); global = q_lm summed over all bonds of the frame",
            mean_neighbours: stein.bonds as f64 / n as f64,
            bonds: stein.bonds,
            zero_length_bonds: stein.zero_length_bonds,
            orders: stein.per_l.iter().map(|o| o.summary.clone()).collect(),
        };
        lap(&mut times.gather);
        Ok(FrameAnalysis {
            times,
            info,
            rdf,
            rdf_metrics,
            contacts: contacts.summary,
            steinhardt,
            particles,
        })
    }
}

/// Refuses a frame whose derived scales are not finite numbers: the mean diameter, the total
/// sphere volume and the extent of the particle centres. Every finite input can still overflow
/// here (a radius of 1e308 doubles to infinity; r³ overflows from r ≈ 5.6e102), and a NaN or
/// infinity at this point would reach every metric.
fn check_scales(frame: &Frame) -> Result<(), String> {
    if frame.is_empty() {
        return Err("the frame has no particles".into());
    }
    let d = frame.mean_diameter();
    if !(d.is_finite() && d > 0.0) {
        return Err(format!(
            "the mean diameter 2<r> = {d:e} is not a finite positive length (largest radius {:e}): the particle sizes overflow",
            frame.max_radius()
        ));
    }
    let phi = frame.phi_nominal();
    if !phi.is_finite() {
        return Err(format!(
            "the total sphere volume Σ 4/3 π r³ is not finite (largest radius {:e}): the particle sizes overflow",
            frame.max_radius()
        ));
    }
    for a in 0..3 {
        let (lo, hi) = frame
            .positions
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p[a]), hi.max(p[a]))
            });
        if !(hi - lo).is_finite() {
            return Err(format!(
                "the particle centres span {lo:e} to {hi:e} along {}: the extent is not a finite length",
                ["x", "y", "z"][a]
            ));
        }
    }
    Ok(())
}
