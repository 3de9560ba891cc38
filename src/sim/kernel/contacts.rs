//! The `Individual` kernel's contact arithmetic: one contact's force ([`contact_force`], which
//! the walls share) and the listed pairs' forces in batches ([`segment`]).
//!
//! A frictional contact is a long chain of dependent operations (a square root for the normal,
//! the history's projection, a square root for its length, the Coulomb test), and one pair at
//! a time the processor overlaps little of one pair with the next: the pour of LAMMPS' example
//! spent 69 % of its time in that loop (perf). So the pairs run in chunks of
//! [`CHUNK`] listed pairs, in four passes over plain arrays:
//!
//! 1. **compact**: the indices of the chunk's touching pairs, kept without a branch on the
//!    outcome (in a bed, whether a listed pair touches is a coin flip);
//! 2. **gather**: their separations, sizes, masses, velocities, spins and histories copied to
//!    columns; then the chunk's histories zeroed, so that a pair that no longer touches forgets
//!    its history;
//! 3. **evaluate**: [`contact_force`] for every entry, in a loop the compiler vectorises (AVX2
//!    when the processor has it, chosen by [`crate::simd`]; no fused multiply-add);
//! 4. **scatter**: forces, torques and histories back, and the diagnostics' tally, in pair order.
//!
//! Copying every listed pair's inputs in pass 1, touching or not, ran as fast on a dense state
//! but made a dilute frictional growth (most listed pairs apart) 1.3–2× slower than one pair at
//! a time, so pass 1 keeps only indices.
//!
//! Every pair's arithmetic is the expression of the one-pair loop this replaced, and every
//! particle's force is the same sum in the same order, so the bits are the same, and the same
//! on every build (tests compare them).

use super::Tally;
use crate::sim::contact::{Cohesion, Tangential};
use crate::sim::normal::NormalLaw;
use crate::sim::verlet::VerletList;

/// Listed pairs per chunk: the chunk's arrays (about 30 kB) stay in the first-level cache
/// between the passes.
pub(super) const CHUNK: usize = 128;

/// What one force evaluation reads: the particles' state, in storage order.
pub(super) struct Bodies<'a> {
    pub positions: &'a [[f64; 3]],
    pub velocities: &'a [[f64; 3]],
    pub angular_velocities: &'a [[f64; 3]],
    pub radii: &'a [f64],
    pub masses: &'a [f64],
}

/// The contact law of a force evaluation: its policies and the timestep.
pub(super) struct Law<N, C, T> {
    pub timestep_s: f64,
    pub policies: (N, C, T),
}

/// One contact's share of a force evaluation: the force on its owner (its partner gets the
/// opposite), the torque term and the two lever arms, and what the diagnostics count.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct PairForce {
    pub slid: bool,
    pub force: [f64; 3],
    /// n × F_t; the owner's torque changes by −c_i·tor, the partner's by −c_j·tor.
    pub tor: [f64; 3],
    pub lever_i: f64,
    pub lever_j: f64,
    /// −F_t·v_tr·dt of a sliding contact, J.
    pub work_j: f64,
}

/// One contact's geometry and motion: the unit normal `en` (towards the owner), the overlap δ
/// (m), R* (m), m* (kg), the relative velocity (owner minus partner, m/s), the lever arms of
/// the torques (m), the distances with which the two angular velocities (rad/s) move the
/// contact points (m; [`Tangential::FULL_RADIUS_KINEMATICS`]) and those angular velocities.
/// A wall is a partner of infinite mass that does not move: m* = m_i, R* its
/// [`Wall::effective_radius_m`](crate::sim::pour::Wall::effective_radius_m), its lever 0.
pub(super) struct Touch<'a> {
    pub en: [f64; 3],
    pub delta: f64,
    pub rstar: f64,
    pub mstar: f64,
    pub dv: [f64; 3],
    pub levers: (f64, f64),
    pub spin_radii: (f64, f64),
    pub spins: (&'a [f64; 3], &'a [f64; 3]),
}

/// The force of one contact on its owner (the policies of [`crate::sim::normal`] and
/// [`crate::sim::contact`]), updating its tangential history `shear`; `attraction(F_n)` is the
/// cohesive force subtracted from the normal force.
#[inline(always)]
pub(super) fn contact_force<N: NormalLaw, C: Cohesion, T: Tangential>(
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
        force: [f * en[0], f * en[1], f * en[2]],
        ..PairForce::default()
    };
    if T::ACTIVE {
        let (cri, crj) = t.spin_radii;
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
        (out.lever_i, out.lever_j) = t.levers;
        for c in 0..3 {
            out.force[c] += ft[c];
        }
    }
    out
}

/// The distances with which a pair's spins move its contact points: its radii under
/// [`Tangential::FULL_RADIUS_KINEMATICS`], else its `levers`.
#[inline(always)]
pub(super) fn pair_spin_radii<T: Tangential>(levers: (f64, f64), radii: (f64, f64)) -> (f64, f64) {
    if T::FULL_RADIUS_KINEMATICS {
        radii
    } else {
        levers
    }
}

type Column = [f64; CHUNK];

/// One chunk's touching pairs as plain arrays (workspace; every field is scratch).
pub(super) struct PairBatch {
    /// The listed pair of each entry.
    pair: [u32; CHUNK],
    /// x_i − x_j with the pair's image shift, m.
    dx: [Column; 3],
    radius: [Column; 2],
    mass: [Column; 2],
    /// v_i − v_j, m/s.
    dv: [Column; 3],
    /// ω_i and ω_j, rad/s.
    spin: [[Column; 3]; 2],
    /// The tangential history, m: the stored one in, the updated one out.
    shear: [Column; 3],
    force: [Column; 3],
    tor: [Column; 3],
    lever: [Column; 2],
    overlap_over_smaller_radius: Column,
    work_j: Column,
    slid: [bool; CHUNK],
    /// Entries in use.
    len: usize,
}

impl PairBatch {
    pub(super) fn new() -> Box<PairBatch> {
        let zero = [0.0; CHUNK];
        Box::new(PairBatch {
            pair: [0; CHUNK],
            dx: [zero; 3],
            radius: [zero; 2],
            mass: [zero; 2],
            dv: [zero; 3],
            spin: [[zero; 3]; 2],
            shear: [zero; 3],
            force: [zero; 3],
            tor: [zero; 3],
            lever: [zero; 2],
            overlap_over_smaller_radius: zero,
            work_j: zero,
            slid: [false; CHUNK],
            len: 0,
        })
    }
}

/// The forces and torques of the listed pairs `range` added to `forces` and `torques`, whose
/// first row is particle `offset` (every particle of the segment's pairs lies in it), in pair
/// order; `shear` holds the range's tangential histories, and `record` its pair-force slots
/// (empty when the run does not record them).
pub(super) fn segment<N: NormalLaw, C: Cohesion, T: Tangential>(
    b: &Bodies,
    list: &VerletList,
    law: &Law<N, C, T>,
    range: std::ops::Range<usize>,
    rows: (&mut [[f64; 3]], &mut [[f64; 3]], usize),
    slots: (&mut [[f64; 3]], &mut [[f64; 3]]),
    batch: &mut PairBatch,
) -> Tally {
    let build = crate::simd::Kernel::best();
    segment_with(build, b, list, law, range, rows, slots, batch)
}

/// [`segment`] with the pair arithmetic of `build`.
#[allow(clippy::too_many_arguments)]
fn segment_with<N: NormalLaw, C: Cohesion, T: Tangential>(
    build: crate::simd::Kernel,
    b: &Bodies,
    list: &VerletList,
    law: &Law<N, C, T>,
    range: std::ops::Range<usize>,
    (forces, torques, offset): (&mut [[f64; 3]], &mut [[f64; 3]], usize),
    (shear, mut record): (&mut [[f64; 3]], &mut [[f64; 3]]),
    batch: &mut PairBatch,
) -> Tally {
    debug_assert_eq!(shear.len(), range.len());
    // One running tally, so that the work adds up in pair order as one sum.
    let mut tally = Tally::default();
    let mut start = range.start;
    for chunk in shear.chunks_mut(CHUNK) {
        let pairs = start..start + chunk.len();
        compact(b, list, pairs.clone(), batch);
        gather::<T>(b, list, (chunk, start), batch);
        evaluate(build, law, batch);
        let rows = (&mut *forces, &mut *torques, offset);
        scatter::<T>(list, batch, rows, (chunk, start), &mut tally);
        let (slots, rest) = super::record_split(record, chunk.len());
        if !slots.is_empty() {
            for t in 0..batch.len {
                slots[batch.pair[t] as usize - start] = [0, 1, 2].map(|c| batch.force[c][t]);
            }
        }
        record = rest;
        start = pairs.end;
    }
    tally
}

/// Pass 1: the chunk's pairs that touch (d < r_i + r_j; `!(<)` rejects a NaN), their indices
/// compacted to the front of the batch.
#[inline(always)]
fn compact(b: &Bodies, list: &VerletList, pairs: std::ops::Range<usize>, batch: &mut PairBatch) {
    let table = &list.shift_table;
    let owners = &list.owners[pairs.clone()];
    let partners = &list.partners[pairs.clone()];
    let shifts = &list.shifts[pairs.clone()];
    let mut n = 0;
    for (t, ((&i, &j), &code)) in owners.iter().zip(partners).zip(shifts).enumerate() {
        let (i, j) = (i as usize, j as usize);
        let (xi, xj, shift) = (&b.positions[i], &b.positions[j], &table[code as usize]);
        let d = [0, 1, 2].map(|c| (xi[c] - xj[c]) - shift[c]);
        let radsum = b.radii[i] + b.radii[j];
        let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        // n ≤ t < CHUNK: the slot exists.
        batch.pair[n] = (pairs.start + t) as u32;
        n += usize::from(r2 < radsum * radsum);
    }
    batch.len = n;
}

/// Pass 2: the touching pairs' separations, sizes, masses, velocities, spins and histories
/// (`chunk`'s, whose first slot is pair `start`) copied to the batch's columns; then the chunk's
/// histories zeroed, which is what a pair that does not touch keeps.
#[inline(always)]
fn gather<T: Tangential>(
    b: &Bodies,
    list: &VerletList,
    (chunk, start): (&mut [[f64; 3]], usize),
    batch: &mut PairBatch,
) {
    for t in 0..batch.len {
        let k = batch.pair[t] as usize;
        let (i, j) = (list.owners[k] as usize, list.partners[k] as usize);
        let (xi, xj) = (&b.positions[i], &b.positions[j]);
        let shift = &list.shift_table[list.shifts[k] as usize];
        let (vi, vj) = (&b.velocities[i], &b.velocities[j]);
        for c in 0..3 {
            batch.dx[c][t] = (xi[c] - xj[c]) - shift[c];
            batch.dv[c][t] = vi[c] - vj[c];
        }
        (batch.radius[0][t], batch.radius[1][t]) = (b.radii[i], b.radii[j]);
        (batch.mass[0][t], batch.mass[1][t]) = (b.masses[i], b.masses[j]);
        if T::ACTIVE {
            let (wi, wj, s) = (
                &b.angular_velocities[i],
                &b.angular_velocities[j],
                &chunk[k - start],
            );
            for c in 0..3 {
                batch.spin[0][c][t] = wi[c];
                batch.spin[1][c][t] = wj[c];
                batch.shear[c][t] = s[c];
            }
        }
    }
    if T::ACTIVE {
        chunk.fill([0.0; 3]);
    }
}

/// Pass 3: [`contact_force`] of every entry.
fn evaluate<N: NormalLaw, C: Cohesion, T: Tangential>(
    build: crate::simd::Kernel,
    law: &Law<N, C, T>,
    batch: &mut PairBatch,
) {
    #[cfg(target_arch = "x86_64")]
    {
        if build.uses_avx2() {
            // SAFETY: the processor supports AVX2 (crate::simd checked it).
            unsafe { evaluate_avx2(law, batch) };
            return;
        }
    }
    evaluate_portable(law, batch);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn evaluate_avx2<N: NormalLaw, C: Cohesion, T: Tangential>(
    law: &Law<N, C, T>,
    batch: &mut PairBatch,
) {
    evaluate_portable(law, batch);
}

/// Per entry: d = |dx| (at least the smallest positive number, so that coincident centres get
/// a finite normal n = dx/d = 0), δ = r_i + r_j − d, R* = r_i r_j/(r_i + r_j),
/// m* = m_i m_j/(m_i + m_j), the normal law's lever arms, then [`contact_force`].
#[inline(always)]
fn evaluate_portable<N: NormalLaw, C: Cohesion, T: Tangential>(
    law: &Law<N, C, T>,
    batch: &mut PairBatch,
) {
    let (normal, cohesion, _) = law.policies;
    let n = batch.len;
    for t in 0..n {
        let dx = [0, 1, 2].map(|c| batch.dx[c][t]);
        let (ri, rj) = (batch.radius[0][t], batch.radius[1][t]);
        let radsum = ri + rj;
        let r2 = dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2];
        let d = r2.sqrt().max(f64::MIN_POSITIVE);
        let delta = radsum - d;
        let inv_d = 1.0 / d;
        let en = [dx[0] * inv_d, dx[1] * inv_d, dx[2] * inv_d];
        let rstar = ri * rj / radsum;
        let (mi, mj) = (batch.mass[0][t], batch.mass[1][t]);
        let mstar = mi * mj / (mi + mj);
        let wi = [0, 1, 2].map(|c| batch.spin[0][c][t]);
        let wj = [0, 1, 2].map(|c| batch.spin[1][c][t]);
        let levers = (normal.lever_m(ri, delta), normal.lever_m(rj, delta));
        let touch = Touch {
            en,
            delta,
            rstar,
            mstar,
            dv: [0, 1, 2].map(|c| batch.dv[c][t]),
            levers,
            spin_radii: pair_spin_radii::<T>(levers, (ri, rj)),
            spins: (&wi, &wj),
        };
        let attraction = |_: f64| cohesion.attraction_pair(ri, rj, d, delta, rstar);
        let mut shear = [0, 1, 2].map(|c| batch.shear[c][t]);
        let p = contact_force(&touch, law.timestep_s, law.policies, attraction, &mut shear);
        for c in 0..3 {
            batch.force[c][t] = p.force[c];
            batch.tor[c][t] = p.tor[c];
            batch.shear[c][t] = shear[c];
        }
        (batch.lever[0][t], batch.lever[1][t]) = (p.lever_i, p.lever_j);
        batch.overlap_over_smaller_radius[t] = delta / ri.min(rj);
        batch.work_j[t] = p.work_j;
        batch.slid[t] = p.slid;
    }
}

/// Pass 4: the entries' forces and torques added to their particles' rows (the first is
/// particle `offset`), their histories stored in `chunk` (whose first slot is pair `start`),
/// and each counted in `tally`, in pair order.
#[inline(always)]
fn scatter<T: Tangential>(
    list: &VerletList,
    batch: &PairBatch,
    (forces, torques, offset): (&mut [[f64; 3]], &mut [[f64; 3]], usize),
    (chunk, start): (&mut [[f64; 3]], usize),
    tally: &mut Tally,
) {
    for t in 0..batch.len {
        let k = batch.pair[t] as usize;
        tally.contacts += 1;
        tally.worst = tally.worst.max(batch.overlap_over_smaller_radius[t]);
        if batch.slid[t] {
            tally.sliding += 1;
            tally.work_j += batch.work_j[t];
        }
        let (i, j) = (
            list.owners[k] as usize - offset,
            list.partners[k] as usize - offset,
        );
        for c in 0..3 {
            forces[i][c] += batch.force[c][t];
            forces[j][c] -= batch.force[c][t];
        }
        if T::ACTIVE {
            for c in 0..3 {
                torques[i][c] -= batch.lever[0][t] * batch.tor[c][t];
                torques[j][c] -= batch.lever[1][t] * batch.tor[c][t];
                chunk[k - start][c] = batch.shear[c][t];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::contact::{
        Frictionless, HistoryFriction, MindlinFriction, NoCohesion, Sjkr, Viscoelastic,
    };
    use crate::sim::normal::{Hertz, Hooke};
    use rand::{Rng, SeedableRng};

    /// Spheres of radius ~0.5 in a 2 × 2 × 2 region (rows: x, v, ω), every pair listed: over
    /// 100 of the 780 pairs touch (asserted).
    fn scene(n: usize) -> (Vec<[[f64; 3]; 3]>, Vec<f64>, Vec<f64>, VerletList) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let mut u = |s: f64| s * (2.0 * rng.random::<f64>() - 1.0);
        let rows = (0..n)
            .map(|_| {
                [
                    [u(1.0), u(1.0), u(1.0)],
                    [u(1.0), u(1.0), u(1.0)],
                    [u(3.0), u(3.0), u(3.0)],
                ]
            })
            .collect();
        let radii = (0..n).map(|i| 0.45 + 0.01 * (i % 11) as f64).collect();
        let masses = (0..n).map(|i| 1.0 + 0.1 * (i % 7) as f64).collect();
        let mut list = VerletList::default();
        for i in 0..n as u32 {
            for j in i + 1..n as u32 {
                list.owners.push(i);
                list.partners.push(j);
                list.shifts.push(0);
            }
        }
        (rows, radii, masses, list)
    }

    /// The forces, torques, histories, tally and pair forces (NaN where a pair does not touch)
    /// of every listed pair one at a time: the loop the batches replaced, written out as the
    /// specification.
    #[allow(clippy::type_complexity)]
    fn one_at_a_time<N: NormalLaw, C: Cohesion, T: Tangential>(
        b: &Bodies,
        list: &VerletList,
        law: &Law<N, C, T>,
        shear: &mut [[f64; 3]],
    ) -> (Vec<[f64; 3]>, Vec<[f64; 3]>, Tally, Vec<[f64; 3]>) {
        let n = b.positions.len();
        let (mut f, mut tq, mut tally) = (vec![[0.0; 3]; n], vec![[0.0; 3]; n], Tally::default());
        let mut pair_forces = vec![[f64::NAN; 3]; list.pairs()];
        let (normal, cohesion, _) = law.policies;
        for k in 0..list.pairs() {
            let (i, j) = (list.owners[k] as usize, list.partners[k] as usize);
            let dx = [0, 1, 2].map(|c| b.positions[i][c] - b.positions[j][c]);
            let (ri, rj) = (b.radii[i], b.radii[j]);
            let r2 = dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2];
            if !(r2 < (ri + rj) * (ri + rj)) {
                shear[k] = [0.0; 3];
                continue;
            }
            let d = r2.sqrt();
            let delta = ri + rj - d;
            let rstar = ri * rj / (ri + rj);
            let (mi, mj) = (b.masses[i], b.masses[j]);
            let levers = (normal.lever_m(ri, delta), normal.lever_m(rj, delta));
            let touch = Touch {
                en: dx.map(|x| x * (1.0 / d)),
                delta,
                rstar,
                mstar: mi * mj / (mi + mj),
                dv: [0, 1, 2].map(|c| b.velocities[i][c] - b.velocities[j][c]),
                levers,
                spin_radii: pair_spin_radii::<T>(levers, (ri, rj)),
                spins: (&b.angular_velocities[i], &b.angular_velocities[j]),
            };
            let attraction = |_: f64| cohesion.attraction_pair(ri, rj, d, delta, rstar);
            let p = contact_force(
                &touch,
                law.timestep_s,
                law.policies,
                attraction,
                &mut shear[k],
            );
            pair_forces[k] = p.force;
            tally.contacts += 1;
            tally.worst = tally.worst.max(delta / ri.min(rj));
            if p.slid {
                tally.sliding += 1;
                tally.work_j += p.work_j;
            }
            for c in 0..3 {
                f[i][c] += p.force[c];
                f[j][c] -= p.force[c];
                tq[i][c] -= p.lever_i * p.tor[c];
                tq[j][c] -= p.lever_j * p.tor[c];
            }
        }
        (f, tq, tally, pair_forces)
    }

    /// Every build of the batched stage gives the bits of one pair at a time, over several
    /// chunks, with sliding and sticking contacts and histories that are zeroed on parting.
    fn batches_match<N: NormalLaw, C: Cohesion, T: Tangential>(policies: (N, C, T)) {
        let (rows, radii, masses, list) = scene(40);
        let pick = |r: usize| rows.iter().map(|x| x[r]).collect::<Vec<_>>();
        let (x, v, w) = (pick(0), pick(1), pick(2));
        let b = Bodies {
            positions: &x,
            velocities: &v,
            angular_velocities: &w,
            radii: &radii,
            masses: &masses,
        };
        let law = Law {
            timestep_s: 1e-3,
            policies,
        };
        // From nothing to well past the Coulomb limit, so that some contacts slide.
        let scale = |k: usize| 10f64.powi(-((k % 7) as i32));
        let history = |k: usize| [0, 1, 2].map(|c| scale(k) * ((k * 3 + c) as f64).sin());
        let mut want_shear: Vec<_> = (0..list.pairs()).map(history).collect();
        let (want_f, want_t, want, want_pairs) = one_at_a_time(&b, &list, &law, &mut want_shear);
        assert!(
            list.pairs() > 3 * CHUNK && want.contacts > 100,
            "{}",
            want.contacts
        );
        let mixed = want.sliding > 0 && want.sliding < want.contacts;
        assert_eq!(
            T::ACTIVE,
            mixed,
            "{} of {} slide",
            want.sliding,
            want.contacts
        );
        for build in crate::simd::Kernel::available() {
            let mut shear: Vec<_> = (0..list.pairs()).map(history).collect();
            let (mut f, mut t) = (vec![[0.0; 3]; 40], vec![[0.0; 3]; 40]);
            let mut batch = PairBatch::new();
            let rows = (&mut f[..], &mut t[..], 0);
            let range = 0..list.pairs();
            let mut pairs = vec![[f64::NAN; 3]; list.pairs()];
            let slots = (&mut shear[..], &mut pairs[..]);
            let got = segment_with(build, &b, &list, &law, range, rows, slots, &mut batch);
            assert_eq!(f, want_f, "{build:?}");
            let bits = |p: &[[f64; 3]]| p.iter().map(|f| f.map(f64::to_bits)).collect::<Vec<_>>();
            assert_eq!(bits(&pairs), bits(&want_pairs), "{build:?}");
            assert_eq!(t, want_t, "{build:?}");
            assert_eq!((got.contacts, got.sliding), (want.contacts, want.sliding));
            assert_eq!(got.worst.to_bits(), want.worst.to_bits());
            assert_eq!(got.work_j.to_bits(), want.work_j.to_bits());
            if T::ACTIVE {
                assert_eq!(shear, want_shear, "{build:?}");
            }
        }
    }

    #[test]
    fn batched_pairs_give_the_bits_of_one_pair_at_a_time() {
        let hooke = Hooke {
            kn_n_m: 2000.0,
            kt_n_m: 600.0,
            gamma_n_per_s: 50.0,
            gamma_t_per_s: 20.0,
        };
        let hertz = Hertz::on_material(5e6, 0.45, Viscoelastic::new(0.5));
        batches_match((hooke, NoCohesion, HistoryFriction { mu: 0.5 }));
        batches_match((hertz, Sjkr { k_j_m3: 3e5 }, MindlinFriction { mu: 0.3 }));
        batches_match((hertz, NoCohesion, Frictionless));
    }
}
