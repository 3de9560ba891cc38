//! The radical (Laguerre, power) Voronoi tessellation of spheres, cell by cell.
//!
//! The cell of sphere i (centre x_i, radius r_i) is the set of points p with
//! |p − x_i|² − r_i² ≤ |p − x_j|² − r_j² for every other sphere j (Gellatly & Finney,
//! J. Non-Cryst. Solids 50, 313 (1982); docs/reference.md §9). The face shared with j lies in
//! the plane perpendicular to x_ij at distance h_ij = (d² + r_i² − r_j²)/(2d) from x_i
//! (d = |x_ij|). For equal radii h = d/2: the ordinary Voronoi tessellation. The cells tile space,
//! so in a periodic box their volumes sum to the box volume.
//!
//! Each cell starts as the region the box allows — along a periodic axis the slab between the
//! planes of the particle's own images (h = L/2 for any radius), along a non-periodic axis the
//! box faces (walls) — and is cut by the plane of each candidate in increasing distance. A
//! candidate at distance d has h ≥ (d² + r_i² − r_max²)/(2d), which grows with d; once that
//! bound exceeds the distance ρ of the cell's farthest vertex, no farther candidate can cut the
//! cell, so the candidates are taken within ρ + √(ρ² + r_max² − r_i²) and no farther. The cell
//! is kept in dual form, each vertex as the triangle of the three planes meeting there (see
//! [`CellBuilder`]), so a cut drops the vertices beyond the plane and adds one vertex per edge of
//! the cap's boundary. Vertices within `eps` of a plane count as on it (lattices put four or more
//! cells' planes through one vertex), and a plane that has no vertex beyond `eps` leaves the cell
//! as it is, so degenerate lattices give exact face counts.
//!
//! Volume V = Σ_faces h_f A_f / 3 (the pyramids on the faces from the centre, divergence
//! theorem), A_f = |Σ_k (v_k × v_{k+1}) · n_f| / 2 over the face's vertices in order.

use crate::frame::SimBox;
use crate::neighbours::{Neighbours, PointGrid};
use crate::simd::Kernel;
use rayon::prelude::*;

/// What is on the other side of a face.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FaceKind {
    /// Another particle or a periodic image (a point index of the neighbour layer).
    Neighbour(u32),
    /// The particle's own periodic image along an axis (a cell as wide as the box).
    OwnImage,
    /// A non-periodic face of the box: the cell is clipped by it.
    Wall,
    /// The provisional bounding cube of a tilted box; never left on a finished cell.
    Bound,
}

/// A convex polyhedron around the origin (the particle's centre), clipped plane by plane, kept
/// in its dual form (Ray, Sokolov, Lefebvre & Lévy, "Meshless Voronoi on the GPU", ACM Trans.
/// Graph. 37 (2018)): a list of planes `n · x ≤ h`, and each vertex as the triangle of the three
/// planes meeting there, ordered anticlockwise seen from outside. Cutting by a new plane P drops
/// the vertices beyond it; the edges of the dropped triangles that no other dropped triangle
/// shares are the boundary of the cap, and each boundary edge (i → j) gets the new vertex
/// (i, j, P), where the edge along planes i and j from the dropped vertex meets P. No polygon is ever rewritten and a plane
/// that cuts nothing costs one pass over the vertex coordinates, which are stored by axis so
/// that pass vectorises.
///
/// Holds its scratch space, so one builder per thread serves every cell without allocating.
pub struct CellBuilder {
    normal: Vec<[f64; 3]>,
    offset: Vec<f64>,
    kind: Vec<FaceKind>,
    /// Vertex coordinates by axis, and the planes of each vertex.
    vx: Vec<f64>,
    vy: Vec<f64>,
    vz: Vec<f64>,
    /// |v|² of each vertex.
    vr2: Vec<f64>,
    tri: Vec<[u16; 3]>,
    /// Bit k: vertex k lies beyond the cutting plane.
    beyond: Vec<u64>,
    /// Squared distance of the farthest vertex.
    reach2: f64,
    /// Directed edges (i << 16 | j) of the triangles a cut removes, with the removed vertex of
    /// each (cells of more than 64 planes); the removed vertices in increasing order; the cap's
    /// boundary edges (i, j) with their removed vertex; the vertices the cut adds.
    cap: Vec<(u32, u32)>,
    holes: Vec<u32>,
    bound: Vec<(u16, u16, u32)>,
    fresh: Vec<([f64; 3], f64, [u16; 3])>,
    /// Per plane: its vertices, as (next plane, previous plane, vertex) around it (measuring
    /// cells of more than 64 planes).
    around: Vec<(u16, u16, u32)>,
    first: Vec<u32>,
    fill: Vec<u32>,
    /// Bit j of row i: the cap holds the edge i → j (rows clear between cuts).
    edge_bits: [u64; 64],
    /// Measuring cells of at most 64 planes: the vertex holding each directed edge (i → j),
    /// and per plane twice the vector area.
    owner: Box<[[u8; 64]; 64]>,
    twice: [[f64; 3]; 64],
    /// Whether the AVX2 build of the vertex test runs (same bits as the portable one).
    avx2: bool,
}

#[inline]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline]
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline]
fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

impl Default for CellBuilder {
    fn default() -> Self {
        CellBuilder {
            normal: Vec::new(),
            offset: Vec::new(),
            kind: Vec::new(),
            vx: Vec::new(),
            vy: Vec::new(),
            vz: Vec::new(),
            vr2: Vec::new(),
            tri: Vec::new(),
            beyond: Vec::new(),
            reach2: 0.0,
            cap: Vec::new(),
            holes: Vec::new(),
            bound: Vec::new(),
            fresh: Vec::new(),
            around: Vec::new(),
            first: Vec::new(),
            fill: Vec::new(),
            edge_bits: [0; 64],
            owner: Box::new([[0; 64]; 64]),
            twice: [[0.0; 3]; 64],
            avx2: Kernel::best().uses_avx2(),
        }
    }
}

#[inline]
fn edge_key(i: u16, j: u16) -> u32 {
    (i as u32) << 16 | j as u32
}

/// One face of a finished cell.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaceInfo {
    pub kind: FaceKind,
    /// Area (file length units²).
    pub area: f64,
    /// Outward unit normal.
    pub normal: [f64; 3],
}

impl CellBuilder {
    /// Resets the cell to the box `[lo, hi]` (coordinates relative to the centre), each face of
    /// the given kind, ordered −x, +x, −y, +y, −z, +z.
    #[inline(always)]
    pub fn reset_cuboid(&mut self, lo: [f64; 3], hi: [f64; 3], kinds: [FaceKind; 6]) {
        const NORMALS: [[f64; 3]; 6] = [
            [-1.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, -1.0],
            [0.0, 0.0, 1.0],
        ];
        // Vertex k is at (lo or hi by bit 0, bit 1, bit 2 of k), on planes x, y, z = bit + 0,
        // 2, 4, ordered anticlockwise seen from outside: det(n_x, n_y, n_z) > 0, else two swap.
        const TRI: [[u16; 3]; 8] = {
            let mut t = [[0u16; 3]; 8];
            let mut k = 0;
            while k < 8 {
                let s = [k as u16 & 1, (k as u16 >> 1) & 1, (k as u16 >> 2) & 1];
                let (x, y, z) = (s[0], 2 + s[1], 4 + s[2]);
                t[k] = if (s[0] + s[1] + s[2]) % 2 == 1 {
                    [x, y, z]
                } else {
                    [x, z, y]
                };
                k += 1;
            }
            t
        };
        self.normal.clear();
        self.normal.extend_from_slice(&NORMALS);
        self.offset.clear();
        self.offset
            .extend_from_slice(&[-lo[0], hi[0], -lo[1], hi[1], -lo[2], hi[2]]);
        self.kind.clear();
        self.kind.extend_from_slice(&kinds);
        self.tri.clear();
        self.tri.extend_from_slice(&TRI);
        let pick = |a: usize, k: usize| if k >> a & 1 == 0 { lo[a] } else { hi[a] };
        let (vx, vy, vz) = (
            std::array::from_fn::<f64, 8, _>(|k| pick(0, k)),
            std::array::from_fn::<f64, 8, _>(|k| pick(1, k)),
            std::array::from_fn::<f64, 8, _>(|k| pick(2, k)),
        );
        let vr2: [f64; 8] = std::array::from_fn(|k| vx[k] * vx[k] + vy[k] * vy[k] + vz[k] * vz[k]);
        self.vx.clear();
        self.vx.extend_from_slice(&vx);
        self.vy.clear();
        self.vy.extend_from_slice(&vy);
        self.vz.clear();
        self.vz.extend_from_slice(&vz);
        self.vr2.clear();
        self.vr2.extend_from_slice(&vr2);
        self.reach2 = vr2.iter().copied().fold(0.0, f64::max);
    }

    /// Squared distance of the farthest vertex from the centre.
    pub fn reach2(&self) -> f64 {
        self.reach2
    }

    /// Distance of the farthest vertex from the centre.
    pub fn reach(&self) -> f64 {
        self.reach2.sqrt()
    }

    pub fn is_empty(&self) -> bool {
        self.tri.is_empty()
    }

    /// Cuts the cell by the half-space `x · n ≤ h` (`n` a unit vector); the new face is of kind
    /// `kind`. Vertices within `eps` of the plane count as on it and stay, so a plane that has
    /// no vertex beyond `eps` leaves the cell as it is. Returns whether anything was cut off.
    #[inline(always)]
    pub fn cut(&mut self, n: [f64; 3], h: f64, kind: FaceKind, eps: f64) -> bool {
        if self.tri.is_empty() || (h > 0.0 && h * h > self.reach2) {
            return false;
        }
        if self.normal.len() >= u16::MAX as usize {
            // (65 535 planes cannot happen for a cell of a sphere packing.)
            return false;
        }
        let (any, mut reach2) = self.mark_beyond(n, h, eps);
        if !any {
            return false;
        }
        let p = self.normal.len() as u16;
        self.normal.push(n);
        self.offset.push(h);
        self.kind.push(kind);
        // The edges of the dropped triangles are the cap; its boundary, the edges whose reverse
        // is not in the cap, gets one new vertex each. With at most 64 planes a bit matrix of the
        // cap's edges answers "is the reverse in the cap" in one lookup per edge; otherwise the
        // cap is listed and searched.
        let small = self.normal.len() <= 64;
        let touched = self.mark_cap(small);
        self.cap_boundary(small);
        let mut rows = touched;
        while rows != 0 {
            self.edge_bits[rows.trailing_zeros() as usize] = 0;
            rows &= rows - 1;
        }
        // The new vertices, in one loop without branches (so the divisions overlap), before any
        // dropped vertex is written over.
        self.fresh.clear();
        for &(i, j, k) in &self.bound {
            let x = self.slide(i, j, self.vertex(k), n, h);
            let r2 = x[0] * x[0] + x[1] * x[1] + x[2] * x[2];
            reach2 = reach2.max(r2);
            self.fresh.push((x, r2, [i, j, p]));
        }
        self.place_fresh();
        self.reach2 = reach2;
        true
    }

    /// The edges of the triangles `beyond` marks (the cap), into `edge_bits` (≤ 64 planes) or
    /// `cap`; returns the planes whose rows of `edge_bits` it set.
    #[inline(always)]
    fn mark_cap(&mut self, small: bool) -> u64 {
        self.cap.clear();
        // The planes of the dropped vertices (rows of `edge_bits` to clear afterwards).
        let mut touched = 0u64;
        for (w, &word) in self.beyond.iter().enumerate() {
            let mut bits = word;
            while bits != 0 {
                let k = 64 * w + bits.trailing_zeros() as usize;
                bits &= bits - 1;
                let t = self.tri[k];
                if small {
                    touched |= 1u64 << t[0] | 1u64 << t[1] | 1u64 << t[2];
                    self.edge_bits[t[0] as usize] |= 1u64 << t[1];
                    self.edge_bits[t[1] as usize] |= 1u64 << t[2];
                    self.edge_bits[t[2] as usize] |= 1u64 << t[0];
                } else {
                    let k = k as u32;
                    self.cap.extend_from_slice(&[
                        (edge_key(t[0], t[1]), k),
                        (edge_key(t[1], t[2]), k),
                        (edge_key(t[2], t[0]), k),
                    ]);
                }
            }
        }
        touched
    }

    /// The cap's boundary into `bound` and its dropped vertices into `holes`.
    #[inline(always)]
    fn cap_boundary(&mut self, small: bool) {
        // The boundary edges (i, j) with their dropped vertex k, stored branch-free (every cap
        // edge is written, the shared ones are not kept), and the dropped vertices as holes.
        self.holes.clear();
        self.bound.clear();
        for w in 0..self.beyond.len() {
            let mut bits = self.beyond[w];
            while bits != 0 {
                let k = 64 * w + bits.trailing_zeros() as usize;
                bits &= bits - 1;
                self.holes.push(k as u32);
                let t = self.tri[k];
                for r in 0..3 {
                    let (i, j) = (t[r], t[(r + 1) % 3]);
                    let shared = if small {
                        self.edge_bits[j as usize] >> i & 1 == 1
                    } else {
                        let twin = edge_key(j, i);
                        self.cap.iter().any(|c| c.0 == twin)
                    };
                    let len = self.bound.len();
                    self.bound.push((i, j, k as u32));
                    self.bound.truncate(len + !shared as usize);
                }
            }
        }
    }

    /// The new vertices of `fresh` written into the holes and appended (see the comment inside).
    #[inline(always)]
    fn place_fresh(&mut self) {
        // The new vertices fill the holes, lowest first, and the rest are appended; holes left
        // over go from the highest down, each taken by the last vertex (then never a hole).
        let placed = self.holes.len().min(self.fresh.len());
        for s in 0..placed {
            let k = self.holes[s] as usize;
            let (x, r2, t) = self.fresh[s];
            self.vx[k] = x[0];
            self.vy[k] = x[1];
            self.vz[k] = x[2];
            self.vr2[k] = r2;
            self.tri[k] = t;
        }
        for &(x, r2, t) in &self.fresh[placed..] {
            self.vx.push(x[0]);
            self.vy.push(x[1]);
            self.vz.push(x[2]);
            self.vr2.push(r2);
            self.tri.push(t);
        }
        for s in (placed..self.holes.len()).rev() {
            let k = self.holes[s] as usize;
            self.vx.swap_remove(k);
            self.vy.swap_remove(k);
            self.vz.swap_remove(k);
            self.vr2.swap_remove(k);
            self.tri.swap_remove(k);
        }
    }

    /// Marks in `beyond` the vertices farther than `eps` beyond the plane n · x = h; returns
    /// whether there is one and the largest |v|² of the others.
    #[inline(always)]
    fn mark_beyond(&mut self, n: [f64; 3], h: f64, eps: f64) -> (bool, f64) {
        let m = self.tri.len();
        self.beyond.clear();
        self.beyond.resize(m.div_ceil(64), 0);
        let v = Vertices {
            x: &self.vx[..m],
            y: &self.vy[..m],
            z: &self.vz[..m],
            r2: &self.vr2[..m],
        };
        let plane = (n, h, eps);
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is set only where the CPU runs AVX2.
            return unsafe { mark_beyond_avx2(v, &mut self.beyond, plane) };
        }
        mark_beyond_portable(v, &mut self.beyond, plane)
    }

    /// The point where the edge along planes i and j from the dropped vertex `v` meets the
    /// plane n · x = h: x = v + t e with e = n_i × n_j and t = (h − n · v)/(n · e). One cross
    /// product, and exact on the edge whatever the angle between the planes.
    #[inline(always)]
    fn slide(&self, i: u16, j: u16, v: [f64; 3], n: [f64; 3], h: f64) -> [f64; 3] {
        let e = cross(self.normal[i as usize], self.normal[j as usize]);
        let t = (h - dot(n, v)) / dot(n, e);
        [v[0] + t * e[0], v[1] + t * e[1], v[2] + t * e[2]]
    }

    /// Gathers, per plane, its vertices with their neighbours around it: the vertex (a, b, c)
    /// lies on face a between the edges to faces b and c, and the next vertex of face a
    /// anticlockwise is the one whose triangle holds the edge (a → c).
    fn gather_faces(&mut self) {
        let planes = self.normal.len();
        self.first.clear();
        self.first.resize(planes + 1, 0);
        for t in &self.tri {
            for &a in t {
                self.first[a as usize + 1] += 1;
            }
        }
        for a in 0..planes {
            self.first[a + 1] += self.first[a];
        }
        self.around.clear();
        self.around.resize(self.first[planes] as usize, (0, 0, 0));
        self.fill.clear();
        self.fill.extend_from_slice(&self.first[..planes]);
        for (v, t) in self.tri.iter().enumerate() {
            for r in 0..3 {
                let (a, b, c) = (t[r], t[(r + 1) % 3], t[(r + 2) % 3]);
                let slot = &mut self.fill[a as usize];
                self.around[*slot as usize] = (c, b, v as u32);
                *slot += 1;
            }
        }
    }

    fn vertex(&self, v: u32) -> [f64; 3] {
        let v = v as usize;
        [self.vx[v], self.vy[v], self.vz[v]]
    }

    /// Volume, surface area, face count and whether a wall clipped the cell, with each face's
    /// kind, area and normal pushed to `faces` when given. A face's area is
    /// |Σ_k (v_k × v_{k+1}) · n| / 2 over its vertices in order around it; the volume is
    /// Σ_faces h A / 3 (the pyramids from the centre, h signed, so a centre outside its own cell
    /// is fine). A plane whose vertices enclose no area (all on one point or one line, at a
    /// degenerate vertex) is no face.
    #[inline(always)]
    pub fn measure(&mut self, faces: Option<&mut Vec<FaceInfo>>) -> CellMeasure {
        if self.normal.len() <= 64 {
            self.measure_by_edges(faces)
        } else {
            self.measure_by_rings(faces)
        }
    }

    /// [`CellBuilder::measure`] for cells of at most 64 planes, one pass over the vertices.
    /// Vertex v holds the directed edges (x → y) of the dual; the one holding (y → x) is the
    /// vertex w after v anticlockwise around face y, so v × w is the term of edge v → w in
    /// face y's sum, and each face gets each of its edges once. No branch: a plane with only
    /// two vertices (a degenerate vertex) gets v × w + w × v, exactly zero, so no face.
    #[inline(always)]
    fn measure_by_edges(&mut self, faces: Option<&mut Vec<FaceInfo>>) -> CellMeasure {
        let planes = self.normal.len();
        debug_assert!(planes <= 64 && self.tri.len() <= 256);
        self.twice[..planes].fill([0.0; 3]);
        for (v, t) in self.tri.iter().enumerate() {
            let v = v as u8;
            self.owner[t[0] as usize][t[1] as usize] = v;
            self.owner[t[1] as usize][t[2] as usize] = v;
            self.owner[t[2] as usize][t[0] as usize] = v;
        }
        for (v, t) in self.tri.iter().enumerate() {
            let pv = [self.vx[v], self.vy[v], self.vz[v]];
            for r in 0..3 {
                let (x, y) = (t[r] as usize, t[(r + 1) % 3] as usize);
                let w = self.owner[y][x] as usize;
                let c = cross(pv, [self.vx[w], self.vy[w], self.vz[w]]);
                let sum = &mut self.twice[y];
                sum[0] += c[0];
                sum[1] += c[1];
                sum[2] += c[2];
            }
        }
        let mut m = CellMeasure::default();
        let mut faces = faces;
        for a in 0..planes {
            let twice = self.twice[a];
            self.add_face(&mut m, a, twice, faces.as_deref_mut());
        }
        m
    }

    /// Adds face `a`, of twice the vector area `twice`, to `m` (and `faces`); no face when its
    /// area is zero.
    #[inline(always)]
    fn add_face(
        &self,
        m: &mut CellMeasure,
        a: usize,
        twice: [f64; 3],
        faces: Option<&mut Vec<FaceInfo>>,
    ) {
        let n = self.normal[a];
        let face_area = dot(twice, n).abs() / 2.0;
        if face_area == 0.0 {
            return;
        }
        m.area += face_area;
        m.volume += self.offset[a] * face_area / 3.0;
        m.faces += 1;
        m.wall |= self.kind[a] == FaceKind::Wall;
        if let Some(out) = faces {
            out.push(FaceInfo {
                kind: self.kind[a],
                area: face_area,
                normal: n,
            });
        }
    }

    /// [`CellBuilder::measure`] for any number of planes: each face's vertices in order around
    /// it, from the vertices gathered per plane.
    fn measure_by_rings(&mut self, faces: Option<&mut Vec<FaceInfo>>) -> CellMeasure {
        self.gather_faces();
        let mut m = CellMeasure::default();
        let mut faces = faces;
        for a in 0..self.normal.len() {
            let run = self.first[a] as usize..self.first[a + 1] as usize;
            if run.len() < 3 {
                continue;
            }
            let ring = &self.around[run];
            let mut twice = [0.0; 3];
            for &(next, _, v) in ring {
                // The vertex after v around face a is the one whose previous plane is `next`.
                let w = ring.iter().find(|e| e.1 == next).map_or(v, |e| e.2);
                let c = cross(self.vertex(v), self.vertex(w));
                (0..3).for_each(|k| twice[k] += c[k]);
            }
            self.add_face(&mut m, a, twice, faces.as_deref_mut());
        }
        m
    }
}

/// A cell's vertices, by axis, with |v|² (the same length each).
#[derive(Clone, Copy)]
struct Vertices<'a> {
    x: &'a [f64],
    y: &'a [f64],
    z: &'a [f64],
    r2: &'a [f64],
}

/// The vertex test of [`CellBuilder::cut`] against the plane `(n, h, eps)`: bit k of `beyond`
/// is set when v_k · n − h > eps; returns whether any is, and max |v_k|² over the others.
fn mark_beyond_portable(
    v: Vertices,
    beyond: &mut [u64],
    (n, h, eps): ([f64; 3], f64, f64),
) -> (bool, f64) {
    let Vertices {
        x: vx,
        y: vy,
        z: vz,
        r2: vr2,
    } = v;
    let m = vx.len();
    let mut reach2 = 0.0f64;
    let mut any = 0u64;
    for (w, word) in beyond.iter_mut().enumerate() {
        let (lo, hi) = (64 * w, (64 * w + 64).min(m));
        let mut bits = 0u64;
        for k in lo..hi {
            let out = vx[k] * n[0] + vy[k] * n[1] + vz[k] * n[2] - h > eps;
            bits |= (out as u64) << (k - lo);
            reach2 = reach2.max(if out { 0.0 } else { vr2[k] });
        }
        *word = bits;
        any |= bits;
    }
    (any != 0, reach2)
}

/// [`mark_beyond_portable`] four vertices at a time, the last four masked: the same operations
/// in the same order (no fused multiply-add), so the same bits; the maximum does not depend on
/// the order.
///
/// # Safety
/// The CPU must run AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn mark_beyond_avx2(
    v: Vertices,
    beyond: &mut [u64],
    (n, h, eps): ([f64; 3], f64, f64),
) -> (bool, f64) {
    use std::arch::x86_64::*;
    let Vertices {
        x: vx,
        y: vy,
        z: vz,
        r2: vr2,
    } = v;
    let m = vx.len();
    assert!(vy.len() == m && vz.len() == m && vr2.len() == m && beyond.len() * 64 >= m);
    let (nx, ny, nz) = (
        _mm256_set1_pd(n[0]),
        _mm256_set1_pd(n[1]),
        _mm256_set1_pd(n[2]),
    );
    let (hv, ev) = (_mm256_set1_pd(h), _mm256_set1_pd(eps));
    let iota = _mm256_set_epi64x(3, 2, 1, 0);
    let mut far = _mm256_setzero_pd();
    let mut any = 0u64;
    for (w, word) in beyond.iter_mut().enumerate() {
        let (lo, hi) = (64 * w, (64 * w + 64).min(m));
        let mut bits = 0u64;
        let mut k = lo;
        while k < hi {
            // The lanes past the last vertex are neither loaded (they read as 0.0, so they
            // add nothing to the maximum) nor marked.
            let valid = _mm256_cmpgt_epi64(_mm256_set1_epi64x((hi - k) as i64), iota);
            // SAFETY: lane l is read only when k + l < hi <= m, the length of every array
            // (asserted above).
            let (x, y, z, r2) = unsafe {
                (
                    _mm256_maskload_pd(vx.as_ptr().add(k), valid),
                    _mm256_maskload_pd(vy.as_ptr().add(k), valid),
                    _mm256_maskload_pd(vz.as_ptr().add(k), valid),
                    _mm256_maskload_pd(vr2.as_ptr().add(k), valid),
                )
            };
            let s = _mm256_add_pd(
                _mm256_add_pd(_mm256_mul_pd(x, nx), _mm256_mul_pd(y, ny)),
                _mm256_mul_pd(z, nz),
            );
            let out = _mm256_and_pd(
                _mm256_cmp_pd::<_CMP_GT_OQ>(_mm256_sub_pd(s, hv), ev),
                _mm256_castsi256_pd(valid),
            );
            bits |= (_mm256_movemask_pd(out) as u64) << (k - lo);
            far = _mm256_max_pd(far, _mm256_andnot_pd(out, r2));
            k += 4;
        }
        *word = bits;
        any |= bits;
    }
    let mut lanes = [0.0f64; 4];
    // SAFETY: `lanes` holds four f64.
    unsafe { _mm256_storeu_pd(lanes.as_mut_ptr(), far) };
    let reach2 = lanes.into_iter().fold(0.0f64, f64::max);
    (any != 0, reach2)
}

impl CellBuilder {
    /// A builder whose vertex test runs in `kernel` (or the best build below it this CPU runs).
    pub fn in_kernel(kernel: Kernel) -> CellBuilder {
        CellBuilder {
            avx2: kernel.uses_avx2(),
            ..CellBuilder::default()
        }
    }
}

/// What [`CellBuilder::measure`] finds of a cell.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CellMeasure {
    /// Volume (file length units³).
    pub volume: f64,
    /// Surface area (file length units²).
    pub area: f64,
    pub faces: u32,
    /// Whether a non-periodic face of the box is one of the faces.
    pub wall: bool,
    /// Distance of the farthest vertex from the particle's centre (file length units).
    pub reach: f64,
}

/// The cell of every particle of a frame, by rank of the neighbour layer.
#[derive(Clone, Debug, Default)]
pub struct Tessellation {
    /// Cell volume (file length units³).
    pub volume: Vec<f64>,
    /// Cell surface area (file length units²).
    pub area: Vec<f64>,
    pub faces: Vec<u32>,
    /// Whether a non-periodic face of the box clipped the cell.
    pub wall: Vec<bool>,
    /// Distance of the cell's farthest vertex from its particle (file length units).
    pub reach: Vec<f64>,
    /// Per rank, `neighbour_offsets[r]..neighbour_offsets[r + 1]` indexes `neighbour_points`
    /// (point indices of the layer) and `neighbour_areas` (face areas): the face-sharing
    /// neighbours, kept when asked for.
    pub neighbour_offsets: Vec<usize>,
    pub neighbour_points: Vec<u32>,
    pub neighbour_areas: Vec<f64>,
}

/// The neighbour layer's margin is too small for some cell: rebuild it with at least this one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NeedsMargin(pub f64);

/// A cell's measure, and its face-sharing neighbours (point index, face area) when kept.
type CellResult = Result<(CellMeasure, Vec<(u32, f64)>), NeedsMargin>;

/// What every cell of a [`Tessellation::compute`] reads.
struct CellJob<'a> {
    nb: &'a Neighbours,
    /// Candidates, weighted by radius² (file length units²).
    grid: PointGrid,
    simbox: &'a SimBox,
    /// The largest radius of the frame, squared (file length units²).
    max_r2: f64,
    eps: f64,
    keep_neighbours: bool,
    avx2: bool,
}

/// One thread's scratch space.
#[derive(Default)]
struct CellWork {
    cell: CellBuilder,
    cand: Vec<u64>,
    faces: Vec<FaceInfo>,
}

impl CellJob<'_> {
    /// [`CellJob::cell`] compiled for AVX2 (the same operations: no fused multiply-add).
    ///
    /// # Safety
    /// The CPU must run AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn cell_avx2(&self, w: &mut CellWork, p: usize, guess: &mut f64) -> CellResult {
        self.cell(w, p, guess)
    }

    /// [`CellJob::cell`] in the build this CPU runs best.
    fn cell_best(&self, w: &mut CellWork, p: usize, guess: &mut f64) -> CellResult {
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is set only where the CPU runs AVX2.
            return unsafe { self.cell_avx2(w, p, guess) };
        }
        self.cell(w, p, guess)
    }

    /// The cell of point `p`, cut by the candidates within a range that starts at `guess`
    /// (file length units) and widens until no farther candidate can cut the cell; `guess`
    /// becomes this cell's range, a little more, for the next cell. The cuts do not depend on
    /// the guess (every candidate within the needed range is used, in distance order, whatever
    /// the guess) except, in the last bits, through the order of candidates whose keys are
    /// equal.
    #[inline(always)]
    fn cell(&self, w: &mut CellWork, p: usize, guess: &mut f64) -> CellResult {
        self.cut_cell(w, p, guess)?;
        w.faces.clear();
        let mut cell = w.cell.measure(self.keep_neighbours.then_some(&mut w.faces));
        cell.reach = w.cell.reach();
        let kept = w
            .faces
            .iter()
            .filter_map(|f| match f.kind {
                FaceKind::Neighbour(q) => Some((q, f.area)),
                _ => None,
            })
            .collect();
        Ok((cell, kept))
    }

    /// Cuts the cell of point `p` by every candidate that can cut it (see [`CellJob::cell`]).
    #[inline(always)]
    fn cut_cell(&self, w: &mut CellWork, p: usize, guess: &mut f64) -> Result<(), NeedsMargin> {
        let nb = self.nb;
        let x = nb.points()[p];
        let ri2 = nb.radius(p).powi(2);
        start_cell(&mut w.cell, self.simbox, x, self.eps);
        let margin = nb.margin();
        let mut done = 0.0f64;
        let mut range = *guess;
        loop {
            if range > margin && !nb.complete_beyond_margin() {
                range = margin;
            }
            w.cand.clear();
            let lo2 = if done == 0.0 { -1.0 } else { done * done };
            self.grid.collect_within(x, range, lo2, &mut w.cand);
            w.cand.sort_unstable();
            for &key in &w.cand {
                let cand = self.grid.point(key as u32 as usize);
                let y = sub(cand.position, x);
                let d2 = dot(y, y);
                if d2 == 0.0 {
                    continue;
                }
                // No farther candidate can cut the cell once h's lower bound
                // (d² + r_i² − r_max²)/(2d), which grows with d, passes its reach. The keys
                // order d² to 2⁻²⁰, so every later candidate is farther than d²(1 − 2⁻¹⁹).
                let d2_later = d2 * (1.0 - 1.0 / 524_288.0);
                let bound2 = d2_later + ri2 - self.max_r2;
                if bound2 > 0.0 && bound2 * bound2 > 4.0 * d2_later * w.cell.reach2() {
                    break;
                }
                let inv = 1.0 / d2.sqrt();
                // h = (d² + r_i² − r_j²)/(2d), the weight being r_j².
                let h = (d2 + ri2 - cand.weight) * (0.5 * inv);
                let kind = FaceKind::Neighbour(cand.index as u32);
                w.cell.cut(y.map(|c| c * inv), h, kind, self.eps);
            }
            let rho = w.cell.reach();
            let need = rho + (rho * rho + self.max_r2 - ri2).max(0.0).sqrt();
            if need <= range || w.cell.is_empty() {
                *guess = need * 1.1;
                break;
            }
            if range >= margin && !nb.complete_beyond_margin() {
                return Err(NeedsMargin(need));
            }
            done = range;
            range = need;
        }
        Ok(())
    }
}

impl Tessellation {
    /// Computes every cell on the layer `nb` of a frame in box `simbox`; `max_radius` is the
    /// largest radius of the frame; `eps` the length below which points count as coincident
    /// (see [`Tessellation::default_eps`]). Keeps the face-sharing neighbours when
    /// `keep_neighbours`. Deterministic: each cell is cut by its candidates in order of
    /// distance (to 2⁻²⁰ of d², then by their place in the candidate grid), whatever the thread.
    pub fn compute(
        nb: &Neighbours,
        simbox: &SimBox,
        max_radius: f64,
        eps: f64,
        keep_neighbours: bool,
    ) -> Result<Tessellation, NeedsMargin> {
        Self::compute_in(nb, simbox, max_radius, eps, keep_neighbours, Kernel::best())
    }

    /// [`Tessellation::compute`] in the given build (tests compare them: same bits).
    fn compute_in(
        nb: &Neighbours,
        simbox: &SimBox,
        max_radius: f64,
        eps: f64,
        keep_neighbours: bool,
        kernel: Kernel,
    ) -> Result<Tessellation, NeedsMargin> {
        let avx2 = kernel.uses_avx2();
        let n = nb.len();
        let mean_diameter =
            2.0 * (0..n).map(|r| nb.radius(nb.point_of_rank(r))).sum::<f64>() / n.max(1) as f64;
        let job = CellJob {
            nb,
            grid: nb
                .point_grid(
                    |q| nb.radius(q).powi(2),
                    // Rows of cells 1.5 diameters wide: fewer rows per query, for a few more
                    // points scanned, is the cheaper side (measured: 1.3 and 1.6 alike).
                    1.5 * mean_diameter.max(f64::MIN_POSITIVE),
                )
                .in_kernel(kernel),
            simbox,
            max_r2: max_radius * max_radius,
            eps,
            keep_neighbours,
            avx2,
        };
        // The range guess starts afresh at each chunk of ranks, whose bounds do not depend on
        // the threads (see [`CellJob::cell`]).
        const CHUNK: usize = 256;
        let chunks: Vec<Vec<CellResult>> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map_init(
                || CellWork {
                    cell: CellBuilder::in_kernel(kernel),
                    ..CellWork::default()
                },
                |w, c| {
                    // A stop request skips the remaining chunks.
                    if crate::cancel::stop_requested() {
                        return Vec::new();
                    }
                    let mut guess = 3.2 * max_radius;
                    (CHUNK * c..(CHUNK * c + CHUNK).min(n))
                        .map(|r| job.cell_best(w, nb.point_of_rank(r), &mut guess))
                        .collect()
                },
            )
            .collect();
        if crate::cancel::stop_requested() {
            // Cells are missing: nothing of this tessellation may be used, and its caller,
            // asked to stop, does not use it.
            return Ok(Tessellation::default());
        }
        let results = chunks.into_iter().flatten();
        let mut t = Tessellation {
            volume: Vec::with_capacity(n),
            area: Vec::with_capacity(n),
            faces: Vec::with_capacity(n),
            wall: Vec::with_capacity(n),
            reach: Vec::with_capacity(n),
            neighbour_offsets: vec![0],
            ..Default::default()
        };
        let mut worst = None;
        for res in results {
            match res {
                Ok((cell, kept)) => {
                    t.volume.push(cell.volume);
                    t.area.push(cell.area);
                    t.faces.push(cell.faces);
                    t.wall.push(cell.wall);
                    t.reach.push(cell.reach);
                    if keep_neighbours {
                        for (q, area) in kept {
                            t.neighbour_points.push(q);
                            t.neighbour_areas.push(area);
                        }
                        t.neighbour_offsets.push(t.neighbour_points.len());
                    }
                }
                Err(NeedsMargin(m)) => worst = Some(worst.map_or(m, |w: f64| w.max(m))),
            }
        }
        match worst {
            Some(m) => Err(NeedsMargin(m)),
            None => Ok(t),
        }
    }

    /// The face-sharing neighbours as a bond list (computed with `keep_neighbours`), leaving out
    /// faces smaller than `min_area` times the cell's surface area, with each bond's face area
    /// (file length units², in the list's order).
    pub fn neighbour_list(&self, min_area: f64) -> (crate::neighbours::NeighbourList, Vec<f64>) {
        let n = self.volume.len();
        let mut offsets = Vec::with_capacity(n + 1);
        offsets.push(0);
        let mut points = Vec::new();
        let mut areas = Vec::new();
        for r in 0..n {
            let (a, b) = (self.neighbour_offsets[r], self.neighbour_offsets[r + 1]);
            let floor = min_area * self.area[r];
            for k in a..b {
                if self.neighbour_areas[k] >= floor {
                    points.push(self.neighbour_points[k]);
                    areas.push(self.neighbour_areas[k]);
                }
            }
            offsets.push(points.len());
        }
        let list = crate::neighbours::NeighbourList {
            offsets,
            points,
            coincident: 0,
        };
        (list, areas)
    }

    /// The length below which two points count as the same in the cell geometry: 10⁻¹¹ of the
    /// mean diameter (far above the rounding of coordinates, far below any real face).
    pub fn default_eps(mean_diameter: f64) -> f64 {
        1e-11 * mean_diameter
    }
}

/// The region the box allows a cell centred on `x`: between the planes of its own images along
/// periodic axes (h = L/2 along an orthogonal axis, |e|/2 along a tilted edge e), within the
/// box faces along the others.
#[inline(always)]
fn start_cell(cell: &mut CellBuilder, b: &SimBox, x: [f64; 3], eps: f64) {
    let l = b.lengths();
    if !b.is_tilted() {
        let mut lo = [0.0; 3];
        let mut hi = [0.0; 3];
        let mut kinds = [FaceKind::Wall; 6];
        for a in 0..3 {
            if b.periodic[a] {
                lo[a] = -l[a] / 2.0;
                hi[a] = l[a] / 2.0;
                kinds[2 * a] = FaceKind::OwnImage;
                kinds[2 * a + 1] = FaceKind::OwnImage;
            } else {
                lo[a] = b.lo[a] - x[a];
                hi[a] = b.hi[a] - x[a];
            }
        }
        cell.reset_cuboid(lo, hi, kinds);
        return;
    }
    // Tilted: a cube bounding everything, then the six planes.
    let e = b.edge_vectors();
    let norm = |v: [f64; 3]| dot(v, v).sqrt();
    let span = norm(e[0]) + norm(e[1]) + norm(e[2]);
    cell.reset_cuboid([-2.0 * span; 3], [2.0 * span; 3], [FaceKind::Bound; 6]);
    for a in 0..3 {
        if b.periodic[a] {
            let len = norm(e[a]);
            let n = e[a].map(|c| c / len);
            cell.cut(n, len / 2.0, FaceKind::OwnImage, eps);
            cell.cut(n.map(|c| -c), len / 2.0, FaceKind::OwnImage, eps);
        } else {
            // The faces spanned by the other two edges, through lo and lo + e_a.
            let (u, v) = (e[(a + 1) % 3], e[(a + 2) % 3]);
            let mut n = cross(u, v);
            let len = norm(n);
            n = n.map(|c| c / len);
            if dot(n, e[a]) < 0.0 {
                n = n.map(|c| -c);
            }
            let rel = sub(x, b.lo);
            let below = dot(rel, n);
            let above = dot(e[a], n) - below;
            cell.cut(n, above, FaceKind::Wall, eps);
            cell.cut(n.map(|c| -c), below, FaceKind::Wall, eps);
        }
    }
}

/// Moment estimate of the shape k of the k-Gamma distribution of cell volumes (Aste & Di Matteo,
/// Phys. Rev. E 77, 021309 (2008)): P(V) ∝ (V − V_min)^(k−1) exp(−k (V − V_min)/(⟨V⟩ − V_min)),
/// whose variance is (⟨V⟩ − V_min)²/k, so k = (⟨V⟩ − V_min)² / Var(V). The volumes are reduced by
/// each particle's diameter cubed, v = V/(2r)³, and v_min = 0.694 is the reduced volume of the
/// regular dodecahedron circumscribing a sphere, the smallest Voronoi cell of equal spheres
/// (Aste's V_min = 0.694 d³). `None` for fewer than two volumes or no spread (sd below 10⁻¹⁰ of
/// the mean).
pub fn k_gamma(reduced_volumes: &[f64]) -> Option<f64> {
    let n = reduced_volumes.len();
    if n < 2 {
        return None;
    }
    let mean = reduced_volumes.iter().sum::<f64>() / n as f64;
    let var = reduced_volumes
        .iter()
        .map(|v| (v - mean).powi(2))
        .sum::<f64>()
        / (n - 1) as f64;
    // No spread (a crystal): k is unbounded, so undefined.
    (var > (1e-10 * mean).powi(2)).then(|| (mean - V_MIN_REDUCED).powi(2) / var)
}

/// The distribution of local φ over a frame's cells, as a histogram, with the k-Gamma fit of
/// their reduced volumes carried over to local φ ([`k_gamma_local_phi_pdf`]).
#[derive(Clone, Debug)]
pub struct LocalPhiDistribution {
    pub bin_width: f64,
    /// Bin centres, over the occupied range only.
    pub centres: Vec<f64>,
    /// Probability density: count / (cells × bin width).
    pub density: Vec<f64>,
    /// The fit's density at each centre: `None` when k is undefined, or when more than
    /// [`K_GAMMA_MAX_BELOW_MIN`] of the cells are smaller than v_min — overlapping spheres
    /// (a compressed packing) have such cells, and the k-Gamma form, which starts at v_min, does
    /// not describe them.
    pub fit: Option<Vec<f64>>,
    pub k: Option<f64>,
    /// Fraction of the cells whose reduced volume is below v_min.
    pub below_v_min: f64,
    pub cells: usize,
}

/// Largest fraction of cells below v_min for which [`LocalPhiDistribution`] draws the fit.
pub const K_GAMMA_MAX_BELOW_MIN: f64 = 0.01;

impl LocalPhiDistribution {
    /// `local_phi` and `reduced` (V/(2r)³) of the same cells.
    pub fn of(local_phi: &[f64], reduced: &[f64], bin_width: f64) -> LocalPhiDistribution {
        let n = local_phi.len();
        let k = k_gamma(reduced);
        let mean_reduced = reduced.iter().sum::<f64>() / n.max(1) as f64;
        let below_v_min =
            reduced.iter().filter(|&&v| v <= V_MIN_REDUCED).count() as f64 / n.max(1) as f64;
        let (lo, hi) = local_phi
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &p| {
                (a.min(p), b.max(p))
            });
        if n == 0 || !(bin_width > 0.0) {
            return LocalPhiDistribution {
                bin_width,
                centres: Vec::new(),
                density: Vec::new(),
                fit: None,
                k,
                below_v_min,
                cells: n,
            };
        }
        let first = (lo / bin_width).floor() as i64;
        let bins = ((hi / bin_width).floor() as i64 - first + 1).max(1) as usize;
        let mut counts = vec![0usize; bins];
        for &p in local_phi {
            let b = ((p / bin_width).floor() as i64 - first).clamp(0, bins as i64 - 1);
            counts[b as usize] += 1;
        }
        let centres: Vec<f64> = (0..bins)
            .map(|b| (first as f64 + b as f64 + 0.5) * bin_width)
            .collect();
        LocalPhiDistribution {
            bin_width,
            density: counts
                .iter()
                .map(|&c| c as f64 / (n as f64 * bin_width))
                .collect(),
            fit: k.filter(|_| below_v_min <= K_GAMMA_MAX_BELOW_MIN).map(|k| {
                centres
                    .iter()
                    .map(|&p| k_gamma_local_phi_pdf(p, k, mean_reduced))
                    .collect()
            }),
            centres,
            k,
            below_v_min,
            cells: n,
        }
    }
}

/// The k-Gamma density of reduced cell volume v = V/(2r)³ (Aste & Di Matteo 2008),
/// f(v) = k^k / Γ(k) · (v − v_min)^(k−1) / (⟨v⟩ − v_min)^k · exp(−k (v − v_min)/(⟨v⟩ − v_min))
/// for v > v_min, carried over to local φ. A sphere of radius r fills (4/3)πr³ = (π/6)(2r)³, so
/// its local φ is φ = (π/6)/v for any size, and p(φ) = f((π/6)/φ) · (π/6)/φ².
pub fn k_gamma_local_phi_pdf(phi: f64, k: f64, mean_reduced: f64) -> f64 {
    if !(phi > 0.0) {
        return 0.0;
    }
    let sixth_pi = std::f64::consts::PI / 6.0;
    let v = sixth_pi / phi;
    let scale = mean_reduced - V_MIN_REDUCED;
    let x = (v - V_MIN_REDUCED) / scale;
    if !(x > 0.0) || !(scale > 0.0) {
        return 0.0;
    }
    let ln_f = k * k.ln() - ln_gamma(k) + (k - 1.0) * x.ln() - k * x - scale.ln();
    ln_f.exp() * sixth_pi / (phi * phi)
}

/// ln Γ(x) for x > 0: Lanczos' approximation with g = 7 and nine coefficients (as in Press et
/// al., Numerical Recipes, and Boost), relative error below 1e-14, and the reflection
/// Γ(x)Γ(1 − x) = π / sin(πx) below 1/2.
pub fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + G + 0.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Aste's V_min in units of d³: the volume of the regular dodecahedron whose inscribed sphere
/// has diameter 1 (0.6938…, [`dodecahedron_reduced_volume`]), rounded as Aste & Di Matteo give it.
pub const V_MIN_REDUCED: f64 = 0.694;

/// The regular dodecahedron of edge a has inradius (a/2)·√((25 + 11√5)/10) and volume
/// (15 + 7√5)/4 · a³; this is that volume for inradius 1/2.
pub fn dodecahedron_reduced_volume() -> f64 {
    let s5 = 5f64.sqrt();
    let a = 2.0 * 0.5 / ((25.0 + 11.0 * s5) / 10.0).sqrt();
    (15.0 + 7.0 * s5) / 4.0 * a.powi(3)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::Frame;

    #[test]
    fn ln_gamma_matches_factorials_and_the_half_integer_values() {
        let mut factorial = 1.0f64;
        for n in 1..=20u32 {
            // Γ(n) = (n − 1)!
            assert!(
                (ln_gamma(n as f64) - factorial.ln()).abs() < 1e-12 * factorial.ln().max(1.0),
                "{n}"
            );
            factorial *= n as f64;
        }
        let sqrt_pi = std::f64::consts::PI.sqrt();
        assert!((ln_gamma(0.5) - sqrt_pi.ln()).abs() < 1e-13);
        assert!((ln_gamma(1.5) - (sqrt_pi / 2.0).ln()).abs() < 1e-13);
        assert!((ln_gamma(0.25) - 3.625_609_908_221_908_3f64.ln()).abs() < 1e-13);
    }

    /// Quadrature of the local-φ density over (0, (π/6)/v_min): total 1, and the mean of
    /// v = (π/6)/φ under it is the ⟨v⟩ it was fitted with (the k-Gamma's first moment).
    #[test]
    fn the_k_gamma_density_of_local_phi_is_normalised_and_keeps_the_mean_volume() {
        let top = std::f64::consts::PI / 6.0 / V_MIN_REDUCED;
        for (k, mean) in [(3.0, 0.95), (12.0, 1.2), (25.0, 1.05), (1.5, 2.0)] {
            let n = 400_000;
            let h = top / n as f64;
            let (mut total, mut first) = (0.0, 0.0);
            for i in 0..n {
                let phi = (i as f64 + 0.5) * h;
                let p = k_gamma_local_phi_pdf(phi, k, mean) * h;
                total += p;
                first += p * std::f64::consts::PI / 6.0 / phi;
            }
            assert!((total - 1.0).abs() < 1e-5, "k {k}: ∫p = {total}");
            assert!(
                (first - mean).abs() < 1e-4 * mean,
                "k {k}: ⟨v⟩ {first} vs {mean}"
            );
        }
    }

    #[test]
    fn the_histogram_is_a_density_over_the_occupied_bins() {
        let phis = [0.601, 0.605, 0.612, 0.655];
        let reduced: Vec<f64> = phis
            .iter()
            .map(|p| std::f64::consts::PI / 6.0 / p)
            .collect();
        let d = LocalPhiDistribution::of(&phis, &reduced, 0.01);
        assert_eq!(d.cells, 4);
        assert_eq!(d.centres.len(), 6, "0.60 … 0.65: {:?}", d.centres);
        assert!((d.centres[0] - 0.605).abs() < 1e-12);
        assert!((d.density.iter().sum::<f64>() * 0.01 - 1.0).abs() < 1e-12);
        assert_eq!(d.density[0], 2.0 / (4.0 * 0.01));
        assert!(d
            .fit
            .as_ref()
            .is_some_and(|f| f.len() == 6 && f.iter().all(|v| v.is_finite())));
    }
    use crate::synth::{cluster, lattice, random_rotation, Lattice};
    use rand::SeedableRng;

    fn tessellate(frame: &Frame) -> Tessellation {
        let mut margin = 2.0 * frame.mean_diameter();
        loop {
            let nb = Neighbours::build(frame, margin).unwrap();
            match Tessellation::compute(
                &nb,
                &frame.simbox,
                frame.max_radius(),
                Tessellation::default_eps(frame.mean_diameter()),
                false,
            ) {
                Ok(t) => return t,
                Err(NeedsMargin(m)) => margin = (m * 1.01).min(2.0 * margin),
            }
        }
    }

    #[test]
    fn a_cube_cut_in_half_keeps_half_its_volume() {
        let mut c = CellBuilder::default();
        c.reset_cuboid([-1.0; 3], [1.0; 3], [FaceKind::Wall; 6]);
        let m = c.measure(None);
        assert!((m.volume - 8.0).abs() < 1e-14);
        assert!((m.area - 24.0).abs() < 1e-14);
        assert_eq!(m.faces, 6);
        let s = 0.5f64.sqrt();
        // A plane through the centre, diagonal: half the cube.
        assert!(c.cut([s, s, 0.0], 0.0, FaceKind::Neighbour(0), 1e-12));
        let m = c.measure(None);
        let (v, a) = (m.volume, m.area);
        assert!((v - 4.0).abs() < 1e-13, "{v}");
        assert_eq!(m.faces, 5);
        // 3 full-ish faces: 2 squares halved (triangles 2 each), the new 2√2 × 2 rectangle...
        let expect = 2.0 * 2.0 + 2.0 * 2.0 + 2.0 * 2.0 + 2.0 * 8f64.sqrt();
        assert!((a - expect).abs() < 1e-12, "{a} vs {expect}");
        // A plane through a vertex only touches it: nothing is cut.
        let t = 1.0 / 3f64.sqrt();
        assert!(!c.cut([-t, -t, -t], 3f64.sqrt(), FaceKind::Neighbour(1), 1e-12));
    }

    /// A cube cut by `count` planes tangent to the unit sphere, in directions spread by a fixed
    /// pseudo-random sequence, in the given order.
    fn tangent_cell(count: usize, reversed: bool) -> CellBuilder {
        let mut c = CellBuilder::default();
        c.reset_cuboid([-3.0; 3], [3.0; 3], [FaceKind::Wall; 6]);
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        let mut order: Vec<usize> = (0..count).collect();
        if reversed {
            order.reverse();
        }
        for k in order {
            // Fibonacci sphere: evenly spread unit vectors.
            let z = 1.0 - 2.0 * (k as f64 + 0.5) / count as f64;
            let rho = (1.0 - z * z).sqrt();
            let a = golden * k as f64;
            c.cut(
                [rho * a.cos(), rho * a.sin(), z],
                1.0,
                FaceKind::Neighbour(k as u32),
                1e-12,
            );
        }
        c
    }

    /// Both ways of measuring agree, over and under 64 planes (where the cut also switches
    /// from the bit matrix to a listed cap), the order of the cuts does not matter, and the
    /// faces close: Σ A_f n_f = 0.
    #[test]
    fn cells_of_many_planes_measure_alike_in_any_order() {
        for count in [20, 58, 150] {
            let mut a = tangent_cell(count, false);
            let mut b = tangent_cell(count, true);
            let mut faces = Vec::new();
            let ma = a.measure(Some(&mut faces));
            let rings = a.measure_by_rings(None);
            let mb = b.measure(None);
            assert_eq!(ma.faces as usize, count, "{count}: every plane is a face");
            assert_eq!(mb.faces, ma.faces);
            assert_eq!(rings.faces, ma.faces);
            for (x, y) in [
                (ma.volume, rings.volume),
                (ma.volume, mb.volume),
                (ma.area, rings.area),
                (ma.area, mb.area),
            ] {
                assert!((x - y).abs() < 1e-12 * x, "{count}: {x} vs {y}");
            }
            // Circumscribed about the unit sphere: more volume and area than it has.
            assert!(ma.volume > 4.0 / 3.0 * std::f64::consts::PI);
            assert!(ma.area > 4.0 * std::f64::consts::PI);
            // Pyramids of height 1 on every face: V = A / 3 exactly.
            assert!((ma.volume - ma.area / 3.0).abs() < 1e-12 * ma.volume);
            let mut closure = [0.0f64; 3];
            for f in &faces {
                (0..3).for_each(|k| closure[k] += f.area * f.normal[k]);
            }
            assert!(
                closure.iter().all(|c| c.abs() < 1e-12 * ma.area),
                "{closure:?}"
            );
        }
    }

    #[test]
    fn a_corner_cut_removes_a_tetrahedron() {
        let mut c = CellBuilder::default();
        c.reset_cuboid([0.0; 3], [1.0; 3], [FaceKind::Wall; 6]);
        let t = 1.0 / 3f64.sqrt();
        // x + y + z ≤ 2.5 cuts the corner (1,1,1): a tetrahedron of legs 0.5.
        assert!(c.cut([t, t, t], 2.5 * t, FaceKind::Neighbour(0), 1e-12));
        let m = c.measure(None);
        let v = m.volume;
        assert!((v - (1.0 - 0.125 / 6.0)).abs() < 1e-14, "{v}");
        assert_eq!(m.faces, 7);
    }

    #[test]
    fn the_dodecahedron_constant_is_aste_vmin() {
        assert!((dodecahedron_reduced_volume() - V_MIN_REDUCED).abs() < 5e-4);
    }

    fn check_lattice(kind: Lattice, reps: [usize; 3], volume: f64, faces: u32) {
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        use rand::Rng;
        let off = [
            rng.random::<f64>(),
            rng.random::<f64>(),
            rng.random::<f64>(),
        ];
        let f = lattice(kind, reps, off);
        let t = tessellate(&f);
        for r in 0..f.len() {
            assert!(
                (t.volume[r] - volume).abs() < 1e-11 * volume,
                "{kind:?} rank {r}: volume {} vs {volume}",
                t.volume[r]
            );
            assert_eq!(t.faces[r], faces, "{kind:?} rank {r}");
        }
        let sum: f64 = t.volume.iter().sum();
        assert!((sum - f.simbox.volume()).abs() < 1e-10 * f.simbox.volume());
        // Rotated and moved: a cluster in a walled box, whose centre particle has its full shell.
        for _ in 0..3 {
            let rot = random_rotation(&mut rng);
            let c = cluster(kind, 2.6, &rot, [rng.random::<f64>() * 3.0; 3]);
            let t = tessellate(&c);
            let nb = Neighbours::build(&c, 1.0).unwrap();
            let r = nb.rank_of_particle(0);
            assert!(
                (t.volume[r] - volume).abs() < 1e-11 * volume,
                "{kind:?} rotated: {} vs {volume}",
                t.volume[r]
            );
            assert_eq!(t.faces[r], faces, "{kind:?} rotated");
            assert!(!t.wall[r]);
            let sum: f64 = t.volume.iter().sum();
            assert!((sum - c.simbox.volume()).abs() < 1e-10 * c.simbox.volume());
        }
    }

    #[test]
    fn periodic_lattices_give_the_exact_cells() {
        // Nearest-neighbour distance 1: FCC cube edge √2 (cell a³/4), BCC 2/√3 (a³/2), SC 1.
        check_lattice(Lattice::Fcc, [3, 3, 3], 2f64.sqrt().powi(3) / 4.0, 12);
        check_lattice(
            Lattice::Bcc,
            [3, 3, 3],
            (2.0 / 3f64.sqrt()).powi(3) / 2.0,
            14,
        );
        check_lattice(Lattice::Sc, [4, 4, 4], 1.0, 6);
        check_lattice(Lattice::Hcp, [4, 3, 3], 1.0 / 2f64.sqrt(), 12);
    }

    /// Every build (portable, AVX2) gives the same cells bit for bit, polydisperse, in a
    /// periodic and a walled box.
    #[test]
    fn every_kernel_build_gives_the_same_bits() {
        for periodic in [[true; 3], [false, true, false]] {
            let b = SimBox::new([0.0; 3], [6.0, 5.0, 7.0], periodic);
            let mut f = crate::synth::ideal_gas(400, b, 0.2, 5);
            f.radii = (0..f.len())
                .map(|i| 0.1 + 0.07 * (i % 5) as f64)
                .collect::<Vec<_>>()
                .into();
            let nb = Neighbours::build(&f, 3.0).unwrap();
            let eps = Tessellation::default_eps(f.mean_diameter());
            let run = |k| Tessellation::compute_in(&nb, &f.simbox, f.max_radius(), eps, true, k);
            let base = run(Kernel::Portable).unwrap();
            for k in Kernel::available() {
                let t = run(k).unwrap();
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&t.volume), bits(&base.volume), "{k:?}");
                assert_eq!(bits(&t.area), bits(&base.area), "{k:?}");
                assert_eq!(t.faces, base.faces, "{k:?}");
                assert_eq!(t.neighbour_points, base.neighbour_points, "{k:?}");
                assert_eq!(
                    bits(&t.neighbour_areas),
                    bits(&base.neighbour_areas),
                    "{k:?}"
                );
            }
        }
    }

    #[test]
    fn ideal_gas_cells_tile_periodic_and_walled_boxes() {
        for periodic in [[true; 3], [false; 3], [true, false, true]] {
            let b = SimBox::new([0.0; 3], [6.0, 5.0, 7.0], periodic);
            let mut f = crate::synth::ideal_gas(300, b, 0.2, 3);
            // Polydisperse: radii 0.1 .. 0.4 in a fixed pattern.
            let radii: Vec<f64> = (0..f.len()).map(|i| 0.1 + 0.1 * (i % 4) as f64).collect();
            f.radii = radii.into();
            let t = tessellate(&f);
            let sum: f64 = t.volume.iter().sum();
            assert!(
                (sum - f.simbox.volume()).abs() < 1e-10 * f.simbox.volume(),
                "{periodic:?}: {sum}"
            );
            assert_eq!(t.wall.iter().any(|&w| w), !periodic.iter().all(|&p| p));
        }
    }
}
