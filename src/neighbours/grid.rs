//! Uniform cell grids over point sets: a Morton (Z-order) sort that gives the neighbour layer
//! its memory locality, and the all-pairs distance histogram of g(r), swept over cells so that
//! every unordered pair is seen once.

use rayon::prelude::*;

/// Bounding box of a point set.
fn bounds(points: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    if points.is_empty() {
        return ([0.0; 3], [0.0; 3]);
    }
    (lo, hi)
}

/// Spreads the low 21 bits of `v` to every third bit.
fn spread(v: u64) -> u64 {
    let mut x = v & 0x1f_ffff;
    x = (x | x << 32) & 0x1f00000000ffff;
    x = (x | x << 16) & 0x1f0000ff0000ff;
    x = (x | x << 8) & 0x100f00f00f00f00f;
    x = (x | x << 4) & 0x10c30c30c30c30c3;
    x = (x | x << 2) & 0x1249249249249249;
    x
}

/// A permutation that sorts points along a Morton curve over cells of about `cell`, so that
/// points close in space are close in memory along all three axes (a row-major order keeps
/// only x-neighbours close). Ties keep input order, so the result is deterministic.
pub fn morton_order(points: &[[f64; 3]], cell: f64) -> Vec<u32> {
    let (lo, hi) = bounds(points);
    let ext = (0..3).map(|a| hi[a] - lo[a]).fold(0.0, f64::max);
    let cell = cell.max(ext / 2_000_000.0).max(f64::MIN_POSITIVE);
    let mut keyed: Vec<(u64, u32)> = points
        .par_iter()
        .enumerate()
        .map(|(i, p)| {
            let c = [0, 1, 2].map(|a| ((p[a] - lo[a]) / cell) as u64);
            (
                spread(c[0]) | spread(c[1]) << 1 | spread(c[2]) << 2,
                i as u32,
            )
        })
        .collect();
    keyed.par_sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

/// Histogram of pair distances in `[r_lo, r_hi)` in `bins` equal bins, over every unordered
/// pair of points once. A pair adds `weight[a] + weight[b]` to its bin, so with weight 1 on the
/// centres to count and 0 elsewhere the result counts ordered (centre, neighbour) pairs: a
/// periodic image pair appears twice, once from each side, and so is counted once per centre.
///
/// The points are counting-sorted into row-major cells of at least `r_hi / 2` and copied into
/// coordinate arrays; then for each cell the candidate partners form 13 contiguous runs (one
/// per row of the half stencil), so the inner loop streams through memory.
pub fn pair_histogram(
    points: &[[f64; 3]],
    weight: &[u8],
    r_lo: f64,
    r_hi: f64,
    bins: usize,
) -> Vec<u64> {
    assert_eq!(points.len(), weight.len());
    assert!(bins > 0 && r_hi > r_lo && r_lo >= 0.0);
    let n = points.len();
    let (lo, hi) = bounds(points);
    let ext = [0, 1, 2].map(|a| (hi[a] - lo[a]).max(0.0));
    // Cells of r_hi/2, coarsened if they would outnumber the points many times over.
    let mut cell = r_hi / 2.0;
    let count = |c: f64| ext.iter().map(|e| (e / c).floor() + 1.0).product::<f64>();
    while count(cell) > 2.0 * n as f64 + 64.0 {
        cell *= 1.25;
    }
    let dims = ext.map(|e| (e / cell).floor() as usize + 1);
    let cell_of = |p: &[f64; 3]| {
        let c = [0, 1, 2].map(|a| (((p[a] - lo[a]) / cell) as usize).min(dims[a] - 1));
        c[0] + dims[0] * (c[1] + dims[1] * c[2])
    };
    let ncell = dims[0] * dims[1] * dims[2];
    let cells: Vec<u32> = points.par_iter().map(|p| cell_of(p) as u32).collect();
    let mut starts = vec![0usize; ncell + 1];
    for &c in &cells {
        starts[c as usize + 1] += 1;
    }
    for c in 0..ncell {
        starts[c + 1] += starts[c];
    }
    let mut fill = starts.clone();
    let mut order = vec![0u32; n];
    for (k, &c) in cells.iter().enumerate() {
        order[fill[c as usize]] = k as u32;
        fill[c as usize] += 1;
    }
    drop(cells);
    let xs: Vec<f64> = order.par_iter().map(|&k| points[k as usize][0]).collect();
    let ys: Vec<f64> = order.par_iter().map(|&k| points[k as usize][1]).collect();
    let zs: Vec<f64> = order.par_iter().map(|&k| points[k as usize][2]).collect();
    let ws: Vec<u8> = order.par_iter().map(|&k| weight[k as usize]).collect();
    drop(order);
    // Weighted points before each sorted index, to skip runs that cannot contribute.
    let mut wcum = vec![0u32; n + 1];
    for k in 0..n {
        wcum[k + 1] = wcum[k] + (ws[k] > 0) as u32;
    }
    let k = (r_hi / cell).ceil() as i64;
    let rows: Vec<(i64, i64)> = (-k..=k)
        .flat_map(|dz| (-k..=k).map(move |dy| (dy, dz)))
        .filter(|&(dy, dz)| (dz, dy) > (0, 0))
        .collect();
    let (lo2, hi2) = (r_lo * r_lo, r_hi * r_hi);
    let inv_dr = bins as f64 / (r_hi - r_lo);
    let idx = |x: usize, y: usize, z: usize| x + dims[0] * (y + dims[1] * z);

    let ctx = Sweep {
        xs: &xs,
        ys: &ys,
        zs: &zs,
        ws: &ws,
        wcum: &wcum,
        lo2,
        hi2,
        r_lo,
        inv_dr,
        bins,
    };
    let avx2 = avx2_available();
    let run = |hist: &mut [u64], a: usize, from: usize, to: usize| {
        if avx2 {
            // SAFETY: the CPU supports AVX2 (checked at run time above).
            #[cfg(target_arch = "x86_64")]
            unsafe {
                ctx.run_avx2(hist, a, from, to)
            }
        } else {
            ctx.run(hist, a, from, to)
        }
    };

    (0..dims[1] * dims[2])
        .into_par_iter()
        .fold(
            || vec![0u64; bins],
            |mut hist, yz| {
                let (y, z) = (yz % dims[1], yz / dims[1]);
                for x in 0..dims[0] {
                    let c = idx(x, y, z);
                    let (s, e) = (starts[c], starts[c + 1]);
                    if s == e {
                        continue;
                    }
                    // Same row: this cell's later points, then the next k cells.
                    let row_end = starts[idx((x + k as usize).min(dims[0] - 1), y, z) + 1];
                    for a in s..e {
                        run(&mut hist, a, a + 1, row_end);
                    }
                    for &(dy, dz) in &rows {
                        let (yy, zz) = (y as i64 + dy, z as i64 + dz);
                        if yy < 0 || zz < 0 || yy >= dims[1] as i64 || zz >= dims[2] as i64 {
                            continue;
                        }
                        let (yy, zz) = (yy as usize, zz as usize);
                        let from = starts[idx(x.saturating_sub(k as usize), yy, zz)];
                        let to = starts[idx((x + k as usize).min(dims[0] - 1), yy, zz) + 1];
                        if from == to {
                            continue;
                        }
                        for a in s..e {
                            run(&mut hist, a, from, to);
                        }
                    }
                }
                hist
            },
        )
        .reduce(
            || vec![0u64; bins],
            |mut x, y| {
                for (a, b) in x.iter_mut().zip(y) {
                    *a += b;
                }
                x
            },
        )
}

fn avx2_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// The sorted coordinate arrays and binning constants of one histogram sweep.
struct Sweep<'a> {
    xs: &'a [f64],
    ys: &'a [f64],
    zs: &'a [f64],
    ws: &'a [u8],
    wcum: &'a [u32],
    lo2: f64,
    hi2: f64,
    r_lo: f64,
    inv_dr: f64,
    bins: usize,
}

impl Sweep<'_> {
    /// Adds the pairs (a, b) for b in `from..to`. Distances are computed in blocks (so they
    /// vectorise), the pairs in range compacted without branches (the in-range test is a coin
    /// toss a branch would mispredict), and only those binned. Same arithmetic on every path,
    /// so the AVX2 build gives identical counts.
    #[inline(always)]
    fn run_body(&self, hist: &mut [u64], a: usize, from: usize, to: usize) {
        const BLOCK: usize = 128;
        let wa = self.ws[a];
        if wa == 0 && self.wcum[to] == self.wcum[from] {
            return;
        }
        let (xa, ya, za) = (self.xs[a], self.ys[a], self.zs[a]);
        // Stack scratch left uninitialised (zeroing it per run cost 4 % of the sweep): every
        // slot is written before it is read.
        use std::mem::MaybeUninit;
        let mut d2s = [const { MaybeUninit::<f64>::uninit() }; BLOCK];
        let mut keep = [const { MaybeUninit::<u16>::uninit() }; BLOCK];
        let top = (self.bins - 1) as f64;
        let mut start = from;
        while start < to {
            let len = (to - start).min(BLOCK);
            let (xb, yb, zb) = (
                &self.xs[start..start + len],
                &self.ys[start..start + len],
                &self.zs[start..start + len],
            );
            for j in 0..len {
                let (dx, dy, dz) = (xb[j] - xa, yb[j] - ya, zb[j] - za);
                d2s[j].write(dx * dx + dy * dy + dz * dz);
            }
            // SAFETY (all assume_init below): slots 0..len of d2s were written just above, and
            // slots 0..kept of keep are written before kept moves past them.
            let mut kept = 0usize;
            for j in 0..len {
                keep[kept].write(j as u16);
                let d2 = unsafe { d2s[j].assume_init() };
                kept += (d2 < self.hi2 && d2 >= self.lo2) as usize;
            }
            for slot in &keep[..kept] {
                let j = unsafe { slot.assume_init() } as usize;
                let w = wa + self.ws[start + j];
                let d2 = unsafe { d2s[j].assume_init() };
                // Clamped in floating point, so the unchecked conversion is in range (and a
                // distance a rounding below r_lo lands in bin 0).
                let x = ((d2.sqrt() - self.r_lo) * self.inv_dr).clamp(0.0, top);
                // SAFETY: 0 <= x <= bins - 1 < 2^32, and x is not NaN since d2 >= lo2 >= 0.
                let bin = unsafe { x.to_int_unchecked::<u32>() } as usize;
                hist[bin] += w as u64;
            }
            start += len;
        }
    }

    fn run(&self, hist: &mut [u64], a: usize, from: usize, to: usize) {
        self.run_body(hist, a, from, to)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn run_avx2(&self, hist: &mut [u64], a: usize, from: usize, to: usize) {
        self.run_body(hist, a, from, to)
    }
}
