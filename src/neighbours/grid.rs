//! A uniform cell grid over a set of points, used to sort them spatially and to sweep all
//! pairs within a distance with each unordered pair seen once.

use rayon::prelude::*;

/// Cells of edge `cell` covering the bounding box of the points, stored row-major (x fastest).
#[derive(Clone, Debug)]
pub struct CellGrid {
    lo: [f64; 3],
    cell: f64,
    dims: [usize; 3],
    /// `starts[c]..starts[c+1]` are the sorted points in cell `c` (after [`CellGrid::with_sorted`]).
    starts: Vec<u32>,
}

impl CellGrid {
    /// A grid with cells of about `range / 2`, enlarged if needed so that there are at most
    /// about two cells per point (so tiny ranges in huge boxes stay affordable).
    pub fn new(points: &[[f64; 3]], range: f64) -> Self {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in points {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        if points.is_empty() {
            lo = [0.0; 3];
            hi = [0.0; 3];
        }
        let ext = [0, 1, 2].map(|a| (hi[a] - lo[a]).max(0.0));
        let mut cell = range / 2.0;
        let budget = 2.0 * points.len() as f64 + 64.0;
        let count = |c: f64| ext.iter().map(|e| (e / c).floor() + 1.0).product::<f64>();
        while count(cell) > budget {
            cell *= 1.25;
        }
        let dims = ext.map(|e| (e / cell).floor() as usize + 1);
        CellGrid { lo, cell, dims, starts: Vec::new() }
    }

    pub fn cell_size(&self) -> f64 {
        self.cell
    }

    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    #[inline]
    fn cell_coords(&self, p: &[f64; 3]) -> [usize; 3] {
        [0, 1, 2].map(|a| (((p[a] - self.lo[a]) / self.cell) as usize).min(self.dims[a] - 1))
    }

    #[inline]
    fn cell_index(&self, c: [usize; 3]) -> usize {
        c[0] + self.dims[0] * (c[1] + self.dims[1] * c[2])
    }

    /// A stable counting-sort permutation of the points by cell.
    pub fn sort_order(&self, points: &[[f64; 3]]) -> Vec<u32> {
        let ncell = self.dims.iter().product::<usize>();
        let cells: Vec<u32> = points.par_iter().map(|p| self.cell_index(self.cell_coords(p)) as u32).collect();
        let mut count = vec![0u32; ncell + 1];
        for &c in &cells {
            count[c as usize + 1] += 1;
        }
        for c in 0..ncell {
            count[c + 1] += count[c];
        }
        let mut order = vec![0u32; points.len()];
        for (k, &c) in cells.iter().enumerate() {
            let slot = &mut count[c as usize];
            order[*slot as usize] = k as u32;
            *slot += 1;
        }
        order
    }

    /// Records the cell ranges of points already sorted by [`CellGrid::sort_order`].
    pub fn with_sorted(mut self, sorted: &[[f64; 3]]) -> Self {
        let ncell = self.dims.iter().product::<usize>();
        let mut starts = vec![0u32; ncell + 1];
        for p in sorted {
            starts[self.cell_index(self.cell_coords(p)) + 1] += 1;
        }
        for c in 0..ncell {
            starts[c + 1] += starts[c];
        }
        self.starts = starts;
        self
    }

    /// Cell offsets within reach of `range`, each unordered pair of distinct cells once
    /// (lexicographically positive offsets); the cell itself is handled separately.
    fn half_stencil(&self, range: f64) -> Vec<[i64; 3]> {
        let k = (range / self.cell).ceil() as i64;
        let mut out = Vec::new();
        for dz in -k..=k {
            for dy in -k..=k {
                for dx in -k..=k {
                    if (dz, dy, dx) <= (0, 0, 0) {
                        continue;
                    }
                    let gap = |d: i64| ((d.abs() - 1).max(0) as f64) * self.cell;
                    let min2 = gap(dx).powi(2) + gap(dy).powi(2) + gap(dz).powi(2);
                    if min2 < range * range {
                        out.push([dx, dy, dz]);
                    }
                }
            }
        }
        out
    }

    /// Histogram of pair distances in `[r_lo, r_hi)` in `bins` equal bins, over every unordered
    /// pair of points once. A pair adds `weight[a] + weight[b]` to its bin, so with
    /// `weight = 1` on the centres to count and 0 elsewhere the result counts ordered
    /// (centre, neighbour) pairs — each image pair of a periodic box appears twice, once from
    /// each side, and so is counted exactly once per centre.
    pub fn pair_histogram(
        &self,
        points: &[[f64; 3]],
        weight: &[u8],
        r_lo: f64,
        r_hi: f64,
        bins: usize,
    ) -> Vec<u64> {
        assert_eq!(points.len(), weight.len());
        assert!(!self.starts.is_empty(), "grid not filled: call with_sorted first");
        let stencil = self.half_stencil(r_hi);
        let ncell = self.dims.iter().product::<usize>();
        // Cells holding no weighted point pair only with cells that do.
        let weighted: Vec<bool> = (0..ncell)
            .map(|c| (self.starts[c]..self.starts[c + 1]).any(|p| weight[p as usize] > 0))
            .collect();
        let (lo2, hi2) = (r_lo * r_lo, r_hi * r_hi);
        let inv_dr = bins as f64 / (r_hi - r_lo);
        let dims = self.dims;
        let add = |hist: &mut Vec<u64>, a: usize, b: usize| {
            let w = weight[a] + weight[b];
            if w == 0 {
                return;
            }
            let (pa, pb) = (points[a], points[b]);
            let d = [pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]];
            let d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            if d2 < hi2 && d2 >= lo2 {
                let bin = (((d2.sqrt() - r_lo) * inv_dr) as usize).min(bins - 1);
                hist[bin] += w as u64;
            }
        };
        (0..ncell)
            .into_par_iter()
            .with_min_len(16)
            .fold(
                || vec![0u64; bins],
                |mut hist, c| {
                    let (s, e) = (self.starts[c] as usize, self.starts[c + 1] as usize);
                    if s == e {
                        return hist;
                    }
                    let cc = [c % dims[0], (c / dims[0]) % dims[1], c / (dims[0] * dims[1])];
                    for a in s..e {
                        for b in a + 1..e {
                            add(&mut hist, a, b);
                        }
                    }
                    for off in &stencil {
                        let mut nc = [0usize; 3];
                        let mut inside = true;
                        for k in 0..3 {
                            let v = cc[k] as i64 + off[k];
                            if v < 0 || v >= dims[k] as i64 {
                                inside = false;
                                break;
                            }
                            nc[k] = v as usize;
                        }
                        if !inside {
                            continue;
                        }
                        let c2 = self.cell_index(nc);
                        if !weighted[c] && !weighted[c2] {
                            continue;
                        }
                        let (s2, e2) = (self.starts[c2] as usize, self.starts[c2 + 1] as usize);
                        for a in s..e {
                            for b in s2..e2 {
                                add(&mut hist, a, b);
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
}
