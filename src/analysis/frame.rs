//! All analyses of one frame on one neighbour layer: g(r), contacts, Steinhardt order.

use super::contacts::{ContactSettings, ContactSummary, Contacts};
use super::rdf::{Rdf, RdfMetrics, RdfSettings, RegionCentres};
use super::region::{Region, Resolved};
use super::steinhardt::{NeighbourRule, OrderSummary, Steinhardt, SteinhardtSettings};
use super::voronoi::{NeedsMargin, Tessellation};
use super::xi::{XiRdf, XiSettings};
use crate::frame::Frame;
use crate::neighbours::{NeighbourList, Neighbours};
use rayon::prelude::*;
use serde::Serialize;

#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct AnalysisSettings {
    pub rdf: RdfSettings,
    pub contacts: ContactSettings,
    pub steinhardt: SteinhardtSettings,
    /// Restrict every metric to the particles whose centres lie in it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub region: Option<Region>,
    /// Compute the radical Voronoi tessellation and the local packing fractions.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub voronoi: bool,
    /// Remove rattlers recursively: particles with fewer than this many contacts (4 = d + 1
    /// for frictionless spheres).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rattlers: Option<u32>,
    /// g(ξ), ξ = |r_ij|/(r_i + r_j), beside g(r); per size-class pair when classes are given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub xi: Option<XiSettings>,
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
    #[error("the rattler threshold must be between 1 and 64 contacts")]
    Rattlers,
    #[error("the ξ range must end between 1.5 and 20")]
    XiMax,
    #[error("the ξ bin width must be positive and give at most 10^6 bins")]
    XiBins,
    #[error("the --fast relative error must be in (0, 1), e.g. 0.01 for 1 %")]
    Fast,
    #[error("the g(r) bin width is wider than r_max: expected a width of at most r_max (a fraction of a diameter, e.g. 0.01d)")]
    BinWiderThanRange,
    #[error("rattler removal follows chains of contacts through every particle, so it cannot run on the sampled centres of --centres: drop one of the two")]
    RattlersWithCentres,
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
        if let crate::analysis::rdf::Bins::Width(w) = self.rdf.bins {
            // In one unit the two compare now; mixed, once a frame fixes d.
            let wider = match (w, self.rdf.r_max) {
                (super::Length::Diameters(a), super::Length::Diameters(b))
                | (super::Length::Absolute(a), super::Length::Absolute(b)) => a > b,
                _ => false,
            };
            if wider {
                return Err(SettingsError::BinWiderThanRange);
            }
        }
        if self.rattlers.is_some_and(|z| !(1..=64).contains(&z)) {
            return Err(SettingsError::Rattlers);
        }
        if let Some(super::rdf::CentreSample {
            size: super::rdf::SampleSize::ErrorBelow(t),
            ..
        }) = self.rdf.centres
        {
            if !(t > 0.0 && t < 1.0) {
                return Err(SettingsError::Fast);
            }
        }
        if self.rattlers.is_some() && self.rdf.centres.is_some() {
            return Err(SettingsError::RattlersWithCentres);
        }
        if let Some(x) = &self.xi {
            x.validate()?;
        }
        Ok(())
    }
}

pub use crate::cancel::{Cancel, NoCancel};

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
        .map_err(|e| format!("{e}; lower r_max (--rmax), or check the particle sizes"))
}

/// The region resolved on a frame's box, which particles (file order) lie in it and how many;
/// an error when none does.
fn region_members(
    frame: &Frame,
    region: Option<&Region>,
    d: f64,
) -> Result<Option<(Resolved, Vec<bool>, usize)>, String> {
    let Some(r) = region else {
        return Ok(None);
    };
    let reg = r.resolve(&frame.simbox, d)?;
    let inside: Vec<bool> = frame
        .positions
        .par_iter()
        .map(|p| reg.contains(p))
        .collect();
    let n = inside.iter().filter(|&&k| k).count();
    if n == 0 {
        return Err(format!("no particle centre lies in the region {r}"));
    }
    Ok(Some((reg, inside, n)))
}

/// g(r) of one frame alone (the same counts as [`FrameAnalysis::compute`]'s), with its centres
/// and density from `region` when given.
pub fn rdf_of(
    frame: &Frame,
    settings: &RdfSettings,
    region: Option<&Region>,
) -> Result<Rdf, String> {
    let reduced = frame.with_reduced_cell();
    let frame = reduced.as_ref().unwrap_or(frame);
    let d = if frame.is_empty() {
        0.0
    } else {
        frame.mean_diameter()
    };
    let (r_max, _, _) = Rdf::bins_for(settings, d)?;
    let members = region_members(frame, region, d)?;
    let nb = prepare(frame, r_max)?;
    let centres = members.as_ref().map(|(reg, _, particles)| RegionCentres {
        region: reg,
        name: region.expect("region").to_string(),
        particles: *particles,
    });
    Rdf::compute_with_pairs(frame, &nb, settings, None, None, centres.as_ref()).map(|(rdf, _)| rdf)
}

/// Contacts of one frame alone, with the per-particle counts in file order; the summary over
/// the particles in `region` when given (contacts with every particle counted).
pub fn contacts_of(
    frame: &Frame,
    settings: &ContactSettings,
    region: Option<&Region>,
) -> Result<(ContactSummary, Vec<u32>), String> {
    let reduced = frame.with_reduced_cell();
    let frame = reduced.as_ref().unwrap_or(frame);
    let max_r = frame.max_radius();
    let reach = 2.0 * max_r * (1.0 + settings.tolerance) * (1.0 + 1e-9);
    let members = region_members(frame, region, frame.mean_diameter())?;
    let nb = prepare(frame, reach)?;
    let c = Contacts::compute(&nb, max_r, settings).map_err(|e| e.to_string())?;
    let counts = (0..frame.len())
        .into_par_iter()
        .map(|i| c.count(nb.rank_of_particle(i)) as u32)
        .collect();
    let summary = match members {
        None => c.summary,
        Some((_, inside, _)) => {
            let by_rank: Vec<bool> = (0..nb.len())
                .into_par_iter()
                .map(|r| inside[nb.origin(nb.point_of_rank(r))])
                .collect();
            c.summary_over(&by_rank, settings.tolerance)
        }
    };
    Ok((summary, counts))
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
    /// (l, ŵ_l of the averaged q̄_lm) per l, with ŵ.
    pub averaged_w: Vec<(usize, Vec<f64>)>,
    /// Whether the centre lies in the region of interest (with `--region`).
    pub in_region: Option<Vec<bool>>,
    /// Rattlers (with `--rattlers`).
    pub rattler: Option<Vec<bool>>,
    pub voronoi: Option<VoronoiColumns>,
}

impl VoronoiColumns {
    /// Keeps the rows (particles, file order) where `keep` is true, in order.
    pub fn retain_rows(&mut self, keep: &[bool]) {
        fn retain<T>(v: &mut Vec<T>, keep: &[bool]) {
            assert_eq!(v.len(), keep.len(), "one flag per row");
            let mut k = keep.iter();
            v.retain(|_| *k.next().expect("one flag per row"));
        }
        retain(&mut self.volume, keep);
        retain(&mut self.local_phi, keep);
        retain(&mut self.faces, keep);
        retain(&mut self.area, keep);
        retain(&mut self.wall, keep);
    }
}

/// The values `f(i)` of the rows `rows` (particle indices in file order), or of every particle.
fn by_rows<T: Send>(
    rows: &Option<Vec<usize>>,
    n: usize,
    f: &(dyn Fn(usize) -> T + Sync),
) -> Vec<T> {
    match rows {
        Some(r) => r.par_iter().map(|&i| f(i)).collect(),
        None => (0..n).into_par_iter().map(f).collect(),
    }
}

/// The radical Voronoi cell of each particle, in file order.
#[derive(Clone, Debug, Default)]
pub struct VoronoiColumns {
    /// Cell volume (file length units³).
    pub volume: Vec<f64>,
    /// (4/3)πr³ over the cell volume.
    pub local_phi: Vec<f64>,
    pub faces: Vec<u32>,
    /// Cell surface area (file length units²).
    pub area: Vec<f64>,
    /// Whether a non-periodic face of the box clipped the cell.
    pub wall: Vec<bool>,
}

/// The region of interest a frame was analysed in.
#[derive(Clone, Debug, Serialize)]
pub struct RegionSummary {
    /// As given, e.g. `cylinder:z,0.3,0.3,0.25,0.1,1.5`.
    pub region: String,
    /// Particles whose centres lie in it.
    pub particles: usize,
    /// Its volume (file length units³): the points of the box inside it, clipped to walled
    /// axes and folded onto periodic ones (each point of the cell counted once).
    pub volume: f64,
    /// Particles over volume (file length units⁻³).
    pub number_density: f64,
    /// Σ (4/3)πr³ of its particles over its volume.
    pub phi: f64,
}

/// The tessellation's numbers over the analysed particles (the region's, or all).
#[derive(Clone, Debug, Serialize)]
pub struct VoronoiSummary {
    /// Σ cell volume over the analysed particles (file length units³).
    pub volume_sum: f64,
    /// Σ sphere volume / Σ cell volume over the analysed cells no wall clipped.
    pub phi_voronoi: f64,
    /// Mean and standard deviation of the local φ over those cells.
    pub local_phi_mean: f64,
    pub local_phi_sd: f64,
    /// Shape of the k-Gamma distribution fitted to their reduced volumes.
    pub k_gamma: Option<f64>,
    /// Cells used for the numbers above, and the analysed cells left out as clipped by a wall.
    pub cells: usize,
    pub wall_cells: usize,
}

/// Recursive rattler removal over the analysed particles.
#[derive(Clone, Debug, Serialize)]
pub struct RattlerSummary {
    pub z_min: u32,
    pub rattler_fraction: f64,
    /// Z over the non-rattlers, counting only contacts between non-rattlers.
    pub z_non_rattler: f64,
    /// z_non_rattler − 6 (the isostatic Z of frictionless spheres).
    pub delta_z: f64,
}

/// The particle metrics under `--centres`: contacts, Z and q_l over a simple random sample
/// (without replacement) of m of the M analysed particles, and the standard error of each mean
/// as an estimate of the mean over all M: s/√m · √(1 − m/M), s the sample standard deviation
/// (Cochran, Sampling Techniques, 3rd ed. 1977, eq. 2.12 with the finite-population correction).
#[derive(Clone, Debug, Serialize)]
pub struct ParticleSample {
    /// Particles sampled (m) and those they were drawn from (M).
    pub particles: u64,
    pub eligible: u64,
    /// Standard error of Z (contacts per particle over the sample).
    pub z_mean_se: f64,
    /// (l, standard error of the mean q_l over the sampled particles with neighbours).
    pub q_mean_se: Vec<(usize, Option<f64>)>,
}

impl ParticleSample {
    /// s/√m · √(1 − m/M) of the values (None for fewer than two).
    pub fn standard_error(values: impl Iterator<Item = f64> + Clone, eligible: u64) -> Option<f64> {
        let m = values.clone().count();
        if m < 2 {
            return None;
        }
        let mean = values.clone().sum::<f64>() / m as f64;
        let var = values.map(|x| (x - mean).powi(2)).sum::<f64>() / (m - 1) as f64;
        let f = (m as f64 / eligible as f64).min(1.0);
        Some((var / m as f64 * (1.0 - f)).sqrt())
    }

    fn of(
        particles: u64,
        eligible: u64,
        mask: &[bool],
        contacts: &Contacts,
        stein: &Steinhardt,
    ) -> ParticleSample {
        let kept = || (0..mask.len()).filter(|&r| mask[r]);
        let z = Self::standard_error(kept().map(|r| contacts.count(r) as f64), eligible);
        let q_mean_se = stein
            .per_l
            .iter()
            .map(|o| {
                let q = kept().map(|r| o.q[r]).filter(|x| !x.is_nan());
                // The defined q_l are a sample of the particles with neighbours.
                let defined = eligible as f64 * q.clone().count() as f64 / particles.max(1) as f64;
                (
                    o.l,
                    Self::standard_error(q, defined.round().max(1.0) as u64),
                )
            })
            .collect();
        ParticleSample {
            particles,
            eligible,
            z_mean_se: z.unwrap_or(f64::NAN),
            q_mean_se,
        }
    }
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
    /// The radical Voronoi tessellation (with `--voronoi`).
    pub voronoi: f64,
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
    pub region: Option<RegionSummary>,
    pub voronoi: Option<VoronoiSummary>,
    pub rattlers: Option<RattlerSummary>,
    /// With `--centres`: the sample the particle metrics are over, and their standard errors.
    pub sample: Option<ParticleSample>,
    /// With `--fast`: the share of centres it chose, and why.
    pub fast: Option<super::fast::FastChoice>,
    /// g(ξ) and the size classes (with `--rdf-variable xi` or `--size-classes`).
    pub xi: Option<XiRdf>,
    /// Things the user should know about the numbers (e.g. an unevenly filled box).
    pub warnings: Vec<String>,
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
        // A cell sheared far (xy of many box lengths) is the same lattice as its reduced cell,
        // which needs few images.
        let reduced = frame.with_reduced_cell();
        let frame = reduced.as_ref().unwrap_or(frame);
        Self::compute_stages(frame, settings, cancel).map_err(|e| match e {
            // A refusal in mean diameters names the particle that sets them, if one does.
            AnalysisError::Refused(m) => match size_outlier_note(frame) {
                Some(note) => AnalysisError::Refused(format!("{m}; {note}")),
                None => AnalysisError::Refused(m),
            },
            other => other,
        })
    }

    fn compute_stages(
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
        if let Some(super::rdf::CentreSample {
            size: super::rdf::SampleSize::ErrorBelow(t),
            seed,
        }) = settings.rdf.centres
        {
            return super::fast::compute(frame, settings, t, seed, cancel);
        }
        check_scales(frame)?;
        let d = frame.mean_diameter();
        let (r_max, _, _) = Rdf::bins_for(&settings.rdf, d)?;
        let max_r = frame.max_radius();
        let (region, in_region, n_region) =
            match region_members(frame, settings.region.as_ref(), d)? {
                Some((r, k, n)) => (Some(r), Some(k), Some(n)),
                None => (None, None, None),
            };
        let mut warnings = Vec::new();
        {
            let whole = Resolved::whole_box(&frame.simbox);
            let all;
            let (reg, inside) = match (&region, &in_region) {
                (Some(r), Some(k)) => (r, k.as_slice()),
                _ => {
                    all = vec![true; frame.len()];
                    (&whole, all.as_slice())
                }
            };
            warnings.extend(super::region::fill_warning(
                reg,
                &frame.positions,
                inside,
                settings.region.as_ref(),
            ));
        }
        let contact_reach = 2.0 * max_r * (1.0 + settings.contacts.tolerance) * (1.0 + 1e-9);
        let rule_cutoff = match settings.steinhardt.rule {
            NeighbourRule::Cutoff(l) => l.resolve(d),
            _ => 0.0,
        };
        let xi_reach = settings
            .xi
            .as_ref()
            .map_or(0.0, |x| x.xi_max * 2.0 * max_r * (1.0 + 1e-9));
        let reach = r_max.max(contact_reach).max(rule_cutoff).max(xi_reach);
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
        if let NeighbourRule::Nearest(k) = settings.steinhardt.rule {
            if k + 1 > frame.len() {
                return Err(format!(
                    "--neighbours knn:{k} asks for {k} neighbours per particle, but the frame has {} particles: k must be at most {}",
                    frame.len(),
                    frame.len().saturating_sub(1)
                )
                .into());
            }
        }
        // What sets the range, for a layer that cannot be built.
        let cause = if reach == r_max {
            "the range is r_max: lower --rmax"
        } else if reach == rule_cutoff {
            "the range is the bond cutoff: lower the cutoff of --neighbours"
        } else if reach == xi_reach {
            "the range is the g(ξ) range, ξ_max sums of the largest radii: lower --xi-max"
        } else {
            "the range is the contact range of the largest sphere: check the particle sizes"
        };
        // The crowding check is timed with the neighbour layer.
        let mut margin = reach;
        let mut nb = neighbour_layer(frame, margin)
            .map_err(|e| format!("{e}; {cause}"))?;
        // knn has no range of its own: grow the margin until every k-th neighbour is inside it.
        let knn_list = match settings.steinhardt.rule {
            NeighbourRule::Nearest(k) => Some(loop {
                match NeighbourList::nearest(&nb, k) {
                    Ok(l) => break l,
                    Err(e) => {
                        margin *= 2.0;
                        nb = Neighbours::build(frame, margin).map_err(|m| {
                            format!("{e}; {m}: the {k} nearest neighbours of some particle lie that far in this box; use a smaller k or a cutoff rule")
                        })?;
                    }
                }
            }),
            _ => None,
        };
        lap(&mut times.neighbours);
        stop()?;
        // The cells come before every other stage: when they need a wider layer than the
        // ranges of g(r) and the bonds, that layer serves every stage.
        let voronoi_rule = match settings.steinhardt.rule {
            NeighbourRule::Voronoi { min_area, .. } => Some(min_area),
            _ => None,
        };
        let mut knn_list = knn_list;
        let tess = if settings.voronoi || voronoi_rule.is_some() {
            let eps = Tessellation::default_eps(d);
            Some(loop {
                let cells =
                    Tessellation::compute(&nb, &frame.simbox, max_r, eps, voronoi_rule.is_some());
                // A stopped tessellation is missing cells: not to be looked at.
                stop()?;
                match cells {
                    Ok(t) => break t,
                    Err(NeedsMargin(m)) => {
                        if !m.is_finite() {
                            return Err(AnalysisError::Refused(
                                "the Voronoi cells need an unbounded neighbour range".into(),
                            ));
                        }
                        margin = (m * 1.01).min(2.0 * nb.margin());
                        nb = neighbour_layer(frame, margin).map_err(|e| {
                            format!("{e}: the radical Voronoi cells of these {} particles reach that far from their centres (cells about the size of the box: too few particles for the periodic images the neighbour layer keeps); analyse a frame with more particles, or leave out the Voronoi analysis", frame.len())
                        })?;
                        if let NeighbourRule::Nearest(k) = settings.steinhardt.rule {
                            knn_list =
                                Some(NeighbourList::nearest(&nb, k).map_err(|e| e.to_string())?);
                        }
                    }
                }
            })
        } else {
            None
        };
        let (voronoi_list, face_areas) = match (voronoi_rule, tess.as_ref()) {
            (Some(min_area), Some(t)) => {
                let (list, areas) = t.neighbour_list(min_area);
                (Some(list), Some(areas))
            }
            _ => (None, None),
        };
        lap(&mut times.voronoi);
        stop()?;
        // A cutoff rule inside the g(r) range takes its bonds from the g(r) sweep itself.
        let swept_cutoff = match settings.steinhardt.rule {
            NeighbourRule::Cutoff(_) if rule_cutoff <= r_max => Some(rule_cutoff),
            _ => None,
        };
        // --centres: contacts, Z and q_l over a sample of the analysed particles, whose bonds
        // the g(r) sweep collects (complete lists for them alone).
        let sample = settings.rdf.centres.map(|cs| {
            super::rdf::sample_members(&nb, cs, frame.len(), |i| {
                in_region.as_ref().is_none_or(|k| k[i])
            })
        });
        let mask: Option<Vec<bool>> = match (&sample, &in_region) {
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
        let centres = match (&region, n_region) {
            (Some(reg), Some(particles)) => Some(RegionCentres {
                region: reg,
                name: settings.region.as_ref().expect("region").to_string(),
                particles,
            }),
            _ => None,
        };
        let (rdf, swept_pairs) = Rdf::compute_with_pairs(
            frame,
            &nb,
            &settings.rdf,
            swept_cutoff,
            sample.as_ref().map(|(flags, _, _)| flags.as_slice()),
            centres.as_ref(),
        )?;
        let rdf_metrics = rdf.metrics();
        let window = match (&settings.region, &region) {
            (Some(given), Some(resolved)) if !resolved.is_whole_cell() => Window::Region(given),
            _ if frame.simbox.periodic.iter().all(|&p| p) => Window::PeriodicCell,
            _ => Window::WalledBox,
        };
        if let Some(w) = rdf_tail_warning(&rdf, &rdf_metrics, window) {
            warnings.push(w);
        }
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
        if let Some(m) = &mask {
            contacts.summary = contacts.summary_over(m, settings.contacts.tolerance);
        }
        let rattler_by_rank = settings.rattlers.map(|z_min| {
            let tol = settings.contacts.tolerance;
            let exact = contacts.list.is_some();
            let source = contacts
                .list
                .as_ref()
                .or(cutoff_list.as_ref())
                .expect("contacts come from their own list or a wider one");
            let partners: Vec<Vec<u32>> = (0..nb.len())
                .into_par_iter()
                .map(|r| {
                    let p = nb.point_of_rank(r);
                    source
                        .of(r)
                        .iter()
                        .filter(|&&q| exact || NeighbourList::touching(&nb, p, q as usize, tol))
                        .map(|&q| nb.rank_of_point(q as usize) as u32)
                        .collect()
                })
                .collect();
            let rattler = super::rattlers::rattlers(nb.len(), |r| &partners[r], z_min);
            let (mut members, mut rattlers, mut bonds) = (0usize, 0usize, 0usize);
            for r in 0..nb.len() {
                if mask.as_ref().is_some_and(|m| !m[r]) {
                    continue;
                }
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
            (
                rattler,
                RattlerSummary {
                    z_min,
                    rattler_fraction: rattlers as f64 / members as f64,
                    z_non_rattler: z,
                    delta_z: z - 6.0,
                },
            )
        });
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
            NeighbourRule::Voronoi { .. } => (
                voronoi_list.expect("Voronoi rule builds its list with the cells"),
                None,
            ),
        };
        let mut xi = match &settings.xi {
            Some(x) => Some(XiRdf::compute(
                frame,
                &nb,
                x,
                centres.as_ref(),
                in_region.as_deref(),
                settings.contacts.tolerance,
            )?),
            None => None,
        };
        let bond_weights = match settings.steinhardt.rule {
            NeighbourRule::Voronoi { weighted: true, .. } => face_areas.as_deref(),
            _ => None,
        };
        // The averaged q̄_l needs each neighbour's complete bonds, which a sample lacks.
        let stein = Steinhardt::compute_weighted(
            &nb,
            &bond_list,
            bond_weights,
            &settings.steinhardt,
            mask.as_deref(),
            sample.is_none(),
        );
        let particle_sample = sample.as_ref().map(|&(_, taken, eligible)| {
            let m = mask.as_deref().expect("a sample masks the ranks");
            ParticleSample::of(taken, eligible, m, &contacts, &stein)
        });
        lap(&mut times.steinhardt);
        stop()?;
        let voronoi = if let (true, Some(tess)) = (settings.voronoi, tess.as_ref()) {
            let layer = &nb;
            let by_file = |i: usize| layer.rank_of_particle(i);
            let n = frame.len();
            let cols = VoronoiColumns {
                volume: (0..n)
                    .into_par_iter()
                    .map(|i| tess.volume[by_file(i)])
                    .collect(),
                local_phi: (0..n)
                    .into_par_iter()
                    .map(|i| sphere_volume(frame.radii[i]) / tess.volume[by_file(i)])
                    .collect(),
                faces: (0..n)
                    .into_par_iter()
                    .map(|i| tess.faces[by_file(i)])
                    .collect(),
                area: (0..n)
                    .into_par_iter()
                    .map(|i| tess.area[by_file(i)])
                    .collect(),
                wall: (0..n)
                    .into_par_iter()
                    .map(|i| tess.wall[by_file(i)])
                    .collect(),
            };
            let summary = voronoi_summary(&cols, &frame.radii, in_region.as_deref());
            Some((cols, summary))
        } else {
            None
        };

        let n = frame.len();
        let rank = |i: usize| nb.rank_of_particle(i);
        // The table's rows: every particle, or (with --centres) the sampled ones alone, whose
        // bonds are complete; gathered directly, so that the cost follows the sample.
        let rows: Option<Vec<usize>> = sample.as_ref().map(|(flags, _, _)| {
            (0..n)
                .into_par_iter()
                .filter(|&i| flags[nb.point_of_rank(rank(i))] > 0)
                .collect()
        });
        let gather = |f: &(dyn Fn(usize) -> f64 + Sync)| -> Vec<f64> { by_rows(&rows, n, f) };
        let mut particles = ParticleTable {
            ids: by_rows(&rows, n, &|i| frame.ids[i]),
            types: frame.types.as_ref().map(|t| by_rows(&rows, n, &|i| t[i])),
            radii: gather(&|i| frame.radii[i]),
            positions: by_rows(&rows, n, &|i| frame.positions[i]),
            contacts: by_rows(&rows, n, &|i| contacts.count(rank(i)) as u32),
            neighbours: by_rows(&rows, n, &|i| stein.neighbour_count[rank(i)]),
            orders: Vec::new(),
            averaged_w: Vec::new(),
            in_region: in_region.as_ref().map(|k| by_rows(&rows, n, &|i| k[i])),
            rattler: rattler_by_rank
                .as_ref()
                .map(|(r, _)| by_rows(&rows, n, &|i| r[rank(i)])),
            voronoi: None,
        };
        for o in &stein.per_l {
            // Rank order to file order: random reads, so both cores share them.
            let by_particle = |v: &Vec<f64>| gather(&|i| v[rank(i)]);
            particles.orders.push((
                o.l,
                by_particle(&o.q),
                by_particle(&o.q_avg),
                o.w.as_ref().map(by_particle),
            ));
            if let Some(w) = &o.w_avg {
                particles.averaged_w.push((o.l, by_particle(w)));
            }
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
            mean_neighbours: stein.bonds as f64
                / particle_sample
                    .as_ref()
                    .map_or(n_region.unwrap_or(n), |p| p.particles as usize) as f64,
            bonds: stein.bonds,
            zero_length_bonds: stein.zero_length_bonds,
            orders: stein.per_l.iter().map(|o| o.summary.clone()).collect(),
        };
        let region_summary = match (&settings.region, &region, &in_region, n_region) {
            (Some(given), Some(reg), Some(inside), Some(particles)) => {
                let volume = reg.volume();
                let spheres: f64 = frame
                    .radii
                    .iter()
                    .zip(inside)
                    .filter(|&(_, &k)| k)
                    .map(|(&r, _)| sphere_volume(r))
                    .sum();
                Some(RegionSummary {
                    region: given.to_string(),
                    particles,
                    volume,
                    number_density: particles as f64 / volume,
                    phi: spheres / volume,
                })
            }
            _ => None,
        };
        let (voronoi_cols, voronoi_summary) = match voronoi {
            Some((c, s)) => (Some(c), Some(s)),
            None => (None, None),
        };
        if let (Some(x), Some(v)) = (xi.as_mut(), voronoi_cols.as_ref()) {
            for (c, class) in x.classes.iter_mut().enumerate() {
                let phis: Vec<f64> = (0..n)
                    .filter(|&i| {
                        x.class_of[i] as usize == c
                            && !v.wall[i]
                            && in_region.as_ref().is_none_or(|k| k[i])
                    })
                    .map(|i| v.local_phi[i])
                    .collect();
                class.local_phi_mean =
                    (!phis.is_empty()).then(|| phis.iter().sum::<f64>() / phis.len() as f64);
            }
        }
        particles.voronoi = voronoi_cols.map(|mut v| {
            if let Some(r) = &rows {
                let mut keep = vec![false; n];
                r.iter().for_each(|&i| keep[i] = true);
                v.retain_rows(&keep);
            }
            v
        });
        lap(&mut times.gather);
        Ok(FrameAnalysis {
            times,
            info,
            rdf,
            rdf_metrics,
            contacts: contacts.summary,
            steinhardt,
            particles,
            region: region_summary,
            voronoi: voronoi_summary,
            rattlers: rattler_by_rank.map(|(_, s)| s),
            xi,
            sample: particle_sample,
            fast: None,
            warnings,
        })
    }
}

/// (4/3) π r³.
fn sphere_volume(r: f64) -> f64 {
    4.0 / 3.0 * std::f64::consts::PI * r * r * r
}

/// The local φ and reduced volume V/(2r)³ of the analysed particles (`inside`, or all) whose
/// cell no wall clipped, in file order.
fn analysed_cells(
    c: &VoronoiColumns,
    radii: &[f64],
    inside: Option<&[bool]>,
) -> (Vec<f64>, Vec<f64>) {
    (0..radii.len())
        .filter(|&i| !inside.is_some_and(|k| !k[i]) && !c.wall[i])
        .map(|i| (c.local_phi[i], c.volume[i] / (2.0 * radii[i]).powi(3)))
        .unzip()
}

impl FrameAnalysis {
    /// The local-φ distribution of the cells the Voronoi summary uses (the region's unclipped
    /// cells), in bins of `bin_width`, with its k-Gamma fit; `None` without `--voronoi`.
    /// `radii` are the analysed frame's, in file order.
    pub fn local_phi_distribution(
        &self,
        radii: &[f64],
        bin_width: f64,
    ) -> Option<super::voronoi::LocalPhiDistribution> {
        let cols = self.particles.voronoi.as_ref()?;
        let (phis, reduced) = analysed_cells(cols, radii, self.particles.in_region.as_deref());
        Some(super::voronoi::LocalPhiDistribution::of(
            &phis, &reduced, bin_width,
        ))
    }
}

/// The tessellation's frame numbers over the analysed particles (`inside`, or all): Σ V over
/// them; φ_Voronoi, local φ and k over those whose cell no wall clipped.
fn voronoi_summary(c: &VoronoiColumns, radii: &[f64], inside: Option<&[bool]>) -> VoronoiSummary {
    let (mut volume_sum, mut spheres, mut cells_volume) = (0.0, 0.0, 0.0);
    let mut wall_cells = 0usize;
    for i in 0..radii.len() {
        if inside.is_some_and(|k| !k[i]) {
            continue;
        }
        volume_sum += c.volume[i];
        if c.wall[i] {
            wall_cells += 1;
            continue;
        }
        spheres += sphere_volume(radii[i]);
        cells_volume += c.volume[i];
    }
    let (phis, reduced) = analysed_cells(c, radii, inside);
    let cells = phis.len();
    let m = phis.len() as f64;
    let mean = phis.iter().sum::<f64>() / m;
    let sd = (phis.iter().map(|p| (p - mean).powi(2)).sum::<f64>() / (m - 1.0)).sqrt();
    VoronoiSummary {
        volume_sum,
        phi_voronoi: spheres / cells_volume,
        local_phi_mean: mean,
        local_phi_sd: sd,
        k_gamma: super::voronoi::k_gamma(&reduced),
        cells,
        wall_cells,
    }
}

/// How far the pair count in the outer half of the g(r) range may sit from its ideal-gas
/// expectation before the density g(r) was normalised with is called wrong.
pub const RDF_TAIL_TOLERANCE: f64 = 0.2;

/// Where g(r) was normalised, for the wording of [`rdf_tail_warning`]: the cause it names
/// depends on it.
#[derive(Clone, Copy)]
enum Window<'a> {
    /// The whole periodic cell: its density is the sample's by construction.
    PeriodicCell,
    /// A box with walls, no region.
    WalledBox,
    Region(&'a Region),
}

/// The warning for a g(r) whose pairs at r_max/2 ≤ r < r_max, over their ideal-gas
/// expectation, are farther than [`RDF_TAIL_TOLERANCE`] from 1: the density it is normalised
/// with is not that of the packing (a disordered packing holds about ρ·V_shell neighbours in
/// so wide a shell once it lies beyond the first peaks). Only asked when r_max/2 lies beyond
/// the first minimum of g: a window inside the first shells measures structure, not density.
fn rdf_tail_warning(rdf: &Rdf, metrics: &RdfMetrics, window: Window) -> Option<String> {
    let from = rdf.bins() / 2;
    let counts: u64 = rdf.counts[from..].iter().sum();
    let ideal: f64 = rdf.ideal[from..].iter().sum();
    let start = rdf.r_lo(from);
    if rdf.centres < 100 || !(ideal > 0.0) || !(start >= metrics.first_min_r) {
        return None;
    }
    let ratio = counts as f64 / ideal;
    if (ratio - 1.0).abs() <= RDF_TAIL_TOLERANCE {
        return None;
    }
    let (what, why) = match window {
        Window::PeriodicCell => (
            "over the periodic box".to_string(),
            "the particles do not fill the box evenly (give the filled part with --region box:…, cylinder:…), or the packing is ordered over that range (a lattice's shells need not average to 1 there)".to_string(),
        ),
        Window::WalledBox => (
            "over the box".to_string(),
            "the box is not the volume the particles fill, so the density g(r) is normalised with is not the packing's; give the filled part with --region (box:…, cylinder:…, inset:LEN)".to_string(),
        ),
        Window::Region(r) => (
            format!("in the region {r}"),
            "the region holds empty space or is filled unevenly, so its density is not the packing's; give a region that lies inside the filled part".to_string(),
        ),
    };
    Some(format!(
        "g(r) {what} averages {ratio:.3} from r_max/2 = {} to r_max = {} (file units) instead of 1: {why}",
        crate::numbers::human(start),
        crate::numbers::human(rdf.r_max)
    ))
}

/// Radius beyond which one particle contributes more to the mean diameter than all the others
/// together: its size then sets every length given in mean diameters.
fn size_outlier_note(frame: &Frame) -> Option<String> {
    let n = frame.len();
    let (k, r) = frame
        .radii
        .iter()
        .copied()
        .enumerate()
        .fold((0, f64::NEG_INFINITY), |best, (i, r)| if r > best.1 { (i, r) } else { best });
    if n < 2 {
        return None;
    }
    // Summed without the outlier: subtracting it from the total would cancel the rest away.
    let rest: f64 = frame
        .radii
        .iter()
        .enumerate()
        .filter(|&(i, _)| i != k)
        .map(|(_, r)| r)
        .sum();
    let rest_mean = rest / (n - 1) as f64;
    if !(r > rest) || !rest_mean.is_finite() {
        return None;
    }
    let place = match frame.first_row_line {
        Some(line) => format!("line {} of {}", line + k, frame.source),
        None => format!("particle {k} in the order of {}", frame.source),
    };
    Some(format!(
        "the mean diameter d = {} is set by one particle: id {} ({place}) has radius {}, the other {} particles {} on average, so every length given in d follows it; check that particle",
        crate::numbers::human(frame.mean_diameter()),
        frame.ids[k],
        crate::numbers::human(r),
        n - 1,
        crate::numbers::human(rest_mean)
    ))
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
