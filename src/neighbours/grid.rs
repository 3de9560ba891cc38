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
pub struct PointGrid(CellGrid);

impl PointGrid {
    /// Bins `points` into cells of at least `cell` (file length units).
    pub fn new(points: &[[f64; 3]], cell: f64) -> Self {
        PointGrid(CellGrid::new(points, cell))
    }

    /// Calls `visit(q, d²)` for every point q within `r` of `x` (inclusive), in a fixed order
    /// (rows of cells, then the points of a row in cell order).
    pub fn for_each_within(&self, x: [f64; 3], r: f64, mut visit: impl FnMut(usize, f64)) {
        let g = &self.0;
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
                let row = g.dims[0] * (cy + g.dims[1] * cz);
                let (a, b) = (g.starts[row + x0], g.starts[row + x1 + 1]);
                for k in a..b {
                    let d = [g.xs[k] - x[0], g.ys[k] - x[1], g.zs[k] - x[2]];
                    let d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                    if d2 <= r2 {
                        visit(g.order[k] as usize, d2);
                    }
                }
            }
        }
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
    };
    let idx = |x: usize, y: usize, z: usize| x + dims[0] * (y + dims[1] * z);

    struct State {
        hist: Vec<u64>,
        /// (row of cells y + dims_y z, its short pairs as sorted indices)
        pairs: Vec<(usize, Vec<[u32; 2]>)>,
        scratch: Candidates,
    }
    let (hist, pairs) = (0..dims[1] * dims[2])
        .into_par_iter()
        .fold(
            || State {
                hist: vec![0u64; bins],
                pairs: Vec::new(),
                scratch: Candidates::default(),
            },
            |mut st, yz| {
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
                    cand.clear();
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
                        let at = Point {
                            x: [grid.xs[a], grid.ys[a], grid.zs[a]],
                            w: wa,
                            f: fa,
                            sorted: a as u32,
                        };
                        let job = Job {
                            hist: &mut st.hist,
                            pairs: &mut row_pairs,
                            a: at,
                            cand,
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
        .map(|st| (st.hist, st.pairs))
        .reduce(
            || (vec![0u64; bins], Vec::new()),
            |(mut h, mut p), (h2, p2)| {
                for (a, b) in h.iter_mut().zip(h2) {
                    *a += b;
                }
                p.extend(p2);
                (h, p)
            },
        );
    (hist, in_point_order(pairs, &grid.order))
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
pub fn centre_sweep(
    points: &[[f64; 3]],
    group: &[Option<u16>],
    groups: usize,
    short: Option<ShortPairs>,
    r_lo: f64,
    r_hi: f64,
    bins: usize,
) -> (Vec<Vec<u64>>, Vec<[u32; 2]>) {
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
    let ctx = Sweep {
        lo2: r_lo * r_lo,
        hi2: r_hi * r_hi,
        cut2: -1.0,
        r_lo,
        inv_dr: bins as f64 / (r_hi - r_lo),
        bins,
    };
    // A point that is both kinds of centre takes its short pairs in the same call; a bond
    // centre alone calls the kernel with an empty histogram range (one throw-away bin).
    let both_ctx = short.map(|sp| Sweep {
        cut2: sp.cutoff * sp.cutoff,
        ..ctx
    });
    let short_ctx = short.map(|sp| Sweep {
        lo2: 0.0,
        hi2: 0.0,
        cut2: sp.cutoff * sp.cutoff,
        r_lo: 0.0,
        inv_dr: 1.0,
        bins: 1,
    });
    let idx = |x: usize, y: usize, z: usize| x + dims[0] * (y + dims[1] * z);
    struct State {
        hists: Vec<Vec<u64>>,
        /// (row of cells y + dims_y z, its short pairs as sorted indices)
        pairs: Vec<(usize, Vec<[u32; 2]>)>,
        cand: Candidates,
    }
    let (hists, pairs) = (0..dims[1] * dims[2])
        .into_par_iter()
        .fold(
            || State {
                hists: vec![vec![0u64; bins]; groups],
                pairs: Vec::new(),
                cand: Candidates::default(),
            },
            |mut st, yz| {
                let (y, z) = (yz % dims[1], yz / dims[1]);
                let mut row_pairs = Vec::new();
                let mut scratch = [0u64; 1];
                for x in 0..dims[0] {
                    let c = idx(x, y, z);
                    let (s, e) = (starts[c], starts[c + 1]);
                    if gs[s..e].iter().all(Option::is_none) && fs[s..e].iter().all(|&f| f == 0) {
                        continue;
                    }
                    let cand = &mut st.cand;
                    cand.clear();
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
                        let at = Point {
                            x: [grid.xs[a], grid.ys[a], grid.zs[a]],
                            w: 1,
                            f: fs[a],
                            sorted: a as u32,
                        };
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
                            a: at,
                            cand,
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
        .map(|st| (st.hists, st.pairs))
        .reduce(
            || (vec![vec![0u64; bins]; groups], Vec::new()),
            |(mut a, mut p), (b, p2)| {
                for (x, y) in a.iter_mut().zip(b) {
                    for (u, v) in x.iter_mut().zip(y) {
                        *u += v;
                    }
                }
                p.extend(p2);
                (a, p)
            },
        );
    (hists, in_point_order(pairs, &grid.order))
}

/// The candidate partners of one cell's points, gathered contiguously.
#[derive(Default)]
struct Candidates {
    xs: Vec<f64>,
    ys: Vec<f64>,
    zs: Vec<f64>,
    ws: Vec<u8>,
    fs: Vec<u8>,
    sorted: Vec<u32>,
    /// Candidates with a weight / a flag, from the current point on.
    weighted: usize,
    flagged: usize,
}

impl Candidates {
    fn clear(&mut self) {
        self.xs.clear();
        self.ys.clear();
        self.zs.clear();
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
        self.xs.extend_from_slice(&g.xs[from..to]);
        self.ys.extend_from_slice(&g.ys[from..to]);
        self.zs.extend_from_slice(&g.zs[from..to]);
        self.ws.extend_from_slice(&ws[from..to]);
        self.fs.extend_from_slice(&fs[from..to]);
        self.sorted.extend(from as u32..to as u32);
        self.weighted += ws[from..to].iter().filter(|&&w| w > 0).count();
        self.flagged += fs[from..to].iter().filter(|&&f| f > 0).count();
    }
}

/// The point whose pairs a kernel call adds.
#[derive(Clone, Copy)]
struct Point {
    x: [f64; 3],
    w: u8,
    f: u8,
    sorted: u32,
}

/// One kernel call: add the pairs of point `a` with the candidates `from..` to `hist` (and
/// the short ones to `pairs` when the sweep collects them).
struct Job<'a> {
    hist: &'a mut [u64],
    pairs: &'a mut Vec<[u32; 2]>,
    a: Point,
    cand: &'a Candidates,
    from: usize,
}

/// The binning constants of one sweep.
struct Sweep {
    lo2: f64,
    hi2: f64,
    /// Squared short-pair cutoff; negative when no short pairs are collected.
    cut2: f64,
    r_lo: f64,
    inv_dr: f64,
    bins: usize,
}

impl Sweep {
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
        let top = (self.bins - 1) as f64;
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

    fn run(&self, job: Job) {
        self.run_body(job)
    }

    /// Runs `job` with the `kernel` build, which the caller has checked runs on this CPU (it is
    /// [`Kernel::best`] or asserted among [`Kernel::available`]).
    #[inline(always)]
    fn dispatch(&self, kernel: Kernel, job: Job) {
        match kernel {
            // SAFETY: the callers pass only builds this CPU runs (see above).
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512 => unsafe { self.run_avx512(job) },
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2 => unsafe { self.run_avx2(job) },
            _ => self.run(job),
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn run_avx2(&self, job: Job) {
        self.run_body(job)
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
            let (hists, none) = centre_sweep(&pts, &group, groups, None, r_lo, r_hi, bins);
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
        let (hists, pairs) = centre_sweep(&pts, &group, 1, short, 0.0, 2.0, 20);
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
        let again = one.install(|| centre_sweep(&pts, &group, 1, short, 0.0, 2.0, 20).1);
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
}
