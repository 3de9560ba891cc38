//! The time step as a pipeline of named stages (rapier-style), each with a counter:
//!
//! 1. **integrate** — fix nve/sphere velocity Verlet, with the second half kick of one step
//!    and the first of the next fused into one pass: v += F·dt/m, x += v·dt;
//! 2. **grow** — every `grow_every` steps, r ← R_k and m ← ρ(4/3)πr³ (fix adapt, applied in
//!    pre_force as LIGGGHTS does; velocities kept);
//! 3. **broad phase** — rebuild the Verlet list when motion plus growth may have used the skin;
//! 4. **contacts** — normal forces of all touching pairs (the compile-time [`ContactLaw`]).
//!
//! The damping force sees v(t − dt/2), as in LIGGGHTS (forces are computed between the two
//! half kicks); snapshots and diagnostics get the full-step v(t).
//!
//! Determinism: each pair force is a pure function of the pair, and each particle's force is
//! the sum of its pair forces in one fixed order (the segments of [`VerletList`], each in pair
//! order), whether the two half-box segments run one after the other or on two threads. So
//! snapshots are byte-identical for any number of threads.

use super::contact::{hertz_time_s, rayleigh_time_s, Cohesion, ContactBatch, ContactLaw, Damping};
use super::diagnostics::{
    BlowUp, Diagnostics, StageCounters, WARN_DT_OVER_HERTZ, WARN_DT_OVER_RAYLEIGH,
};
use super::scene::{EngineOptions, Scene};
use super::schedule::{sphere_volume, GrowthSchedule};
use super::verlet::{minimum_image, Builder, VerletList};
use rayon::prelude::*;
use std::time::{Duration, Instant};

/// Particles below which integration runs serially even in a parallel run: waking rayon's
/// workers costs tens of microseconds on a virtual machine, more than such a stage.
/// Integration is element-wise, so the choice never shows in the results.
pub const PARALLEL_MIN_WORK: usize = 32_768;

/// Identical growing spheres in a periodic cube, with the contact law compiled in.
pub struct Simulation<D: Damping, C: Cohesion> {
    pub law: ContactLaw<D, C>,
    pub schedule: GrowthSchedule,
    pub timestep_s: f64,
    pub density_kg_m3: f64,
    youngs_pa: f64,
    poisson: f64,
    skin_diameters: f64,
    /// Particle ids (1-based) in the current, spatially sorted, storage order.
    pub ids: Vec<u32>,
    pub positions: Vec<[f64; 3]>,
    /// v(t − dt/2) once stepping has started (see [`Simulation::velocities_full_step`]).
    velocities: Vec<[f64; 3]>,
    pub forces: Vec<[f64; 3]>,
    at_half_step: bool,
    pub step: u64,
    pub event: u64,
    pub total_steps: u64,
    pub counters: StageCounters,
    list: VerletList,
    builder: Builder,
    batches: [ContactBatch; 2],
    parallel_min_pairs: usize,
    displacement_bound_m: f64,
    parallel: bool,
    last_contacts: u64,
    last_max_overlap: f64,
    /// Fastest drift speed of the last step, m/s.
    last_max_speed: f64,
}

impl<D: Damping, C: Cohesion> Simulation<D, C> {
    /// A simulation of `scene` from the given initial state (ids 1…N in this order).
    pub fn new(
        scene: &Scene,
        law: ContactLaw<D, C>,
        positions: Vec<[f64; 3]>,
        velocities: Vec<[f64; 3]>,
        options: EngineOptions,
    ) -> Self {
        let schedule = GrowthSchedule::new(scene);
        let n = positions.len();
        assert_eq!(velocities.len(), n);
        let parallel = rayon::current_num_threads() > 1 && n >= options.parallel_min_particles;
        let mut sim = Simulation {
            law,
            schedule,
            timestep_s: scene.growth.timestep_s,
            density_kg_m3: scene.particles.density_kg_m3,
            youngs_pa: scene.material.youngs_modulus_pa,
            poisson: scene.material.poisson_ratio,
            skin_diameters: scene.neighbours.skin_diameters,
            ids: (1..=n as u32).collect(),
            positions,
            velocities,
            forces: vec![[0.0; 3]; n],
            at_half_step: false,
            step: 0,
            event: 0,
            total_steps: scene.growth.grow_steps + scene.growth.relax_steps,
            counters: StageCounters::default(),
            list: VerletList::default(),
            builder: Builder::new(),
            batches: Default::default(),
            parallel_min_pairs: options.parallel_min_pairs,
            displacement_bound_m: 0.0,
            parallel,
            last_contacts: 0,
            last_max_overlap: 0.0,
            // Unknown until the first drift (the initial velocities may be anything).
            last_max_speed: f64::INFINITY,
        };
        let r = sim.schedule.radius_at(0);
        sim.law.set_size(r, sim.density_kg_m3 * sphere_volume(r));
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

    pub fn box_edge_m(&self) -> f64 {
        self.schedule.box_edge_m
    }

    pub fn volume_fraction(&self) -> f64 {
        self.schedule.phi_at(self.event)
    }

    pub fn verlet_list(&self) -> &VerletList {
        &self.list
    }

    /// Whether the forces are summed by the parallel kernel.
    pub fn is_parallel(&self) -> bool {
        self.parallel
    }

    /// Forces the serial or the parallel kernel (both give identical bits).
    pub fn set_parallel(&mut self, parallel: bool) {
        self.parallel = parallel;
        self.rebuild();
        self.compute_forces();
    }

    /// Touching pairs and the largest overlap found by the last force evaluation.
    pub fn last_contacts(&self) -> (u64, f64) {
        (self.last_contacts, self.last_max_overlap)
    }

    pub fn finished(&self) -> bool {
        self.step >= self.total_steps
    }

    /// Advances one step. Returns whether a growth event happened.
    pub fn step(&mut self) -> Result<bool, BlowUp> {
        let dt = self.timestep_s;
        let t0 = Instant::now();
        // Nothing moves and nothing touches (the first thousands of steps of a run from rest):
        // the kick and the drift would add exact zeros, so they are skipped.
        let at_rest = self.last_max_speed == 0.0 && self.last_contacts == 0;
        let max_speed = if at_rest {
            self.at_half_step = true;
            0.0
        } else {
            self.kick_and_drift()
        };
        self.step += 1;
        self.last_max_speed = max_speed;
        // `!(<=)` is also true for NaN and infinity.
        if !(max_speed * dt <= self.law.radius_m()) {
            return Err(self.blow_up(format!(
                "a sphere moves {:.3e} m per step (speed {:.3e} m/s), more than its radius {:.3e} m — energy is exploding; reduce growth.timestep_s or slow the growth",
                max_speed * dt,
                max_speed,
                self.law.radius_m()
            )));
        }
        self.displacement_bound_m += max_speed * dt;
        let t1 = Instant::now();
        let grew = self.step <= self.schedule.events * self.schedule.grow_every
            && self.step % self.schedule.grow_every == 0;
        if grew {
            self.event += 1;
            let r = self.schedule.radius_at(self.event);
            self.law.set_size(r, self.density_kg_m3 * sphere_volume(r));
            self.counters.growth_events += 1;
        }
        let t2 = Instant::now();
        if self
            .list
            .needs_rebuild(self.displacement_bound_m, self.law.radius_m())
        {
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
        if !(self.last_max_overlap <= self.law.radius_m()) {
            return Err(self.blow_up(format!(
                "two spheres overlap by {:.3} diameters, more than a radius (coincident centres, or growth faster than the contacts can push apart: raise growth.grow_steps)",
                self.last_max_overlap / (2.0 * self.law.radius_m())
            )));
        }
        Ok(grew)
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
                "dt/T_Rayleigh = {rayleigh:.3} > {WARN_DT_OVER_RAYLEIGH} with contacts (step {}, volume fraction {:.4}): contacts are poorly resolved",
                self.step,
                self.volume_fraction()
            )));
        }
        if hertz > WARN_DT_OVER_HERTZ {
            w.push(super::diagnostics::SimWarning::new(super::diagnostics::WarningKind::HertzTime, format!(
                "dt/T_Hertz = {hertz:.3} > {WARN_DT_OVER_HERTZ} with contacts (step {}, volume fraction {:.4}): fewer than 10 steps per collision",
                self.step,
                self.volume_fraction()
            )));
        }
        w
    }

    fn timestep_ratios(&self, max_speed: f64) -> (f64, f64) {
        let r = self.law.radius_m();
        let dt = self.timestep_s;
        let rayleigh = dt / rayleigh_time_s(r, self.density_kg_m3, self.youngs_pa, self.poisson);
        let hertz = if max_speed > 0.0 {
            dt / hertz_time_s(
                self.law.mass_kg() / 2.0,
                r / 2.0,
                self.law.y_eff_pa,
                2.0 * max_speed,
            )
        } else {
            0.0
        };
        (rayleigh, hertz)
    }

    fn blow_up(&self, reason: String) -> BlowUp {
        BlowUp {
            step: self.step,
            volume_fraction: self.volume_fraction(),
            reason,
        }
    }

    /// The second half kick of the previous step fused with the first half kick of this one
    /// (v += F·dt/m, exactly velocity Verlet's two half kicks with the same mass, in one pass
    /// over memory), then the drift x += v·dt. Returns the fastest drift speed.
    fn kick_and_drift(&mut self) -> f64 {
        let dt = self.timestep_s;
        let kick = if self.at_half_step { 1.0 } else { 0.5 } * dt / self.law.mass_kg();
        self.at_half_step = true;
        let chunk =
            |x: &mut [[f64; 3]], v: &mut [[f64; 3]], f: &[[f64; 3]]| kick_drift(x, v, f, kick, dt);
        let max_sq = if self.parallel && self.positions.len() >= PARALLEL_MIN_WORK {
            const PARTICLES: usize = 4096;
            self.positions
                .par_chunks_mut(PARTICLES)
                .zip(self.velocities.par_chunks_mut(PARTICLES))
                .zip(self.forces.par_chunks(PARTICLES))
                .map(|((x, v), f)| chunk(x, v, f))
                .reduce(|| 0.0, nan_max)
        } else {
            chunk(&mut self.positions, &mut self.velocities, &self.forces)
        };
        max_sq.sqrt()
    }

    /// The velocities the last force evaluation saw: v(t − dt/2) once stepping has started
    /// (as LIGGGHTS' damping sees them), v(0) before.
    pub fn velocities_seen_by_forces(&self) -> &[[f64; 3]] {
        &self.velocities
    }

    /// Velocities at the current step, v(t) = v(t − dt/2) + F(t)·dt/(2m) (velocity Verlet's
    /// second half kick, which the stored half-step velocities have not had yet).
    pub fn velocities_full_step(&self) -> Vec<[f64; 3]> {
        if !self.at_half_step {
            return self.velocities.clone();
        }
        let half = 0.5 * self.timestep_s / self.law.mass_kg();
        self.velocities
            .iter()
            .zip(&self.forces)
            .map(|(v, f)| [v[0] + f[0] * half, v[1] + f[1] * half, v[2] + f[2] * half])
            .collect()
    }

    fn rebuild(&mut self) {
        let t = Instant::now();
        let r = self.law.radius_m();
        let skin = self.skin_diameters * 2.0 * r;
        self.builder.build(
            &mut self.list,
            self.schedule.box_edge_m,
            r,
            skin,
            &mut self.positions,
            &mut self.velocities,
            &mut self.forces,
            &mut self.ids,
            self.parallel,
        );
        self.displacement_bound_m = 0.0;
        self.counters.list_builds += 1;
        // Counted in the broad phase by the caller during steps; this covers the initial build.
        if self.step == 0 {
            self.counters.broad_phase_s += secs(t.elapsed());
        }
    }

    /// Forces of all listed pairs; records the contact count and the largest overlap.
    ///
    /// Newton's third law over the touching pairs, segment by segment (within the first half
    /// of the particles, within the second, across; see [`VerletList`]): the two halves run
    /// concurrently when the run is parallel and the list long enough, then the pairs across.
    /// Each particle's force is the same sum in the same order either way.
    pub fn compute_forces(&mut self) {
        self.forces.iter_mut().for_each(|f| *f = [0.0; 3]);
        let law = &self.law;
        let list = &self.list;
        let (x, v) = (&self.positions, &self.velocities);
        let [first, second, across] = list.segments.clone();
        let (lo, hi) = self.forces.split_at_mut(list.split);
        let [b0, b1] = &mut self.batches;
        let (a, b) = if self.parallel && list.pairs() >= self.parallel_min_pairs {
            rayon::join(
                || contact_segment(law, list, first, x, v, lo, 0, b0),
                || contact_segment(law, list, second, x, v, hi, list.split, b1),
            )
        } else {
            (
                contact_segment(law, list, first, x, v, lo, 0, b0),
                contact_segment(law, list, second, x, v, hi, list.split, b1),
            )
        };
        let c = contact_segment(law, list, across, x, v, &mut self.forces, 0, b0);
        let contacts = a.0 + b.0 + c.0;
        let max_overlap = a.1.max(b.1).max(c.1);
        self.counters.pair_checks += self.list.pairs() as u64;
        self.counters.contact_evaluations += contacts;
        self.last_contacts = contacts;
        self.last_max_overlap = max_overlap;
    }

    /// Energies, contacts, overlaps, speeds and timestep ratios now.
    pub fn diagnostics(&mut self) -> Diagnostics {
        let t = Instant::now();
        let edge = self.schedule.box_edge_m;
        let half = 0.5 * edge;
        let r = self.law.radius_m();
        let m = self.law.mass_kg();
        let (mut contacts, mut sum_overlap, mut max_overlap, mut elastic) =
            (0u64, 0.0, 0.0f64, 0.0);
        for (&i, &j) in self.list.owners.iter().zip(&self.list.partners) {
            {
                let (i, j) = (i as usize, j as usize);
                let (xi, xj) = (self.positions[i], self.positions[j]);
                let dx = [0, 1, 2].map(|c| minimum_image(xi[c] - xj[c], edge, half));
                let Some(pf) = self.law.pair_force(dx, [0.0; 3]) else {
                    continue;
                };
                contacts += 1;
                sum_overlap += pf.overlap;
                max_overlap = max_overlap.max(pf.overlap);
                elastic += self.law.elastic_energy_j(pf.overlap);
            }
        }
        let mut kinetic = 0.0;
        let mut max_speed_sq = 0.0f64;
        let mut momentum = [0.0; 3];
        for v in &self.velocities_full_step() {
            let s = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
            kinetic += 0.5 * m * s;
            max_speed_sq = max_speed_sq.max(s);
            for c in 0..3 {
                momentum[c] += m * v[c];
            }
        }
        let max_speed = max_speed_sq.sqrt();
        let (rayleigh, hertz) = self.timestep_ratios(max_speed);
        let d = 2.0 * r;
        let mut diagnostics = Diagnostics {
            step: self.step,
            time_s: self.step as f64 * self.timestep_s,
            growth_event: self.event,
            volume_fraction: self.volume_fraction(),
            radius_m: r,
            kinetic_energy_j: kinetic,
            elastic_energy_j: elastic,
            contacts,
            contacts_per_particle: if self.is_empty() {
                0.0
            } else {
                2.0 * contacts as f64 / self.len() as f64
            },
            mean_overlap_over_diameter: if contacts > 0 {
                sum_overlap / contacts as f64 / d
            } else {
                0.0
            },
            max_overlap_over_diameter: max_overlap / d,
            max_speed_m_s: max_speed,
            momentum_kg_m_s: momentum,
            dt_over_rayleigh_time: rayleigh,
            dt_over_hertz_time: hertz,
            warnings: Vec::new(),
            ..Default::default()
        };
        let regime = super::regime::Regime {
            y_eff_pa: self.law.y_eff_pa,
            density_kg_m3: self.density_kg_m3,
            timestep_s: self.timestep_s,
            cohesive: C::NAME != "none",
            frictional: false,
        };
        diagnostics.warnings = regime.warnings(&diagnostics, &self.schedule, self.len());
        self.counters.diagnostics_s += secs(t.elapsed());
        diagnostics
    }

    /// Positions (wrapped into [0, L)), velocities and ids, sorted by id.
    pub fn state_by_id(&self) -> (Vec<u32>, Vec<[f64; 3]>, Vec<[f64; 3]>) {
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
        let ids = order.iter().map(|&i| self.ids[i]).collect();
        let x = order.iter().map(|&i| self.positions[i].map(wrap)).collect();
        let full = self.velocities_full_step();
        let v = order.iter().map(|&i| full[i]).collect();
        (ids, x, v)
    }
}

/// The listed pairs in `range` that touch now, with their minimum-image separation (and
/// relative velocity when damped), compacted into `batch` without a branch on the outcome: in
/// a dense packing whether a listed pair touches is a coin flip, and mispredicted branches
/// would stall the force arithmetic, while in a dilute one this cheap pass is all there is.
/// The forces of the touching pairs in `range`, added to `f` (which holds particles from
/// `offset` on), in pair order. Returns the touching pairs and the largest overlap.
#[allow(clippy::too_many_arguments)]
fn contact_segment<D: Damping, C: Cohesion>(
    law: &ContactLaw<D, C>,
    list: &VerletList,
    range: std::ops::Range<usize>,
    x: &[[f64; 3]],
    v: &[[f64; 3]],
    f: &mut [[f64; 3]],
    offset: usize,
    batch: &mut ContactBatch,
) -> (u64, f64) {
    collect_touching::<D>(list, range, x, v, law.contact_distance_m(), batch);
    law.batch_forces(batch);
    let n = batch.len;
    let max_overlap = batch.overlap[..n].iter().fold(0.0f64, |m, &o| m.max(o));
    let [f0, f1, f2] = &batch.force;
    let (f0, f1, f2) = (&f0[..n], &f1[..n], &f2[..n]);
    for (t, &k) in batch.pair[..n].iter().enumerate() {
        let i = list.owners[k as usize] as usize - offset;
        let j = list.partners[k as usize] as usize - offset;
        let force = [f0[t], f1[t], f2[t]];
        for c in 0..3 {
            f[i][c] += force[c];
            f[j][c] -= force[c];
        }
    }
    (n as u64, max_overlap)
}

#[inline(always)]
fn collect_touching<D: Damping>(
    list: &VerletList,
    range: std::ops::Range<usize>,
    x: &[[f64; 3]],
    v: &[[f64; 3]],
    contact_distance: f64,
    batch: &mut ContactBatch,
) {
    let cd2 = contact_distance * contact_distance;
    let len = range.len();
    batch.reserve_entries(len);
    let owners = &list.owners[range.clone()];
    let partners = &list.partners[range.clone()];
    let shifts = &list.shifts[range.clone()];
    let table = &list.shift_table;
    let base = range.start;
    // Local slices: writes through the batch's Vecs would otherwise force the compiler to
    // reload every Vec pointer on every pair.
    let pair = &mut batch.pair[..len];
    let [dx0, dx1, dx2] = &mut batch.dx;
    let (dx0, dx1, dx2) = (&mut dx0[..len], &mut dx1[..len], &mut dx2[..len]);
    let mut count = 0;
    for (t, ((&i, &j), &code)) in owners.iter().zip(partners).zip(shifts).enumerate() {
        let (xi, xj, s) = (&x[i as usize], &x[j as usize], &table[code as usize]);
        let a = (xi[0] - xj[0]) - s[0];
        let b = (xi[1] - xj[1]) - s[1];
        let c = (xi[2] - xj[2]) - s[2];
        // `count` ≤ t < len: the slots exist.
        dx0[count] = a;
        dx1[count] = b;
        dx2[count] = c;
        pair[count] = (base + t) as u32;
        count += usize::from(a * a + b * b + c * c < cd2);
    }
    batch.len = count;
    if D::ACTIVE {
        // Velocities only for the pairs that touch.
        let [dv0, dv1, dv2] = &mut batch.dv;
        let (dv0, dv1, dv2) = (&mut dv0[..count], &mut dv1[..count], &mut dv2[..count]);
        for (t, &k) in batch.pair[..count].iter().enumerate() {
            let (i, j) = (
                list.owners[k as usize] as usize,
                list.partners[k as usize] as usize,
            );
            let (vi, vj) = (&v[i], &v[j]);
            dv0[t] = vi[0] - vj[0];
            dv1[t] = vi[1] - vj[1];
            dv2[t] = vi[2] - vj[2];
        }
    }
}

/// v += f·kick, x += v·dt as one element-wise loop over the flattened coordinates, which the
/// compiler vectorises (AVX2 when present; no FMA, so the bits do not depend on it). Returns
/// the largest v² — taken over the bit patterns, which for non-negative doubles order like the
/// values and make a NaN win, so that the reduction vectorises too.
fn kick_drift(x: &mut [[f64; 3]], v: &mut [[f64; 3]], f: &[[f64; 3]], kick: f64, dt: f64) -> f64 {
    #[inline(always)]
    fn body(x: &mut [[f64; 3]], v: &mut [[f64; 3]], f: &[[f64; 3]], kick: f64, dt: f64) -> f64 {
        {
            let (x, v, f) = (x.as_flattened_mut(), v.as_flattened_mut(), f.as_flattened());
            let n = x.len();
            let (v, f) = (&mut v[..n], &f[..n]);
            for k in 0..n {
                v[k] += f[k] * kick;
                x[k] += v[k] * dt;
            }
        }
        let max_bits = v
            .iter()
            .map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).to_bits())
            .max()
            .unwrap_or(0);
        f64::from_bits(max_bits)
    }
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx2")]
        unsafe fn avx2(
            x: &mut [[f64; 3]],
            v: &mut [[f64; 3]],
            f: &[[f64; 3]],
            kick: f64,
            dt: f64,
        ) -> f64 {
            body(x, v, f, kick, dt)
        }
        if crate::simd::Kernel::best().uses_avx2() {
            // SAFETY: the processor supports AVX2 (crate::simd checked it).
            return unsafe { avx2(x, v, f, kick, dt) };
        }
    }
    body(x, v, f, kick, dt)
}

/// max that lets NaN win, so that a NaN anywhere reaches the stability checks.
#[inline(always)]
fn nan_max(a: f64, b: f64) -> f64 {
    if a >= b {
        a
    } else if b >= a || b.is_nan() {
        b
    } else {
        a
    }
}

fn secs(d: Duration) -> f64 {
    d.as_secs_f64()
}
