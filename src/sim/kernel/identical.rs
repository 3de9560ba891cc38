//! The reference study's kernel: identical frictionless Hertz spheres (± damping, ± sJKR or
//! sJKR2 cohesion), LIGGGHTS `pair_style gran model hertz tangential off` with `fix adapt`.
//!
//! With one radius and mass for all, the kick is one factor and the list one cutoff, and the
//! pairs' forces run in batches ([`ContactBatch`]) the compiler vectorises: the listed pairs
//! that touch are compacted without a branch, then [`ContactLaw::batch_forces`] evaluates them
//! as plain arrays. This is the kernel whose bytes the golden files hold.

use super::{record_split, zeroed, Kernel, PairSums, Tally};
use crate::sim::contact::{
    hertz_time_s, rayleigh_time_s, Cohesion, ContactBatch, ContactLaw, Damping,
};
use crate::sim::pour::Wall;
use crate::sim::scene::Scene;
use crate::sim::schedule::{sphere_volume, GrowthSchedule};
use crate::sim::state::State;
use crate::sim::verlet::{minimum_image, Builder, VerletList};
use rayon::prelude::*;

/// Particles below which integration runs serially even in a parallel run: waking rayon's
/// workers costs tens of microseconds on a virtual machine, more than such a stage.
/// Integration is element-wise, so the choice never shows in the results.
pub const PARALLEL_MIN_WORK: usize = 32_768;

/// Identical frictionless spheres: the contact law at the current size, and one batch of
/// touching pairs per half-box segment (workspace).
pub struct Identical<D: Damping, C: Cohesion> {
    pub law: ContactLaw<D, C>,
    batches: [ContactBatch; 2],
}

impl<D: Damping, C: Cohesion> Identical<D, C> {
    /// The kernel of `law` (its size is reset from the schedule when the engine starts).
    pub fn new(law: ContactLaw<D, C>) -> Self {
        Identical {
            law,
            batches: Default::default(),
        }
    }
}

impl<D: Damping, C: Cohesion> Kernel for Identical<D, C> {
    const ROTATES: bool = false;
    const COHESIVE: bool = C::ACTIVE;
    const COLLISION: &'static str = "Hertz";
    /// A step of 10⁴ identical spheres is a few tens of microseconds: on two cores with
    /// rayon's joins it was slower on two threads than on one (waking the second worker every
    /// step cost more than it saved), and 10⁵ 1.3× faster (docs/performance.md). With the
    /// run's helper awake ([`crate::team`]) 10⁴ ran 1.0–1.3× faster on two threads when set to
    /// (`[engine] parallel_min_particles = 2000`, two runs): a threshold to measure again.
    const PARALLEL_MIN_PARTICLES: usize = 50_000;

    fn schedule(scene: &Scene, _radii: &[f64]) -> GrowthSchedule {
        GrowthSchedule::new(scene)
    }

    /// r = R_k of the schedule (fix adapt's radius after event k), m = ρ(4/3)πr³, for all.
    fn set_sizes(
        &mut self,
        schedule: &GrowthSchedule,
        event: u64,
        density_kg_m3: f64,
        state: &mut State,
    ) -> (f64, f64) {
        let r = schedule.radius_at(event);
        let m = density_kg_m3 * sphere_volume(r);
        self.law.set_size(r, m);
        // Fills, not a division per sphere: this runs at every growth event of the study.
        let fill = |a: &mut [f64], value: f64| a.iter_mut().for_each(|x| *x = value);
        fill(&mut state.radii, r);
        fill(&mut state.masses, m);
        fill(&mut state.inverse_masses, 1.0 / m);
        fill(&mut state.inverse_inertias, 1.0 / (0.4 * m * r * r));
        (r, r)
    }

    fn kick_and_drift(&self, state: &mut State, half_dt_s: f64, dt_s: f64, parallel: bool) -> f64 {
        let kick = half_dt_s / self.law.mass_kg();
        let chunk = |x: &mut [[f64; 3]], v: &mut [[f64; 3]], f: &[[f64; 3]]| {
            kick_drift(x, v, f, kick, dt_s)
        };
        if parallel && state.len() >= PARALLEL_MIN_WORK {
            const PARTICLES: usize = 4096;
            state
                .positions
                .par_chunks_mut(PARTICLES)
                .zip(state.velocities.par_chunks_mut(PARTICLES))
                .zip(state.forces.par_chunks(PARTICLES))
                .map(|((x, v), f)| chunk(x, v, f))
                .reduce(|| 0.0, nan_max)
        } else {
            chunk(&mut state.positions, &mut state.velocities, &state.forces)
        }
    }

    fn build(
        &self,
        builder: &mut Builder,
        list: &mut VerletList,
        edge_m: f64,
        largest_radius_m: f64,
        skin_m: f64,
        state: &mut State,
        parallel: bool,
    ) {
        builder.build(
            list,
            edge_m,
            largest_radius_m,
            skin_m,
            &mut state.positions,
            &mut state.velocities,
            &mut state.forces,
            &mut state.ids,
            parallel,
        );
    }

    /// Newton's third law over the touching pairs, segment by segment (within the first half
    /// of the particles, within the second, across; see [`VerletList`]): the two halves
    /// concurrently when `two_threads`, then the pairs across. Each particle's force is the
    /// same sum in the same order either way.
    fn pair_forces(
        &mut self,
        state: &mut State,
        list: &VerletList,
        _dt_s: f64,
        two_threads: bool,
    ) -> Tally {
        super::pair_force_slots(state, list.pairs());
        let law = &self.law;
        let (x, v) = (&state.positions, &state.velocities);
        let [first, second, across] = list.segments.clone();
        let (lo, hi) = state.forces.split_at_mut(list.split);
        let (r_first, r_rest) = record_split(&mut state.pair_forces, second.start);
        let (r_second, r_across) = record_split(r_rest, second.len());
        let [b0, b1] = &mut self.batches;
        let split = list.split;
        let b = &mut *b0;
        let lo = move || {
            let rows = (zeroed(lo), 0);
            contact_segment(law, list, first, (x, v), rows, r_first, b)
        };
        let hi = move || {
            let rows = (zeroed(hi), split);
            contact_segment(law, list, second, (x, v), rows, r_second, b1)
        };
        let (a, b) = if two_threads {
            crate::team::join(lo, hi)
        } else {
            (lo(), hi())
        };
        let rows = (&mut state.forces[..], 0);
        let c = contact_segment(law, list, across, (x, v), rows, r_across, b0);
        let max_overlap = a.1.max(b.1).max(c.1);
        Tally {
            contacts: a.0 + b.0 + c.0,
            worst: max_overlap / law.radius_m(),
            ..Tally::default()
        }
    }

    fn walls_and_gravity(
        &self,
        _state: &mut State,
        _dt_s: f64,
        _walls: &[Wall],
        _gravity_m_s2: [f64; 3],
        _wall_shear: &mut Vec<[f64; 3]>,
        _parallel: bool,
    ) -> Tally {
        unreachable!("only the Individual kernel pours (Simulation::new_pour)")
    }

    fn pair_sums(&self, state: &State, list: &VerletList, edge_m: f64) -> PairSums {
        let half = 0.5 * edge_m;
        let (mut contacts, mut sum_overlap, mut max_overlap, mut elastic) =
            (0u64, 0.0, 0.0f64, 0.0);
        for (&i, &j) in list.owners.iter().zip(&list.partners) {
            let (xi, xj) = (state.positions[i as usize], state.positions[j as usize]);
            let dx = [0, 1, 2].map(|c| minimum_image(xi[c] - xj[c], edge_m, half));
            let Some(pf) = self.law.pair_force(dx, [0.0; 3]) else {
                continue;
            };
            contacts += 1;
            sum_overlap += pf.overlap;
            max_overlap = max_overlap.max(pf.overlap);
            elastic += self.law.elastic_energy_j(pf.overlap);
        }
        let d = 2.0 * self.law.radius_m();
        PairSums::new(contacts, sum_overlap, max_overlap, elastic, d)
    }

    fn timestep_ratios(
        &self,
        (density_kg_m3, youngs_pa, poisson): (f64, f64, f64),
        dt_s: f64,
        radius_m: f64,
        relative_speed_m_s: f64,
    ) -> (f64, f64) {
        let rayleigh = dt_s / rayleigh_time_s(radius_m, density_kg_m3, youngs_pa, poisson);
        let hertz = if relative_speed_m_s > 0.0 {
            dt_s / hertz_time_s(
                self.law.mass_kg() / 2.0,
                radius_m / 2.0,
                self.law.y_eff_pa,
                relative_speed_m_s,
            )
        } else {
            0.0
        };
        (rayleigh, hertz)
    }

    fn material_modulus_pa(&self) -> Option<f64> {
        Some(self.law.y_eff_pa)
    }

    fn name(&self, _several_sizes: bool, _pour: bool) -> String {
        format!("hertz/{}/{}", D::NAME, C::NAME)
    }
}

/// The forces of the touching pairs in `range`, added to `f` (which holds particles from
/// `offset` on), in pair order. Returns the touching pairs and the largest overlap, m.
/// The forces of the listed pairs `range` added to `f` (whose first row is particle
/// `offset`), and copied to `record` (the range's slots) when the run records them. Returns
/// the touching pairs and the largest overlap, m.
fn contact_segment<D: Damping, C: Cohesion>(
    law: &ContactLaw<D, C>,
    list: &VerletList,
    range: std::ops::Range<usize>,
    (x, v): (&[[f64; 3]], &[[f64; 3]]),
    (f, offset): (&mut [[f64; 3]], usize),
    record: &mut [[f64; 3]],
    batch: &mut ContactBatch,
) -> (u64, f64) {
    let start = range.start;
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
    if !record.is_empty() {
        for (t, &k) in batch.pair[..n].iter().enumerate() {
            record[k as usize - start] = [f0[t], f1[t], f2[t]];
        }
    }
    (n as u64, max_overlap)
}

/// The listed pairs in `range` that touch now, with their separation (and relative velocity
/// when damped), compacted into `batch` without a branch on the outcome: in a dense packing
/// whether a listed pair touches is a coin flip, and mispredicted branches would stall the
/// force arithmetic, while in a dilute one this cheap pass is all there is.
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
