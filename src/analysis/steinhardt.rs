//! Steinhardt bond-orientational order (Steinhardt, Nelson & Ronchetti, PRB 28, 784 (1983)) and
//! its neighbour-averaged form (Lechner & Dellago, J. Chem. Phys. 129, 114707 (2008)).
//!
//! For particle i with neighbours N(i) (N_b of them) and unit bond vectors u_ij:
//! - q_lm(i) = (1/N_b) Σ_j Y_lm(u_ij);  q_l(i) = sqrt(4π/(2l+1) Σ_m |q_lm(i)|²)
//!   (prefactor 4π/(2l+1), not the report's 4π/3: docs/reference.md §1.1; a single bond gives 1);
//! - q̄_lm(i) = (1/(N_b+1)) Σ_{k ∈ {i} ∪ N(i)} q_lm(k), the same neighbours N(i) as for q_lm;
//!   q̄_l(i) from q̄_lm(i) as above;
//! - global Q_l: Q_lm = (Σ over all bonds of the frame Y_lm)/N_bonds, then the same norm;
//! - ŵ_l(i) = Σ_{m1+m2+m3=0} (l l l; m1 m2 m3) q_lm1 q_lm2 q_lm3 / (Σ_m |q_lm|²)^{3/2}.
//!
//! A particle with no neighbour has no value (NaN), is left out of the means and counted as
//! `undefined`. Bonds of zero length (coincident particles) have no direction: they are left
//! out and counted.

use super::wigner::w_coefficients;
use super::ylm::{index, Lanes, YlmTable, ALL_DEGREES, LANES};
use crate::neighbours::{NeighbourList, Neighbours};
use crate::simd::Kernel;
use num_complex::Complex64;
use rayon::prelude::*;
use serde::Serialize;
use std::f64::consts::PI;

pub use crate::neighbours::plan::NeighbourRule;

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SteinhardtSettings {
    pub ls: Vec<usize>,
    pub wigner: bool,
    pub rule: NeighbourRule,
}

impl Default for SteinhardtSettings {
    fn default() -> Self {
        SteinhardtSettings {
            ls: vec![4, 6],
            wigner: false,
            rule: NeighbourRule::default(),
        }
    }
}

/// Results for one l. Per-particle vectors are indexed by rank (see `Neighbours`).
#[derive(Clone, Debug)]
pub struct OrderL {
    pub l: usize,
    pub q: Vec<f64>,
    pub q_avg: Vec<f64>,
    pub w: Option<Vec<f64>>,
    /// ŵ_l of the Lechner–Dellago averaged q̄_lm, with ŵ.
    pub w_avg: Option<Vec<f64>>,
    pub summary: OrderSummary,
}

#[derive(Clone, Debug, Serialize)]
pub struct OrderSummary {
    pub l: usize,
    /// Mean of q_l(i) over particles with neighbours.
    pub mean: Option<f64>,
    /// Mean of the Lechner–Dellago q̄_l(i).
    pub averaged_mean: Option<f64>,
    /// Q_l from q_lm summed over all bonds of the frame.
    pub global: Option<f64>,
    /// Mean of ŵ_l(i), when asked for.
    pub w_mean: Option<f64>,
    /// Mean of ŵ_l computed from the averaged q̄_lm (with ŵ).
    pub averaged_w_mean: Option<f64>,
    /// Particles with no neighbour (no value).
    pub undefined: usize,
}

pub struct Steinhardt {
    pub per_l: Vec<OrderL>,
    /// Neighbours per particle (by rank), after dropping zero-length bonds.
    pub neighbour_count: Vec<u32>,
    pub bonds: usize,
    pub zero_length_bonds: usize,
}

fn norm_l(l: usize, q: &[Complex64]) -> f64 {
    let mut s = q[0].norm_sqr();
    for m in 1..=l {
        s += 2.0 * q[m].norm_sqr();
    }
    (4.0 * PI / (2 * l + 1) as f64 * s).sqrt()
}

/// q_l,m for any sign of m from the stored m >= 0 values.
#[inline]
fn q_signed(q: &[Complex64], m: i64) -> Complex64 {
    let v = q[m.unsigned_abs() as usize];
    if m >= 0 {
        v
    } else if m % 2 == 0 {
        v.conj()
    } else {
        -v.conj()
    }
}

fn w_hat(coeffs: &[(i64, i64, i64, f64)], l: usize, q: &[Complex64]) -> f64 {
    let mut s = Complex64::new(0.0, 0.0);
    for &(m1, m2, m3, c) in coeffs {
        s += c * q_signed(q, m1) * q_signed(q, m2) * q_signed(q, m3);
    }
    let mut n2 = q[0].norm_sqr();
    for m in 1..=l {
        n2 += 2.0 * q[m].norm_sqr();
    }
    s.re / n2.powf(1.5)
}

/// Mean of the defined (non-NaN) values whose rank `mask` keeps (all without one).
fn mean_defined(v: &[f64], mask: Option<&[bool]>) -> Option<f64> {
    let (s, n) = v
        .iter()
        .enumerate()
        .filter(|&(r, x)| !x.is_nan() && mask.is_none_or(|m| m[r]))
        .fold((0.0, 0usize), |(s, n), (_, x)| (s + x, n + 1));
    (n > 0).then(|| s / n as f64)
}

/// Ranks per block of the bond sums (fixed, so that sums do not depend on the thread count).
const BLOCK: usize = 4096;

/// The bond sums Σ_j Y_lm(u_ij) of one block of ranks, four bonds at a time.
struct Accumulate<'a> {
    nb: &'a Neighbours,
    list: &'a NeighbourList,
    table: &'a YlmTable,
    ls: &'a [usize],
    offs: &'a [usize],
    stride: usize,
    symmetric: bool,
    /// The rank of each row of `list` when it holds a subset of the ranks (row = rank without).
    ranks: Option<&'a [usize]>,
    /// Per bond of `list`, its weight (all 1 without).
    weights: Option<&'a [f64]>,
    /// The degrees `ls` as a bit mask, for [`YlmTable::eval_lanes`].
    degrees: u64,
}

impl Accumulate<'_> {
    /// Every rank's bond sums q_lm (turned into means over its bonds), bond counts and weight
    /// sums, and each block's share of the global sum over the ranks `mask` keeps.
    fn block_sums(&self, n: usize, mask: Option<&[bool]>) -> BlockSums {
        let stride = self.stride;
        let mut qlm = vec![Complex64::new(0.0, 0.0); n * stride];
        let mut counts = vec![0u32; n];
        let mut weight_sums = vec![0.0f64; n];
        let avx2 = Kernel::best().uses_avx2();
        // Per block: the bond sums, then (the block's rows being final) its share of the global
        // sum in rank order, then the rows turned from sums into means.
        let partial_sums: Vec<Vec<Complex64>> = qlm
            .par_chunks_mut(BLOCK * stride.max(1))
            .zip(counts.par_chunks_mut(BLOCK))
            .zip(weight_sums.par_chunks_mut(BLOCK))
            .enumerate()
            .map(|(b, ((rows, cnt), wsum))| {
                // A stop request skips the remaining blocks (the caller discards the result).
                if crate::cancel::stop_requested() {
                    return vec![Complex64::new(0.0, 0.0); stride];
                }
                if avx2 {
                    // SAFETY: the CPU supports AVX2 (checked at run time above).
                    #[cfg(target_arch = "x86_64")]
                    unsafe {
                        self.block_avx2(b * BLOCK, rows, cnt, wsum)
                    }
                } else {
                    self.block(b * BLOCK, rows, cnt, wsum)
                }
                let mut sum = vec![Complex64::new(0.0, 0.0); stride];
                for (k, (row, &ws)) in rows.chunks_mut(stride.max(1)).zip(wsum.iter()).enumerate() {
                    if mask.is_none_or(|m| m[b * BLOCK + k]) {
                        for (s, v) in sum.iter_mut().zip(row.iter()) {
                            *s += v;
                        }
                    }
                    if ws > 0.0 {
                        let inv = 1.0 / ws;
                        row.iter_mut().for_each(|v| *v *= inv);
                    }
                }
                sum
            })
            .collect();
        (qlm, counts, weight_sums, partial_sums)
    }
}

/// Per rank: q_lm means, bond counts, weight sums; per block: its share of the global sum.
type BlockSums = (Vec<Complex64>, Vec<u32>, Vec<f64>, Vec<Vec<Complex64>>);

/// What the per-rank pass over the orders reads.
struct PerRank<'a> {
    nb: &'a Neighbours,
    list: &'a NeighbourList,
    ls: &'a [usize],
    offs: &'a [usize],
    stride: usize,
    qlm: &'a [Complex64],
    counts: &'a [u32],
}

/// q_l and the Lechner–Dellago q̄_l of every rank for every l in one pass over the particles:
/// `both[r * width + li]` = q_l, `[.. + nls + li]` = q̄_l and, with ŵ, `[.. + 2 nls + li]` = ŵ
/// of the averaged q̄_lm (scale-free, so of their sum). NaN where a rank has no bond.
fn per_rank_orders(p: &PerRank<'_>, width: usize, averaged: bool, wigner: bool) -> Vec<f64> {
    let PerRank {
        nb,
        list,
        ls,
        offs,
        stride,
        qlm,
        counts,
    } = *p;
    let avg_coeffs: Vec<_> = if wigner {
        ls.iter().map(|&l| w_coefficients(l)).collect()
    } else {
        Vec::new()
    };
    let nls = ls.len();
    let n = counts.len();
    let mut both = vec![f64::NAN; n * width];
    both.par_chunks_mut(width.max(1)).enumerate().for_each_init(
        || vec![Complex64::new(0.0, 0.0); stride],
        |acc, (r, out)| {
            if counts[r] == 0 {
                return;
            }
            let own = &qlm[r * stride..(r + 1) * stride];
            for (li, &l) in ls.iter().enumerate() {
                out[li] = norm_l(l, &own[offs[li]..offs[li] + l + 1]);
            }
            if !averaged {
                return;
            }
            acc.copy_from_slice(own);
            let mut members = 1usize;
            for &pt in list.of(r) {
                let k = nb.rank_of_point(pt as usize);
                if counts[k] == 0 {
                    continue;
                }
                for (a, v) in acc.iter_mut().zip(&qlm[k * stride..(k + 1) * stride]) {
                    *a += v;
                }
                members += 1;
            }
            let inv = 1.0 / members as f64;
            for (li, &l) in ls.iter().enumerate() {
                let mut s = acc[offs[li]].norm_sqr();
                for m in 1..=l {
                    s += 2.0 * acc[offs[li] + m].norm_sqr();
                }
                out[nls + li] = (4.0 * PI / (2 * l + 1) as f64 * s).sqrt() * inv;
            }
            for (li, (&l, c)) in ls.iter().zip(&avg_coeffs).enumerate() {
                out[2 * nls + li] = w_hat(c, l, &acc[offs[li]..offs[li] + l + 1]);
            }
        },
    );
    both
}

/// The per-rank orders of [`per_rank_orders`] with what their frame numbers need.
struct OrderTable<'a> {
    both: &'a [f64],
    width: usize,
    nls: usize,
    qlm: &'a [Complex64],
    counts: &'a [u32],
    stride: usize,
    mask: Option<&'a [bool]>,
}

impl OrderTable<'_> {
    /// Order `l` (the `li`-th, its q_lm at offset `o` of a rank's row): the per-rank q_l, q̄_l,
    /// ŵ_l and ŵ̄_l columns and their frame summary, with the global Q_l `global`.
    fn order(&self, li: usize, l: usize, o: usize, wigner: bool, global_q: Option<f64>) -> OrderL {
        let OrderTable {
            both,
            width,
            nls,
            qlm,
            counts,
            stride,
            mask,
        } = *self;
        let n = counts.len();
        let column = |c: usize| -> Vec<f64> { both.par_chunks(width).map(|row| row[c]).collect() };
        let (q, q_avg) = (column(li), column(nls + li));
        let w_avg = wigner.then(|| column(2 * nls + li));
        let w = wigner.then(|| {
            let coeffs = w_coefficients(l);
            (0..n)
                .into_par_iter()
                .map(|r| {
                    if counts[r] == 0 {
                        f64::NAN
                    } else {
                        w_hat(&coeffs, l, &qlm[r * stride + o..r * stride + o + l + 1])
                    }
                })
                .collect::<Vec<f64>>()
        });
        let summary = OrderSummary {
            l,
            mean: mean_defined(&q, mask),
            averaged_mean: mean_defined(&q_avg, mask),
            global: global_q,
            w_mean: w.as_deref().and_then(|w| mean_defined(w, mask)),
            averaged_w_mean: w_avg.as_deref().and_then(|w| mean_defined(w, mask)),
            undefined: counts
                .iter()
                .enumerate()
                .filter(|&(r, &c)| c == 0 && mask.is_none_or(|m| m[r]))
                .count(),
        };
        OrderL {
            l,
            q,
            q_avg,
            w,
            w_avg,
            summary,
        }
    }
}

/// Over the ranks `mask` keeps: the bonds, the sum of their weights (exactly the bonds without
/// weights), and the global Q_lm sum over all of them, added block by block in rank order so
/// that it does not depend on the threads.
fn frame_totals(
    counts: &[u32],
    weight_sums: &[f64],
    partial_sums: &[Vec<Complex64>],
    mask: Option<&[bool]>,
    stride: usize,
) -> (usize, f64, Vec<Complex64>) {
    let kept = |r: usize| mask.is_none_or(|m| m[r]);
    let bonds: usize = (0..counts.len())
        .filter(|&r| kept(r))
        .map(|r| counts[r] as usize)
        .sum();
    let total_weight: f64 = (0..weight_sums.len())
        .filter(|&r| kept(r))
        .map(|r| weight_sums[r])
        .sum();
    let mut global = vec![Complex64::new(0.0, 0.0); stride];
    for part in partial_sums {
        for (g, v) in global.iter_mut().zip(part) {
            *g += v;
        }
    }
    (bonds, total_weight, global)
}

/// Up to four bonds waiting for their Y_lm: offset (made a unit vector at the flush), row of the particle, row of the
/// partner when it is in the same block (`usize::MAX` when not), and the evaluation scratch.
struct BondQueue {
    ux: Lanes,
    uy: Lanes,
    uz: Lanes,
    row_i: [usize; LANES],
    row_k: [usize; LANES],
    weight: Lanes,
    len: usize,
    re: Vec<Lanes>,
    im: Vec<Lanes>,
}

impl BondQueue {
    fn new(l_max: usize) -> Self {
        let terms = index(l_max, l_max) + 1;
        BondQueue {
            ux: [0.0; LANES],
            uy: [0.0; LANES],
            uz: [0.0; LANES],
            row_i: [0; LANES],
            row_k: [usize::MAX; LANES],
            weight: [1.0; LANES],
            len: 0,
            re: vec![[0.0; LANES]; terms],
            im: vec![[0.0; LANES]; terms],
        }
    }

    /// Queues a bond by its non-zero offset `u`; true when the queue is full.
    #[inline(always)]
    fn push(&mut self, u: [f64; 3], weight: f64, row_i: usize, row_k: Option<usize>) -> bool {
        let k = self.len;
        (self.ux[k], self.uy[k], self.uz[k]) = (u[0], u[1], u[2]);
        self.weight[k] = weight;
        self.row_i[k] = row_i;
        self.row_k[k] = row_k.unwrap_or(usize::MAX);
        self.len += 1;
        self.len == LANES
    }
}

impl Accumulate<'_> {
    /// Adds into `rows` (`stride` values per rank, ranks `b0..`) the Y_lm of every bond of
    /// those ranks (times its weight), counts the bonds into `cnt` and sums their weights into
    /// `wsum`. Bonds are queued in list order and
    /// evaluated four at a time by [`YlmTable::eval_lanes`]; their values are then added lane by
    /// lane in the same order, so every sum is bit-identical to one bond at a time.
    #[inline(always)]
    fn block_body(&self, b0: usize, rows: &mut [Complex64], cnt: &mut [u32], wsum: &mut [f64]) {
        let (nb, stride) = (self.nb, self.stride);
        let b1 = b0 + cnt.len();
        let mut queue = BondQueue::new(self.table.l_max());
        for i in b0..b1 {
            let xp = nb.points()[nb.point_of_rank(self.ranks.map_or(i, |r| r[i]))];
            let first_bond = self.list.offsets[i];
            for (b, &q) in self.list.of(i).iter().enumerate() {
                let k = nb.rank_of_point(q as usize);
                let both = self.symmetric && k != i && k >= b0 && k < b1;
                if both && k < i {
                    continue;
                }
                let xq = nb.points()[q as usize];
                let d = [xq[0] - xp[0], xq[1] - xp[1], xq[2] - xp[2]];
                // |d| = 0 exactly when |d|² = 0 (the square root of a non-negative number is
                // 0 only at 0); the length and the unit vector are computed four bonds at a
                // time when the queue is flushed.
                if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] == 0.0 {
                    continue;
                }
                let row_k = both.then(|| (k - b0) * stride);
                let w = self.weights.map_or(1.0, |w| w[first_bond + b]);
                if queue.push(d, w, (i - b0) * stride, row_k) {
                    self.flush(&mut queue, rows);
                }
                cnt[i - b0] += 1;
                wsum[i - b0] += w;
                if both {
                    cnt[k - b0] += 1;
                    wsum[k - b0] += w;
                }
            }
        }
        self.flush(&mut queue, rows);
    }

    /// Evaluates the queued bonds and adds them to their rows, lane by lane, then empties the
    /// queue. (A method, not a closure: closures do not inherit the caller's AVX2 feature.)
    #[inline(always)]
    fn flush(&self, q: &mut BondQueue, rows: &mut [Complex64]) {
        if q.len == 0 {
            return;
        }
        // Idle lanes evaluate a harmless direction; their values are not used.
        for k in q.len..LANES {
            (q.ux[k], q.uy[k], q.uz[k]) = (0.0, 0.0, 1.0);
        }
        // The queued offsets made unit vectors, lane by lane as one bond at a time would
        // (square root and division are correctly rounded, in a vector as in a scalar).
        for k in 0..LANES {
            let r = (q.ux[k] * q.ux[k] + q.uy[k] * q.uy[k] + q.uz[k] * q.uz[k]).sqrt();
            (q.ux[k], q.uy[k], q.uz[k]) = (q.ux[k] / r, q.uy[k] / r, q.uz[k] / r);
        }
        self.table
            .eval_lanes(self.degrees, &q.ux, &q.uy, &q.uz, &mut q.re, &mut q.im);
        // Multiplying by a weight of 1 and by a sign of ±1 is exact, so unweighted bonds skip
        // the one and the sign is a negation: the same bits as the general form.
        let weighted = self.weights.is_some();
        for lane in 0..q.len {
            let w = q.weight[lane];
            let row_k = q.row_k[lane];
            for (li, &l) in self.ls.iter().enumerate() {
                let odd = l % 2 == 1;
                let oi = q.row_i[lane] + self.offs[li];
                for m in 0..=l {
                    let t = index(l, m);
                    let y = Complex64::new(q.re[t][lane], q.im[t][lane]);
                    let v = if weighted { y * w } else { y };
                    rows[oi + m] += v;
                    if row_k != usize::MAX {
                        rows[row_k + self.offs[li] + m] += if odd { -v } else { v };
                    }
                }
            }
        }
        q.len = 0;
    }

    fn block(&self, b0: usize, rows: &mut [Complex64], cnt: &mut [u32], wsum: &mut [f64]) {
        self.block_body(b0, rows, cnt, wsum)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn block_avx2(
        &self,
        b0: usize,
        rows: &mut [Complex64],
        cnt: &mut [u32],
        wsum: &mut [f64],
    ) {
        self.block_body(b0, rows, cnt, wsum)
    }
}

impl Steinhardt {
    /// The bond order of every particle (by rank) over the bonds of `list`; the means over the
    /// ranks `mask` keeps (all without one).
    pub fn compute(
        nb: &Neighbours,
        list: &NeighbourList,
        settings: &SteinhardtSettings,
        mask: Option<&[bool]>,
    ) -> Steinhardt {
        Self::compute_weighted(nb, list, None, settings, mask, true)
    }

    /// [`Steinhardt::compute`] with a weight per bond of `list` (`weights[k]` for
    /// `list.points[k]`): q_lm(i) = Σ_j w_ij Y_lm(u_ij) / Σ_j w_ij, and the global Q_lm the sum
    /// over every bond of w Y_lm over the sum of w. With Voronoi face areas as weights this is
    /// the Minkowski-structure-metric form of Mickel et al. (J. Chem. Phys. 138, 044501 (2013)),
    /// q_lm(i) = Σ_f (A_f / A_i) Y_lm(n_f), the face normals being the bond directions.
    ///
    /// With `averaged` false the Lechner–Dellago q̄_l (and ŵ of q̄_lm) are left undefined (NaN):
    /// they need every neighbour's complete bonds, which a list of sampled centres' bonds
    /// (`--centres`) does not hold.
    pub fn compute_weighted(
        nb: &Neighbours,
        list: &NeighbourList,
        weights: Option<&[f64]>,
        settings: &SteinhardtSettings,
        mask: Option<&[bool]>,
        averaged: bool,
    ) -> Steinhardt {
        if let Some(w) = weights {
            assert_eq!(w.len(), list.points.len(), "one weight per bond");
        }
        let (Some(keep), false) = (mask, averaged) else {
            return Self::compute_rows(nb, list, None, weights, settings, mask, averaged);
        };
        // Plain q_l over a sparse sample (`--centres`): the kept ranks' bonds alone, in a compact
        // list, so that the cost follows the sample, then scattered back to every rank (NaN and
        // no neighbours elsewhere).
        let ranks: Vec<usize> = (0..nb.len()).filter(|&r| keep[r]).collect();
        let mut offsets = Vec::with_capacity(ranks.len() + 1);
        offsets.push(0);
        let mut points = Vec::new();
        let mut kept_weights = weights.map(|_| Vec::new());
        for &r in &ranks {
            points.extend_from_slice(list.of(r));
            if let (Some(kw), Some(w)) = (&mut kept_weights, weights) {
                kw.extend_from_slice(&w[list.offsets[r]..list.offsets[r + 1]]);
            }
            offsets.push(points.len());
        }
        let compact = NeighbourList {
            offsets,
            points,
            coincident: 0,
        };
        let rows = Self::compute_rows(
            nb,
            &compact,
            Some(&ranks),
            kept_weights.as_deref(),
            settings,
            None,
            false,
        );
        let n = nb.len();
        let scatter = |v: &[f64]| {
            let mut out = vec![f64::NAN; n];
            for (&r, &x) in ranks.iter().zip(v) {
                out[r] = x;
            }
            out
        };
        let mut neighbour_count = vec![0u32; n];
        for (&r, &c) in ranks.iter().zip(&rows.neighbour_count) {
            neighbour_count[r] = c;
        }
        Steinhardt {
            per_l: rows
                .per_l
                .into_iter()
                .map(|o| OrderL {
                    q: scatter(&o.q),
                    q_avg: scatter(&o.q_avg),
                    w: o.w.as_deref().map(scatter),
                    w_avg: o.w_avg.as_deref().map(scatter),
                    ..o
                })
                .collect(),
            neighbour_count,
            bonds: rows.bonds,
            zero_length_bonds: rows.zero_length_bonds,
        }
    }

    /// [`Steinhardt::compute_weighted`] over the rows of `list`: every rank, or the ranks
    /// `ranks` names (row k is rank `ranks[k]`; then the list is not symmetric and every bond is
    /// evaluated from its own row).
    fn compute_rows(
        nb: &Neighbours,
        list: &NeighbourList,
        ranks: Option<&[usize]>,
        weights: Option<&[f64]>,
        settings: &SteinhardtSettings,
        mask: Option<&[bool]>,
        averaged: bool,
    ) -> Steinhardt {
        let l_max = settings.ls.iter().copied().max().unwrap_or(0);
        let table = YlmTable::new(l_max);
        let n = list.len();
        // Per rank, all needed (l, m >= 0) packed: stride = Σ (l + 1).
        let offs: Vec<usize> = settings
            .ls
            .iter()
            .scan(0, |at, &l| Some(std::mem::replace(at, *at + l + 1)))
            .collect();
        let stride: usize = settings.ls.iter().map(|l| l + 1).sum();
        // Rule-symmetric lists (cutoff, contacts, first-min) hold every bond twice, i→j and
        // j→i, and Y_lm(−u) = (−1)^l Y_lm(u): within a block of ranks each bond is evaluated
        // once and added to both ends. Blocks have a fixed size, so the result does not depend
        // on the number of threads. k-nearest lists are not symmetric and take every bond.
        let acc = Accumulate {
            nb,
            list,
            table: &table,
            ls: &settings.ls,
            offs: &offs,
            stride,
            weights,
            symmetric: ranks.is_none() && settings.rule.symmetric(),
            ranks,
            degrees: settings.ls.iter().fold(0, |mask, &l| {
                mask | 1u64.checked_shl(l as u32).unwrap_or(ALL_DEGREES)
            }),
        };
        let (qlm, counts, weight_sums, partial_sums) = acc.block_sums(n, mask);
        let all_bonds: usize = counts.iter().map(|&c| c as usize).sum();
        let zero_length_bonds = list.bond_count() - all_bonds;
        let (bonds, total_weight, global) =
            frame_totals(&counts, &weight_sums, &partial_sums, mask, stride);
        // q_l and the Lechner–Dellago q̄_l for every l in one pass over the particles:
        // `both[r * width + li]` = q_l, `[.. + nls + li]` = q̄_l and, with ŵ, `[.. + 2 nls + li]`
        // = ŵ of the averaged q̄_lm (scale-free, so of their sum).
        let nls = settings.ls.len();
        let width = if settings.wigner { 3 * nls } else { 2 * nls };
        let both = per_rank_orders(
            &PerRank {
                nb,
                list,
                ls: &settings.ls,
                offs: &offs,
                stride,
                qlm: &qlm,
                counts: &counts,
            },
            width,
            averaged,
            settings.wigner,
        );
        let table = OrderTable {
            both: &both,
            width,
            nls,
            qlm: &qlm,
            counts: &counts,
            stride,
            mask,
        };
        let per_l: Vec<OrderL> = settings
            .ls
            .iter()
            .enumerate()
            .map(|(li, &l)| {
                let o = offs[li];
                let global_q = (bonds > 0 && total_weight > 0.0).then(|| {
                    let g: Vec<Complex64> = global[o..o + l + 1]
                        .iter()
                        .map(|v| v / total_weight)
                        .collect();
                    norm_l(l, &g)
                });
                table.order(li, l, o, settings.wigner, global_q)
            })
            .collect();
        Steinhardt {
            per_l,
            neighbour_count: counts,
            bonds,
            zero_length_bonds,
        }
    }
}
