//! The simulator for scenes beyond identical frictionless Hertz spheres, and for pours: every
//! sphere its own radius and mass, a normal law ([`NormalLaw`]), and (with a frictional
//! [`Tangential`] policy) tangential forces, torques and rotation.
//!
//! Scenes of identical frictionless spheres never come here: they run
//! [`super::engine::Simulation`], the kernel of the reference study, unchanged. This engine
//! composes the same damping and cohesion policies with a tangential policy ([`Tangential`]) at
//! compile time, so a frictionless polydisperse scene carries no tangential instruction.
//!
//! The stages are those of [`super::engine`]:
//! 1. **integrate** — `fix nve/sphere` velocity Verlet with the two half kicks fused:
//!    v += F·dt/m_i, ω += τ·dt/I_i with I_i = (2/5)m_i r_i², x += v·dt;
//! 2. **grow** — every radius r_i = b_i·s_k (b_i initial, s_k the schedule's common factor),
//!    m_i = ρ(4/3)πr_i³;
//! 3. **broad phase** — the Verlet list of [`super::verlet`] with each pair's own cutoff
//!    r_i + r_j + skin (cells sized for the largest pair), the skin in diameters of the largest
//!    sphere; tangential histories are carried across a
//!    rebuild by particle ids, so the list's skin and order never change a trajectory;
//! 4. **contacts** — per pair: R* = r_i r_j/(r_i + r_j), m* = m_i m_j/(m_i + m_j),
//!    δ = r_i + r_j − d, the normal law's F_n, k_t, γ_t and lever arm ([`super::normal`]:
//!    Hertz, k_n = (4/3)Y*√(R*δ), F_n = k_n δ − γ_n v_n, k_t = 8G*√(R*δ), γ_t =
//!    −2√(5/6)β√(k_t m*), LIGGGHTS `normal_model_hertz.h`; or LAMMPS' Hooke spring–dashpot),
//!    cohesion subtracted, then the tangential policy.
//!
//! Determinism: the force sum runs over the list's segments in their fixed order (the two
//! half-box segments on two threads when there are two), so each particle's sum, and the
//! bits, do not depend on the thread count.

use super::contact::{rayleigh_time_s, Cohesion, Tangential};
use super::diagnostics::{
    BlowUp, Diagnostics, StageCounters, WARN_DT_OVER_HERTZ, WARN_DT_OVER_RAYLEIGH,
};
use super::normal::NormalLaw;
use super::pour::{place_batch, Container, Insertion, Settle, Wall, SETTLE_CHECK_EVERY};
use super::scene::Scene;
use super::schedule::{sphere_volume, spheres_volume_m3, GrowthSchedule};
use super::verlet::{minimum_image, permute, Builder, VerletList};
use crate::frame::SimBox;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use rustc_hash::FxHashMap;
use std::time::{Duration, Instant};

/// Growing spheres of individual radii in a periodic cube, with the contact law compiled in.
pub struct GranularSimulation<N: NormalLaw, C: Cohesion, T: Tangential> {
    pub schedule: GrowthSchedule,
    pub timestep_s: f64,
    pub density_kg_m3: f64,
    /// Young's modulus and Poisson ratio of the material (the Rayleigh check; unused by a law
    /// of given stiffnesses).
    youngs_pa: f64,
    poisson: f64,
    pub normal: N,
    pub cohesion: C,
    pub tangential: T,
    skin_diameters: f64,
    pub ids: Vec<u32>,
    pub positions: Vec<[f64; 3]>,
    velocities: Vec<[f64; 3]>,
    angular_velocities: Vec<[f64; 3]>,
    pub forces: Vec<[f64; 3]>,
    pub torques: Vec<[f64; 3]>,
    /// Initial radii b_i, m (storage order).
    base_radii: Vec<f64>,
    radii: Vec<f64>,
    masses: Vec<f64>,
    /// 1/m_i and 1/I_i, so that the kicks multiply (set at every growth event).
    inverse_masses: Vec<f64>,
    inverse_inertias: Vec<f64>,
    largest_radius_m: f64,
    smallest_radius_m: f64,
    /// Elastic tangential displacement of each listed pair, m (zero while not touching).
    shear: Vec<[f64; 3]>,
    at_half_step: bool,
    pub step: u64,
    pub event: u64,
    pub total_steps: u64,
    pub counters: StageCounters,
    list: VerletList,
    builder: Builder,
    displacement_bound_m: f64,
    last_contacts: u64,
    /// Largest δ/min(r_i, r_j) of the last force evaluation.
    last_overlap_over_smaller_radius: f64,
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

/// What a pour adds to the engine ([`super::pour`]). Positions are internal coordinates.
struct PourWorld {
    container: Container,
    gravity_m_s2: [f64; 3],
    walls: Vec<Wall>,
    /// Tangential history of each (sphere, wall) pair, sphere-major (storage order), m.
    wall_shear: Vec<[f64; 3]>,
    /// Every sphere's radius in id order, m; the first `inserted` are in the box.
    radii_by_id: Vec<f64>,
    inserted: usize,
    insertion: Insertion,
    region: ([f64; 3], [f64; 3]),
    rng: ChaCha8Rng,
    settle: Settle,
    /// The settling threshold: kinetic_energy_over_mgd · m̄ g d̄, J per sphere.
    quiet_energy_j: f64,
    quiet_since: Option<u64>,
    settled: bool,
    last_wall_contacts: u64,
}

impl<N: NormalLaw, C: Cohesion, T: Tangential> GranularSimulation<N, C, T> {
    /// A pour of `scene` (validated, [`Scene::is_pour`]) for spheres of `radii` (id order, m),
    /// with its first batch inserted.
    pub fn new_pour(scene: &Scene, laws: (N, C, T), radii: Vec<f64>) -> Result<Self, BlowUp> {
        let mut sim = GranularSimulation::new(scene, laws, Vec::new(), Vec::new(), Vec::new());
        let largest = radii.iter().copied().fold(0.0f64, f64::max);
        let skin_m = scene.neighbours.skin_diameters * 2.0 * largest;
        let b = scene
            .container
            .as_ref()
            .expect("a validated pour has a box");
        let container = Container::new(b, largest, skin_m).expect("a validated pour's box embeds");
        let gravity = scene.gravity.clone().unwrap_or_default();
        let insertion = scene.insertion.clone().expect("a pour has an insertion");
        let settle = scene.settle_or_default();
        sim.schedule = GrowthSchedule::fixed(
            radii.len(),
            container.cube_edge_m,
            largest,
            spheres_volume_m3(&radii),
        );
        sim.total_steps = settle.max_steps;
        let quiet_energy_j = super::pour_scene::quiet_energy_j(scene, &radii);
        sim.pour = Some(Box::new(PourWorld {
            walls: scene
                .walls
                .iter()
                .map(|w| Wall::new(w, &container))
                .collect(),
            region: (
                container.to_internal(insertion.region_lo_m),
                container.to_internal(insertion.region_hi_m),
            ),
            container,
            gravity_m_s2: gravity.vector_m_s2(),
            wall_shear: Vec::new(),
            radii_by_id: radii,
            inserted: 0,
            insertion,
            rng: ChaCha8Rng::seed_from_u64(scene.seed),
            quiet_energy_j,
            settle,
            quiet_since: None,
            settled: false,
            last_wall_contacts: 0,
        }));
        sim.insert_batch()?;
        Ok(sim)
    }

    /// Inserts the next batch of a pour: random non-overlapping positions in the region, the
    /// insertion velocity, ids in order; then a list build.
    fn insert_batch(&mut self) -> Result<(), BlowUp> {
        let pour = self.pour.as_mut().expect("a pour");
        let count = pour.radii_by_id.len();
        let k = pour.insertion.batch_size(count).min(count - pour.inserted);
        let radii = &pour.radii_by_id[pour.inserted..pour.inserted + k];
        let placed = place_batch(
            &mut pour.rng,
            radii,
            pour.region,
            (&self.positions, &self.radii),
            &pour.walls,
            pour.container.cube_edge_m,
        );
        let placed = match placed {
            Ok(p) => p,
            Err(reason) => return Err(self.blow_up(reason)),
        };
        let pour = self.pour.as_mut().expect("a pour");
        let first_id = pour.inserted as u32 + 1;
        self.base_radii
            .extend_from_slice(&pour.radii_by_id[pour.inserted..pour.inserted + k]);
        pour.inserted += k;
        pour.wall_shear
            .resize(pour.inserted * pour.walls.len(), [0.0; 3]);
        let (ins, region, g) = (&pour.insertion, pour.region, pour.gravity_m_s2);
        self.ids.extend(first_id..first_id + k as u32);
        self.velocities
            .extend(placed.iter().map(|&x| ins.velocity_at(x, region, g)));
        self.positions.extend(placed);
        for a in [
            &mut self.angular_velocities,
            &mut self.forces,
            &mut self.torques,
        ] {
            a.resize(self.ids.len(), [0.0; 3]);
        }
        for a in [
            &mut self.radii,
            &mut self.masses,
            &mut self.inverse_masses,
            &mut self.inverse_inertias,
        ] {
            a.resize(self.ids.len(), 0.0);
        }
        self.set_sizes();
        self.rebuild();
        self.compute_forces();
        Ok(())
    }

    /// After a step of a pour: the next batch when it is due, and the settling condition.
    fn pour_stage(&mut self) -> Result<(), BlowUp> {
        let Some(pour) = self.pour.as_ref() else {
            return Ok(());
        };
        let count = pour.radii_by_id.len();
        if pour.inserted < count {
            if self.step % pour.insertion.every_steps.max(1) == 0 {
                self.insert_batch()?;
            }
            return Ok(());
        }
        if self.step % SETTLE_CHECK_EVERY != 0 {
            return Ok(());
        }
        let kinetic = self.kinetic_energy_half_step_j() / self.len() as f64;
        let step = self.step;
        let pour = self.pour.as_mut().expect("a pour");
        if kinetic < pour.quiet_energy_j {
            let since = *pour.quiet_since.get_or_insert(step);
            pour.settled = step - since >= pour.settle.quiet_steps;
        } else {
            pour.quiet_since = None;
        }
        Ok(())
    }

    /// Σ (1/2)m v² + (1/2)Iω² from the half-step velocities, J: a settling test's measure, one
    /// pass without the second half kick.
    fn kinetic_energy_half_step_j(&self) -> f64 {
        let mut e = 0.0;
        for i in 0..self.len() {
            let v = &self.velocities[i];
            e += 0.5 * self.masses[i] * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
            if T::ACTIVE {
                let w = &self.angular_velocities[i];
                e += 0.5 * self.moment_of_inertia(i) * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
            }
        }
        e
    }

    /// Whether a pour's bed has come to rest ([`Settle`]); always false for growth.
    pub fn settled(&self) -> bool {
        self.pour.as_ref().is_some_and(|p| p.settled)
    }

    /// The box the snapshots are written in: a pour's own box, or the growth's periodic cube.
    pub fn simbox(&self) -> SimBox {
        match &self.pour {
            None => SimBox::periodic_cube(self.schedule.box_edge_m),
            Some(p) => {
                let c = &p.container;
                SimBox::new(
                    c.lo_m,
                    [0, 1, 2].map(|a| c.lo_m[a] + c.lengths_m[a]),
                    c.periodic,
                )
            }
        }
    }

    /// A pour's spheres are inside its box along the fixed axes (checked before each list
    /// build: between builds no centre moves farther than half a skin, well inside the margin).
    fn stay_in_the_box(&self) -> Result<(), BlowUp> {
        let Some(p) = &self.pour else {
            return Ok(());
        };
        let escaped = self
            .positions
            .iter()
            .zip(&self.radii)
            .find_map(|(x, &r)| p.container.escaped(x, r));
        match escaped {
            None => Ok(()),
            Some((axis, side)) => Err(self.blow_up(format!(
                "a sphere left the box through its fixed {side} face along {}: add a wall there (a floor, a lid) or enlarge the box",
                ["x", "y", "z"][axis]
            ))),
        }
    }

    /// Whether this is a pour.
    pub fn is_pour(&self) -> bool {
        self.pour.is_some()
    }

    /// A simulation of `scene` from the given initial radii, positions and velocities (ids 1…N
    /// in this order; angular velocities zero).
    pub fn new(
        scene: &Scene,
        laws: (N, C, T),
        radii: Vec<f64>,
        positions: Vec<[f64; 3]>,
        velocities: Vec<[f64; 3]>,
    ) -> Self {
        let schedule = GrowthSchedule::with_radii(scene, &radii);
        let n = positions.len();
        assert_eq!(velocities.len(), n);
        assert_eq!(radii.len(), n);
        let m = &scene.material;
        let (normal, cohesion, tangential) = laws;
        let mut sim = GranularSimulation {
            timestep_s: scene.growth.timestep_s,
            density_kg_m3: scene.particles.density_kg_m3,
            youngs_pa: m.youngs_modulus_pa,
            poisson: m.poisson_ratio,
            normal,
            cohesion,
            tangential,
            skin_diameters: scene.neighbours.skin_diameters,
            ids: (1..=n as u32).collect(),
            positions,
            velocities,
            angular_velocities: vec![[0.0; 3]; n],
            forces: vec![[0.0; 3]; n],
            torques: vec![[0.0; 3]; n],
            base_radii: radii,
            radii: vec![0.0; n],
            masses: vec![0.0; n],
            inverse_masses: vec![0.0; n],
            inverse_inertias: vec![0.0; n],
            largest_radius_m: 0.0,
            smallest_radius_m: 0.0,
            shear: Vec::new(),
            at_half_step: false,
            step: 0,
            event: 0,
            total_steps: scene.growth.grow_steps + scene.growth.relax_steps,
            counters: StageCounters::default(),
            list: VerletList::default(),
            builder: Builder::new(),
            displacement_bound_m: 0.0,
            last_contacts: 0,
            last_overlap_over_smaller_radius: 0.0,
            last_max_speed: f64::INFINITY,
            last_sliding: 0,
            friction_work_j: 0.0,
            scratch_f64: Vec::new(),
            scratch3: Vec::new(),
            pour: None,
            schedule,
        };
        sim.set_sizes();
        sim.rebuild();
        sim.compute_forces();
        sim
    }

    pub fn len(&self) -> usize {
        self.positions.len()
    }

    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Nominal Σ(4/3)πr³ over the box volume: the growth cube's, or a pour's box (spheres
    /// inserted so far).
    pub fn volume_fraction(&self) -> f64 {
        match &self.pour {
            None => self.schedule.phi_at(self.event),
            Some(p) => spheres_volume_m3(&p.radii_by_id[..p.inserted]) / p.container.volume_m3(),
        }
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

    /// Replaces the angular velocities (rad/s, storage order) — for impact tests.
    pub fn set_angular_velocities(&mut self, omega: Vec<[f64; 3]>) {
        assert_eq!(omega.len(), self.len());
        assert!(!self.at_half_step, "set before the first step");
        self.angular_velocities = omega;
        self.compute_forces();
    }

    /// r_i = b_i·s_k and m_i = ρ(4/3)πr_i³ for the current event.
    fn set_sizes(&mut self) {
        let scale = self.schedule.scale_at(self.event);
        let rho = self.density_kg_m3;
        let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
        for ((r, m), &b) in self
            .radii
            .iter_mut()
            .zip(self.masses.iter_mut())
            .zip(&self.base_radii)
        {
            *r = b * scale;
            *m = rho * sphere_volume(*r);
            lo = lo.min(*r);
            hi = hi.max(*r);
        }
        self.smallest_radius_m = lo;
        self.largest_radius_m = hi;
        self.set_inverses();
    }

    fn set_inverses(&mut self) {
        for i in 0..self.masses.len() {
            self.inverse_masses[i] = 1.0 / self.masses[i];
            self.inverse_inertias[i] = 1.0 / self.moment_of_inertia(i);
        }
    }

    pub fn finished(&self) -> bool {
        self.step >= self.total_steps
    }

    /// Advances one step. Returns whether a growth event happened.
    pub fn step(&mut self) -> Result<bool, BlowUp> {
        let dt = self.timestep_s;
        let t0 = Instant::now();
        let at_rest = self.last_max_speed == 0.0 && self.last_contacts == 0 && self.pour.is_none();
        let max_speed = if at_rest {
            self.at_half_step = true;
            0.0
        } else {
            self.kick_and_drift()
        };
        self.step += 1;
        self.last_max_speed = max_speed;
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
        if !(self.last_overlap_over_smaller_radius <= 1.0) {
            return Err(self.blow_up(format!(
                "two spheres (or a sphere and a wall) overlap by {:.3} times the smaller one's radius (coincident centres, or growth faster than the contacts can push apart: raise growth.grow_steps)",
                self.last_overlap_over_smaller_radius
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

    /// The fused half kicks (translation and, with friction, rotation) and the drift. Returns
    /// the fastest drift speed.
    fn kick_and_drift(&mut self) -> f64 {
        let dt = self.timestep_s;
        let half = if self.at_half_step { 1.0 } else { 0.5 } * dt;
        self.at_half_step = true;
        // Plain slices in separate passes, so that each loop vectorises (as the reference
        // kernel's kick_drift does; no FMA, so the bits do not depend on the processor).
        {
            let v = &mut self.velocities[..];
            let f = &self.forces[..v.len()];
            let inv = &self.inverse_masses[..v.len()];
            for i in 0..v.len() {
                let kick = half * inv[i];
                for c in 0..3 {
                    v[i][c] += f[i][c] * kick;
                }
            }
            let x = self.positions.as_flattened_mut();
            let v = &self.velocities.as_flattened()[..x.len()];
            for k in 0..x.len() {
                x[k] += v[k] * dt;
            }
        }
        // Non-negative doubles order like their bit patterns, and a NaN's bits win.
        let max_sq = f64::from_bits(
            self.velocities
                .iter()
                .map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).to_bits())
                .max()
                .unwrap_or(0),
        );
        if T::ACTIVE {
            let w = &mut self.angular_velocities[..];
            let t = &self.torques[..w.len()];
            let inv = &self.inverse_inertias[..w.len()];
            for i in 0..w.len() {
                let kick = half * inv[i];
                for c in 0..3 {
                    w[i][c] += t[i][c] * kick;
                }
            }
        }
        max_sq.sqrt()
    }

    /// I = (2/5) m r² of a solid sphere, kg·m².
    fn moment_of_inertia(&self, i: usize) -> f64 {
        0.4 * self.masses[i] * self.radii[i] * self.radii[i]
    }

    fn rebuild(&mut self) {
        let t = Instant::now();
        // Histories by particle ids, each oriented from the smaller id to the larger.
        // Fx hashing: a fixed function of the ids (no random state), several times cheaper
        // than the default for the tens of thousands of contacts a rebuild carries over.
        let saved: FxHashMap<(u32, u32), [f64; 3]> = if T::ACTIVE {
            self.list
                .owners
                .iter()
                .zip(&self.list.partners)
                .zip(&self.shear)
                .filter(|(_, s)| **s != [0.0; 3])
                .map(|((&i, &j), s)| {
                    let (a, b) = (self.ids[i as usize], self.ids[j as usize]);
                    if a < b {
                        ((a, b), *s)
                    } else {
                        ((b, a), s.map(|x| -x))
                    }
                })
                .collect()
        } else {
            FxHashMap::default()
        };
        let r = self.largest_radius_m;
        let skin = self.skin_diameters * 2.0 * r;
        // The rows in blocks on every core: the same list (verlet.rs tests both).
        let parallel =
            rayon::current_num_threads() > 1 && self.positions.len() >= PARALLEL_MIN_PARTICLES;
        self.builder.build_sized(
            &mut self.list,
            self.schedule.box_edge_m,
            r,
            skin,
            &mut self.positions,
            &mut self.velocities,
            &mut self.forces,
            &mut self.ids,
            &mut self.radii,
            parallel,
        );
        if let Some(order) = self.builder.last_order() {
            permute(order, &mut self.base_radii, &mut self.scratch_f64);
            permute(order, &mut self.masses, &mut self.scratch_f64);
            permute(order, &mut self.inverse_masses, &mut self.scratch_f64);
            permute(order, &mut self.inverse_inertias, &mut self.scratch_f64);
            permute(order, &mut self.angular_velocities, &mut self.scratch3);
            permute(order, &mut self.torques, &mut self.scratch3);
            if let Some(p) = self.pour.as_mut() {
                permute_rows(order, p.walls.len(), &mut p.wall_shear, &mut self.scratch3);
            }
        }
        self.shear.clear();
        if T::ACTIVE {
            let ids = &self.ids;
            self.shear.extend(
                self.list
                    .owners
                    .iter()
                    .zip(&self.list.partners)
                    .map(|(&i, &j)| {
                        let (a, b) = (ids[i as usize], ids[j as usize]);
                        if a < b {
                            saved.get(&(a, b)).copied().unwrap_or([0.0; 3])
                        } else {
                            saved.get(&(b, a)).map_or([0.0; 3], |s| s.map(|x| -x))
                        }
                    }),
            );
        }
        self.displacement_bound_m = 0.0;
        self.counters.list_builds += 1;
        if self.step == 0 {
            self.counters.broad_phase_s += secs(t.elapsed());
        }
    }

    /// Forces and torques of all listed pairs, segment by segment (within the first half of
    /// the particles, within the second, across; see [`VerletList`]): the two halves run
    /// concurrently when there are threads to spare and pairs enough, then the pairs across.
    /// Each particle's force and torque is the same sum in the same order either way, so the
    /// bits do not depend on the thread count (as the reference kernel's).
    pub fn compute_forces(&mut self) {
        self.forces.iter_mut().for_each(|f| *f = [0.0; 3]);
        if T::ACTIVE {
            self.torques.iter_mut().for_each(|t| *t = [0.0; 3]);
        } else {
            // The frictionless law keeps no history; a slot per pair keeps the loop one shape.
            self.shear.resize(self.list.pairs(), [0.0; 3]);
        }
        let list = &self.list;
        let law = Law {
            timestep_s: self.timestep_s,
            policies: (self.normal, self.cohesion, self.tangential),
        };
        let bodies = Bodies {
            positions: &self.positions,
            velocities: &self.velocities,
            angular_velocities: &self.angular_velocities,
            radii: &self.radii,
            masses: &self.masses,
        };
        let [first, second, across] = list.segments.clone();
        let (f_lo, f_hi) = self.forces.split_at_mut(list.split);
        let (t_lo, t_hi) = self.torques.split_at_mut(list.split);
        let (s_first, rest) = self.shear.split_at_mut(second.start);
        let (s_second, s_across) = rest.split_at_mut(second.len());
        let (b, l) = (&bodies, &law);
        let mut lo = move || segment(b, list, l, first.clone(), (f_lo, t_lo, 0), s_first);
        let split = list.split;
        let mut hi = move || segment(b, list, l, second.clone(), (f_hi, t_hi, split), s_second);
        let (a, b) = if rayon::current_num_threads() > 1 && list.pairs() >= PARALLEL_MIN_PAIRS {
            rayon::join(lo, hi)
        } else {
            (lo(), hi())
        };
        let whole = (&mut self.forces[..], &mut self.torques[..], 0);
        let c = segment(&bodies, list, &law, across, whole, s_across);
        let w = match self.pour.as_mut() {
            Some(p) => {
                let t = walls_and_gravity(&bodies, &law, p, &mut self.forces, &mut self.torques);
                p.last_wall_contacts = t.contacts;
                t
            }
            None => Tally::default(),
        };
        let contacts = a.contacts + b.contacts + c.contacts;
        self.counters.pair_checks += list.pairs() as u64;
        self.counters.contact_evaluations += contacts;
        self.last_contacts = contacts;
        self.last_sliding = a.sliding + b.sliding + c.sliding + w.sliding;
        self.last_overlap_over_smaller_radius = a.worst.max(b.worst).max(c.worst).max(w.worst);
        self.friction_work_j += a.work_j + b.work_j + c.work_j + w.work_j;
    }

    /// v(t) and ω(t) from the stored half-step values (velocity Verlet's second half kicks).
    pub fn velocities_full_step(&self) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
        if !self.at_half_step {
            return (self.velocities.clone(), self.angular_velocities.clone());
        }
        let half = 0.5 * self.timestep_s;
        let v = (0..self.len())
            .map(|i| {
                let k = half / self.masses[i];
                let (v, f) = (&self.velocities[i], &self.forces[i]);
                [v[0] + f[0] * k, v[1] + f[1] * k, v[2] + f[2] * k]
            })
            .collect();
        let w = (0..self.len())
            .map(|i| {
                if !T::ACTIVE {
                    return self.angular_velocities[i];
                }
                let k = half / self.moment_of_inertia(i);
                let (w, t) = (&self.angular_velocities[i], &self.torques[i]);
                [w[0] + t[0] * k, w[1] + t[1] * k, w[2] + t[2] * k]
            })
            .collect();
        (v, w)
    }

    /// dt over the Rayleigh time (NaN for a law without a material) and over the collision
    /// time of the normal law at relative speed twice `max_speed`.
    fn timestep_ratios(&self, max_speed: f64) -> (f64, f64) {
        // The smallest spheres have the shortest Rayleigh and collision times.
        let r = self.smallest_radius_m;
        let dt = self.timestep_s;
        let rayleigh = match self.normal.material_modulus_pa() {
            Some(_) => dt / rayleigh_time_s(r, self.density_kg_m3, self.youngs_pa, self.poisson),
            None => f64::NAN,
        };
        let collision = if max_speed > 0.0 {
            let m = self.density_kg_m3 * sphere_volume(r);
            dt / self
                .normal
                .collision_time_s(m / 2.0, r / 2.0, 2.0 * max_speed)
        } else {
            0.0
        };
        (rayleigh, collision)
    }

    /// The timestep warnings that apply now (empty when none), for growth events with contacts.
    pub fn timestep_warnings(&self) -> Vec<super::diagnostics::SimWarning> {
        let mut w = Vec::new();
        if self.last_contacts == 0 {
            return w;
        }
        let (rayleigh, hertz) = self.timestep_ratios(self.last_max_speed);
        if rayleigh > WARN_DT_OVER_RAYLEIGH {
            w.push(super::diagnostics::SimWarning::new(super::diagnostics::WarningKind::RayleighTime, format!(
                "dt/T_Rayleigh = {rayleigh:.3} > {WARN_DT_OVER_RAYLEIGH} for the smallest spheres with contacts (step {}, volume fraction {:.4}): contacts are poorly resolved",
                self.step,
                self.volume_fraction()
            )));
        }
        if hertz > WARN_DT_OVER_HERTZ {
            w.push(super::diagnostics::SimWarning::new(super::diagnostics::WarningKind::HertzTime, format!(
                "dt/T_{} = {hertz:.3} > {WARN_DT_OVER_HERTZ} for the smallest spheres with contacts (step {}, volume fraction {:.4}): fewer than 10 steps per collision",
                N::COLLISION,
                self.step,
                self.volume_fraction()
            )));
        }
        w
    }

    /// Energies, contacts, overlaps, speeds and timestep ratios now. `radius_m` is the largest
    /// radius; overlaps are δ/(r_i + r_j), the pair's mean diameter.
    pub fn diagnostics(&mut self) -> Diagnostics {
        let t = Instant::now();
        let edge = self.schedule.box_edge_m;
        let half = 0.5 * edge;
        let (mut contacts, mut sum_overlap, mut max_overlap, mut elastic) =
            (0u64, 0.0, 0.0f64, 0.0);
        for (&i, &j) in self.list.owners.iter().zip(&self.list.partners) {
            let (i, j) = (i as usize, j as usize);
            let (xi, xj) = (self.positions[i], self.positions[j]);
            let dx = [0, 1, 2].map(|c| minimum_image(xi[c] - xj[c], edge, half));
            let radsum = self.radii[i] + self.radii[j];
            let d = (dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2]).sqrt();
            if !(d < radsum) {
                continue;
            }
            let delta = radsum - d;
            let rstar = self.radii[i] * self.radii[j] / radsum;
            contacts += 1;
            sum_overlap += delta / radsum;
            max_overlap = max_overlap.max(delta / radsum);
            elastic += self.normal.elastic_energy_j(delta, rstar);
        }
        let (v, w) = self.velocities_full_step();
        let (mut kinetic, mut rotational, mut max_speed_sq) = (0.0, 0.0, 0.0f64);
        let mut momentum = [0.0; 3];
        for i in 0..self.len() {
            let s = v[i][0] * v[i][0] + v[i][1] * v[i][1] + v[i][2] * v[i][2];
            kinetic += 0.5 * self.masses[i] * s;
            max_speed_sq = max_speed_sq.max(s);
            for c in 0..3 {
                momentum[c] += self.masses[i] * v[i][c];
            }
            if T::ACTIVE {
                let o = w[i][0] * w[i][0] + w[i][1] * w[i][1] + w[i][2] * w[i][2];
                rotational += 0.5 * self.moment_of_inertia(i) * o;
            }
        }
        let max_speed = max_speed_sq.sqrt();
        let (rayleigh, hertz) = self.timestep_ratios(max_speed);
        let mut diagnostics = Diagnostics {
            step: self.step,
            time_s: self.step as f64 * self.timestep_s,
            growth_event: self.event,
            volume_fraction: self.volume_fraction(),
            radius_m: self.largest_radius_m,
            kinetic_energy_j: kinetic,
            elastic_energy_j: elastic,
            contacts,
            contacts_per_particle: if self.is_empty() {
                0.0
            } else {
                2.0 * contacts as f64 / self.len() as f64
            },
            mean_overlap_over_diameter: if contacts > 0 {
                sum_overlap / contacts as f64
            } else {
                0.0
            },
            max_overlap_over_diameter: max_overlap,
            max_speed_m_s: max_speed,
            momentum_kg_m_s: momentum,
            dt_over_rayleigh_time: rayleigh,
            dt_over_hertz_time: hertz,
            warnings: Vec::new(),
            ..Default::default()
        };
        if let Some(p) = &self.pour {
            diagnostics.wall_contacts = Some(p.last_wall_contacts);
        }
        if T::ACTIVE {
            diagnostics.rotational_kinetic_energy_j = Some(rotational);
            diagnostics.sliding_contacts = Some(self.last_sliding);
            diagnostics.friction_work_j = Some(self.friction_work_j);
        }
        // The regime bounds are calibrated on identical spheres (docs/physics.md).
        // They are Hertz's: a law of given stiffnesses has no regime bounds.
        let material = self.normal.material_modulus_pa();
        if let (None, Some(y_eff_pa)) = (self.schedule.polydisperse_volume_m3, material) {
            let regime = super::regime::Regime {
                y_eff_pa,
                density_kg_m3: self.density_kg_m3,
                timestep_s: self.timestep_s,
                cohesive: C::ACTIVE,
                frictional: T::ACTIVE,
            };
            diagnostics.warnings = regime.warnings(&diagnostics, &self.schedule, self.len());
        }
        self.counters.diagnostics_s += secs(t.elapsed());
        diagnostics
    }

    /// Ids, wrapped positions, velocities, angular velocities and radii, sorted by id.
    #[allow(clippy::type_complexity)]
    pub fn state_by_id(
        &self,
    ) -> (
        Vec<u32>,
        Vec<[f64; 3]>,
        Vec<[f64; 3]>,
        Vec<[f64; 3]>,
        Vec<f64>,
    ) {
        let edge = self.schedule.box_edge_m;
        let mut order: Vec<usize> = (0..self.len()).collect();
        order.sort_unstable_by_key(|&i| self.ids[i]);
        let wrap = |x: f64| {
            let y = x - edge * (x / edge).floor();
            if y >= edge {
                0.0
            } else {
                y
            }
        };
        let place = |p: &[f64; 3]| match &self.pour {
            None => p.map(wrap),
            Some(pour) => pour.container.to_scene(*p),
        };
        let (v, w) = self.velocities_full_step();
        (
            order.iter().map(|&i| self.ids[i]).collect(),
            order.iter().map(|&i| place(&self.positions[i])).collect(),
            order.iter().map(|&i| v[i]).collect(),
            order.iter().map(|&i| w[i]).collect(),
            order.iter().map(|&i| self.radii[i]).collect(),
        )
    }

    /// Masses in storage order, kg.
    pub fn masses(&self) -> &[f64] {
        &self.masses
    }

    /// Radii in storage order, m.
    pub fn radii(&self) -> &[f64] {
        &self.radii
    }

    /// Half-step (velocities, angular velocities) as the last force evaluation saw them.
    pub fn velocities_seen_by_forces(&self) -> (&[[f64; 3]], &[[f64; 3]]) {
        (&self.velocities, &self.angular_velocities)
    }
}

/// Particles below which the list is built on one thread: waking rayon costs more than the
/// rows of a small system.
const PARALLEL_MIN_PARTICLES: usize = 2048;

/// Listed pairs below which the two halves run one after the other: splitting costs a few
/// microseconds, the pairs' forces tens of nanoseconds each.
const PARALLEL_MIN_PAIRS: usize = 4096;

/// What one pair's force evaluation reads: the particles' state, in storage order.
struct Bodies<'a> {
    positions: &'a [[f64; 3]],
    velocities: &'a [[f64; 3]],
    angular_velocities: &'a [[f64; 3]],
    radii: &'a [f64],
    masses: &'a [f64],
}

/// One listed pair's share of a force evaluation: the force on its owner (its partner gets
/// the opposite), the torque term and the two lever arms, and what the diagnostics count.
#[derive(Clone, Copy, Debug, Default)]
struct PairForce {
    touching: bool,
    slid: bool,
    force: [f64; 3],
    /// n × F_t; the owner's torque changes by −c_i·tor, the partner's by −c_j·tor.
    tor: [f64; 3],
    lever_i: f64,
    lever_j: f64,
    overlap_over_smaller_radius: f64,
    /// −F_t·v_tr·dt of a sliding contact, J.
    work_j: f64,
}

/// The force of listed pair `k` (the policies of [`super::normal`] and [`super::contact`]; see
/// the module's stage 4), updating its tangential history `shear`.
#[inline]
fn pair_force<N: NormalLaw, C: Cohesion, T: Tangential>(
    b: &Bodies,
    list: &VerletList,
    k: usize,
    dt: f64,
    (normal, cohesion, tangential): (N, C, T),
    shear: &mut [f64; 3],
) -> PairForce {
    let (i, j) = (list.owners[k] as usize, list.partners[k] as usize);
    let s = &list.shift_table[list.shifts[k] as usize];
    let (xi, xj) = (&b.positions[i], &b.positions[j]);
    let dx = [
        (xi[0] - xj[0]) - s[0],
        (xi[1] - xj[1]) - s[1],
        (xi[2] - xj[2]) - s[2],
    ];
    let (ri, rj) = (b.radii[i], b.radii[j]);
    let radsum = ri + rj;
    let r2 = dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2];
    if !(r2 < radsum * radsum) {
        if T::ACTIVE {
            *shear = [0.0; 3];
        }
        return PairForce::default();
    }
    let d = r2.sqrt().max(f64::MIN_POSITIVE);
    let delta = radsum - d;
    let inv_d = 1.0 / d;
    let en = [dx[0] * inv_d, dx[1] * inv_d, dx[2] * inv_d];
    let rstar = ri * rj / radsum;
    let (mi, mj) = (b.masses[i], b.masses[j]);
    let mstar = mi * mj / (mi + mj);
    let (vi, vj) = (&b.velocities[i], &b.velocities[j]);
    let dv = [vi[0] - vj[0], vi[1] - vj[1], vi[2] - vj[2]];
    let touch = Touch {
        en,
        delta,
        rstar,
        mstar,
        dv,
        levers: (normal.lever_m(ri, delta), normal.lever_m(rj, delta)),
        spins: (&b.angular_velocities[i], &b.angular_velocities[j]),
    };
    let attraction = |_: f64| cohesion.attraction_pair(ri, rj, d, delta, rstar);
    let mut out = contact_force(
        &touch,
        dt,
        (normal, cohesion, tangential),
        attraction,
        shear,
    );
    out.overlap_over_smaller_radius = delta / ri.min(rj);
    out
}

/// One contact's geometry and motion: the unit normal `en` (towards the owner), the overlap δ
/// (m), R* (m), m* (kg), the relative velocity (owner minus partner, m/s), the lever arms from
/// each centre to the contact point (m) and the two angular velocities (rad/s). A wall is a
/// partner of infinite radius and mass that does not move: R* = r_i, m* = m_i, its lever 0.
struct Touch<'a> {
    en: [f64; 3],
    delta: f64,
    rstar: f64,
    mstar: f64,
    dv: [f64; 3],
    levers: (f64, f64),
    spins: (&'a [f64; 3], &'a [f64; 3]),
}

/// The force of one contact on its owner (the policies of [`super::normal`] and
/// [`super::contact`]; see the module's stage 4), updating its tangential history `shear`;
/// `attraction(F_n)` is the cohesive force subtracted from the normal force.
#[inline(always)]
fn contact_force<N: NormalLaw, C: Cohesion, T: Tangential>(
    t: &Touch,
    dt: f64,
    (normal, _cohesion, tangential): (N, C, T),
    attraction: impl Fn(f64) -> f64,
    shear: &mut [f64; 3],
) -> PairForce {
    let (en, delta, dv) = (t.en, t.delta, t.dv);
    let vn = dv[0] * en[0] + dv[1] * en[1] + dv[2] * en[2];
    let law = normal.contact(delta, t.rstar, t.mstar, vn);
    let fnormal = law.force_n;
    let f = fnormal - attraction(fnormal);
    let mut out = PairForce {
        touching: true,
        force: [f * en[0], f * en[1], f * en[2]],
        ..PairForce::default()
    };
    if T::ACTIVE {
        let (cri, crj) = t.levers;
        let (wi, wj) = t.spins;
        let w = [
            cri * wi[0] + crj * wj[0],
            cri * wi[1] + crj * wj[1],
            cri * wi[2] + crj * wj[2],
        ];
        // v_tr = v_t − W × n: the contact points' relative velocity in the plane.
        let vtr = [
            dv[0] - vn * en[0] - (w[1] * en[2] - w[2] * en[1]),
            dv[1] - vn * en[1] - (w[2] * en[0] - w[0] * en[2]),
            dv[2] - vn * en[2] - (w[0] * en[1] - w[1] * en[0]),
        ];
        let (kt, gammat) = (law.kt_n_m, law.gammat_kg_s);
        let (ft, slid) = tangential.force(en, vtr, kt, gammat, fnormal, dt, shear);
        if slid {
            out.slid = true;
            out.work_j = -(ft[0] * vtr[0] + ft[1] * vtr[1] + ft[2] * vtr[2]) * dt;
        }
        out.tor = [
            en[1] * ft[2] - en[2] * ft[1],
            en[2] * ft[0] - en[0] * ft[2],
            en[0] * ft[1] - en[1] * ft[0],
        ];
        (out.lever_i, out.lever_j) = (cri, crj);
        for c in 0..3 {
            out.force[c] += ft[c];
        }
    }
    out
}

/// The contact law of a force evaluation: its policies and the timestep.
struct Law<N, C, T> {
    timestep_s: f64,
    policies: (N, C, T),
}

/// What a segment's pairs add to the diagnostics.
#[derive(Default)]
struct Tally {
    contacts: u64,
    sliding: u64,
    worst: f64,
    work_j: f64,
}

/// The forces and torques of the listed pairs `range` added to `forces` and `torques`, whose
/// first row is particle `offset` (every particle of the segment's pairs lies in it), in pair
/// order; `shear` holds the range's tangential histories.
fn segment<N: NormalLaw, C: Cohesion, T: Tangential>(
    b: &Bodies,
    list: &VerletList,
    law: &Law<N, C, T>,
    range: std::ops::Range<usize>,
    (forces, torques, offset): (&mut [[f64; 3]], &mut [[f64; 3]], usize),
    shear: &mut [[f64; 3]],
) -> Tally {
    let mut tally = Tally::default();
    let start = range.start;
    for k in range {
        let p = pair_force(
            b,
            list,
            k,
            law.timestep_s,
            law.policies,
            &mut shear[k - start],
        );
        if !p.touching {
            continue;
        }
        tally.contacts += 1;
        tally.worst = tally.worst.max(p.overlap_over_smaller_radius);
        if p.slid {
            tally.sliding += 1;
            tally.work_j += p.work_j;
        }
        let (i, j) = (
            list.owners[k] as usize - offset,
            list.partners[k] as usize - offset,
        );
        for c in 0..3 {
            forces[i][c] += p.force[c];
            forces[j][c] -= p.force[c];
        }
        if T::ACTIVE {
            for c in 0..3 {
                torques[i][c] -= p.lever_i * p.tor[c];
                torques[j][c] -= p.lever_j * p.tor[c];
            }
        }
    }
    tally
}

/// Spheres per block of the wall stage: a fixed size, so that the blocks, and the order in
/// which their tallies add up, do not depend on the thread count.
const WALL_BLOCK: usize = 1024;

/// The wall forces (each wall as a sphere of infinite radius and mass at rest: R* = r_i,
/// m* = m_i, the normal law's lever, no cohesion; LAMMPS `fix wall/gran`) and gravity m_i·g, added
/// to each sphere after its pair forces. Every sphere's additions are its own, in wall order,
/// so blocks of spheres run on any thread with the same bits.
fn walls_and_gravity<N: NormalLaw, C: Cohesion, T: Tangential>(
    b: &Bodies,
    law: &Law<N, C, T>,
    pour: &mut PourWorld,
    forces: &mut [[f64; 3]],
    torques: &mut [[f64; 3]],
) -> Tally {
    let (walls, g) = (&pour.walls, pour.gravity_m_s2);
    let nw = walls.len().max(1);
    if pour.wall_shear.len() < forces.len() * nw {
        pour.wall_shear.resize(forces.len() * nw, [0.0; 3]);
    }
    let spin_of_a_wall = [0.0; 3];
    let block =
        |(k, ((f, t), shear)): (usize, ((&mut [[f64; 3]], &mut [[f64; 3]]), &mut [[f64; 3]]))| {
            let mut tally = Tally::default();
            for (o, (f, t)) in f.iter_mut().zip(t.iter_mut()).enumerate() {
                let i = k * WALL_BLOCK + o;
                let (x, r) = (&b.positions[i], b.radii[i]);
                for (w, wall) in walls.iter().enumerate() {
                    let slot = &mut shear[o * nw + w];
                    let (gap, en) = wall.gap(x);
                    if !(gap < r) {
                        if T::ACTIVE {
                            *slot = [0.0; 3];
                        }
                        continue;
                    }
                    let delta = r - gap;
                    let touch = Touch {
                        en,
                        delta,
                        rstar: r,
                        mstar: b.masses[i],
                        dv: b.velocities[i],
                        levers: (law.policies.0.lever_m(r, delta), 0.0),
                        spins: (&b.angular_velocities[i], &spin_of_a_wall),
                    };
                    let p = contact_force(&touch, law.timestep_s, law.policies, |_| 0.0, slot);
                    tally.contacts += 1;
                    tally.worst = tally.worst.max(delta / r);
                    if p.slid {
                        tally.sliding += 1;
                        tally.work_j += p.work_j;
                    }
                    for c in 0..3 {
                        f[c] += p.force[c];
                    }
                    if T::ACTIVE {
                        for c in 0..3 {
                            t[c] -= p.lever_i * p.tor[c];
                        }
                    }
                }
                let m = b.masses[i];
                for c in 0..3 {
                    f[c] += m * g[c];
                }
            }
            tally
        };
    let parallel = rayon::current_num_threads() > 1 && forces.len() >= PARALLEL_MIN_PARTICLES;
    let shear = &mut pour.wall_shear[..forces.len() * nw];
    let blocks = forces
        .par_chunks_mut(WALL_BLOCK)
        .zip(torques.par_chunks_mut(WALL_BLOCK))
        .zip(shear.par_chunks_mut(WALL_BLOCK * nw))
        .enumerate();
    let tallies: Vec<Tally> = if parallel {
        blocks.map(block).collect()
    } else {
        blocks.collect::<Vec<_>>().into_iter().map(block).collect()
    };
    tallies.into_iter().fold(Tally::default(), |a, t| Tally {
        contacts: a.contacts + t.contacts,
        sliding: a.sliding + t.sliding,
        worst: a.worst.max(t.worst),
        work_j: a.work_j + t.work_j,
    })
}

/// `permute` for `width` consecutive rows per particle.
fn permute_rows(order: &[u32], width: usize, data: &mut [[f64; 3]], scratch: &mut Vec<[f64; 3]>) {
    if width == 0 {
        return;
    }
    scratch.clear();
    for &o in order {
        let o = o as usize * width;
        scratch.extend_from_slice(&data[o..o + width]);
    }
    data[..scratch.len()].copy_from_slice(scratch);
}

fn secs(d: Duration) -> f64 {
    d.as_secs_f64()
}
