//! The force kernels of the one engine ([`super::engine::Simulation`]): what differs between
//! scenes, compiled in, so that a scene pays only for what it models.
//!
//! The engine's stages (integrate, grow or insert, broad phase, pair forces, walls, checks)
//! are the same for every scene; a [`Kernel`] supplies the steps whose arithmetic depends on
//! the scene:
//! - [`Identical`]: identical frictionless Hertz spheres, the original study's scene. One
//!   radius and mass for all, so one kick factor and one list cutoff, and the pair forces in
//!   batches the compiler vectorises (the reference kernel; its bytes are the golden files').
//! - [`Individual`]: every sphere its own radius and mass, any normal law, cohesion and
//!   tangential law ([`super::normal`], [`super::contact`]), torques and rotation, walls and
//!   gravity. Pours and polydisperse or frictional growth run it.
//!
//! Both sum each particle's force in the list's fixed segment order, so a kernel's bits do not
//! depend on the thread count.

mod contacts;
mod identical;
mod individual;

pub use identical::Identical;
pub use individual::Individual;

use super::pour::Wall;
use super::scene::Scene;
use super::schedule::GrowthSchedule;
use super::state::State;
use super::verlet::{Builder, VerletList};

/// The scene-dependent steps of the engine (see the module doc).
pub trait Kernel: Send {
    /// Whether spheres turn: a tangential law gives torques, and ω is kicked.
    const ROTATES: bool;
    /// Whether a cohesive potential is part of the mechanical energy.
    const COHESIVE: bool;
    /// The normal law's collision time in warnings: "Hertz", "Hooke".
    const COLLISION: &'static str;
    /// Spheres from which a step runs its parallel paths unless the scene's `[engine]` says
    /// otherwise: where sharing a step over two workers starts to pay for waking them.
    const PARALLEL_MIN_PARTICLES: usize;

    /// The growth schedule of `scene` for spheres of initial radii `radii`, m.
    fn schedule(scene: &Scene, radii: &[f64]) -> GrowthSchedule;

    /// Sets r_i, m_i, 1/m_i and 1/I_i for growth event `event`. Returns the smallest and the
    /// largest radius, m.
    fn set_sizes(
        &mut self,
        schedule: &GrowthSchedule,
        event: u64,
        density_kg_m3: f64,
        state: &mut State,
    ) -> (f64, f64);

    /// The half kicks v += F·`half_dt_s`/m and, when spheres turn, ω += τ·`half_dt_s`/I
    /// (velocity Verlet's second half kick of the last step fused with the first of this one)
    /// and the drift x += v·`dt_s`. Returns the largest v² (NaN wins, so that it reaches the
    /// stability checks).
    fn kick_and_drift(&self, state: &mut State, half_dt_s: f64, dt_s: f64, parallel: bool) -> f64;

    /// Lists the pairs within the cutoff (cells sized for `largest_radius_m`, skin `skin_m`)
    /// and re-sorts the rows the builder moves.
    #[allow(clippy::too_many_arguments)]
    fn build(
        &self,
        builder: &mut Builder,
        list: &mut VerletList,
        edge_m: f64,
        largest_radius_m: f64,
        skin_m: f64,
        state: &mut State,
        parallel: bool,
    );

    /// Sets `state.forces` (and torques) to the sums over all listed pairs, updating the
    /// tangential histories; the list's two half-box segments run on two threads when
    /// `two_threads`, each zeroing its own rows first (on the core that sums into them).
    fn pair_forces(
        &mut self,
        state: &mut State,
        list: &VerletList,
        dt_s: f64,
        two_threads: bool,
    ) -> Tally;

    /// Adds a pour's wall forces and gravity m_i·g after the pair forces.
    #[allow(clippy::too_many_arguments)]
    fn walls_and_gravity(
        &self,
        state: &mut State,
        dt_s: f64,
        walls: &[Wall],
        gravity_m_s2: [f64; 3],
        wall_shear: &mut Vec<[f64; 3]>,
        parallel: bool,
    ) -> Tally;

    /// The touching pairs' count, overlaps and elastic energy now, for the diagnostics.
    fn pair_sums(&self, state: &State, list: &VerletList, edge_m: f64) -> PairSums;

    /// dt over the Rayleigh time (NaN for a law without a material) and over the collision
    /// time of two spheres of `radius_m` meeting at `relative_speed_m_s` (0: no collision).
    fn timestep_ratios(
        &self,
        material: (f64, f64, f64),
        dt_s: f64,
        radius_m: f64,
        relative_speed_m_s: f64,
    ) -> (f64, f64);

    /// Y* of a law on a material (Hertz), `None` for one of given stiffnesses (Hooke).
    fn material_modulus_pa(&self) -> Option<f64>;

    /// The compiled kernel's name, e.g. "hertz/damped/sjkr".
    fn name(&self, several_sizes: bool, pour: bool) -> String;
}

/// What a force evaluation adds to the diagnostics.
#[derive(Clone, Copy, Debug, Default)]
pub struct Tally {
    pub contacts: u64,
    pub sliding: u64,
    /// Largest δ/min(r_i, r_j) (δ/r_i against a wall).
    pub worst: f64,
    /// Σ −F_t·v_tr·dt over sliding contacts, J.
    pub work_j: f64,
}

impl Tally {
    pub fn and(self, t: Tally) -> Tally {
        Tally {
            contacts: self.contacts + t.contacts,
            sliding: self.sliding + t.sliding,
            worst: self.worst.max(t.worst),
            work_j: self.work_j + t.work_j,
        }
    }
}

/// The touching pairs as the diagnostics report them.
#[derive(Clone, Copy, Debug, Default)]
pub struct PairSums {
    pub contacts: u64,
    /// Mean and largest δ over the pair's mean diameter r_i + r_j.
    pub mean_overlap_over_d: f64,
    pub max_overlap_over_d: f64,
    /// Σ of the normal law's elastic energy, J.
    pub elastic_j: f64,
}

impl PairSums {
    /// From `contacts` touching pairs whose overlaps sum to `sum` and peak at `max`, both in
    /// units of `diameter` (m, or 1 when already over each pair's r_i + r_j).
    pub fn new(contacts: u64, sum: f64, max: f64, elastic_j: f64, diameter: f64) -> PairSums {
        PairSums {
            contacts,
            mean_overlap_over_d: if contacts > 0 {
                sum / contacts as f64 / diameter
            } else {
                0.0
            },
            max_overlap_over_d: max / diameter,
            elastic_j,
        }
    }
}

/// `state.pair_forces` made ready for an evaluation of `pairs` listed pairs: NaN (no touch)
/// in every slot when the run records them, else empty, so that the kernels' copy loops run
/// over nothing.
fn pair_force_slots(state: &mut State, pairs: usize) {
    state.pair_forces.clear();
    if state.records_pair_forces {
        state.pair_forces.resize(pairs, [f64::NAN; 3]);
    }
}

/// `slots` cut at `mid`, or two empty halves when the run does not record its pair forces.
fn record_split(slots: &mut [[f64; 3]], mid: usize) -> (&mut [[f64; 3]], &mut [[f64; 3]]) {
    if slots.is_empty() {
        (&mut [], &mut [])
    } else {
        slots.split_at_mut(mid)
    }
}

/// `rows` set to zero, on the thread that then sums into them (so that their cache lines are
/// that core's when the sums come).
fn zeroed(rows: &mut [[f64; 3]]) -> &mut [[f64; 3]] {
    rows.iter_mut().for_each(|r| *r = [0.0; 3]);
    rows
}
