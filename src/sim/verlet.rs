//! The broad phase: a Verlet list (each pair once, j > i) built from a cell list that is
//! re-sized at every build, because the radii grow 20-fold during a run and cells sized for the
//! first radius would hold the whole box by the end (the LIGGGHTS crash of docs/reference.md §2).
//!
//! A pair absent from the list was at least `cutoff = 2r_b + skin` apart at the build (radius
//! r_b). Each centre has since moved at most D (a bound accumulated from the fastest speed of
//! every step) and the radius has grown to r, so the pair can touch only if
//! 2r_b + skin − 2D < 2r. The list therefore stays complete while skin ≥ 2D + 2(r − r_b), and
//! [`VerletList::needs_rebuild`] asks for a rebuild just before that can fail.

use rayon::prelude::*;

/// Pairs (owner i < partner j) stored in three segments, in this order: pairs within the
/// first half of the (spatially sorted) particles, pairs within the second half, and pairs
/// across. The force stage sums the segments in this order whatever the thread count — the two
/// halves concurrently on two threads, since they touch disjoint particles — so a particle's
/// force is the same sum in the same order on any number of threads.
#[derive(Clone, Debug, Default)]
pub struct VerletList {
    /// Partner j of each pair.
    pub partners: Vec<u32>,
    /// Owner i of each pair, so that loops run over pairs, not particles: most particles have
    /// no listed pair while the packing is dilute.
    pub owners: Vec<u32>,
    /// Pair ranges [within first half, within second half, across].
    pub segments: [std::ops::Range<usize>; 3],
    /// First particle index of the second half.
    pub split: usize,
    /// Row starts of the build (scratch).
    starts: Vec<u32>,
    /// Periodic image of each pair, fixed for the life of the list (a listed pair is far
    /// closer than half the box, and centres are wrapped only at builds): x_i − x_j minus
    /// `shift_table[shifts[k]]` is the minimum-image separation, with no per-step test.
    pub shifts: Vec<u8>,
    pub shift_table: [[f64; 3]; 27],
    /// Centre distance below which pairs were listed, m.
    pub cutoff_m: f64,
    pub skin_m: f64,
    pub radius_at_build_m: f64,
    /// Cells per axis used for the build (1 = all pairs, for tiny boxes).
    pub cells_per_axis: usize,
}

impl VerletList {
    pub fn pairs(&self) -> usize {
        self.partners.len()
    }

    /// True when the list may miss a contact after the centres moved by up to
    /// `displacement_bound_m` and the radius grew to `radius_m`.
    pub fn needs_rebuild(&self, displacement_bound_m: f64, radius_m: f64) -> bool {
        let used = 2.0 * displacement_bound_m + 2.0 * (radius_m - self.radius_at_build_m);
        // A hair of margin against round-off in the bound itself.
        used >= self.skin_m * (1.0 - 1e-9)
    }
}

/// Minimum image of one coordinate difference, for |dx| < 1.5 L (centres wrapped at the last
/// build and moved less than a skin since).
#[inline(always)]
pub fn minimum_image(mut dx: f64, edge: f64, half_edge: f64) -> f64 {
    if dx > half_edge {
        dx -= edge;
    } else if dx < -half_edge {
        dx += edge;
    }
    dx
}

/// Wraps `x` into [0, L). Done only at builds (and for snapshots), so that a pair's separation
/// changes smoothly between them.
pub fn wrap(x: f64, edge: f64) -> f64 {
    let mut y = x - edge * (x / edge).floor();
    if y >= edge {
        y = 0.0;
    }
    y
}

/// Spatial order, wrapping and the new list. Positions, velocities, forces and ids are
/// permuted into cell order (so neighbours sit close in memory, as they must for a file of
/// unsorted particles), then the list is built on the new indices.
pub struct Builder {
    cell_of: Vec<u32>,
    order: Vec<u32>,
    cell_starts: Vec<u32>,
    scratch3: Vec<[f64; 3]>,
    scratch_ids: Vec<u32>,
    scratch_f64: Vec<f64>,
    permuted: bool,
}

impl Builder {
    pub fn new() -> Self {
        Builder {
            cell_of: Vec::new(),
            order: Vec::new(),
            cell_starts: Vec::new(),
            scratch3: Vec::new(),
            scratch_ids: Vec::new(),
            scratch_f64: Vec::new(),
            permuted: false,
        }
    }

    /// The permutation the last build applied (new index i holds old index `order[i]`), or
    /// `None` when it kept the order (tiny boxes, listed by all pairs). Callers with more
    /// per-particle arrays apply it to theirs with [`permute`].
    pub fn last_order(&self) -> Option<&[u32]> {
        self.permuted.then_some(&self.order[..])
    }

    /// Lists every pair closer than 2·`radius_m` + `skin_m` (identical spheres).
    #[allow(clippy::too_many_arguments)]
    pub fn build(
        &mut self,
        list: &mut VerletList,
        edge: f64,
        radius_m: f64,
        skin_m: f64,
        positions: &mut [[f64; 3]],
        velocities: &mut [[f64; 3]],
        forces: &mut [[f64; 3]],
        ids: &mut [u32],
        parallel: bool,
    ) {
        self.build_inner(
            list, edge, radius_m, skin_m, positions, velocities, forces, ids, None, parallel,
        );
    }

    /// Lists every pair closer than r_i + r_j + `skin_m`, with cells sized for the largest
    /// radius `radius_m`; `radii` are permuted with the particles.
    #[allow(clippy::too_many_arguments)]
    pub fn build_sized(
        &mut self,
        list: &mut VerletList,
        edge: f64,
        radius_m: f64,
        skin_m: f64,
        positions: &mut [[f64; 3]],
        velocities: &mut [[f64; 3]],
        forces: &mut [[f64; 3]],
        ids: &mut [u32],
        radii: &mut [f64],
        parallel: bool,
    ) {
        self.build_inner(
            list,
            edge,
            radius_m,
            skin_m,
            positions,
            velocities,
            forces,
            ids,
            Some(radii),
            parallel,
        );
    }

    #[allow(clippy::too_many_arguments)]
    fn build_inner(
        &mut self,
        list: &mut VerletList,
        edge: f64,
        radius_m: f64,
        skin_m: f64,
        positions: &mut [[f64; 3]],
        velocities: &mut [[f64; 3]],
        forces: &mut [[f64; 3]],
        ids: &mut [u32],
        mut radii: Option<&mut [f64]>,
        parallel: bool,
    ) {
        let n = positions.len();
        for p in positions.iter_mut() {
            for c in p.iter_mut() {
                *c = wrap(*c, edge);
            }
        }
        let cutoff = 2.0 * radius_m + skin_m;
        // Cells at least one cutoff wide, and not many more cells than particles (at φ = 1e-4
        // the cutoff is 1/150 of the box: 3·10⁶ cells for 1000 spheres would cost more than
        // they save).
        let by_size = (edge / cutoff).floor().max(1.0) as usize;
        let by_count = ((n as f64).cbrt().ceil() as usize).max(1);
        let nc = by_size.min(by_count);
        list.cutoff_m = cutoff;
        list.skin_m = skin_m;
        list.radius_at_build_m = radius_m;
        list.cells_per_axis = nc;
        self.permuted = nc >= 3;
        let uniform = UniformCut {
            cutoff_sq: cutoff * cutoff,
        };
        if nc < 3 {
            match radii {
                None => build_all_pairs(list, edge, positions, &uniform),
                Some(r) => build_all_pairs(list, edge, positions, &SizedCut { radii: r, skin_m }),
            }
        } else {
            self.sort_into_cells(nc, edge, positions, velocities, forces, ids);
            if let Some(r) = radii.as_deref_mut() {
                permute(&self.order, r, &mut self.scratch_f64);
            }
            let (starts, cells) = (&self.cell_starts, &self.cell_of);
            match radii {
                None => {
                    build_from_cells(list, nc, edge, starts, cells, positions, parallel, &uniform)
                }
                Some(r) => build_from_cells(
                    list,
                    nc,
                    edge,
                    starts,
                    cells,
                    positions,
                    parallel,
                    &SizedCut { radii: r, skin_m },
                ),
            }
        }
        list.owners.clear();
        for i in 0..n {
            let len = (list.starts[i + 1] - list.starts[i]) as usize;
            list.owners.extend(std::iter::repeat_n(i as u32, len));
        }
        partition_halves(list, n);
        let half = 0.5 * edge;
        for (code, shift) in list.shift_table.iter_mut().enumerate() {
            let axis = |a: usize| ((code / 3usize.pow(2 - a as u32)) % 3) as f64 - 1.0;
            *shift = [axis(0) * edge, axis(1) * edge, axis(2) * edge];
        }
        list.shifts.clear();
        list.shifts
            .extend(list.owners.iter().zip(&list.partners).map(|(&i, &j)| {
                let (a, b) = (&positions[i as usize], &positions[j as usize]);
                let trit = |c: usize| {
                    let d = a[c] - b[c];
                    1 + u8::from(d > half) - u8::from(d < -half)
                };
                trit(0) * 9 + trit(1) * 3 + trit(2)
            }));
    }

    fn sort_into_cells(
        &mut self,
        nc: usize,
        edge: f64,
        positions: &mut [[f64; 3]],
        velocities: &mut [[f64; 3]],
        forces: &mut [[f64; 3]],
        ids: &mut [u32],
    ) {
        let n = positions.len();
        let scale = nc as f64 / edge;
        let cell_index = |p: &[f64; 3]| -> usize {
            let c = |x: f64| ((x * scale) as usize).min(nc - 1);
            (c(p[0]) * nc + c(p[1])) * nc + c(p[2])
        };
        let ncell = nc * nc * nc;
        self.cell_starts.clear();
        self.cell_starts.resize(ncell + 1, 0);
        self.cell_of.clear();
        self.cell_of
            .extend(positions.iter().map(|p| cell_index(p) as u32));
        for &c in &self.cell_of {
            self.cell_starts[c as usize + 1] += 1;
        }
        for c in 0..ncell {
            self.cell_starts[c + 1] += self.cell_starts[c];
        }
        // Counting sort, stable: equal cells keep their previous relative order.
        self.order.clear();
        self.order.resize(n, 0);
        let mut next = self.cell_starts.clone();
        for (i, &c) in self.cell_of.iter().enumerate() {
            self.order[next[c as usize] as usize] = i as u32;
            next[c as usize] += 1;
        }
        permute(&self.order, positions, &mut self.scratch3);
        permute(&self.order, velocities, &mut self.scratch3);
        permute(&self.order, forces, &mut self.scratch3);
        permute(&self.order, ids, &mut self.scratch_ids);
        let order = &self.order;
        let old = std::mem::take(&mut self.cell_of);
        self.cell_of = order.iter().map(|&o| old[o as usize]).collect();
    }
}

impl Default for Builder {
    fn default() -> Self {
        Self::new()
    }
}

/// `data[i] = old data[order[i]]`.
pub fn permute<T: Copy>(order: &[u32], data: &mut [T], scratch: &mut Vec<T>) {
    scratch.clear();
    scratch.extend(order.iter().map(|&o| data[o as usize]));
    data.copy_from_slice(scratch);
}

/// Which pairs a build lists: all closer than one cutoff ([`UniformCut`], identical spheres), or
/// closer than r_i + r_j + skin ([`SizedCut`], spheres of different sizes, where one cutoff
/// for the largest pair would list many times the pairs that can touch). Compiled per policy,
/// so the identical-sphere build is the loop it always was.
pub trait PairCut: Sync {
    fn lists(&self, i: usize, j: usize, d2: f64) -> bool;
}

/// d < cutoff for every pair.
pub struct UniformCut {
    pub cutoff_sq: f64,
}

impl PairCut for UniformCut {
    #[inline(always)]
    fn lists(&self, _: usize, _: usize, d2: f64) -> bool {
        d2 < self.cutoff_sq
    }
}

/// d < r_i + r_j + skin, with the radii at the build (storage order after the sort).
pub struct SizedCut<'a> {
    pub radii: &'a [f64],
    pub skin_m: f64,
}

impl PairCut for SizedCut<'_> {
    #[inline(always)]
    fn lists(&self, i: usize, j: usize, d2: f64) -> bool {
        let c = self.radii[i] + self.radii[j] + self.skin_m;
        d2 < c * c
    }
}

#[inline(always)]
fn distance_sq(a: &[f64; 3], b: &[f64; 3], edge: f64) -> f64 {
    let h = 0.5 * edge;
    let dx = minimum_image(a[0] - b[0], edge, h);
    let dy = minimum_image(a[1] - b[1], edge, h);
    let dz = minimum_image(a[2] - b[2], edge, h);
    dx * dx + dy * dy + dz * dz
}

#[inline(always)]
#[cfg(test)]
fn within(a: &[f64; 3], b: &[f64; 3], edge: f64, cutoff_sq: f64) -> bool {
    let h = 0.5 * edge;
    let dx = minimum_image(a[0] - b[0], edge, h);
    let dy = minimum_image(a[1] - b[1], edge, h);
    let dz = minimum_image(a[2] - b[2], edge, h);
    dx * dx + dy * dy + dz * dz < cutoff_sq
}

fn build_all_pairs<P: PairCut>(list: &mut VerletList, edge: f64, positions: &[[f64; 3]], cut: &P) {
    let n = positions.len();
    list.starts.clear();
    list.partners.clear();
    list.starts.push(0);
    for i in 0..n {
        for j in i + 1..n {
            if cut.lists(i, j, distance_sq(&positions[i], &positions[j], edge)) {
                list.partners.push(j as u32);
            }
        }
        list.starts.push(list.partners.len() as u32);
    }
}

/// Rows from the 27 cells around each particle's cell (distinct, since nc ≥ 3), in a fixed
/// order, so the list — and with it every force sum — is the same for any thread count.
#[allow(clippy::too_many_arguments)]
fn build_from_cells<P: PairCut>(
    list: &mut VerletList,
    nc: usize,
    edge: f64,
    cell_starts: &[u32],
    cell_of: &[u32],
    positions: &[[f64; 3]],
    parallel: bool,
    cut: &P,
) {
    let n = positions.len();
    let row = |i: usize, out: &mut Vec<u32>| {
        let c = cell_of[i] as usize;
        let (cx, cy, cz) = (c / (nc * nc), (c / nc) % nc, c % nc);
        let p = &positions[i];
        // (c + o) mod nc for c, o < nc, with a compare rather than a division.
        let cell_mod = |c: usize| if c >= nc { c - nc } else { c };
        // A column's cells z−1, z, z+1 are consecutive cells, whose particles are consecutive
        // rows: one run of rows, or two where the column wraps, in the same order as cell by
        // cell. Three tiny loops of unpredictable length cost more than one of their sum.
        let runs = if cz == 0 {
            [(nc - 1, nc), (0, 2)]
        } else if cz == nc - 1 {
            [(nc - 2, nc), (0, 1)]
        } else {
            [(cz - 1, cz + 2), (0, 0)]
        };
        for ox in [nc - 1, 0, 1] {
            let x = cell_mod(cx + ox);
            for oy in [nc - 1, 0, 1] {
                let column = (x * nc + cell_mod(cy + oy)) * nc;
                for (first, end) in runs {
                    let lo = cell_starts[column + first] as usize;
                    let hi = cell_starts[column + end] as usize;
                    for j in lo.max(i + 1)..hi.max(i + 1) {
                        if cut.lists(i, j, distance_sq(p, &positions[j], edge)) {
                            out.push(j as u32);
                        }
                    }
                }
            }
        }
    };
    list.starts.clear();
    list.partners.clear();
    list.starts.push(0);
    if parallel {
        const ROWS: usize = 1024;
        let blocks: Vec<(Vec<u32>, Vec<u32>)> = (0..n.div_ceil(ROWS))
            .into_par_iter()
            .map(|b| {
                let mut partners = Vec::new();
                let mut ends = Vec::with_capacity(ROWS);
                for i in b * ROWS..((b + 1) * ROWS).min(n) {
                    row(i, &mut partners);
                    ends.push(partners.len() as u32);
                }
                (ends, partners)
            })
            .collect();
        for (ends, partners) in blocks {
            let base = list.partners.len() as u32;
            list.starts.extend(ends.iter().map(|e| e + base));
            list.partners.extend_from_slice(&partners);
        }
    } else {
        let mut partners = std::mem::take(&mut list.partners);
        for i in 0..n {
            row(i, &mut partners);
            list.starts.push(partners.len() as u32);
        }
        list.partners = partners;
    }
}

/// Stable partition of the row-ordered pairs into [within first half | within second half |
/// across]. Rows of the second half only hold second-half partners (partner > owner).
fn partition_halves(list: &mut VerletList, n: usize) {
    let split = n / 2;
    list.split = split;
    let rows_end_first = list.starts[split] as usize;
    let mut owners = Vec::with_capacity(list.owners.len());
    let mut partners = Vec::with_capacity(list.partners.len());
    let mut across_o = Vec::new();
    let mut across_p = Vec::new();
    for k in 0..rows_end_first {
        if (list.partners[k] as usize) < split {
            owners.push(list.owners[k]);
            partners.push(list.partners[k]);
        } else {
            across_o.push(list.owners[k]);
            across_p.push(list.partners[k]);
        }
    }
    let first = owners.len();
    owners.extend_from_slice(&list.owners[rows_end_first..]);
    partners.extend_from_slice(&list.partners[rows_end_first..]);
    let second = owners.len();
    owners.extend_from_slice(&across_o);
    partners.extend_from_slice(&across_p);
    list.segments = [0..first, first..second, second..owners.len()];
    list.owners = owners;
    list.partners = partners;
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn brute(positions: &[[f64; 3]], edge: f64, cutoff: f64) -> Vec<(u32, u32)> {
        let mut v = Vec::new();
        for i in 0..positions.len() {
            for j in i + 1..positions.len() {
                if within(&positions[i], &positions[j], edge, cutoff * cutoff) {
                    v.push((i as u32, j as u32));
                }
            }
        }
        v
    }

    #[test]
    fn cell_list_equals_all_pairs_and_permutes_consistently() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for &(n, r) in &[(10usize, 0.2), (500, 0.05), (2000, 0.03), (300, 0.001)] {
            let edge = 1.0;
            let mut x: Vec<[f64; 3]> = (0..n)
                .map(|_| {
                    [
                        rng.random::<f64>() * 1.02 - 0.01,
                        rng.random(),
                        rng.random(),
                    ]
                })
                .collect();
            let mut v: Vec<[f64; 3]> = (0..n).map(|i| [i as f64, 0.0, 0.0]).collect();
            let mut f = v.clone();
            let mut ids: Vec<u32> = (1..=n as u32).collect();
            for parallel in [false, true] {
                let mut list = VerletList::default();
                Builder::new().build(
                    &mut list,
                    edge,
                    r,
                    0.3 * r,
                    &mut x,
                    &mut v,
                    &mut f,
                    &mut ids,
                    parallel,
                );
                for i in 0..n {
                    assert_eq!(v[i][0] as u32 + 1, ids[i], "velocity follows its particle");
                    assert!(x[i].iter().all(|&c| (0.0..edge).contains(&c)));
                }
                let mut got: Vec<(u32, u32)> = list
                    .owners
                    .iter()
                    .copied()
                    .zip(list.partners.iter().copied())
                    .collect();
                let [a, b, c] = list.segments.clone();
                assert_eq!(
                    (a.start, a.end, b.end, c.end),
                    (0, b.start, c.start, list.pairs())
                );
                for (k, &(i, j)) in got.iter().enumerate() {
                    assert!(i < j);
                    let half = |p: u32| (p as usize) >= list.split;
                    let expect = if k < a.end {
                        (false, false)
                    } else if k < b.end {
                        (true, true)
                    } else {
                        (false, true)
                    };
                    assert_eq!((half(i), half(j)), expect, "pair {k} in the wrong segment");
                }
                got.sort();
                assert_eq!(got, brute(&x, edge, 2.0 * r + 0.3 * r), "n {n} r {r}");
                for k in 0..list.pairs() {
                    let (i, j) = (list.owners[k] as usize, list.partners[k] as usize);
                    let s = list.shift_table[list.shifts[k] as usize];
                    for c in 0..3 {
                        let d = x[i][c] - x[j][c] - s[c];
                        assert_eq!(d, minimum_image(x[i][c] - x[j][c], edge, 0.5 * edge));
                    }
                }
            }
        }
    }

    #[test]
    fn sized_lists_hold_exactly_the_pairs_within_their_own_cutoff() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for &n in &[12usize, 800] {
            let edge = 1.0;
            let mut x: Vec<[f64; 3]> = (0..n)
                .map(|_| [rng.random(), rng.random(), rng.random()])
                .collect();
            let mut radii: Vec<f64> = (0..n).map(|_| 0.005 + 0.03 * rng.random::<f64>()).collect();
            let id_radius: Vec<f64> = radii.clone();
            let mut v = vec![[0.0; 3]; n];
            let mut f = v.clone();
            let mut ids: Vec<u32> = (1..=n as u32).collect();
            let (largest, skin) = (0.035, 0.01);
            let mut list = VerletList::default();
            let mut b = Builder::new();
            b.build_sized(
                &mut list, edge, largest, skin, &mut x, &mut v, &mut f, &mut ids, &mut radii, false,
            );
            for i in 0..n {
                assert_eq!(
                    radii[i],
                    id_radius[ids[i] as usize - 1],
                    "radius follows its particle"
                );
            }
            let mut got: Vec<(u32, u32)> = list
                .owners
                .iter()
                .copied()
                .zip(list.partners.iter().copied())
                .collect();
            got.sort();
            let mut want = Vec::new();
            for i in 0..n {
                for j in i + 1..n {
                    let c = radii[i] + radii[j] + skin;
                    if within(&x[i], &x[j], edge, c * c) {
                        want.push((i as u32, j as u32));
                    }
                }
            }
            assert_eq!(got, want, "n {n}");
        }
    }

    #[test]
    fn rebuild_criterion_counts_growth_and_motion() {
        let list = VerletList {
            skin_m: 0.1,
            radius_at_build_m: 1.0,
            ..Default::default()
        };
        assert!(!list.needs_rebuild(0.02, 1.02));
        assert!(list.needs_rebuild(0.0, 1.05));
        assert!(list.needs_rebuild(0.05, 1.0));
        assert!(list.needs_rebuild(0.03, 1.02));
    }
}
