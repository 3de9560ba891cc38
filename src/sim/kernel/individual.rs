//! The kernel for every scene beyond identical frictionless Hertz spheres, and for pours:
//! every sphere its own radius and mass, a normal law ([`NormalLaw`]), cohesion, and (with a
//! frictional [`Tangential`] policy) tangential forces, torques and rotation; walls and gravity.
//!
//! Per pair: R* = r_i r_j/(r_i + r_j), m* = m_i m_j/(m_i + m_j), δ = r_i + r_j − d; the normal
//! law's F_n, k_t, γ_t and lever arm ([`crate::sim::normal`]: Hertz, k_n = (4/3)Y*√(R*δ),
//! F_n = k_n δ − γ_n v_n, k_t = 8G*√(R*δ), γ_t = −2√(5/6)β√(k_t m*), LIGGGHTS
//! `normal_model_hertz.h`; or LAMMPS' Hooke spring–dashpot), cohesion subtracted, then the
//! tangential policy. The list has each pair's own cutoff r_i + r_j + skin (cells sized for the
//! largest pair). Each normal × cohesion × tangential combination is its own compiled kernel,
//! so a frictionless polydisperse scene carries no tangential instruction.

use super::contacts::{contact_force, segment, Bodies, Law, PairBatch, Touch};
use super::{record_split, zeroed, Kernel, PairSums, Tally};
use crate::sim::contact::{rayleigh_time_s, Cohesion, Tangential};
use crate::sim::normal::NormalLaw;
use crate::sim::pour::Wall;
use crate::sim::scene::Scene;
use crate::sim::schedule::{sphere_volume, GrowthSchedule};
use crate::sim::state::State;
use crate::sim::verlet::{minimum_image, Builder, VerletList};
use rayon::prelude::*;

/// Spheres of individual sizes under the normal law `N`, cohesion `C` and tangential law `T`,
/// and one batch of pairs per half-box segment (workspace).
pub struct Individual<N: NormalLaw, C: Cohesion, T: Tangential> {
    pub normal: N,
    pub cohesion: C,
    pub tangential: T,
    batches: [Box<PairBatch>; 2],
}

impl<N: NormalLaw, C: Cohesion, T: Tangential> Individual<N, C, T> {
    pub fn new((normal, cohesion, tangential): (N, C, T)) -> Self {
        Individual {
            normal,
            cohesion,
            tangential,
            batches: [PairBatch::new(), PairBatch::new()],
        }
    }

    fn law(&self, dt_s: f64) -> Law<N, C, T> {
        Law {
            timestep_s: dt_s,
            policies: (self.normal, self.cohesion, self.tangential),
        }
    }
}

impl<N: NormalLaw, C: Cohesion, T: Tangential> Kernel for Individual<N, C, T> {
    const ROTATES: bool = T::ACTIVE;
    const COHESIVE: bool = C::ACTIVE;
    const COLLISION: &'static str = N::COLLISION;
    /// A pair costs several times the batched kernel's (each its own sizes, a tangential
    /// history, torques): a pour of 3000 spheres runs 1.5× faster on two threads
    /// (docs/performance.md).
    const PARALLEL_MIN_PARTICLES: usize = 2_000;

    fn schedule(scene: &Scene, radii: &[f64]) -> GrowthSchedule {
        GrowthSchedule::with_radii(scene, radii)
    }

    /// r_i = b_i·s_k (b_i initial, s_k the schedule's common factor), m_i = ρ(4/3)πr_i³.
    fn set_sizes(
        &mut self,
        schedule: &GrowthSchedule,
        event: u64,
        density_kg_m3: f64,
        state: &mut State,
    ) -> (f64, f64) {
        let scale = schedule.scale_at(event);
        let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
        for ((r, m), &b) in state
            .radii
            .iter_mut()
            .zip(state.masses.iter_mut())
            .zip(&state.base_radii)
        {
            *r = b * scale;
            *m = density_kg_m3 * sphere_volume(*r);
            lo = lo.min(*r);
            hi = hi.max(*r);
        }
        state.set_inverses();
        (lo, hi)
    }

    /// Translation and, when spheres turn, rotation, in one pass per sphere; on two threads
    /// when `parallel` (each sphere's update is its own, and the largest v² is a maximum, so
    /// the bits are the same).
    fn kick_and_drift(&self, state: &mut State, half_dt_s: f64, dt_s: f64, parallel: bool) -> f64 {
        let n = state.len();
        let rows = Rows {
            x: &mut state.positions[..n],
            v: &mut state.velocities[..n],
            f: &state.forces[..n],
            inverse_mass: &state.inverse_masses[..n],
            w: &mut state.angular_velocities[..n],
            t: &state.torques[..n],
            inverse_inertia: &state.inverse_inertias[..n],
        };
        let step = |r: Rows| r.advance::<T>(half_dt_s, dt_s);
        let min_rows = if crate::team::helper_is_awake() {
            PARALLEL_MIN_ROWS_AWAKE
        } else {
            PARALLEL_MIN_ROWS
        };
        let max_bits = if parallel && n >= min_rows {
            let (a, b) = rows.split_at(n / 2);
            let (a, b) = crate::team::join(|| step(a), || step(b));
            a.max(b)
        } else {
            step(rows)
        };
        f64::from_bits(max_bits)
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
        builder.build_sized(
            list,
            edge_m,
            largest_radius_m,
            skin_m,
            &mut state.positions,
            &mut state.velocities,
            &mut state.forces,
            &mut state.ids,
            &mut state.radii,
            parallel,
        );
    }

    /// Segment by segment (within the first half of the particles, within the second, across;
    /// see [`VerletList`]): the two halves concurrently when `two_threads`, then the pairs
    /// across. Each particle's force and torque is the same sum in the same order either way.
    fn pair_forces(
        &mut self,
        state: &mut State,
        list: &VerletList,
        dt_s: f64,
        two_threads: bool,
    ) -> Tally {
        if !T::ACTIVE {
            // The frictionless law keeps no history; a slot per pair keeps the loop one shape.
            state.shear.resize(list.pairs(), [0.0; 3]);
        }
        super::pair_force_slots(state, list.pairs());
        let law = self.law(dt_s);
        let (bodies, forces, torques, shear, record) = split(state);
        let [first, second, across] = list.segments.clone();
        let (f_lo, f_hi) = forces.split_at_mut(list.split);
        let (t_lo, t_hi) = torques.split_at_mut(list.split);
        let (s_first, rest) = shear.split_at_mut(second.start);
        let (s_second, s_across) = rest.split_at_mut(second.len());
        let (r_first, rest) = record_split(record, second.start);
        let (r_second, r_across) = record_split(rest, second.len());
        let (b, l) = (&bodies, &law);
        let [batch_lo, batch_hi] = &mut self.batches;
        // Each half zeroes its rows on the thread that sums into them.
        let mut lo = || {
            let rows = zeroed_rows::<T>(f_lo, t_lo);
            let rows = (rows.0, rows.1, 0);
            segment(
                b,
                list,
                l,
                first.clone(),
                rows,
                (s_first, r_first),
                batch_lo,
            )
        };
        let split = list.split;
        let mut hi = || {
            let rows = zeroed_rows::<T>(f_hi, t_hi);
            let rows = (rows.0, rows.1, split);
            segment(
                b,
                list,
                l,
                second.clone(),
                rows,
                (s_second, r_second),
                batch_hi,
            )
        };
        let (a, b) = if two_threads {
            crate::team::join(lo, hi)
        } else {
            (lo(), hi())
        };
        let whole = (&mut forces[..], &mut torques[..], 0);
        let slots = (s_across, r_across);
        let c = segment(&bodies, list, &law, across, whole, slots, batch_lo);
        a.and(b).and(c)
    }

    fn walls_and_gravity(
        &self,
        state: &mut State,
        dt_s: f64,
        walls: &[Wall],
        gravity_m_s2: [f64; 3],
        wall_shear: &mut Vec<[f64; 3]>,
        parallel: bool,
    ) -> Tally {
        let law = self.law(dt_s);
        let (bodies, forces, torques, _, _) = split(state);
        let world = (walls, gravity_m_s2, wall_shear);
        walls_and_gravity(&bodies, &law, world, forces, torques, parallel)
    }

    fn pair_sums(&self, state: &State, list: &VerletList, edge_m: f64) -> PairSums {
        let half = 0.5 * edge_m;
        let (mut contacts, mut sum_overlap, mut max_overlap, mut elastic) =
            (0u64, 0.0, 0.0f64, 0.0);
        for (&i, &j) in list.owners.iter().zip(&list.partners) {
            let (i, j) = (i as usize, j as usize);
            let (xi, xj) = (state.positions[i], state.positions[j]);
            let dx = [0, 1, 2].map(|c| minimum_image(xi[c] - xj[c], edge_m, half));
            let radsum = state.radii[i] + state.radii[j];
            let d = (dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2]).sqrt();
            if !(d < radsum) {
                continue;
            }
            let delta = radsum - d;
            let rstar = state.radii[i] * state.radii[j] / radsum;
            contacts += 1;
            sum_overlap += delta / radsum;
            max_overlap = max_overlap.max(delta / radsum);
            elastic += self.normal.elastic_energy_j(delta, rstar);
        }
        // Already over each pair's r_i + r_j: dividing by 1 leaves the bits.
        PairSums::new(contacts, sum_overlap, max_overlap, elastic, 1.0)
    }

    fn timestep_ratios(
        &self,
        (density_kg_m3, youngs_pa, poisson): (f64, f64, f64),
        dt_s: f64,
        radius_m: f64,
        relative_speed_m_s: f64,
    ) -> (f64, f64) {
        let rayleigh = match self.normal.material_modulus_pa() {
            Some(_) => dt_s / rayleigh_time_s(radius_m, density_kg_m3, youngs_pa, poisson),
            None => f64::NAN,
        };
        let collision = if relative_speed_m_s > 0.0 {
            let m = density_kg_m3 * sphere_volume(radius_m);
            dt_s / self
                .normal
                .collision_time_s(m / 2.0, radius_m / 2.0, relative_speed_m_s)
        } else {
            0.0
        };
        (rayleigh, collision)
    }

    fn material_modulus_pa(&self) -> Option<f64> {
        self.normal.material_modulus_pa()
    }

    fn name(&self, several_sizes: bool, pour: bool) -> String {
        let sizes = if several_sizes {
            "polydisperse"
        } else {
            "monodisperse"
        };
        let scene = if pour { "/pour" } else { "" };
        format!(
            "{}/{}/{}/{}/{sizes}{scene}",
            N::NAME,
            N::DAMPING,
            C::NAME,
            T::NAME
        )
    }
}

/// Forces (and, when spheres turn, torques) set to zero ([`zeroed`]).
fn zeroed_rows<'a, T: Tangential>(
    forces: &'a mut [[f64; 3]],
    torques: &'a mut [[f64; 3]],
) -> (&'a mut [[f64; 3]], &'a mut [[f64; 3]]) {
    let torques = if T::ACTIVE { zeroed(torques) } else { torques };
    (zeroed(forces), torques)
}

/// Spheres below which the kick stays on one thread even in a parallel run: a rayon fork
/// costs about 15 µs on this 2-core machine, and splitting the kick of a 10⁴-sphere
/// frictional growth (35 µs a step) that way made the stage slower (0.73 → 1.04 s over
/// 20 000 steps).
const PARALLEL_MIN_ROWS: usize = 32_768;

/// The same with the run's helper awake ([`crate::team`]), whose join costs about 1 µs.
const PARALLEL_MIN_ROWS_AWAKE: usize = 2048;

/// The rows one kick-and-drift pass updates.
struct Rows<'a> {
    x: &'a mut [[f64; 3]],
    v: &'a mut [[f64; 3]],
    f: &'a [[f64; 3]],
    inverse_mass: &'a [f64],
    w: &'a mut [[f64; 3]],
    t: &'a [[f64; 3]],
    inverse_inertia: &'a [f64],
}

impl<'a> Rows<'a> {
    fn split_at(self, mid: usize) -> (Rows<'a>, Rows<'a>) {
        let (x0, x1) = self.x.split_at_mut(mid);
        let (v0, v1) = self.v.split_at_mut(mid);
        let (f0, f1) = self.f.split_at(mid);
        let (m0, m1) = self.inverse_mass.split_at(mid);
        let (w0, w1) = self.w.split_at_mut(mid);
        let (t0, t1) = self.t.split_at(mid);
        let (i0, i1) = self.inverse_inertia.split_at(mid);
        (
            Rows {
                x: x0,
                v: v0,
                f: f0,
                inverse_mass: m0,
                w: w0,
                t: t0,
                inverse_inertia: i0,
            },
            Rows {
                x: x1,
                v: v1,
                f: f1,
                inverse_mass: m1,
                w: w1,
                t: t1,
                inverse_inertia: i1,
            },
        )
    }

    /// v += F·half/m, x += v·dt and (when spheres turn) ω += τ·half/I, one sphere at a time
    /// (no FMA, so the bits do not depend on the processor). Returns the bits of the largest
    /// v²: non-negative doubles order like their bit patterns, and a NaN's bits win.
    fn advance<T: Tangential>(self, half_dt_s: f64, dt_s: f64) -> u64 {
        let mut max_bits = 0u64;
        for i in 0..self.x.len() {
            let kick = half_dt_s * self.inverse_mass[i];
            let (v, x, f) = (&mut self.v[i], &mut self.x[i], &self.f[i]);
            for c in 0..3 {
                v[c] += f[c] * kick;
                x[c] += v[c] * dt_s;
            }
            max_bits = max_bits.max((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).to_bits());
            if T::ACTIVE {
                let kick = half_dt_s * self.inverse_inertia[i];
                let (w, t) = (&mut self.w[i], &self.t[i]);
                for c in 0..3 {
                    w[c] += t[c] * kick;
                }
            }
        }
        max_bits
    }
}

/// The state split into what a force evaluation reads and what it writes (forces, torques,
/// the pairs' tangential histories).
#[allow(clippy::type_complexity)]
/// The state as a force evaluation sees it: the bodies it reads, and the forces, torques,
/// tangential histories and pair-force records it writes.
#[allow(clippy::type_complexity)]
fn split(
    state: &mut State,
) -> (
    Bodies<'_>,
    &mut [[f64; 3]],
    &mut [[f64; 3]],
    &mut [[f64; 3]],
    &mut [[f64; 3]],
) {
    let State {
        positions,
        velocities,
        angular_velocities,
        radii,
        masses,
        forces,
        torques,
        shear,
        pair_forces,
        ..
    } = state;
    let bodies = Bodies {
        positions,
        velocities,
        angular_velocities,
        radii,
        masses,
    };
    (bodies, forces, torques, shear, pair_forces)
}

/// Spheres per block of the wall stage: a fixed size, so that the blocks, and the order in
/// which their tallies add up, do not depend on the thread count.
const WALL_BLOCK: usize = 1024;

/// The wall forces (each wall as a partner of infinite mass at rest: m* = m_i, R* the wall's
/// [`Wall::effective_radius_m`], the normal law's lever, no cohesion; LAMMPS `fix wall/gran`)
/// and gravity m_i·g, added to each sphere after its pair forces. Every sphere's additions are
/// its own, in wall order, so blocks of spheres run on any thread with the same bits.
fn walls_and_gravity<N: NormalLaw, C: Cohesion, T: Tangential>(
    b: &Bodies,
    law: &Law<N, C, T>,
    (walls, g, wall_shear): (&[Wall], [f64; 3], &mut Vec<[f64; 3]>),
    forces: &mut [[f64; 3]],
    torques: &mut [[f64; 3]],
    parallel: bool,
) -> Tally {
    let nw = walls.len().max(1);
    if wall_shear.len() < forces.len() * nw {
        wall_shear.resize(forces.len() * nw, [0.0; 3]);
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
                    let lever = wall_lever::<N, T>(law.policies.0, r, delta);
                    let touch = Touch {
                        en,
                        delta,
                        rstar: wall.effective_radius_m(r),
                        mstar: b.masses[i],
                        dv: b.velocities[i],
                        levers: (lever, 0.0),
                        spin_radii: (lever, 0.0),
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
    let shear = &mut wall_shear[..forces.len() * nw];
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
    tallies.into_iter().fold(Tally::default(), Tally::and)
}

/// A wall contact's lever arm, for its torque and for its contact point's velocity: the full
/// radius under [`Tangential::FULL_RADIUS_KINEMATICS`] (LAMMPS' `GranularModel` scales a
/// wall's torque by r_i), else the normal law's.
#[inline(always)]
fn wall_lever<N: NormalLaw, T: Tangential>(normal: N, radius_m: f64, delta_m: f64) -> f64 {
    if T::FULL_RADIUS_KINEMATICS {
        radius_m
    } else {
        normal.lever_m(radius_m, delta_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::contact::HistoryFriction;

    /// The parallel kick (two halves, then the larger maximum) gives the bits of one pass.
    #[test]
    fn a_kick_in_two_halves_is_the_kick_in_one() {
        let n = 1001;
        let row = |i: usize, k: f64| [0, 1, 2].map(|c| ((i * 7 + c) as f64 * k).sin());
        let rows = |i: usize| {
            (
                row(i, 0.3),
                row(i, 1.1),
                row(i, 0.7),
                row(i, 2.3),
                row(i, 0.9),
            )
        };
        let make = || {
            let (mut x, mut v, mut f, mut w, mut t) = (vec![], vec![], vec![], vec![], vec![]);
            for i in 0..n {
                let (a, b, c, d, e) = rows(i);
                x.push(a);
                v.push(b);
                f.push(c);
                w.push(d);
                t.push(e);
            }
            let inv: Vec<f64> = (0..n).map(|i| 1.0 + i as f64 * 1e-3).collect();
            (x, v, f, w, t, inv)
        };
        let advance = |halves: bool| {
            let (mut x, mut v, f, mut w, t, inv) = make();
            let rows = Rows {
                x: &mut x,
                v: &mut v,
                f: &f,
                inverse_mass: &inv,
                w: &mut w,
                t: &t,
                inverse_inertia: &inv,
            };
            let max = if halves {
                let (a, b) = rows.split_at(n / 2);
                let (a, b) = rayon::join(
                    || a.advance::<HistoryFriction>(0.25, 0.5),
                    || b.advance::<HistoryFriction>(0.25, 0.5),
                );
                a.max(b)
            } else {
                rows.advance::<HistoryFriction>(0.25, 0.5)
            };
            (x, v, w, max)
        };
        let (one, two) = (advance(false), advance(true));
        assert_eq!(one, two);
        assert!(f64::from_bits(one.3) > 0.0);
    }
}
