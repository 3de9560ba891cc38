//! The one simulation engine: every scene, growth or pour, runs [`Simulation`], its time step
//! a pipeline of named stages (rapier-style), each with a counter:
//!
//! 1. **integrate** — `fix nve/sphere` velocity Verlet, with the second half kick of one step
//!    and the first of the next fused into one pass: v += F·dt/m_i, ω += τ·dt/I_i with
//!    I_i = (2/5)m_i r_i², x += v·dt;
//! 2. **grow** — every `grow_every` steps the radii grow by the schedule's factor and
//!    m_i = ρ(4/3)πr_i³ (fix adapt, applied in pre_force as LIGGGHTS does; velocities kept);
//! 3. **broad phase** — rebuild the Verlet list ([`crate::sim::verlet`]) when motion plus
//!    growth may have used the skin (in diameters of the largest sphere); tangential
//!    histories are carried across a rebuild by particle ids, so the list's skin and order
//!    never change a trajectory's physics;
//! 4. **pair forces** — the compiled [`Kernel`]: identical frictionless spheres in vectorised
//!    batches ([`Identical`]), or each pair's own sizes, normal, cohesion and tangential laws
//!    ([`Individual`]);
//! 5. **walls and gravity** — a pour's (`fix wall/gran`, `fix gravity`; [`pouring`]);
//! 6. **checks** — the stability bounds, then a pour's insertion and settling.
//!
//! The state ([`State`]: positions, velocities, spins, sizes, histories) is apart from the
//! pipeline's workspace (the list, its builder, the kernel's batches, the counters).
//!
//! The damping force sees v(t − dt/2), as in LIGGGHTS (forces are computed between the two
//! half kicks); snapshots and diagnostics get the full-step v(t).
//!
//! Determinism: each pair force is a pure function of the pair, and each particle's force is
//! the sum of its pair forces in one fixed order (the segments of [`VerletList`], each in pair
//! order), then its walls in wall order, whether the two half-box segments run one after the
//! other or on two threads. So snapshots are byte-identical for any number of threads.

mod pouring;
mod report;

use crate::sim::contact::{Cohesion, ContactLaw, Damping, Tangential};
use crate::sim::diagnostics::{BlowUp, StageCounters};
use crate::sim::kernel::{Individual, Kernel};
use crate::sim::normal::NormalLaw;
use crate::sim::scene::{EngineOptions, Scene};
use crate::sim::schedule::GrowthSchedule;
use crate::sim::state::State;
use crate::sim::verlet::{Builder, VerletList};
use rustc_hash::FxHashMap;
use std::time::{Duration, Instant};

pub use crate::sim::kernel::Identical;
use pouring::PourWorld;
pub use report::{PairContact, StateById};

/// A simulation of spheres under the compiled kernel `K` (see the module doc).
pub struct Simulation<K: Kernel> {
    pub kernel: K,
    pub state: State,
    pub schedule: GrowthSchedule,
    pub timestep_s: f64,
    pub density_kg_m3: f64,
    /// Young's modulus and Poisson ratio of the material (the Rayleigh check; unused by a law
    /// of given stiffnesses).
    youngs_pa: f64,
    poisson: f64,
    skin_diameters: f64,
    pub step: u64,
    pub event: u64,
    pub total_steps: u64,
    pub counters: StageCounters,
    list: VerletList,
    builder: Builder,
    options: EngineOptions,
    /// Forces the parallel or the serial paths (both give identical bits); `None` decides by
    /// the thread count and `options`.
    parallel_override: Option<bool>,
    displacement_bound_m: f64,
    largest_radius_m: f64,
    smallest_radius_m: f64,
    last_contacts: u64,
    /// Largest δ/min(r_i, r_j) of the last force evaluation (walls included).
    last_worst_overlap: f64,
    /// Fastest drift speed of the last step, m/s.
    last_max_speed: f64,
    last_sliding: u64,
    /// Σ over steps and sliding contacts of −F_t·v_tr·dt, J: the energy friction dissipated.
    friction_work_j: f64,
    scratch_f64: Vec<f64>,
    scratch3: Vec<[f64; 3]>,
    /// The container, gravity, walls, insertion and settling of a pour scene; `None` in growth
    /// scenes, which then pay nothing for them.
    pour: Option<Box<PourWorld>>,
}

/// The reference study's simulation: identical frictionless Hertz spheres.
pub type IdenticalSimulation<D, C> = Simulation<Identical<D, C>>;

/// A simulation of spheres of individual sizes and any contact law.
pub type IndividualSimulation<N, C, T> = Simulation<Individual<N, C, T>>;

impl<D: Damping, C: Cohesion> Simulation<Identical<D, C>> {
    /// Identical spheres of `scene` under `law` (sized from the schedule) from given positions
    /// and velocities.
    pub fn identical(
        scene: &Scene,
        law: ContactLaw<D, C>,
        positions: Vec<[f64; 3]>,
        velocities: Vec<[f64; 3]>,
        options: EngineOptions,
    ) -> Self {
        let radii = vec![scene.particles.radius_m; positions.len()];
        Simulation::new(
            scene,
            Identical::new(law),
            radii,
            positions,
            velocities,
            options,
        )
    }
}

impl<N: NormalLaw, C: Cohesion, T: Tangential> Simulation<Individual<N, C, T>> {
    /// Spheres of initial `radii` under the laws `(normal, cohesion, tangential)`.
    pub fn individual(
        scene: &Scene,
        laws: (N, C, T),
        radii: Vec<f64>,
        positions: Vec<[f64; 3]>,
        velocities: Vec<[f64; 3]>,
        options: EngineOptions,
    ) -> Self {
        let kernel = Individual::new(laws);
        Simulation::new(scene, kernel, radii, positions, velocities, options)
    }
}

impl<K: Kernel> Simulation<K> {
    /// A simulation of `scene` under `kernel` from initial radii, positions and velocities
    /// (ids 1…N in this order; angular velocities zero). The [`Identical`] kernel takes its one
    /// radius from the scene's schedule.
    pub fn new(
        scene: &Scene,
        kernel: K,
        radii: Vec<f64>,
        positions: Vec<[f64; 3]>,
        velocities: Vec<[f64; 3]>,
        options: EngineOptions,
    ) -> Self {
        let m = &scene.material;
        let mut sim = Simulation {
            kernel,
            schedule: K::schedule(scene, &radii),
            state: State::new(radii, positions, velocities),
            timestep_s: scene.growth.timestep_s,
            density_kg_m3: scene.particles.density_kg_m3,
            youngs_pa: m.youngs_modulus_pa,
            poisson: m.poisson_ratio,
            skin_diameters: scene.neighbours.skin_diameters,
            step: 0,
            event: 0,
            total_steps: scene.growth.grow_steps + scene.growth.relax_steps,
            counters: StageCounters::default(),
            list: VerletList::default(),
            builder: Builder::new(),
            options,
            parallel_override: None,
            displacement_bound_m: 0.0,
            largest_radius_m: 0.0,
            smallest_radius_m: 0.0,
            last_contacts: 0,
            last_worst_overlap: 0.0,
            // Unknown until the first drift (the initial velocities may be anything).
            last_max_speed: f64::INFINITY,
            last_sliding: 0,
            friction_work_j: 0.0,
            scratch_f64: Vec::new(),
            scratch3: Vec::new(),
            pour: None,
        };
        sim.state.records_pair_forces = scene.output.contacts;
        sim.set_sizes();
        sim.rebuild();
        sim.compute_forces();
        sim
    }

    pub fn len(&self) -> usize {
        self.state.len()
    }

    pub fn is_empty(&self) -> bool {
        self.state.is_empty()
    }

    pub fn box_edge_m(&self) -> f64 {
        self.schedule.box_edge_m
    }

    pub fn largest_radius_m(&self) -> f64 {
        self.largest_radius_m
    }

    pub fn smallest_radius_m(&self) -> f64 {
        self.smallest_radius_m
    }

    pub fn verlet_list(&self) -> &VerletList {
        &self.list
    }

    /// Energy friction has dissipated so far, J.
    pub fn friction_work_j(&self) -> f64 {
        self.friction_work_j
    }

    /// Touching pairs and the largest δ/min(r_i, r_j) found by the last force evaluation.
    pub fn last_contacts(&self) -> (u64, f64) {
        (self.last_contacts, self.last_worst_overlap)
    }

    pub fn finished(&self) -> bool {
        self.step >= self.total_steps
    }

    /// Whether the stages run their parallel paths now.
    pub fn is_parallel(&self) -> bool {
        self.parallel_with(self.len())
    }

    /// Whether the stages run their parallel paths at some point of the run: now, or once a
    /// pour's spheres are all in.
    pub fn runs_parallel(&self) -> bool {
        self.parallel_with(self.pour.as_ref().map_or(self.len(), |p| p.count()))
    }

    fn parallel_with(&self, spheres: usize) -> bool {
        let threshold = self
            .options
            .parallel_min_particles
            .unwrap_or(K::PARALLEL_MIN_PARTICLES);
        self.parallel_override
            .unwrap_or(rayon::current_num_threads() > 1 && spheres >= threshold)
    }

    /// Forces the serial or the parallel paths (both give identical bits).
    pub fn set_parallel(&mut self, parallel: bool) {
        self.parallel_override = Some(parallel);
        self.rebuild();
        self.compute_forces();
    }

    /// Replaces the angular velocities (rad/s, storage order) — for impact tests.
    pub fn set_angular_velocities(&mut self, omega: Vec<[f64; 3]>) {
        assert_eq!(omega.len(), self.len());
        assert!(!self.state.at_half_step, "set before the first step");
        self.state.angular_velocities = omega;
        self.compute_forces();
    }

    /// Masses in storage order, kg.
    pub fn masses(&self) -> &[f64] {
        &self.state.masses
    }

    /// Radii in storage order, m.
    pub fn radii(&self) -> &[f64] {
        &self.state.radii
    }

    /// Half-step (velocities, angular velocities) as the last force evaluation saw them:
    /// v(t − dt/2) once stepping has started (as LIGGGHTS' damping sees them), v(0) before.
    pub fn velocities_seen_by_forces(&self) -> (&[[f64; 3]], &[[f64; 3]]) {
        (&self.state.velocities, &self.state.angular_velocities)
    }

    fn set_sizes(&mut self) {
        let rho = self.density_kg_m3;
        let (lo, hi) = self
            .kernel
            .set_sizes(&self.schedule, self.event, rho, &mut self.state);
        (self.smallest_radius_m, self.largest_radius_m) = (lo, hi);
    }

    /// Advances one step. Returns whether a growth event happened.
    pub fn step(&mut self) -> Result<bool, BlowUp> {
        let dt = self.timestep_s;
        let t0 = Instant::now();
        // Nothing moves and nothing touches (the first thousands of steps of a growth from
        // rest): the kick and the drift would add exact zeros, so they are skipped.
        let at_rest = self.last_max_speed == 0.0 && self.last_contacts == 0 && self.pour.is_none();
        let max_speed = if at_rest {
            self.state.at_half_step = true;
            0.0
        } else {
            self.kick_and_drift()
        };
        self.step += 1;
        self.last_max_speed = max_speed;
        // `!(<=)` is also true for NaN and infinity.
        if !(max_speed * dt <= self.smallest_radius_m) {
            return Err(self.blow_up(format!(
                "a sphere moves {:.3e} m per step (speed {:.3e} m/s), more than the smallest radius {:.3e} m — energy is exploding; reduce growth.timestep_s or slow the growth",
                max_speed * dt,
                max_speed,
                self.smallest_radius_m
            )));
        }
        self.displacement_bound_m += max_speed * dt;
        let t1 = Instant::now();
        let grew = self.step <= self.schedule.events * self.schedule.grow_every
            && self.step % self.schedule.grow_every == 0;
        if grew {
            self.event += 1;
            self.set_sizes();
            self.counters.growth_events += 1;
        }
        let t2 = Instant::now();
        if self
            .list
            .needs_rebuild(self.displacement_bound_m, self.largest_radius_m)
        {
            self.stay_in_the_box()?;
            self.rebuild();
        }
        let t3 = Instant::now();
        self.compute_forces();
        let t4 = Instant::now();
        let c = &mut self.counters;
        c.steps += 1;
        c.integrate_s += secs(t1 - t0);
        c.grow_s += secs(t2 - t1);
        c.broad_phase_s += secs(t3 - t2);
        c.contacts_s += secs(t4 - t3);
        if !(self.last_worst_overlap <= 1.0) {
            return Err(self.blow_up(format!(
                "two spheres (or a sphere and a wall) overlap by {:.3} times the smaller one's radius (coincident centres, or growth faster than the contacts can push apart: raise growth.grow_steps)",
                self.last_worst_overlap
            )));
        }
        self.pour_stage()?;
        Ok(grew)
    }

    fn blow_up(&self, reason: String) -> BlowUp {
        BlowUp {
            step: self.step,
            volume_fraction: self.volume_fraction(),
            reason,
        }
    }

    /// The fused half kicks (translation and, when spheres turn, rotation; the kernel's) and
    /// the drift. Returns the fastest drift speed.
    fn kick_and_drift(&mut self) -> f64 {
        let dt = self.timestep_s;
        let half = if self.state.at_half_step { 1.0 } else { 0.5 } * dt;
        self.state.at_half_step = true;
        let parallel = self.is_parallel();
        let max_sq = self
            .kernel
            .kick_and_drift(&mut self.state, half, dt, parallel);
        max_sq.sqrt()
    }

    fn rebuild(&mut self) {
        let t = Instant::now();
        let saved = self.histories_by_ids();
        let r = self.largest_radius_m;
        let skin = self.skin_diameters * 2.0 * r;
        let parallel = self.is_parallel();
        let edge = self.schedule.box_edge_m;
        self.kernel.build(
            &mut self.builder,
            &mut self.list,
            edge,
            r,
            skin,
            &mut self.state,
            parallel,
        );
        if let Some(order) = self.builder.last_order() {
            let (s, s3) = (&mut self.scratch_f64, &mut self.scratch3);
            self.state.permute_the_rest(order, s, s3);
            if let Some(p) = self.pour.as_mut() {
                p.permute_wall_histories(order, s3);
            }
        }
        self.restore_histories(&saved);
        self.displacement_bound_m = 0.0;
        self.counters.list_builds += 1;
        // Counted in the broad phase by the caller during steps; this covers the initial build.
        if self.step == 0 {
            self.counters.broad_phase_s += secs(t.elapsed());
        }
    }

    /// The listed pairs' tangential histories by particle ids, each oriented from the smaller
    /// id to the larger (empty without a tangential law). Fx hashing: a fixed function of the
    /// ids (no random state), several times cheaper than the default for the tens of
    /// thousands of contacts a rebuild carries over.
    fn histories_by_ids(&self) -> FxHashMap<(u32, u32), [f64; 3]> {
        if !K::ROTATES {
            return FxHashMap::default();
        }
        let ids = &self.state.ids;
        self.list
            .owners
            .iter()
            .zip(&self.list.partners)
            .zip(&self.state.shear)
            .filter(|(_, s)| **s != [0.0; 3])
            .map(|((&i, &j), s)| {
                let (a, b) = (ids[i as usize], ids[j as usize]);
                if a < b {
                    ((a, b), *s)
                } else {
                    ((b, a), s.map(|x| -x))
                }
            })
            .collect()
    }

    /// The histories of the new list's pairs from [`Self::histories_by_ids`].
    fn restore_histories(&mut self, saved: &FxHashMap<(u32, u32), [f64; 3]>) {
        self.state.shear.clear();
        if !K::ROTATES {
            return;
        }
        let ids = &self.state.ids;
        let list = &self.list;
        self.state
            .shear
            .extend(list.owners.iter().zip(&list.partners).map(|(&i, &j)| {
                let (a, b) = (ids[i as usize], ids[j as usize]);
                if a < b {
                    saved.get(&(a, b)).copied().unwrap_or([0.0; 3])
                } else {
                    saved.get(&(b, a)).map_or([0.0; 3], |s| s.map(|x| -x))
                }
            }));
    }

    /// Forces (and torques) of all listed pairs by the kernel, then a pour's walls and
    /// gravity; records the contacts, sliding contacts, worst overlap and friction work.
    pub fn compute_forces(&mut self) {
        let parallel = self.is_parallel();
        let two_threads = parallel && self.list.pairs() >= self.options.parallel_min_pairs;
        let dt = self.timestep_s;
        let pairs = self
            .kernel
            .pair_forces(&mut self.state, &self.list, dt, two_threads);
        let mut all = pairs;
        if let Some(p) = self.pour.as_mut() {
            let w = self.kernel.walls_and_gravity(
                &mut self.state,
                dt,
                &p.walls,
                p.gravity_m_s2,
                &mut p.wall_shear,
                parallel,
            );
            p.last_wall_contacts = w.contacts;
            all = all.and(w);
        }
        self.counters.pair_checks += self.list.pairs() as u64;
        self.counters.contact_evaluations += pairs.contacts;
        self.last_contacts = pairs.contacts;
        self.last_sliding = all.sliding;
        self.last_worst_overlap = all.worst;
        self.friction_work_j += all.work_j;
    }
}

fn secs(d: Duration) -> f64 {
    d.as_secs_f64()
}
