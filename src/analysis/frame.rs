//! The results of one frame's analysis: what [`FrameAnalysis::compute`] returns (the entry is
//! in `compute.rs`, the stages in [`super::pipeline`]).

use super::contacts::{ContactSummary, Contacts};
use super::rdf::{Rdf, RdfMetrics};
use super::steinhardt::{OrderSummary, Steinhardt};
use super::xi::XiRdf;
use serde::Serialize;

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
    /// With a contact file: each particle's most compressive principal stress and its chain.
    pub load: Option<ParticleLoad>,
}

/// Each particle's share of a contact file's load, in file order.
#[derive(Clone, Debug, Default)]
pub struct ParticleLoad {
    /// σ₁ of the particle's stress over its sphere's volume (file force over file length²).
    pub sigma1: Vec<f64>,
    /// Its force chain, from 1 (0: none).
    pub chain: Vec<u32>,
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
        retain(&mut self.surface, keep);
    }

    /// Whether cell `i` is left out of φ_Voronoi and the local-φ statistics: clipped by a wall,
    /// or open at a free surface.
    pub fn left_out(&self, i: usize) -> bool {
        self.wall[i] || self.surface[i]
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
    /// Whether the cell is open at a free surface: no wall clipped it, and it reaches farther
    /// from its particle than the surface reach (default 1.2 d, in a box with a non-periodic
    /// axis or a region), as only a cell with empty space on one side does in a packing.
    pub surface: Vec<bool>,
}

/// The region of interest a frame was analysed in.
#[derive(Clone, Debug, Serialize)]
pub struct RegionSummary {
    /// As given, e.g. `cylinder:z,0.3,0.3,0.25,0.1,1.5`.
    pub region: String,
    /// As resolved on this frame: equal to `region` except for a `bed` region, which becomes the
    /// box from the floor to the free surface less the margin.
    pub resolved: String,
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
    /// Shape of the k-Gamma distribution fitted to their reduced volumes, for a frame of one
    /// size (a mixture's reduced volumes mix distributions: see the size classes' own).
    pub k_gamma: Option<f64>,
    /// Cells used for the numbers above, and the analysed cells left out as clipped by a wall
    /// or as open at a free surface.
    pub cells: usize,
    pub wall_cells: usize,
    pub surface_cells: usize,
    /// The reach beyond which an unclipped cell is a surface cell (file length units).
    pub surface_reach: f64,
}

/// Recursive rattler removal over the analysed particles.
#[derive(Clone, Debug, Serialize)]
pub struct RattlerSummary {
    pub z_min: u32,
    pub rattler_fraction: f64,
    /// Z over the non-rattlers, counting only contacts between non-rattlers.
    pub z_non_rattler: f64,
    /// The isostatic Z of the threshold ([`super::rattlers::isostatic_z`]): 6 for z_min ≥ 4,
    /// 4 below.
    pub z_isostatic: f64,
    /// z_non_rattler − z_isostatic.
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

    pub(super) fn of(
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
    /// With a contact file: reading its frame, and the load and fabric of its contacts.
    pub contact_read: f64,
    pub load: f64,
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
    /// The contact fabric (with `--fabric`, or from a contact file's contacts).
    pub fabric: Option<super::fabric::Fabric>,
    /// What a contact file's forces add up to (with a contact file).
    pub load: Option<super::load::LoadSummary>,
    /// With `--centres`: the sample the particle metrics are over, and their standard errors.
    pub sample: Option<ParticleSample>,
    /// With `--fast`: the share of centres it chose, and why.
    pub fast: Option<FastChoice>,
    /// g(ξ) and the size classes (with `--rdf-variable xi` or `--size-classes`).
    pub xi: Option<XiRdf>,
    /// The packing in slices along an axis (with `--profile`).
    pub profile: Option<super::profile::Profile>,
    /// Things the user should know about the numbers (e.g. an unevenly filled box).
    pub warnings: Vec<String>,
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

/// What `--fast` chose, for the record and the message.
#[derive(Clone, Debug, Serialize)]
pub struct FastChoice {
    /// The relative standard error asked for.
    pub threshold: f64,
    pub pilot_centres: u64,
    /// The share of centres chosen (1: all, exact).
    pub fraction: f64,
    /// The metric that needed the largest share.
    pub limiting: String,
    /// Analyses after the pilot (more than 1 when a result's stated error was still too
    /// large and it served as the next pilot).
    pub rounds: usize,
    /// Per metric, the relative standard error the pilot predicts at the share finally used.
    pub predicted: std::collections::BTreeMap<String, f64>,
}

/// The local φ and reduced volume V/(2r)³ of the analysed particles (`inside`, or all) whose
/// cell no wall clipped, in file order.
pub(super) fn analysed_cells(
    c: &VoronoiColumns,
    radii: &[f64],
    inside: Option<&[bool]>,
) -> (Vec<f64>, Vec<f64>) {
    (0..radii.len())
        .filter(|&i| !inside.is_some_and(|k| !k[i]) && !c.left_out(i))
        .map(|i| (c.local_phi[i], c.volume[i] / (2.0 * radii[i]).powi(3)))
        .unzip()
}
