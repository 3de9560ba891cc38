//! Uniform cell grids over point sets: a Morton (Z-order) sort that gives the neighbour layer
//! its memory locality, and the all-pairs distance histogram of g(r), swept over cells so that
//! every unordered pair is seen once.

use crate::simd::Kernel;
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

/// Points counting-sorted into row-major cells of a uniform grid and copied into coordinate
/// arrays in cell order, so that the points of a row of cells form one contiguous run.
struct CellGrid {
    lo: [f64; 3],
    cell: f64,
    dims: [usize; 3],
    /// Sorted points of cell c are `starts[c]..starts[c + 1]`.
    starts: Vec<usize>,
    /// Sorted position → index of the point in the input slice (input order within a cell).
    order: Vec<u32>,
    xs: Vec<f64>,
    ys: Vec<f64>,
    zs: Vec<f64>,
}

impl CellGrid {
    /// Cells of at least `min_cell`, coarsened if they would outnumber the points many times
    /// over (a long thin box, or very few points).
    fn new(points: &[[f64; 3]], min_cell: f64) -> Self {
        let n = points.len();
        let (lo, hi) = bounds(points);
        let ext = [0, 1, 2].map(|a| (hi[a] - lo[a]).max(0.0));
        let mut cell = min_cell;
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
        let xs = order.par_iter().map(|&k| points[k as usize][0]).collect();
        let ys = order.par_iter().map(|&k| points[k as usize][1]).collect();
        let zs = order.par_iter().map(|&k| points[k as usize][2]).collect();
        CellGrid {
            lo,
            cell,
            dims,
            starts,
            order,
            xs,
            ys,
            zs,
        }
    }
}

/// Points of a set binned into a uniform grid, for ball queries that scan rows of cells (one
/// contiguous run of coordinates per row) instead of walking a tree: a query of a few particle
/// spacings, as every cell of a tessellation asks, then costs a short branch-free loop per row.
/// Each point carries a weight (a radius², say), kept in the grid's order beside its
/// coordinates, so that reading a candidate found by a query touches the rows it just scanned.
pub struct PointGrid {
    grid: CellGrid,
    weights: Vec<f64>,
    /// Whether the AVX2 build of the row scan runs (same keys as the portable one).
    avx2: bool,
}

/// A point of a [`PointGrid`], by its slot in the grid's order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridPoint {
    /// Index of the point in the slice the grid was built from.
    pub index: usize,
    pub position: [f64; 3],
    pub weight: f64,
}

impl PointGrid {
    /// Bins `points` (with one weight each) into cells of at least `cell` (file length units).
    pub fn new(points: &[[f64; 3]], weight: impl Fn(usize) -> f64 + Sync, cell: f64) -> Self {
        let grid = CellGrid::new(points, cell);
        let weights = grid.order.par_iter().map(|&k| weight(k as usize)).collect();
        PointGrid {
            grid,
            weights,
            avx2: Kernel::best().uses_avx2(),
        }
    }

    /// The same grid, its row scan in `kernel` (or the best build below it this CPU runs).
    pub fn in_kernel(mut self, kernel: crate::simd::Kernel) -> Self {
        self.avx2 = kernel.uses_avx2();
        self
    }

    /// The point in slot `slot` (as [`PointGrid::collect_within`] gives it).
    #[inline]
    pub fn point(&self, slot: usize) -> GridPoint {
        let g = &self.grid;
        GridPoint {
            index: g.order[slot] as usize,
            position: [g.xs[slot], g.ys[slot], g.zs[slot]],
            weight: self.weights[slot],
        }
    }

    /// Appends to `out` a sort key for every point with `lo2 < d² ≤ r²`, d its distance from
    /// `x` (pass a negative `lo2` for every point within `r`): the bits of d² with the low 32
    /// replaced by the point's slot (see [`PointGrid::point`]). Keys of positive doubles sort
    /// as the doubles do, so sorting the keys orders the points by distance to 20 of the 52
    /// mantissa bits (ties by slot); d² itself is for the caller to recompute. Points come in a
    /// fixed order (rows of cells), written branch-free: every point of a row is stored and only
    /// the ones in range are kept.
    #[inline(always)]
    pub fn collect_within(&self, x: [f64; 3], r: f64, lo2: f64, out: &mut Vec<u64>) {
        let g = &self.grid;
        debug_assert!(g.xs.len() < 1 << 32);
        let r2 = r * r;
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is set only where the CPU runs AVX2.
            self.rows_within(x, r, |a, b| unsafe {
                collect_row_avx2(g, a, b, x, r2, lo2, out)
            });
            return;
        }
        self.rows_within(x, r, |a, b| collect_row(g, a, b, x, r2, lo2, out));
    }

    /// Calls `row(a, b)` for the slots `a..b` of each row of cells that may hold a point within
    /// `r` of `x`, in a fixed order.
    #[inline(always)]
    fn rows_within(&self, x: [f64; 3], r: f64, mut row: impl FnMut(usize, usize)) {
        let g = &self.grid;
        let r2 = r * r;
        let span = |a: usize| {
            let lo = ((x[a] - r - g.lo[a]) / g.cell).floor().max(0.0) as usize;
            let hi = ((x[a] + r - g.lo[a]) / g.cell).floor();
            if hi < 0.0 {
                return None;
            }
            let hi = (hi as usize).min(g.dims[a] - 1);
            (lo <= hi).then_some((lo, hi))
        };
        let (Some((x0, x1)), Some((y0, y1)), Some((z0, z1))) = (span(0), span(1), span(2)) else {
            return;
        };
        // Squared distance from x to the slab of cells c along axis a.
        let gap2 = |a: usize, c: usize| {
            let (lo, hi) = (
                g.lo[a] + c as f64 * g.cell,
                g.lo[a] + (c + 1) as f64 * g.cell,
            );
            let d = (lo - x[a]).max(x[a] - hi).max(0.0);
            d * d
        };
        for cz in z0..=z1 {
            let dz2 = gap2(2, cz);
            if dz2 > r2 {
                continue;
            }
            for cy in y0..=y1 {
                let dyz2 = dz2 + gap2(1, cy);
                if dyz2 > r2 {
                    continue;
                }
                let first = g.dims[0] * (cy + g.dims[1] * cz);
                row(g.starts[first + x0], g.starts[first + x1 + 1]);
            }
        }
    }
}

/// The keys of [`PointGrid::collect_within`] for the slots `from..b` of a row.
#[inline]
fn collect_row(
    g: &CellGrid,
    from: usize,
    b: usize,
    x: [f64; 3],
    r2: f64,
    lo2: f64,
    out: &mut Vec<u64>,
) {
    debug_assert!(from <= b);
    out.reserve(b - from);
    let len = out.len();
    let spare = &mut out.spare_capacity_mut()[..b - from];
    let mut kept = 0;
    for k in from..b {
        let d = [g.xs[k] - x[0], g.ys[k] - x[1], g.zs[k] - x[2]];
        let d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        spare[kept].write(d2.to_bits() & !0xffff_ffff | k as u64);
        kept += ((d2 <= r2) & (d2 > lo2)) as usize;
    }
    // SAFETY: the first `kept` (≤ b − from) spare slots were written just now.
    unsafe { out.set_len(len + kept) };
}

/// For each 4-bit mask of 64-bit lanes, the 8-bit mask of their 32-bit halves (to look up
/// [`LEFT_PACK`]).
const SPREAD: [u8; 16] = {
    let mut t = [0u8; 16];
    let mut m = 0;
    while m < 16 {
        let mut l = 0;
        while l < 4 {
            if m >> l & 1 == 1 {
                t[m] |= 3 << (2 * l);
            }
            l += 1;
        }
        m += 1;
    }
    t
};

/// [`collect_row`] four slots at a time: the same operations in the same order, so the same
/// keys in the same order; the in-range lanes are packed to the front by [`LEFT_PACK`] and
/// stored together. The last slots of the grid, where four would read past its end, go
/// through [`collect_row`].
///
/// # Safety
/// The CPU must run AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn collect_row_avx2(
    g: &CellGrid,
    a: usize,
    b: usize,
    x: [f64; 3],
    r2: f64,
    lo2: f64,
    out: &mut Vec<u64>,
) {
    use std::arch::x86_64::*;
    let total = g.xs.len();
    assert!(b <= total && g.ys.len() == total && g.zs.len() == total);
    out.reserve(b - a + 4);
    let len = out.len();
    // SAFETY: `reserve` made room for b − a + 4 keys past `len`.
    let dst = unsafe { out.as_mut_ptr().add(len) };
    let (px, py, pz) = (
        _mm256_set1_pd(x[0]),
        _mm256_set1_pd(x[1]),
        _mm256_set1_pd(x[2]),
    );
    let (hi2, lo2v) = (_mm256_set1_pd(r2), _mm256_set1_pd(lo2));
    let high = _mm256_set1_epi64x(!0xffff_ffff);
    let iota = _mm256_set_epi64x(3, 2, 1, 0);
    let mut kept = 0usize;
    let mut k = a;
    while k < b && k + 4 <= total {
        // SAFETY: k + 4 <= total, the length of the three arrays.
        let (dx, dy, dz) = unsafe {
            (
                _mm256_sub_pd(_mm256_loadu_pd(g.xs.as_ptr().add(k)), px),
                _mm256_sub_pd(_mm256_loadu_pd(g.ys.as_ptr().add(k)), py),
                _mm256_sub_pd(_mm256_loadu_pd(g.zs.as_ptr().add(k)), pz),
            )
        };
        let d2 = _mm256_add_pd(
            _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)),
            _mm256_mul_pd(dz, dz),
        );
        let inside = _mm256_and_pd(
            _mm256_cmp_pd::<_CMP_LE_OQ>(d2, hi2),
            _mm256_cmp_pd::<_CMP_GT_OQ>(d2, lo2v),
        );
        // Lanes past the row's end are another row's points.
        let lanes = (b - k).min(4);
        let m = _mm256_movemask_pd(inside) as usize & ((1 << lanes) - 1);
        let slots = _mm256_add_epi64(_mm256_set1_epi64x(k as i64), iota);
        let keys = _mm256_or_si256(_mm256_and_si256(_mm256_castpd_si256(d2), high), slots);
        // SAFETY: LEFT_PACK rows hold eight lane indices; the store writes four keys at
        // dst + kept, kept + 4 <= b − a + 4 reserved.
        unsafe {
            let perm = _mm256_loadu_si256(LEFT_PACK[SPREAD[m] as usize].as_ptr() as *const __m256i);
            _mm256_storeu_si256(
                dst.add(kept) as *mut __m256i,
                _mm256_permutevar8x32_epi32(keys, perm),
            );
        }
        kept += m.count_ones() as usize;
        k += 4;
    }
    // SAFETY: the first `kept` keys past `len` were written (the rest of each store is spare).
    unsafe { out.set_len(len + kept) };
    if k < b {
        collect_row(g, k, b, x, r2, lo2, out);
    }
}

/// Which short pairs a [`pair_sweep`] also collects: every unordered pair at distance
/// `<= cutoff` (inclusive, `cutoff <= r_hi`) with at least one point flagged in `flags`.
#[derive(Clone, Copy)]
pub struct ShortPairs<'a> {
    pub flags: &'a [u8],
    pub cutoff: f64,
}

/// Histogram of pair distances in `[r_lo, r_hi)` in `bins` equal bins, over every unordered
/// pair of points once, and, in the same pass, the short pairs asked for (as point indices, in
/// a fixed order that does not depend on the number of threads): the bond-order neighbours
/// then cost no query of their own.
///
/// A pair adds `weight[a] + weight[b]` to its bin, so with weight 1 on the centres to count
/// and 0 elsewhere the result counts ordered (centre, neighbour) pairs: a periodic image pair
/// appears twice, once from each side, and so is counted once per centre.
///
/// The points are counting-sorted into row-major cells of at least `r_hi / 2` and copied into
/// coordinate arrays. For each cell, the candidate partners of its points (the rest of its own
/// row up to `r_hi`, then the 12 rows of the half stencil) are gathered once into one
/// contiguous scratch array, and each point of the cell sweeps the part of it after itself in
/// one long branch-free loop: per point, one loop instead of 13 short ones whose exits the
/// branch predictor would miss.
pub fn pair_sweep(
    points: &[[f64; 3]],
    weight: &[u8],
    short: Option<ShortPairs>,
    r_lo: f64,
    r_hi: f64,
    bins: usize,
) -> (Vec<u64>, Vec<[u32; 2]>) {
    pair_sweep_with(points, weight, short, r_lo, r_hi, bins, Kernel::best())
}

/// [`pair_sweep`] with a chosen build of the kernel (which must run on this CPU: see
/// [`Kernel::available`]); every build gives the same result.
pub fn pair_sweep_with(
    points: &[[f64; 3]],
    weight: &[u8],
    short: Option<ShortPairs>,
    r_lo: f64,
    r_hi: f64,
    bins: usize,
    kernel: Kernel,
) -> (Vec<u64>, Vec<[u32; 2]>) {
    let swept = pair_sweep_in(
        points,
        weight,
        short,
        r_lo,
        r_hi,
        bins,
        Precision::F64,
        kernel,
    );
    (swept.hist, swept.pairs)
}

/// [`pair_sweep`] in the arithmetic `precision` asks for, with the pairs that f32 rounding
/// could have moved across a bin edge counted (see [`Precision`]).
#[allow(clippy::too_many_arguments)]
pub fn pair_sweep_in(
    points: &[[f64; 3]],
    weight: &[u8],
    short: Option<ShortPairs>,
    r_lo: f64,
    r_hi: f64,
    bins: usize,
    precision: Precision,
    kernel: Kernel,
) -> Swept {
    assert!(
        Kernel::available().contains(&kernel),
        "{kernel:?} does not run on this CPU"
    );
    assert_eq!(points.len(), weight.len());
    assert!(bins > 0 && r_hi > r_lo && r_lo >= 0.0);
    if let Some(sp) = short {
        assert_eq!(sp.flags.len(), points.len());
        assert!(
            sp.cutoff <= r_hi,
            "short-pair cutoff beyond the sweep range"
        );
    }
    let n = points.len();
    let grid = CellGrid::new(points, r_hi / 2.0);
    let (cell, dims, starts) = (grid.cell, grid.dims, &grid.starts);
    let ws: Vec<u8> = grid.order.par_iter().map(|&k| weight[k as usize]).collect();
    let fs: Vec<u8> = match short {
        Some(sp) => grid
            .order
            .par_iter()
            .map(|&k| sp.flags[k as usize])
            .collect(),
        None => vec![0; n],
    };
    let k = (r_hi / cell).ceil() as usize;
    // The half stencil: rows (dy, dz) after (0, 0), each spanning x - k ..= x + k.
    let rows: Vec<(i64, i64)> = (-(k as i64)..=k as i64)
        .flat_map(|dz| (-(k as i64)..=k as i64).map(move |dy| (dy, dz)))
        .filter(|&(dy, dz)| (dz, dy) > (0, 0))
        .collect();
    let ctx = Sweep {
        lo2: r_lo * r_lo,
        hi2: r_hi * r_hi,
        cut2: short.map_or(-1.0, |sp| sp.cutoff * sp.cutoff),
        r_lo,
        inv_dr: bins as f64 / (r_hi - r_lo),
        bins,
        single: None,
    }
    .in_precision(precision, &grid, k, r_hi);
    let idx = |x: usize, y: usize, z: usize| x + dims[0] * (y + dims[1] * z);

    struct State {
        hist: Vec<u64>,
        /// (row of cells y + dims_y z, its short pairs as sorted indices)
        pairs: Vec<(usize, Vec<[u32; 2]>)>,
        scratch: Candidates,
        tally: RoundingTally,
    }
    let (hist, pairs, tally) = (0..dims[1] * dims[2])
        .into_par_iter()
        .fold(
            || State {
                hist: histogram(bins),
                pairs: Vec::new(),
                scratch: Candidates::default(),
                tally: RoundingTally::default(),
            },
            |mut st, yz| {
                // A stop request skips the remaining rows (the caller discards the result).
                if crate::cancel::stop_requested() {
                    return st;
                }
                let (y, z) = (yz % dims[1], yz / dims[1]);
                let mut row_pairs = Vec::new();
                for x in 0..dims[0] {
                    let c = idx(x, y, z);
                    let (s, e) = (starts[c], starts[c + 1]);
                    if s == e {
                        continue;
                    }
                    // Own cell first (its points are candidates of the ones before them), then
                    // the rest of the row and the other rows.
                    let cand = &mut st.scratch;
                    cand.clear(ctx.single.map(|_| grid.centre_of(x, y, z)));
                    let row_end = starts[idx((x + k).min(dims[0] - 1), y, z) + 1];
                    cand.push_run(&grid, &ws, &fs, s, row_end);
                    for &(dy, dz) in &rows {
                        let (yy, zz) = (y as i64 + dy, z as i64 + dz);
                        if yy < 0 || zz < 0 || yy >= dims[1] as i64 || zz >= dims[2] as i64 {
                            continue;
                        }
                        let (yy, zz) = (yy as usize, zz as usize);
                        let from = starts[idx(x.saturating_sub(k), yy, zz)];
                        let to = starts[idx((x + k).min(dims[0] - 1), yy, zz) + 1];
                        cand.push_run(&grid, &ws, &fs, from, to);
                    }
                    for (i, a) in (s..e).enumerate() {
                        let (wa, fa) = (ws[a], fs[a]);
                        cand.weighted -= (wa > 0) as usize;
                        cand.flagged -= (fa > 0) as usize;
                        if wa == 0 && cand.weighted == 0 && (fa == 0 && cand.flagged == 0) {
                            continue;
                        }
                        let at = Point::new(&grid, a, wa, fa, cand.origin);
                        let job = Job {
                            hist: &mut st.hist,
                            pairs: &mut row_pairs,
                            tally: &mut st.tally,
                            a: at,
                            cand,
                            grid: &grid,
                            from: i + 1,
                        };
                        ctx.dispatch(kernel, job);
                    }
                }
                if !row_pairs.is_empty() {
                    st.pairs.push((yz, row_pairs));
                }
                st
            },
        )
        .map(|st| (st.hist, st.pairs, st.tally))
        .reduce(
            || (histogram(bins), Vec::new(), RoundingTally::default()),
            |(mut h, mut p, t), (h2, p2, t2)| {
                for (a, b) in h.iter_mut().zip(h2) {
                    *a += b;
                }
                p.extend(p2);
                (h, p, t.plus(t2))
            },
        );
    Swept {
        hist: folded(hist, bins),
        pairs: in_point_order(pairs, &grid.order),
        rounding: tally,
    }
}

/// Short pairs collected per row of cells (as sorted indices), in row order and as point
/// indices: a fixed order whatever thread swept which row.
fn in_point_order(mut rows: Vec<(usize, Vec<[u32; 2]>)>, order: &[u32]) -> Vec<[u32; 2]> {
    rows.sort_unstable_by_key(|(yz, _)| *yz);
    rows.par_iter()
        .flat_map_iter(|(_, v)| {
            v.iter()
                .map(|&[a, b]| [order[a as usize], order[b as usize]])
        })
        .collect()
}

/// Cells per r_hi of the centre sweep's grid. Finer cells fit the stencil closer to the ball of
/// radius r_hi (see [`ball_stencil`]) but serve fewer centres per gathered stencil: at 10⁶
/// spheres and 10 % of them as centres, 3 divisions took 1.3× the time of 2.
const STENCIL_DIVISIONS: usize = 2;

/// The rows (dy, dz) of cells, each with its reach kx along x, whose cells (dx, dy, dz),
/// |dx| ≤ kx, can hold a point within `r` of a point of cell (0, 0, 0): the cells at least
/// partly inside the ball of radius r around the cell. Two cells offset by (dx, dy, dz) are at
/// least `cell` · √Σ max(|d| − 1, 0)² apart.
///
/// ```text
/// cell = r/2: 10.5 r³ of cells gathered (the cube c³ widened by r) against (5c)³ = 15.6 r³
/// ```
fn ball_stencil(cell: f64, r: f64) -> Vec<(i64, i64, usize)> {
    let k = (r / cell).ceil() as i64;
    // A point's cell is found by a rounded division: a relative margin keeps the pairs at
    // exactly r of points binned an ulp off their cell's edge.
    let r = r * (1.0 + 1e-9);
    let gap = |d: i64| ((d.abs() - 1).max(0) as f64) * cell;
    let mut rows = Vec::new();
    for dz in -k..=k {
        for dy in -k..=k {
            let yz = gap(dy).powi(2) + gap(dz).powi(2);
            if yz > r * r {
                continue;
            }
            let kx = (0..=k)
                .take_while(|&dx| yz + gap(dx).powi(2) <= r * r)
                .last()
                .unwrap_or(0);
            rows.push((dy, dz, kx as usize));
        }
    }
    rows
}

/// Histogram of the distances from each centre (`group[p]` = Some(g)) to every other point within
/// [r_lo, r_hi), one histogram per group g < `groups`: ordered (centre, neighbour) pairs, as
/// [`pair_sweep`] counts them with weight 1 on the centres and 0 elsewhere, but in time
/// proportional to the centres rather than to all points. Each cell that holds a centre gathers
/// its full stencil (every row within r_hi, not half of it) once; each of its centres then
/// sweeps all of it with the same kernel as [`pair_sweep`] (so the same bins). A centre meets
/// itself at distance 0, which the kernel would count in bin 0 when r_lo = 0: that one pair per
/// centre is taken off again.
///
/// With `short`, the same pass also collects, for every point flagged in `short.flags` (a bond
/// centre, which need not be a g(r) centre), its pairs with every other point at distance
/// `<= short.cutoff`: each unordered pair once (a pair of two bond centres from the lower
/// index), as point indices, in an order that does not depend on the number of threads. The
/// bond lists built from them are complete for the bond centres only.
#[allow(clippy::too_many_arguments)]
pub fn centre_sweep(
    points: &[[f64; 3]],
    group: &[Option<u16>],
    groups: usize,
    short: Option<ShortPairs>,
    r_lo: f64,
    r_hi: f64,
    bins: usize,
    precision: Precision,
) -> (Vec<Vec<u64>>, Vec<[u32; 2]>, RoundingTally) {
    let kernel = Kernel::best();
    assert_eq!(points.len(), group.len());
    assert!(bins > 0 && r_hi > r_lo && r_lo >= 0.0 && groups > 0);
    if let Some(sp) = short {
        assert_eq!(sp.flags.len(), points.len());
        assert!(
            sp.cutoff <= r_hi,
            "short-pair cutoff beyond the sweep range"
        );
    }
    let grid = CellGrid::new(points, r_hi / STENCIL_DIVISIONS as f64);
    let (cell, dims, starts) = (grid.cell, grid.dims, &grid.starts);
    let gs: Vec<Option<u16>> = grid.order.par_iter().map(|&k| group[k as usize]).collect();
    let n = points.len();
    let fs: Vec<u8> = match short {
        Some(sp) => grid
            .order
            .par_iter()
            .map(|&k| sp.flags[k as usize])
            .collect(),
        None => vec![0; n],
    };
    let ws = vec![0u8; n];
    let rows = ball_stencil(cell, r_hi);
    let reach = (r_hi / cell).ceil() as usize;
    let ctx = Sweep {
        lo2: r_lo * r_lo,
        hi2: r_hi * r_hi,
        cut2: -1.0,
        r_lo,
        inv_dr: bins as f64 / (r_hi - r_lo),
        bins,
        single: None,
    }
    .in_precision(precision, &grid, reach, r_hi);
    // A point that is both kinds of centre takes its short pairs in the same call; a bond
    // centre alone calls the kernel with an empty histogram range (one throw-away bin).
    let both_ctx = short.map(|sp| {
        Sweep {
            cut2: sp.cutoff * sp.cutoff,
            ..ctx
        }
        .in_precision(precision, &grid, reach, r_hi)
    });
    let short_ctx = short.map(|sp| {
        Sweep {
            lo2: 0.0,
            hi2: 0.0,
            cut2: sp.cutoff * sp.cutoff,
            r_lo: 0.0,
            inv_dr: 1.0,
            bins: 1,
            single: None,
        }
        .in_precision(precision, &grid, reach, r_hi)
    });
    let idx = |x: usize, y: usize, z: usize| x + dims[0] * (y + dims[1] * z);
    struct State {
        hists: Vec<Vec<u64>>,
        /// (row of cells y + dims_y z, its short pairs as sorted indices)
        pairs: Vec<(usize, Vec<[u32; 2]>)>,
        cand: Candidates,
        tally: RoundingTally,
    }
    let (hists, pairs, tally) = (0..dims[1] * dims[2])
        .into_par_iter()
        .fold(
            || State {
                hists: vec![histogram(bins); groups],
                pairs: Vec::new(),
                cand: Candidates::default(),
                tally: RoundingTally::default(),
            },
            |mut st, yz| {
                if crate::cancel::stop_requested() {
                    return st;
                }
                let (y, z) = (yz % dims[1], yz / dims[1]);
                let mut row_pairs = Vec::new();
                let mut scratch = [0u64; 1 + DUMP_SLOTS];
                for x in 0..dims[0] {
                    let c = idx(x, y, z);
                    let (s, e) = (starts[c], starts[c + 1]);
                    if gs[s..e].iter().all(Option::is_none) && fs[s..e].iter().all(|&f| f == 0) {
                        continue;
                    }
                    let cand = &mut st.cand;
                    cand.clear(ctx.single.map(|_| grid.centre_of(x, y, z)));
                    for &(dy, dz, kx) in &rows {
                        let (yy, zz) = (y as i64 + dy, z as i64 + dz);
                        if yy < 0 || zz < 0 || yy >= dims[1] as i64 || zz >= dims[2] as i64 {
                            continue;
                        }
                        let (yy, zz) = (yy as usize, zz as usize);
                        let from = starts[idx(x.saturating_sub(kx), yy, zz)];
                        let to = starts[idx((x + kx).min(dims[0] - 1), yy, zz) + 1];
                        cand.push_run(&grid, &ws, &fs, from, to);
                    }
                    for a in s..e {
                        let at = Point::new(&grid, a, 1, fs[a], cand.origin);
                        let before = row_pairs.len();
                        let (sweep, hist) = match (gs[a], fs[a] > 0) {
                            (None, false) => continue,
                            (Some(g), false) => (&ctx, &mut st.hists[g as usize][..]),
                            (Some(g), true) => (
                                both_ctx.as_ref().expect("flags come with a cutoff"),
                                &mut st.hists[g as usize][..],
                            ),
                            (None, true) => (
                                short_ctx.as_ref().expect("flags come with a cutoff"),
                                &mut scratch[..],
                            ),
                        };
                        let job = Job {
                            hist,
                            pairs: &mut row_pairs,
                            tally: &mut st.tally,
                            a: at,
                            cand,
                            grid: &grid,
                            from: 0,
                        };
                        sweep.dispatch(kernel, job);
                        if let (Some(g), 0.0) = (gs[a], r_lo) {
                            st.hists[g as usize][0] -= 1;
                        }
                        if fs[a] > 0 {
                            // Itself, and a pair with another bond centre that centre collects
                            // from its side (the lower index keeps it).
                            let mut w = before;
                            for t in before..row_pairs.len() {
                                let [p, q] = row_pairs[t];
                                if p != q && (fs[q as usize] == 0 || p < q) {
                                    row_pairs[w] = [p, q];
                                    w += 1;
                                }
                            }
                            row_pairs.truncate(w);
                        }
                    }
                }
                if !row_pairs.is_empty() {
                    st.pairs.push((yz, row_pairs));
                }
                st
            },
        )
        .map(|st| (st.hists, st.pairs, st.tally))
        .reduce(
            || {
                (
                    vec![histogram(bins); groups],
                    Vec::new(),
                    RoundingTally::default(),
                )
            },
            |(mut a, mut p, t), (b, p2, t2)| {
                for (x, y) in a.iter_mut().zip(b) {
                    for (u, v) in x.iter_mut().zip(y) {
                        *u += v;
                    }
                }
                p.extend(p2);
                (a, p, t.plus(t2))
            },
        );
    let hists = hists.into_iter().map(|h| folded(h, bins)).collect();
    (hists, in_point_order(pairs, &grid.order), tally)
}

/// The candidate partners of one cell's points, gathered contiguously.
#[derive(Default)]
struct Candidates {
    xs: Vec<f64>,
    ys: Vec<f64>,
    zs: Vec<f64>,
    /// With an f32 sweep: the coordinates relative to `origin`, rounded to f32.
    xr: Vec<f32>,
    yr: Vec<f32>,
    zr: Vec<f32>,
    /// The centre of the cell whose points sweep these candidates (f32 sweeps only).
    origin: Option<[f64; 3]>,
    ws: Vec<u8>,
    fs: Vec<u8>,
    sorted: Vec<u32>,
    /// Candidates with a weight / a flag, from the current point on.
    weighted: usize,
    flagged: usize,
}

impl Candidates {
    /// Empties the gather; `origin` is the swept cell's centre when the sweep is in f32.
    fn clear(&mut self, origin: Option<[f64; 3]>) {
        self.xs.clear();
        self.ys.clear();
        self.zs.clear();
        self.xr.clear();
        self.yr.clear();
        self.zr.clear();
        self.origin = origin;
        self.ws.clear();
        self.fs.clear();
        self.sorted.clear();
        self.weighted = 0;
        self.flagged = 0;
    }

    fn push_run(&mut self, g: &CellGrid, ws: &[u8], fs: &[u8], from: usize, to: usize) {
        if from == to {
            return;
        }
        if let Some(o) = self.origin {
            // The difference in f64 (exact to 2⁻⁵³ of the offset), then one rounding to f32.
            // No f64 copy: the rare pairs that need one read it from the grid.
            self.xr
                .extend(g.xs[from..to].iter().map(|&v| (v - o[0]) as f32));
            self.yr
                .extend(g.ys[from..to].iter().map(|&v| (v - o[1]) as f32));
            self.zr
                .extend(g.zs[from..to].iter().map(|&v| (v - o[2]) as f32));
        } else {
            self.xs.extend_from_slice(&g.xs[from..to]);
            self.ys.extend_from_slice(&g.ys[from..to]);
            self.zs.extend_from_slice(&g.zs[from..to]);
        }
        self.ws.extend_from_slice(&ws[from..to]);
        self.fs.extend_from_slice(&fs[from..to]);
        self.sorted.extend(from as u32..to as u32);
        self.weighted += ws[from..to].iter().filter(|&&w| w > 0).count();
        self.flagged += fs[from..to].iter().filter(|&&f| f > 0).count();
    }
}

impl CellGrid {
    /// The centre of cell (x, y, z): the origin of an f32 sweep's relative coordinates.
    fn centre_of(&self, x: usize, y: usize, z: usize) -> [f64; 3] {
        let c = [x, y, z];
        [0, 1, 2].map(|a| self.lo[a] + (c[a] as f64 + 0.5) * self.cell)
    }
}

/// The point whose pairs a kernel call adds.
#[derive(Clone, Copy)]
struct Point {
    x: [f64; 3],
    /// Relative to the candidates' origin, in f32 (f32 sweeps only).
    rel: [f32; 3],
    w: u8,
    f: u8,
    sorted: u32,
}

impl Point {
    /// Sorted point `a` of `grid`, with its f32 coordinates relative to `origin` if given.
    fn new(grid: &CellGrid, a: usize, w: u8, f: u8, origin: Option<[f64; 3]>) -> Point {
        let x = [grid.xs[a], grid.ys[a], grid.zs[a]];
        Point {
            x,
            rel: origin.map_or([0.0; 3], |o| [0, 1, 2].map(|k| (x[k] - o[k]) as f32)),
            w,
            f,
            sorted: a as u32,
        }
    }
}

/// One kernel call: add the pairs of point `a` with the candidates `from..` to `hist` (and
/// the short ones to `pairs` when the sweep collects them).
struct Job<'a> {
    hist: &'a mut [u64],
    pairs: &'a mut Vec<[u32; 2]>,
    tally: &'a mut RoundingTally,
    a: Point,
    cand: &'a Candidates,
    /// The grid the candidates come from (an f32 sweep reads a rare pair's f64 coordinates
    /// there: its gather holds only the f32 offsets).
    grid: &'a CellGrid,
    from: usize,
}

/// The arithmetic of a pair sweep's distances (`--sweep-precision`).
///
/// In f32, each swept cell's candidates are gathered as offsets from that cell's centre,
/// computed in f64 and rounded once to f32, so their error is bounded by the stencil's size, not
/// by where the box lies or how large it is. The f32 distance d̃ of a pair then differs from
/// the exact d by at most
///
/// ```text
/// δ = 4 u (2√3 R + 3 r_hi),   u = 2⁻²⁴ (f32 unit roundoff),   R = (k + 1) · cell
/// ```
///
/// (R bounds the offsets: candidates lie within k cells of the swept cell along each axis;
/// 2√3 u R covers the two rounded offsets of each coordinate, 3 u d the rounded difference,
/// squares, sum and square root, first order in u — Higham, *Accuracy and Stability of
/// Numerical Algorithms*, 2nd ed. 2002, §3.1 — and the factor 4 the higher orders). A pair
/// whose d̃ lies within 2δ of a bin edge, plus 16 u (bins + 1) bins for the rounded f32 bin
/// arithmetic (its first-order 4 u (bins + 1) with the same factor 4), is an *edge pair* (the
/// range's ends included, since the range is widened by 2δ so that no pair the f64 sweep keeps
/// is dropped; the lower end at r = 0 excepted, as no distance is below it): exact arithmetic
/// might put it in the neighbouring bin. Every
/// other pair lands in the bin the f64 sweep gives it. Short pairs (bond neighbours) are always
/// decided in f64, so bonds do not depend on the precision.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Precision {
    /// Distances in f64.
    #[default]
    F64,
    /// Distances in f32; edge pairs binned as f32 puts them and counted.
    F32,
    /// Distances in f32; edge pairs counted and re-binned from their f64 distances, so the
    /// histogram is the f64 one, and those whose bin differs counted too.
    F32Exact,
}

crate::named::named_choices!(Precision, "sweep precision", [
    F64 => "f64",
    F32 => "f32",
    F32Exact => "f32-exact",
]);

/// What f32 rounding did to a sweep's pairs, in the histogram's units (a pair adds its weight).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct RoundingTally {
    /// Pairs within the f32 error bound of a bin edge (see [`Precision`]).
    pub edge: u64,
    /// Of those, the pairs whose f32 bin differs from the f64 one (`f32-exact` only: the other
    /// modes do not compute the f64 distance).
    pub changed: u64,
}

impl RoundingTally {
    pub fn plus(self, o: RoundingTally) -> RoundingTally {
        RoundingTally {
            edge: self.edge + o.edge,
            changed: self.changed + o.changed,
        }
    }
}

/// A [`pair_sweep_in`]'s result.
#[derive(Clone, Debug, PartialEq)]
pub struct Swept {
    pub hist: Vec<u64>,
    pub pairs: Vec<[u32; 2]>,
    pub rounding: RoundingTally,
}

/// For each 8-bit mask, the lane permutation that moves the set lanes, in order, to the front
/// (the AVX2 left-pack of [`Sweep::run_single_avx2`]).
static LEFT_PACK: [[u32; 8]; 256] = left_pack_table();

const fn left_pack_table() -> [[u32; 8]; 256] {
    let mut table = [[0u32; 8]; 256];
    let mut m = 0;
    while m < 256 {
        let mut k = 0;
        let mut lane = 0;
        while lane < 8 {
            if m >> lane & 1 == 1 {
                table[m][k] = lane as u32;
                k += 1;
            }
            lane += 1;
        }
        m += 1;
    }
    table
}

/// Throw-away histogram slots past the bins of an f32 sweep (a power of two).
const DUMP_SLOTS: usize = 8;

/// Copies of a sweep's histogram, each `bins + DUMP_SLOTS` long. The AVX2 f64 kernel adds
/// pair `t` of a block to copy `t % HIST_COPIES`: two pairs in a row that fall in one bin then
/// do not wait on each other's store (that wait was the kernel's largest cost); the other
/// kernels use copy 0. Counts are integers, so folding the copies is exact.
const HIST_COPIES: usize = 4;

/// A zeroed sweep histogram: [`HIST_COPIES`] copies of `bins` bins and the dump slots.
fn histogram(bins: usize) -> Vec<u64> {
    vec![0; HIST_COPIES * (bins + DUMP_SLOTS)]
}

/// The `bins` counts of a [`histogram`]: its copies summed, the dump slots dropped.
fn folded(hist: Vec<u64>, bins: usize) -> Vec<u64> {
    let stride = bins + DUMP_SLOTS;
    (0..bins)
        .map(|k| (0..HIST_COPIES).map(|c| hist[c * stride + k]).sum())
        .collect()
}

/// The constants of an f32 sweep (see [`Precision`]).
#[derive(Clone, Copy)]
struct Single {
    exact: bool,
    /// The squared range and short-pair cutoff widened by twice the error bound, so that no pair
    /// the f64 sweep keeps is dropped (negative: nothing kept).
    lo2: f32,
    hi2: f32,
    cut2: f32,
    r_lo: f32,
    inv_dr: f32,
    /// The error bound in bins: a pair within it of an edge is an edge pair.
    eta: f32,
    /// Whether bin 0's lower edge counts (not when it is r = 0).
    low_edge: bool,
}

/// The binning constants of one sweep.
#[derive(Clone, Copy)]
struct Sweep {
    lo2: f64,
    hi2: f64,
    /// Squared short-pair cutoff; negative when no short pairs are collected.
    cut2: f64,
    r_lo: f64,
    inv_dr: f64,
    bins: usize,
    /// With an f32 sweep.
    single: Option<Single>,
}

impl Sweep {
    /// This sweep in `precision`, over `grid` with candidates at most `reach` cells away along
    /// each axis and distances below `r_hi`.
    fn in_precision(self, precision: Precision, grid: &CellGrid, reach: usize, r_hi: f64) -> Sweep {
        let exact = match precision {
            Precision::F64 => {
                return Sweep {
                    single: None,
                    ..self
                }
            }
            Precision::F32 => false,
            Precision::F32Exact => true,
        };
        let u = f32::EPSILON as f64 / 2.0;
        let offsets = (reach as f64 + 1.0) * grid.cell;
        let delta = 4.0 * u * (2.0 * 3f64.sqrt() * offsets + 3.0 * r_hi);
        let widened = |r2: f64, by: f64| {
            if r2 < 0.0 || (r2 == 0.0 && by > 0.0) {
                -1.0
            } else {
                let r = (r2.sqrt() + by).max(0.0);
                (r * r) as f32
            }
        };
        // The edge band in bins: the widened range's 2δ, and the f32 bin arithmetic.
        let eta = 2.0 * delta * self.inv_dr + 16.0 * u * (self.bins as f64 + 1.0);
        Sweep {
            single: Some(Single {
                exact,
                lo2: if self.r_lo > 2.0 * delta {
                    ((self.r_lo - 2.0 * delta).powi(2)) as f32
                } else {
                    0.0
                },
                hi2: widened(self.hi2, 2.0 * delta),
                cut2: widened(self.cut2, 2.0 * delta),
                r_lo: self.r_lo as f32,
                inv_dr: self.inv_dr as f32,
                eta: eta as f32,
                low_edge: self.r_lo > 0.0,
            }),
            ..self
        }
    }

    /// The bin of a squared distance in range (`lo2 <= d2 < hi2`), in f64: the one formula
    /// every kernel's bins must equal bit for bit.
    #[inline(always)]
    fn bin_of(&self, d2: f64) -> usize {
        debug_assert!(d2 >= self.lo2 && d2 < self.hi2);
        // Clamped in floating point, so the unchecked conversion is in range (and a distance a
        // rounding below r_lo lands in bin 0).
        let x = ((d2.sqrt() - self.r_lo) * self.inv_dr).clamp(0.0, (self.bins - 1) as f64);
        // SAFETY: 0 <= x <= bins - 1 < 2^32, and x is not NaN since d2 >= lo2 >= 0.
        (unsafe { x.to_int_unchecked::<u32>() }) as usize
    }

    #[inline(always)]
    fn collects(&self) -> bool {
        self.cut2 >= 0.0
    }

    /// Adds the pairs of `a` with the candidates `from..`. Distances are computed in blocks (so
    /// they vectorise), the pairs in range compacted without branches (the in-range test is a
    /// coin toss a branch would mispredict), and only those binned. Same arithmetic on every
    /// path, so the AVX2 build gives identical counts.
    #[inline(always)]
    fn run_body(&self, job: Job) {
        let Job {
            hist,
            pairs,
            a,
            cand,
            from,
            ..
        } = job;
        const BLOCK: usize = 128;
        let collect = self.collects();
        let to = cand.xs.len();
        let [xa, ya, za] = a.x;
        // Stack scratch left uninitialised (zeroing it per run cost 4 % of the sweep): every
        // slot is written before it is read.
        use std::mem::MaybeUninit;
        let mut d2s = [const { MaybeUninit::<f64>::uninit() }; BLOCK];
        let mut keep = [const { MaybeUninit::<u16>::uninit() }; BLOCK];
        let mut short = [const { MaybeUninit::<u16>::uninit() }; BLOCK];
        let mut start = from;
        while start < to {
            let len = (to - start).min(BLOCK);
            let (xb, yb, zb) = (
                &cand.xs[start..start + len],
                &cand.ys[start..start + len],
                &cand.zs[start..start + len],
            );
            for j in 0..len {
                let (dx, dy, dz) = (xb[j] - xa, yb[j] - ya, zb[j] - za);
                d2s[j].write(dx * dx + dy * dy + dz * dz);
            }
            // SAFETY (all assume_init below): slots 0..len of d2s were written just above, and
            // slots 0..kept of keep (0..n_short of short) are written before the count moves
            // past them.
            let mut kept = 0usize;
            for j in 0..len {
                keep[kept].write(j as u16);
                let d2 = unsafe { d2s[j].assume_init() };
                kept += (d2 < self.hi2 && d2 >= self.lo2) as usize;
            }
            if collect {
                let mut n_short = 0usize;
                for j in 0..len {
                    short[n_short].write(j as u16);
                    let d2 = unsafe { d2s[j].assume_init() };
                    n_short += (d2 <= self.cut2) as usize;
                }
                for slot in &short[..n_short] {
                    let j = unsafe { slot.assume_init() } as usize;
                    if a.f | cand.fs[start + j] != 0 {
                        pairs.push([a.sorted, cand.sorted[start + j]]);
                    }
                }
            }
            for slot in &keep[..kept] {
                let j = unsafe { slot.assume_init() } as usize;
                let w = a.w + cand.ws[start + j];
                let d2 = unsafe { d2s[j].assume_init() };
                hist[self.bin_of(d2)] += w as u64;
            }
            start += len;
        }
    }

    fn run(&self, job: Job) {
        self.run_body(job)
    }

    /// [`Sweep::run_body`] in f32 (see [`Precision`]), in blocks of candidates. One
    /// branch-free pass computes each candidate's distance, bin, edge test and *slot*: its bin
    /// if it is in range and not an edge pair, else one of [`DUMP_SLOTS`] throw-away slots past
    /// the bins (`hist` is that much longer), taken in turn so that their increments do not
    /// wait on each other. A second pass adds every candidate's weight to its slot — no
    /// compaction, whose running count is a serial chain. A third visits the rare candidates
    /// that are edge pairs in range or short pairs: edge pairs are counted and, with `exact`,
    /// re-binned from f64 exactly as `run_body` would; short pairs are decided in f64.
    #[inline(always)]
    fn run_single_body(&self, s: &Single, job: Job) {
        let Job {
            hist,
            pairs,
            tally,
            a,
            cand,
            grid,
            from,
        } = job;
        const BLOCK: usize = 128;
        debug_assert!(hist.len() >= self.bins + DUMP_SLOTS);
        let collect = self.collects();
        let to = cand.xr.len();
        let [xa, ya, za] = a.rel;
        let bins_f = self.bins as f32;
        let dump = self.bins as u32;
        let mut slot = [0u32; BLOCK];
        let mut bin = [0u32; BLOCK];
        let mut rare = [0u8; BLOCK];
        let mut start = from;
        while start < to {
            let len = (to - start).min(BLOCK);
            let (xb, yb, zb) = (
                &cand.xr[start..start + len],
                &cand.yr[start..start + len],
                &cand.zr[start..start + len],
            );
            let mut any = 0u8;
            for j in 0..len {
                let (dx, dy, dz) = (xb[j] - xa, yb[j] - ya, zb[j] - za);
                let d2 = dx * dx + dy * dy + dz * dz;
                let x = (d2.sqrt() - s.r_lo) * s.inv_dr;
                // max maps NaN to 0, so the value converted lies in [0, bins]: converted
                // unchecked (a checked `as` saturates lane by lane, unvectorised) and signed
                // (AVX2 has no vector f32 → u32).
                // SAFETY: 0 <= x <= bins < 2^31.
                let t = unsafe { x.max(0.0).min(bins_f).to_int_unchecked::<i32>() } as u32;
                let frac = x - t as f32;
                let edge = ((frac < s.eta) & ((t > 0) | s.low_edge)) | (frac > 1.0 - s.eta);
                let in_range = (d2 < s.hi2) & (d2 >= s.lo2);
                let plain = in_range & !edge;
                slot[j] = if plain {
                    t
                } else {
                    dump + (j as u32 & (DUMP_SLOTS as u32 - 1))
                };
                bin[j] = t;
                let r = ((in_range & edge) as u8) | (((d2 <= s.cut2) & collect) as u8) << 1;
                rare[j] = r;
                any |= r;
            }
            let ws = &cand.ws[start..start + len];
            for j in 0..len {
                hist[slot[j] as usize] += (a.w + ws[j]) as u64;
            }
            if any == 0 {
                start += len;
                continue;
            }
            for j in 0..len {
                let r = rare[j];
                if r != 0 {
                    let w = (a.w + ws[j]) as u64;
                    self.settle(
                        s,
                        &mut *hist,
                        &mut *pairs,
                        &mut *tally,
                        &a,
                        cand,
                        grid,
                        start + j,
                        bin[j],
                        r,
                        w,
                    );
                }
            }
            start += len;
        }
    }

    /// A rare candidate `k` of an f32 sweep (`r`: bit 0 an edge pair in range, bit 1 a short
    /// pair candidate) whose f32 bin is `bin` (`bins` if beyond the range) and weight `w`: a short
    /// pair is decided in f64 (bonds do not depend on the precision); an edge pair is counted
    /// and binned as f32 puts it or, with `exact`, re-binned from f64 exactly as `run_body`
    /// would, counting it as changed if that bin differs.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn settle(
        &self,
        s: &Single,
        hist: &mut [u64],
        pairs: &mut Vec<[u32; 2]>,
        tally: &mut RoundingTally,
        a: &Point,
        cand: &Candidates,
        grid: &CellGrid,
        k: usize,
        bin: u32,
        r: u8,
        w: u64,
    ) {
        let q = cand.sorted[k] as usize;
        let (dx, dy, dz) = (
            grid.xs[q] - a.x[0],
            grid.ys[q] - a.x[1],
            grid.zs[q] - a.x[2],
        );
        let d2 = dx * dx + dy * dy + dz * dz;
        if r & 2 != 0 && a.f | cand.fs[k] != 0 && d2 <= self.cut2 {
            pairs.push([a.sorted, cand.sorted[k]]);
        }
        if r & 1 == 0 {
            return;
        }
        tally.edge += w;
        let in_f32 = bin < self.bins as u32;
        if !s.exact {
            if in_f32 {
                hist[bin as usize] += w;
            }
            return;
        }
        if d2 < self.hi2 && d2 >= self.lo2 {
            let b = self.bin_of(d2);
            hist[b] += w;
            tally.changed += w * (!in_f32 || bin as usize != b) as u64;
        } else {
            tally.changed += w * in_f32 as u64;
        }
    }

    fn run_single(&self, s: &Single, job: Job) {
        self.run_single_body(s, job)
    }

    /// [`Sweep::run_single_body`] with AVX2 intrinsics: eight candidates per vector, the same
    /// operations in the same order (so the same bins and edge tests), and instead of the dump
    /// slots a left-pack — a table maps each 8-bit in-range mask to the permutation that moves
    /// those lanes to the front — so that only the pairs in range are binned.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn run_single_avx2(&self, s: &Single, job: Job) {
        use std::arch::x86_64::*;
        let Job {
            hist,
            pairs,
            tally,
            a,
            cand,
            grid,
            from,
        } = job;
        const BLOCK: usize = 128;
        let collect = self.collects();
        let to = cand.xr.len();
        let (xa, ya, za) = (
            _mm256_set1_ps(a.rel[0]),
            _mm256_set1_ps(a.rel[1]),
            _mm256_set1_ps(a.rel[2]),
        );
        let (lo2, hi2, cut2) = (
            _mm256_set1_ps(s.lo2),
            _mm256_set1_ps(s.hi2),
            _mm256_set1_ps(s.cut2),
        );
        let (r_lo, inv_dr) = (_mm256_set1_ps(s.r_lo), _mm256_set1_ps(s.inv_dr));
        let (zero, bins_f) = (_mm256_setzero_ps(), _mm256_set1_ps(self.bins as f32));
        let (eta, one_eta) = (_mm256_set1_ps(s.eta), _mm256_set1_ps(1.0 - s.eta));
        let low_edge = _mm256_set1_epi32(if s.low_edge { -1 } else { 0 });
        let izero = _mm256_setzero_si256();
        let lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        // Packed bins and candidate offsets of the pairs in range; 8 spare slots for the last store.
        let mut kb = [0u32; BLOCK + 8];
        let mut kj = [0u32; BLOCK + 8];
        let mut lane_bins = [0u32; 8];
        let mut start = from;
        while start < to {
            let len = (to - start).min(BLOCK);
            let mut kept = 0usize;
            let mut j = 0usize;
            while j < len {
                let at = start + j;
                let n = (len - j).min(8) as i32;
                let valid = _mm256_cmpgt_epi32(_mm256_set1_epi32(n), lane);
                // SAFETY: only lanes < n, inside the candidates, are loaded.
                let xb = _mm256_maskload_ps(cand.xr.as_ptr().add(at), valid);
                let yb = _mm256_maskload_ps(cand.yr.as_ptr().add(at), valid);
                let zb = _mm256_maskload_ps(cand.zr.as_ptr().add(at), valid);
                let (dx, dy, dz) = (
                    _mm256_sub_ps(xb, xa),
                    _mm256_sub_ps(yb, ya),
                    _mm256_sub_ps(zb, za),
                );
                let d2 = _mm256_add_ps(
                    _mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)),
                    _mm256_mul_ps(dz, dz),
                );
                let x = _mm256_mul_ps(_mm256_sub_ps(_mm256_sqrt_ps(d2), r_lo), inv_dr);
                // max(x, 0) returns 0 for NaN, as f32::max does.
                let xc = _mm256_min_ps(_mm256_max_ps(x, zero), bins_f);
                let t = _mm256_cvttps_epi32(xc);
                let frac = _mm256_sub_ps(x, _mm256_cvtepi32_ps(t));
                let near_lo = _mm256_and_si256(
                    _mm256_castps_si256(_mm256_cmp_ps::<_CMP_LT_OQ>(frac, eta)),
                    _mm256_or_si256(_mm256_cmpgt_epi32(t, izero), low_edge),
                );
                let near_hi = _mm256_castps_si256(_mm256_cmp_ps::<_CMP_GT_OQ>(frac, one_eta));
                let edge = _mm256_or_si256(near_lo, near_hi);
                let in_range = _mm256_and_si256(
                    valid,
                    _mm256_castps_si256(_mm256_and_ps(
                        _mm256_cmp_ps::<_CMP_LT_OQ>(d2, hi2),
                        _mm256_cmp_ps::<_CMP_GE_OQ>(d2, lo2),
                    )),
                );
                let plain = _mm256_andnot_si256(edge, in_range);
                let m = _mm256_movemask_ps(_mm256_castsi256_ps(plain)) as usize;
                let perm = _mm256_loadu_si256(LEFT_PACK[m].as_ptr() as *const __m256i);
                _mm256_storeu_si256(
                    kb.as_mut_ptr().add(kept) as *mut __m256i,
                    _mm256_permutevar8x32_epi32(t, perm),
                );
                let js = _mm256_add_epi32(lane, _mm256_set1_epi32(j as i32));
                _mm256_storeu_si256(
                    kj.as_mut_ptr().add(kept) as *mut __m256i,
                    _mm256_permutevar8x32_epi32(js, perm),
                );
                kept += m.count_ones() as usize;
                let rare_edge =
                    _mm256_movemask_ps(_mm256_castsi256_ps(_mm256_and_si256(in_range, edge)))
                        as u32;
                let rare_short = if collect {
                    let sh = _mm256_and_si256(
                        valid,
                        _mm256_castps_si256(_mm256_cmp_ps::<_CMP_LE_OQ>(d2, cut2)),
                    );
                    _mm256_movemask_ps(_mm256_castsi256_ps(sh)) as u32
                } else {
                    0
                };
                if rare_edge | rare_short != 0 {
                    _mm256_storeu_si256(lane_bins.as_mut_ptr() as *mut __m256i, t);
                    let mut both = rare_edge | rare_short;
                    while both != 0 {
                        let l = both.trailing_zeros();
                        let r = (rare_edge >> l & 1) as u8 | ((rare_short >> l & 1) as u8) << 1;
                        let k = at + l as usize;
                        let w = (a.w + cand.ws[k]) as u64;
                        self.settle(
                            s,
                            &mut *hist,
                            &mut *pairs,
                            &mut *tally,
                            &a,
                            cand,
                            grid,
                            k,
                            lane_bins[l as usize],
                            r,
                            w,
                        );
                        both &= both - 1;
                    }
                }
                j += 8;
            }
            for t in 0..kept {
                let w = a.w + cand.ws[start + kj[t] as usize];
                hist[kb[t] as usize] += w as u64;
            }
            start += len;
        }
    }

    /// Runs `job` with the `kernel` build, which the caller has checked runs on this CPU (it is
    /// [`Kernel::best`] or asserted among [`Kernel::available`]). An f32 sweep has no AVX-512
    /// build: where that runs, so does AVX2.
    #[inline(always)]
    fn dispatch(&self, kernel: Kernel, job: Job) {
        if let Some(s) = &self.single {
            match kernel {
                // SAFETY: AVX-512 implies AVX2, and callers pass only builds this CPU runs.
                #[cfg(target_arch = "x86_64")]
                Kernel::Avx512 | Kernel::Avx2 => unsafe { self.run_single_avx2(s, job) },
                _ => self.run_single(s, job),
            }
            return;
        }
        match kernel {
            // SAFETY: the callers pass only builds this CPU runs (see above).
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512 => unsafe { self.run_avx512(job) },
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2 => unsafe { self.run_avx2(job) },
            _ => self.run(job),
        }
    }

    /// [`Sweep::run_body`] with AVX2 intrinsics: four distances per vector, the in-range ones
    /// left-packed by [`LEFT_PACK`] (the scalar body's compaction is a serial count, one
    /// candidate per step, and took about 40 % of the sweep), their square roots and bins
    /// computed four at a time. The operations per distance are those of `run_body` (no fused
    /// multiply-add; clamping by max then min, equal to `clamp` for the non-NaN values a finite
    /// frame gives; truncation to an integer), so the bins are the same; short pairs are taken
    /// in candidate order, as there.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn run_avx2(&self, job: Job) {
        use std::arch::x86_64::*;
        use std::mem::MaybeUninit;
        let Job {
            hist,
            pairs,
            a,
            cand,
            from,
            ..
        } = job;
        const BLOCK: usize = 128;
        let collect = self.collects();
        let to = cand.xs.len();
        let (xa, ya, za) = (
            _mm256_set1_pd(a.x[0]),
            _mm256_set1_pd(a.x[1]),
            _mm256_set1_pd(a.x[2]),
        );
        let (lo2, hi2, cut2) = (
            _mm256_set1_pd(self.lo2),
            _mm256_set1_pd(self.hi2),
            _mm256_set1_pd(self.cut2),
        );
        let (r_lo, inv_dr) = (_mm256_set1_pd(self.r_lo), _mm256_set1_pd(self.inv_dr));
        let (zero, top) = (_mm256_setzero_pd(), _mm256_set1_pd((self.bins - 1) as f64));
        let iota = _mm256_set_epi64x(3, 2, 1, 0);
        // Packed squared distances, candidate offsets and bins; 4 spare slots for the last
        // store. Left uninitialised (zeroing them per point costs more than the pairs of a
        // sparse cell): only slots below `kept`, all written, are read.
        let mut kd2 = [const { MaybeUninit::<f64>::uninit() }; BLOCK + 4];
        let mut kj = [const { MaybeUninit::<i64>::uninit() }; BLOCK + 4];
        let mut bins = [const { MaybeUninit::<i32>::uninit() }; BLOCK + 4];
        let mut start = from;
        while start < to {
            let len = (to - start).min(BLOCK);
            let mut kept = 0usize;
            let mut j = 0usize;
            while j < len {
                let at = start + j;
                let lanes = (len - j).min(4);
                let valid = _mm256_cmpgt_epi64(_mm256_set1_epi64x(lanes as i64), iota);
                // SAFETY: only the `lanes` lanes inside the candidates are loaded.
                let (xb, yb, zb) = unsafe {
                    (
                        _mm256_maskload_pd(cand.xs.as_ptr().add(at), valid),
                        _mm256_maskload_pd(cand.ys.as_ptr().add(at), valid),
                        _mm256_maskload_pd(cand.zs.as_ptr().add(at), valid),
                    )
                };
                let (dx, dy, dz) = (
                    _mm256_sub_pd(xb, xa),
                    _mm256_sub_pd(yb, ya),
                    _mm256_sub_pd(zb, za),
                );
                let d2 = _mm256_add_pd(
                    _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)),
                    _mm256_mul_pd(dz, dz),
                );
                let in_range = _mm256_and_pd(
                    _mm256_cmp_pd::<_CMP_LT_OQ>(d2, hi2),
                    _mm256_cmp_pd::<_CMP_GE_OQ>(d2, lo2),
                );
                let lane_mask = (1usize << lanes) - 1;
                let m = _mm256_movemask_pd(in_range) as usize & lane_mask;
                let offsets = _mm256_add_epi64(_mm256_set1_epi64x(j as i64), iota);
                // SAFETY: LEFT_PACK rows hold eight 32-bit lane indices; each store writes four
                // slots at `kept` <= BLOCK.
                unsafe {
                    let perm = _mm256_loadu_si256(
                        LEFT_PACK[SPREAD[m] as usize].as_ptr() as *const __m256i
                    );
                    _mm256_storeu_pd(
                        kd2.as_mut_ptr().add(kept) as *mut f64,
                        _mm256_castsi256_pd(_mm256_permutevar8x32_epi32(
                            _mm256_castpd_si256(d2),
                            perm,
                        )),
                    );
                    _mm256_storeu_si256(
                        kj.as_mut_ptr().add(kept) as *mut __m256i,
                        _mm256_permutevar8x32_epi32(offsets, perm),
                    );
                }
                kept += m.count_ones() as usize;
                if collect {
                    let mut short = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LE_OQ>(d2, cut2))
                        as usize
                        & lane_mask;
                    while short != 0 {
                        let b = at + short.trailing_zeros() as usize;
                        if a.f | cand.fs[b] != 0 {
                            pairs.push([a.sorted, cand.sorted[b]]);
                        }
                        short &= short - 1;
                    }
                }
                j += 4;
            }
            // SAFETY (assume_init and the loads below): slots 0..kept of kd2 and kj were
            // written by the packing stores, and bins 0..kept are written before they are read.
            let mut t = 0usize;
            while t + 4 <= kept {
                let d2 = unsafe { _mm256_loadu_pd(kd2.as_ptr().add(t) as *const f64) };
                let x = _mm256_mul_pd(_mm256_sub_pd(_mm256_sqrt_pd(d2), r_lo), inv_dr);
                let x = _mm256_min_pd(_mm256_max_pd(x, zero), top);
                unsafe {
                    _mm_storeu_si128(
                        bins.as_mut_ptr().add(t) as *mut __m128i,
                        _mm256_cvttpd_epi32(x),
                    )
                };
                t += 4;
            }
            for slot in t..kept {
                let d2 = unsafe { kd2[slot].assume_init() };
                bins[slot].write(self.bin_of(d2) as i32);
            }
            let stride = self.bins + DUMP_SLOTS;
            for t in 0..kept {
                let (bin, j) = unsafe { (bins[t].assume_init(), kj[t].assume_init()) };
                let w = a.w + cand.ws[start + j as usize];
                hist[(t % HIST_COPIES) * stride + bin as usize] += w as u64;
            }
            start += len;
        }
    }

    /// [`Sweep::run_body`] with AVX-512: eight distances per vector, the in-range ones
    /// compress-stored (no per-candidate scalar step), their square roots and bins computed
    /// eight at a time. The operations per distance are those of `run_body`, so the bins are
    /// the same; short pairs are taken in candidate order, as there.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl")]
    unsafe fn run_avx512(&self, job: Job) {
        let Job {
            hist,
            pairs,
            a,
            cand,
            from,
            ..
        } = job;
        use std::arch::x86_64::*;
        const BLOCK: usize = 128;
        let collect = self.collects();
        let to = cand.xs.len();
        let (xa, ya, za) = (
            _mm512_set1_pd(a.x[0]),
            _mm512_set1_pd(a.x[1]),
            _mm512_set1_pd(a.x[2]),
        );
        let (lo2, hi2, cut2) = (
            _mm512_set1_pd(self.lo2),
            _mm512_set1_pd(self.hi2),
            _mm512_set1_pd(self.cut2),
        );
        let (r_lo, inv_dr) = (_mm512_set1_pd(self.r_lo), _mm512_set1_pd(self.inv_dr));
        let (zero, top) = (_mm512_setzero_pd(), _mm512_set1_pd((self.bins - 1) as f64));
        let lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        // Compacted squared distances and candidate offsets; 8 spare slots for the last store.
        let mut kd2 = [0.0f64; BLOCK + 8];
        let mut kj = [0i32; BLOCK + 8];
        let mut bins = [0u32; BLOCK + 8];
        let mut start = from;
        while start < to {
            let len = (to - start).min(BLOCK);
            let mut kept = 0usize;
            let mut j = 0usize;
            while j < len {
                let tail: __mmask8 = if len - j >= 8 {
                    0xff
                } else {
                    (1u8 << (len - j)) - 1
                };
                let at = start + j;
                // SAFETY: lanes outside `tail` are neither read nor stored.
                let xb = _mm512_maskz_loadu_pd(tail, cand.xs.as_ptr().add(at));
                let yb = _mm512_maskz_loadu_pd(tail, cand.ys.as_ptr().add(at));
                let zb = _mm512_maskz_loadu_pd(tail, cand.zs.as_ptr().add(at));
                let (dx, dy, dz) = (
                    _mm512_sub_pd(xb, xa),
                    _mm512_sub_pd(yb, ya),
                    _mm512_sub_pd(zb, za),
                );
                let d2 = _mm512_add_pd(
                    _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)),
                    _mm512_mul_pd(dz, dz),
                );
                let in_range = tail
                    & _mm512_cmp_pd_mask::<_CMP_LT_OQ>(d2, hi2)
                    & _mm512_cmp_pd_mask::<_CMP_GE_OQ>(d2, lo2);
                _mm512_mask_compressstoreu_pd(kd2.as_mut_ptr().add(kept), in_range, d2);
                let offs = _mm256_add_epi32(lane, _mm256_set1_epi32(j as i32));
                _mm256_mask_compressstoreu_epi32(kj.as_mut_ptr().add(kept), in_range, offs);
                kept += in_range.count_ones() as usize;
                if collect {
                    let mut short = tail & _mm512_cmp_pd_mask::<_CMP_LE_OQ>(d2, cut2);
                    while short != 0 {
                        let b = at + short.trailing_zeros() as usize;
                        if a.f | cand.fs[b] != 0 {
                            pairs.push([a.sorted, cand.sorted[b]]);
                        }
                        short &= short - 1;
                    }
                }
                j += 8;
            }
            let mut t = 0usize;
            while t < kept {
                let x = _mm512_mul_pd(
                    _mm512_sub_pd(_mm512_sqrt_pd(_mm512_loadu_pd(kd2.as_ptr().add(t))), r_lo),
                    inv_dr,
                );
                let x = _mm512_min_pd(_mm512_max_pd(x, zero), top);
                _mm256_storeu_si256(
                    bins.as_mut_ptr().add(t) as *mut __m256i,
                    _mm512_cvttpd_epu32(x),
                );
                t += 8;
            }
            for t in 0..kept {
                let w = a.w + cand.ws[start + kj[t] as usize];
                hist[bins[t] as usize] += w as u64;
            }
            start += len;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The candidate query finds exactly the points a brute-force scan finds in (lo, r], with
    /// keys that sort them by distance and name their slot; every build gives the same keys in
    /// the same order, including queries near the last slots of the grid and past its edges.
    #[test]
    fn the_point_grid_collects_what_brute_force_finds() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let pts: Vec<[f64; 3]> = (0..2500)
            .map(|_| {
                [
                    rng.random::<f64>() * 9.0,
                    rng.random::<f64>() * 7.0,
                    rng.random::<f64>() * 8.0,
                ]
            })
            .collect();
        let weight = |q: usize| q as f64 * 0.5;
        let builds: Vec<PointGrid> = crate::simd::Kernel::available()
            .into_iter()
            .map(|k| PointGrid::new(&pts, weight, 0.9).in_kernel(k))
            .collect();
        for trial in 0..300 {
            let x = [
                rng.random::<f64>() * 11.0 - 1.0,
                rng.random::<f64>() * 9.0 - 1.0,
                rng.random::<f64>() * 10.0 - 1.0,
            ];
            let r = 0.2 + rng.random::<f64>() * 2.0;
            let lo2 = if trial % 3 == 0 {
                -1.0
            } else {
                (0.4 * r).powi(2)
            };
            let mut expect: Vec<usize> = (0..pts.len())
                .filter(|&q| {
                    let d = [pts[q][0] - x[0], pts[q][1] - x[1], pts[q][2] - x[2]];
                    let d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                    d2 <= r * r && d2 > lo2
                })
                .collect();
            expect.sort_unstable();
            let mut first: Option<Vec<u64>> = None;
            for grid in &builds {
                let mut keys = Vec::new();
                grid.collect_within(x, r, lo2, &mut keys);
                let mut found: Vec<usize> = keys
                    .iter()
                    .map(|&k| {
                        let p = grid.point(k as u32 as usize);
                        assert_eq!(p.position, pts[p.index]);
                        assert_eq!(p.weight, weight(p.index));
                        p.index
                    })
                    .collect();
                found.sort_unstable();
                assert_eq!(found, expect, "trial {trial}");
                let mut sorted = keys.clone();
                sorted.sort_unstable();
                let d2 = |k: u64| {
                    let p = grid.point(k as u32 as usize).position;
                    (0..3).map(|a| (p[a] - x[a]).powi(2)).sum::<f64>()
                };
                for w in sorted.windows(2) {
                    assert!(
                        d2(w[0]) <= d2(w[1]) * (1.0 + 1e-5),
                        "trial {trial}: keys out of order"
                    );
                }
                match &first {
                    None => first = Some(keys),
                    Some(f) => assert_eq!(&keys, f, "trial {trial}: builds differ"),
                }
            }
        }
    }

    /// Every build of the sweep kernel this CPU runs gives the portable build's histogram and
    /// short pairs, bit for bit, at sizes that leave every kind of partial vector.
    #[test]
    fn the_centre_sweep_counts_what_the_weighted_sweep_counts() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let pts: Vec<[f64; 3]> = (0..3000)
            .map(|_| {
                [
                    rng.random::<f64>() * 12.0,
                    rng.random::<f64>() * 9.0,
                    rng.random::<f64>() * 15.0,
                ]
            })
            .collect();
        let groups = 5;
        let group: Vec<Option<u16>> = (0..pts.len())
            .map(|_| (rng.random::<f64>() < 0.3).then(|| rng.random_range(0..groups as u16)))
            .collect();
        for (r_lo, r_hi, bins) in [(0.0, 2.5, 50), (0.3, 1.7, 7)] {
            let (hists, none, _) =
                centre_sweep(&pts, &group, groups, None, r_lo, r_hi, bins, Precision::F64);
            assert!(none.is_empty());
            for g in 0..groups as u16 {
                // The weighted sweep with weight 1 on this group's centres: one count per
                // ordered (centre, other) pair, as the centre sweep counts them.
                let w: Vec<u8> = group.iter().map(|&x| (x == Some(g)) as u8).collect();
                let (exact, _) = pair_sweep(&pts, &w, None, r_lo, r_hi, bins);
                assert_eq!(hists[g as usize], exact, "group {g}, range {r_lo}..{r_hi}");
            }
        }
    }

    #[test]
    fn the_centre_sweep_collects_every_short_pair_of_its_bond_centres_once() {
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        let pts: Vec<[f64; 3]> = (0..2500)
            .map(|_| {
                [
                    rng.random::<f64>() * 10.0,
                    rng.random::<f64>() * 8.0,
                    rng.random::<f64>() * 9.0,
                ]
            })
            .collect();
        // Bond centres partly overlapping the g(r) centres, some cells with bond centres only.
        let group: Vec<Option<u16>> = (0..pts.len())
            .map(|_| (rng.random::<f64>() < 0.1).then_some(0))
            .collect();
        let flags: Vec<u8> = (0..pts.len())
            .map(|_| (rng.random::<f64>() < 0.2) as u8)
            .collect();
        let cutoff = 0.9;
        let short = Some(ShortPairs {
            flags: &flags,
            cutoff,
        });
        let (hists, pairs, _) = centre_sweep(&pts, &group, 1, short, 0.0, 2.0, 20, Precision::F64);
        let w: Vec<u8> = group.iter().map(|g| g.is_some() as u8).collect();
        let (exact_hist, exact_pairs) = pair_sweep(&pts, &w, short, 0.0, 2.0, 20);
        assert_eq!(hists[0], exact_hist);
        let key = |[a, b]: [u32; 2]| [a.min(b), a.max(b)];
        let mut got: Vec<[u32; 2]> = pairs.iter().map(|&p| key(p)).collect();
        let mut want: Vec<[u32; 2]> = exact_pairs.iter().map(|&p| key(p)).collect();
        got.sort_unstable();
        want.sort_unstable();
        assert!(want.len() > 1000, "{} pairs", want.len());
        let before = got.len();
        got.dedup();
        assert_eq!(got.len(), before, "a pair collected twice");
        assert_eq!(got, want);
        // The order is fixed by the cells, not the threads.
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let again =
            one.install(|| centre_sweep(&pts, &group, 1, short, 0.0, 2.0, 20, Precision::F64).1);
        assert_eq!(again, pairs);
    }

    #[test]
    fn every_kernel_build_gives_the_same_counts_and_pairs() {
        let kernels = Kernel::available();
        for (seed, n) in [(1u64, 3usize), (2, 37), (3, 500), (4, 2000)] {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let points: Vec<[f64; 3]> = (0..n)
                .map(|_| {
                    [
                        rng.random::<f64>(),
                        rng.random::<f64>() * 0.7,
                        rng.random::<f64>(),
                    ]
                })
                .collect();
            let weight: Vec<u8> = (0..n).map(|_| rng.random_range(0..2)).collect();
            let flags: Vec<u8> = (0..n).map(|_| rng.random_range(0..2)).collect();
            let short = Some(ShortPairs {
                flags: &flags,
                cutoff: 0.08,
            });
            let want = pair_sweep_with(&points, &weight, short, 0.01, 0.3, 53, Kernel::Portable);
            if n >= 500 {
                assert!(want.0.iter().sum::<u64>() > 0 && !want.1.is_empty());
            }
            for &k in &kernels {
                let got = pair_sweep_with(&points, &weight, short, 0.01, 0.3, 53, k);
                assert_eq!(got, want, "{k:?} at n = {n}");
            }
        }
    }

    /// Random points in a box of side `side` whose corner is at `offset` along each axis.
    fn cloud(seed: u64, n: usize, side: f64, offset: f64) -> Vec<[f64; 3]> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| [0; 3].map(|_| offset + rng.random::<f64>() * side))
            .collect()
    }

    /// The f32 sweep's bound: `f32-exact` gives the f64 histogram and pairs bit for bit (so no
    /// pair outside the edge band moved), `f32` differs from it by at most the edge pairs, the
    /// changed pairs are among the edge pairs, and both hold as well far from the origin, where
    /// the absolute f32 spacing of the coordinates exceeds a bin width many times over.
    #[test]
    fn the_f32_sweep_moves_only_edge_pairs_and_f32_exact_moves_none() {
        for (offset, r_lo) in [(0.0, 0.0), (3.0e6, 0.0), (-1.0e7, 0.05)] {
            let pts = cloud(21, 4000, 4.0, offset);
            let weight: Vec<u8> = (0..pts.len()).map(|i| (i % 3 != 0) as u8).collect();
            let flags: Vec<u8> = (0..pts.len()).map(|i| (i % 2) as u8).collect();
            let short = Some(ShortPairs {
                flags: &flags,
                cutoff: 0.2,
            });
            let (r_hi, bins) = (0.6, 300);
            let portable = pair_sweep_in(
                &pts,
                &weight,
                short,
                r_lo,
                r_hi,
                bins,
                Precision::F32,
                Kernel::Portable,
            );
            for kernel in Kernel::available() {
                let run = |p| pair_sweep_in(&pts, &weight, short, r_lo, r_hi, bins, p, kernel);
                let f64s = run(Precision::F64);
                assert_eq!(f64s.rounding, RoundingTally::default());
                let exact = run(Precision::F32Exact);
                assert_eq!(exact.hist, f64s.hist, "offset {offset}, {kernel:?}");
                assert_eq!(exact.pairs, f64s.pairs, "bonds are decided in f64");
                let f32s = run(Precision::F32);
                assert_eq!(f32s, portable, "every build bins alike, {kernel:?}");
                assert_eq!(f32s.pairs, f64s.pairs);
                assert_eq!(f32s.rounding.edge, exact.rounding.edge);
                assert_eq!(f32s.rounding.changed, 0, "f32 alone does not know");
                let moved: u64 = f32s
                    .hist
                    .iter()
                    .zip(&f64s.hist)
                    .map(|(a, b)| a.abs_diff(*b))
                    .sum();
                // A changed pair leaves one bin and enters another (or the range).
                assert!(moved <= 2 * exact.rounding.changed, "{moved} moved");
                assert!(exact.rounding.changed <= exact.rounding.edge);
                let total: u64 = f64s.hist.iter().sum();
                let share = exact.rounding.edge as f64 / total as f64;
                // The band is 2η ≈ 2.9e-3 of a bin here, wherever the box lies.
                assert!(
                    share > 1e-3 && share < 5e-3,
                    "edge share {share} at {offset}"
                );
                eprintln!(
                    "offset {offset}: {} edge, {} changed of {total}",
                    exact.rounding.edge, exact.rounding.changed
                );
            }
        }
    }

    /// The centre sweep in f32-exact counts what it counts in f64, with its tally.
    #[test]
    fn the_centre_sweep_in_f32_exact_gives_the_f64_counts() {
        let pts = cloud(22, 3000, 5.0, 1.0e5);
        let group: Vec<Option<u16>> = (0..pts.len())
            .map(|i| (i % 4 == 0).then_some((i % 3) as u16))
            .collect();
        let flags: Vec<u8> = (0..pts.len()).map(|i| (i % 5 == 0) as u8).collect();
        let short = Some(ShortPairs {
            flags: &flags,
            cutoff: 0.3,
        });
        let run = |p| centre_sweep(&pts, &group, 3, short, 0.0, 0.9, 90, p);
        let (h64, p64, t64) = run(Precision::F64);
        let (h32, p32, t32) = run(Precision::F32Exact);
        assert_eq!(t64, RoundingTally::default());
        assert_eq!((h32, p32), (h64.clone(), p64));
        assert!(t32.edge > 0 && t32.changed <= t32.edge);
        let (hf, pf, tf) = run(Precision::F32);
        let moved: u64 = hf
            .iter()
            .flatten()
            .zip(h64.iter().flatten())
            .map(|(a, b)| a.abs_diff(*b))
            .sum();
        assert!(moved <= 2 * t32.changed && tf.edge == t32.edge);
        // Integer sums and pairs in row order: the same result on one thread.
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        assert_eq!(one.install(|| run(Precision::F32)), (hf, pf, tf));
    }

    #[test]
    fn sweep_precisions_parse_and_print_alike() {
        for p in [Precision::F64, Precision::F32, Precision::F32Exact] {
            assert_eq!(p.name().parse::<Precision>(), Ok(p));
        }
        assert!("f16"
            .parse::<Precision>()
            .unwrap_err()
            .contains("f32-exact"));
    }
}
