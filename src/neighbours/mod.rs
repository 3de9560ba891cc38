//! The one neighbour layer every analysis uses: a frame's particles sorted spatially into cells,
//! explicit periodic images ("ghosts") within a margin of the periodic faces, and a kiddo k-d tree
//! over both (built on first use).
//!
//! Two kinds of query run on it:
//! - the all-pairs sweep of g(r) over a cell grid, in which each unordered pair of points is
//!   seen once — for radii of several diameters this beats per-particle tree queries by far
//!   (docs/reference.md §7). It can collect the short pairs (the bond-order cutoff) on the way, so the
//!   default analysis needs no other pair search;
//! - queries from one particle on the k-d tree (all within `r`, `k` nearest, contacts),
//!   visited without allocation: the k-nearest rule, the first-minimum rule (whose cutoff is
//!   known only after g(r)) and a cutoff beyond the g(r) range use these.
//!
//! Sorting first matters: dumps come in arbitrary order, and queries issued in file order
//! thrash the cache (OVITO: 58 s unsorted against 2.2 s sorted for 10⁶ spheres).
//!
//! Ghosts make every distance a plain Euclidean one, so the same code serves periodic, walled and
//! mixed boxes, and a margin larger than half the box simply produces more images — every image
//! within the margin is present, which is the correct periodic answer at any range.

mod grid;
mod list;
pub mod plan;

pub use grid::{
    centre_sweep, morton_order, pair_sweep, pair_sweep_in, pair_sweep_with, PointGrid, Precision,
    RoundingTally, ShortPairs, Swept,
};
pub use list::NeighbourList;

use crate::frame::Frame;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;
use std::num::NonZeroUsize;
use std::sync::OnceLock;

/// Refuse margins that would need more than this many images per particle.
const MAX_IMAGES_PER_PARTICLE: usize = 64;

#[derive(Debug, Clone, PartialEq)]
pub struct NeighbourError(pub String);

impl std::fmt::Display for NeighbourError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for NeighbourError {}

/// Sorted particles plus periodic images of one frame, with a k-d tree and a cell grid.
pub struct Neighbours {
    /// Every point (real and image), sorted by cell.
    points: Vec<[f64; 3]>,
    /// For each point, the index in the frame of the particle it is a copy of.
    origin: Vec<u32>,
    /// For each point, whether it is the particle itself (not an image).
    real: Vec<bool>,
    /// Real points in sorted order: `real_points[rank]` is a point index.
    real_points: Vec<u32>,
    /// For each frame index, its rank in `real_points`.
    rank_of_particle: Vec<u32>,
    /// For each point, the rank of its particle (kept in point order for locality).
    point_rank: Vec<u32>,
    radii: Vec<f64>,
    margin: f64,
    /// Whether some axis is periodic (only then can a query beyond the margin miss images).
    periodic: bool,
    /// Built on first use: only the k-nearest rule (and the reference queries) need it.
    tree: OnceLock<Result<ImmutableKdTree<f64, 3>, NeighbourError>>,
}

impl Neighbours {
    /// Builds the layer for queries up to `margin` (file length units) from any particle.
    ///
    /// Errors if the margin would need more than 64 periodic images per particle.
    pub fn build(frame: &Frame, margin: f64) -> Result<Self, NeighbourError> {
        if !(margin > 0.0 && margin.is_finite()) {
            return Err(NeighbourError(format!(
                "the query range {margin:e} is not a positive finite length (particle sizes or {} overflow)",
                crate::setting::Setting::Rmax
            )));
        }
        let b = &frame.simbox;
        let l = b.lengths();
        let n = frame.len();
        if n >= u32::MAX as usize / 2 {
            return Err(NeighbourError(format!(
                "{n} particles: at most 2^31 are supported"
            )));
        }
        // Images needed along each axis, as integer shifts of the box edge; counted in floating
        // point because a huge range over a small box overflows any integer.
        // A tilted cell is crossed by a shift along an edge over its face spacing, not its
        // edge length: images are counted, and made, in fractional coordinates.
        let tilted = b.is_tilted();
        let spacing = if tilted {
            [0, 1, 2].map(|a| b.face_spacing(a))
        } else {
            l
        };
        let images: f64 = (0..3)
            .filter(|&a| b.periodic[a])
            .map(|a| 2.0 * (margin / spacing[a]).ceil() + 1.0)
            .product();
        if !(images <= MAX_IMAGES_PER_PARTICLE as f64) {
            return Err(NeighbourError(format!(
                "the query range {margin:.6e} needs up to {images:.3e} periodic images of every particle (box {:.6e} x {:.6e} x {:.6e}, at most {MAX_IMAGES_PER_PARTICLE} allowed)",
                l[0], l[1], l[2]
            )));
        }
        // Each particle, then its images within the margin of the box, in particle order
        // (chunks are built in parallel and joined in order, so the layout is deterministic).
        let chunks: Vec<(Vec<[f64; 3]>, Vec<u32>, Vec<bool>)> = frame
            .positions
            .par_chunks(8192)
            .enumerate()
            .map(|(c, chunk)| {
                let mut pts = Vec::with_capacity(chunk.len() * 5 / 4);
                let mut org = Vec::with_capacity(chunk.len() * 5 / 4);
                let mut rl = Vec::with_capacity(chunk.len() * 5 / 4);
                let mut shifts: [Vec<f64>; 3] = Default::default();
                for (k, p) in chunk.iter().enumerate() {
                    let i = (c * 8192 + k) as u32;
                    pts.push(*p);
                    org.push(i);
                    rl.push(true);
                    if tilted {
                        push_tilted_images(b, &spacing, margin, *p, i, &mut pts, &mut org, &mut rl);
                        continue;
                    }
                    for a in 0..3 {
                        shifts[a].clear();
                        shifts[a].push(0.0);
                        if b.periodic[a] {
                            let k = (margin / l[a]).ceil() as i64;
                            for s in (-k..=k).filter(|&s| s != 0) {
                                let x = p[a] + s as f64 * l[a];
                                if x >= b.lo[a] - margin && x < b.hi[a] + margin {
                                    shifts[a].push(s as f64 * l[a]);
                                }
                            }
                        }
                    }
                    for &sx in &shifts[0] {
                        for &sy in &shifts[1] {
                            for &sz in &shifts[2] {
                                if sx == 0.0 && sy == 0.0 && sz == 0.0 {
                                    continue;
                                }
                                pts.push([p[0] + sx, p[1] + sy, p[2] + sz]);
                                org.push(i);
                                rl.push(false);
                            }
                        }
                    }
                }
                (pts, org, rl)
            })
            .collect();
        let total: usize = chunks.iter().map(|c| c.0.len()).sum();
        let mut points = Vec::with_capacity(total);
        let mut origin = Vec::with_capacity(total);
        let mut real = Vec::with_capacity(total);
        for (p, o, r) in chunks {
            points.extend(p);
            origin.extend(o);
            real.extend(r);
        }
        // Morton order over cells of about one particle spacing.
        let spacing = (b.volume() / n.max(1) as f64).cbrt();
        let order = morton_order(&points, spacing);
        let points: Vec<[f64; 3]> = order.par_iter().map(|&k| points[k as usize]).collect();
        let origin: Vec<u32> = order.par_iter().map(|&k| origin[k as usize]).collect();
        let real: Vec<bool> = order.par_iter().map(|&k| real[k as usize]).collect();
        let mut real_points = Vec::with_capacity(n);
        let mut rank_of_particle = vec![0u32; n];
        for (p, &r) in real.iter().enumerate() {
            if r {
                rank_of_particle[origin[p] as usize] = real_points.len() as u32;
                real_points.push(p as u32);
            }
        }
        let point_rank = origin
            .par_iter()
            .map(|&i| rank_of_particle[i as usize])
            .collect();
        let radii = origin
            .par_iter()
            .map(|&i| frame.radii[i as usize])
            .collect();
        Ok(Neighbours {
            points,
            origin,
            real,
            real_points,
            rank_of_particle,
            point_rank,
            radii,
            margin,
            periodic: b.periodic.iter().any(|&p| p),
            tree: OnceLock::new(),
        })
    }

    /// Number of real particles.
    pub fn len(&self) -> usize {
        self.real_points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.real_points.is_empty()
    }

    /// Number of points including periodic images.
    pub fn point_count(&self) -> usize {
        self.points.len()
    }

    pub fn margin(&self) -> f64 {
        self.margin
    }

    pub fn points(&self) -> &[[f64; 3]] {
        &self.points
    }

    /// Frame index of the particle that point `p` is (an image of).
    #[inline]
    pub fn origin(&self, p: usize) -> usize {
        self.origin[p] as usize
    }

    #[inline]
    pub fn is_real(&self, p: usize) -> bool {
        self.real[p]
    }

    #[inline]
    pub fn radius(&self, p: usize) -> f64 {
        self.radii[p]
    }

    /// Point index of the particle of rank `rank` (ranks follow the spatial sort).
    #[inline]
    pub fn point_of_rank(&self, rank: usize) -> usize {
        self.real_points[rank] as usize
    }

    /// Rank of the point or image `p`'s particle.
    #[inline]
    pub fn rank_of_point(&self, p: usize) -> usize {
        self.point_rank[p] as usize
    }

    /// Rank of frame particle `i`.
    #[inline]
    pub fn rank_of_particle(&self, i: usize) -> usize {
        self.rank_of_particle[i] as usize
    }

    /// Histogram of pair distances over all points (see [`pair_sweep`]) and, when
    /// `short_cutoff` is given, every pair within it that has a real particle at one end
    /// (see [`pair_sweep`]); `r_hi` must not exceed the margin. Distances in `precision`.
    pub fn pair_sweep(
        &self,
        weight: &[u8],
        short_cutoff: Option<f64>,
        r_lo: f64,
        r_hi: f64,
        bins: usize,
        precision: Precision,
    ) -> Swept {
        self.check_range(r_hi);
        let flags: Vec<u8> = match short_cutoff {
            Some(_) => self.real.iter().map(|&r| r as u8).collect(),
            None => Vec::new(),
        };
        let short = short_cutoff.map(|cutoff| ShortPairs {
            flags: &flags,
            cutoff,
        });
        pair_sweep_in(
            &self.points,
            weight,
            short,
            r_lo,
            r_hi,
            bins,
            precision,
            crate::simd::Kernel::best(),
        )
    }

    /// Whether queries beyond the margin are still complete: no axis is periodic, so there are
    /// no images to miss.
    #[inline]
    pub fn complete_beyond_margin(&self) -> bool {
        !self.periodic
    }

    /// Panics if `r` exceeds the margin the layer was built for (a programming error: the
    /// answer would silently miss images).
    #[inline]
    pub fn check_range(&self, r: f64) {
        assert!(
            r <= self.margin * (1.0 + 1e-12) || self.complete_beyond_margin(),
            "query radius {r} beyond the built margin {}",
            self.margin
        );
    }

    /// A uniform grid over every point (real and image) with cells of at least `cell` (file
    /// length units), each point weighted by `weight(point index)`, for many short ball
    /// queries; like every query of the layer, it sees the images only up to the margin.
    pub fn point_grid(&self, weight: impl Fn(usize) -> f64 + Sync, cell: f64) -> PointGrid {
        PointGrid::new(&self.points, weight, cell)
    }

    /// The kiddo k-d tree over every point, built on first call.
    pub fn tree(&self) -> Result<&ImmutableKdTree<f64, 3>, NeighbourError> {
        self.tree
            .get_or_init(|| {
                ImmutableKdTree::<f64, 3>::new_from_slice_parallel(&self.points)
                    .map_err(|e| NeighbourError(format!("k-d tree construction failed: {e:?}")))
            })
            .as_ref()
            .map_err(Clone::clone)
    }

    /// Calls `visit(q, distance²)` for every point `q != p` with `|x_q - x_p| <= r`, on the
    /// k-d tree (see [`Neighbours::check_range`] for `r`).
    #[inline]
    pub fn for_each_within(
        &self,
        p: usize,
        r: f64,
        mut visit: impl FnMut(usize, f64),
    ) -> Result<(), NeighbourError> {
        self.check_range(r);
        let x = self.points[p];
        self.tree()?
            .query(&x)
            .within::<SquaredEuclidean<f64>>(r * r)
            .unsorted()
            .visit(|res| {
                let q = res.item as usize;
                if q != p {
                    visit(q, res.distance);
                }
            });
        Ok(())
    }

    /// The `k` nearest points to point `p` (excluding `p` itself), nearest first, as
    /// `(q, distance²)`; `None` if the k-th lies beyond the margin, where an image could be missing.
    pub fn nearest(&self, p: usize, k: usize) -> Result<Option<Vec<(usize, f64)>>, NeighbourError> {
        let x = self.points[p];
        let want = NonZeroUsize::new(k + 1).expect("k + 1 > 0");
        let found = self
            .tree()?
            .query(&x)
            .nearest_n::<SquaredEuclidean<f64>>(want)
            .execute();
        let mut out: Vec<(usize, f64)> = found
            .iter()
            .map(|r| (r.item as usize, r.distance))
            .filter(|&(q, _)| q != p)
            .collect();
        out.truncate(k);
        if out.len() < k
            || out
                .last()
                .is_some_and(|&(_, d2)| d2 > self.margin * self.margin)
        {
            return Ok(None);
        }
        Ok(Some(out))
    }
}

/// Appends the periodic images of point `p` (particle `i`) of a tilted box that lie within
/// `margin` of the cell: shifts `n_a a + n_b b + n_c c` whose fractional coordinates
/// `s + n` lie within `margin / spacing` of `[0, 1]` on each periodic axis. Every image within
/// `margin` of a point in the cell is among them (a superset: the slabs bound the cell's
/// `margin`-neighbourhood), so distances up to `margin` from any real particle are complete at
/// any tilt — unlike a minimum image in fractional coordinates, which is right only inside the
/// cell's inscribed sphere.
#[allow(clippy::too_many_arguments)]
fn push_tilted_images(
    b: &crate::frame::SimBox,
    spacing: &[f64; 3],
    margin: f64,
    p: [f64; 3],
    i: u32,
    pts: &mut Vec<[f64; 3]>,
    org: &mut Vec<u32>,
    rl: &mut Vec<bool>,
) {
    let s = b.to_fractional(p);
    let e = b.edge_vectors();
    let mut shifts: [Vec<i64>; 3] = Default::default();
    for a in 0..3 {
        shifts[a].push(0);
        if b.periodic[a] {
            let m = margin / spacing[a];
            let k = m.ceil() as i64 + 1;
            for n in (-k..=k).filter(|&n| n != 0) {
                let x = s[a] + n as f64;
                if x >= -m && x < 1.0 + m {
                    shifts[a].push(n);
                }
            }
        }
    }
    for &na in &shifts[0] {
        for &nb in &shifts[1] {
            for &nc in &shifts[2] {
                if na == 0 && nb == 0 && nc == 0 {
                    continue;
                }
                let (fa, fb, fc) = (na as f64, nb as f64, nc as f64);
                pts.push([0, 1, 2].map(|k| p[k] + fa * e[0][k] + fb * e[1][k] + fc * e[2][k]));
                org.push(i);
                rl.push(false);
            }
        }
    }
}

/// Pairs in a cell of edge `h` that an ordinary packing can hold, per particle: at most about
/// one sphere per d³·π/6 (volume fraction 1), so `ρ h³ / 2 ≤ (6/π) (h/d)³ / 2` pairs per
/// particle share a cell; a crowd is refused above [`CROWDING_FACTOR`] times that.
const CROWDING_FACTOR: f64 = 16.0;

/// Refuses frames in which so many particles crowd into a small space (coincident or nearly
/// coincident centres, or radii far larger than the spacing) that the pair searches for a range
/// `h` would need far more pairs than any packing of that size: 30 000 particles at one point
/// hold 4.5·10⁸ pairs, which the bond list would try to store.
///
/// The estimate sorts the real particles into cubic cells of edge `h` (a hash of the cell's
/// integer coordinates, so an empty box costs nothing) and sums `n_c (n_c − 1) / 2` over cells:
/// for a uniform packing this is about a quarter of the pairs within `h`, and for a crowd it is
/// the crowd's own pair count. The budget is [`CROWDING_FACTOR`] · N · (6/π)(h/d)³ / 2 + 10⁶
/// pairs, `d` the mean diameter (file length units, as `h`). O(N log N), no per-pair memory.
pub fn check_crowding(frame: &Frame, h: f64, d: f64) -> Result<(), NeighbourError> {
    let n = frame.len();
    if n < 2 || !(h > 0.0 && h.is_finite()) {
        return Ok(());
    }
    let lo = frame.positions.iter().fold([f64::INFINITY; 3], |m, p| {
        [m[0].min(p[0]), m[1].min(p[1]), m[2].min(p[2])]
    });
    // 21 bits per axis; cells farther apart than 2^21 edges share a key, which can only
    // overestimate (and only in frames millions of cutoffs across).
    let mut keys: Vec<u64> = frame
        .positions
        .par_iter()
        .with_min_len(16384)
        .map(|p| {
            let c = [0, 1, 2].map(|a| (((p[a] - lo[a]) / h) as u64) & 0x1f_ffff);
            c[0] | c[1] << 21 | c[2] << 42
        })
        .collect();
    keys.par_sort_unstable();
    let mut pairs = 0f64;
    let mut worst = (0usize, 0u64);
    let mut run = 0usize;
    for k in 0..n {
        run += 1;
        if k + 1 == n || keys[k + 1] != keys[k] {
            pairs += (run * (run - 1) / 2) as f64;
            if run > worst.0 {
                worst = (run, keys[k]);
            }
            run = 0;
        }
    }
    let per_particle = 6.0 / std::f64::consts::PI * (h / d).powi(3) / 2.0;
    let budget = CROWDING_FACTOR * n as f64 * per_particle + 1e6;
    if pairs > budget {
        let cell = [0, 21, 42].map(|s| ((worst.1 >> s) & 0x1f_ffff) as f64);
        let at = [0, 1, 2].map(|a| lo[a] + cell[a] * h);
        return Err(NeighbourError(format!(
            "{} of {n} particles have their centres in one cube of edge {h:.4e} with corner ({:.4e}, {:.4e}, {:.4e}) (coincident or crowded particles, or radii far larger than their spacing): the pair search would need about {pairs:.3e} pairs, more than the {budget:.3e} any packing of {n} spheres of mean diameter {d:.4e} needs; check the positions and sizes (or {})",
            worst.0, at[0], at[1], at[2], crate::setting::Setting::Radius
        )));
    }
    Ok(())
}
