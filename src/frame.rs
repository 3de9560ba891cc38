//! A snapshot of a sphere packing: the box and the particles in it.
//!
//! Every analysis reads a [`Frame`]; the readers in [`crate::io`] produce them and the
//! synthetic builders in [`crate::synth`] make them for tests.

use crate::buffer::Buffer;
use serde::Serialize;
use std::fmt;

/// A simulation box, per axis periodic or not: orthogonal `[lo, hi)`, or a LAMMPS triclinic
/// (tilted) parallelepiped.
///
/// LAMMPS "Howto triclinic": the cell is spanned from the origin `lo` by the edge vectors
/// `a = (lx, 0, 0)`, `b = (xy, ly, 0)`, `c = (xz, yz, lz)` with `lx = hi_x − lo_x` etc. and the
/// tilt factors `(xy, xz, yz)`; an orthogonal box has zero tilt. A point is
/// `x = lo + s_a a + s_b b + s_c c` with fractional coordinates `s ∈ [0, 1)³`, and its periodic
/// images are shifted by integer combinations of `a`, `b`, `c`. The volume is `lx·ly·lz` for
/// any tilt.
///
/// Lengths are in the units of the file (SI metres for LIGGGHTS `units si`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SimBox {
    pub lo: [f64; 3],
    /// `lo + (lx, ly, lz)`: for a tilted box the upper bounds of the *untilted* box (LAMMPS'
    /// xhi, yhi, zhi), not of its bounding box.
    pub hi: [f64; 3],
    /// `true` for an axis written `pp` in the dump (periodic); `false` for `ff fs fm ss sm mm`.
    pub periodic: [bool; 3],
    /// Tilt factors `(xy, xz, yz)` in file length units; all zero for an orthogonal box.
    pub tilt: [f64; 3],
    /// The LAMMPS flags of the non-periodic axes as the file wrote them (`ff`, `fm`, `ss`, …;
    /// all walls are alike to the analysis, but a user reads back the flags they wrote).
    #[serde(skip)]
    pub wall_flags: [[u8; 2]; 3],
}

impl SimBox {
    pub fn new(lo: [f64; 3], hi: [f64; 3], periodic: [bool; 3]) -> Self {
        SimBox {
            lo,
            hi,
            periodic,
            tilt: [0.0; 3],
            wall_flags: [*b"ff"; 3],
        }
    }

    /// The same box with the file's boundary flags (`pp` axes periodic, any other a wall
    /// written as given).
    pub fn with_boundary(mut self, flags: [[u8; 2]; 3]) -> Self {
        self.periodic = flags.map(|f| &f == b"pp");
        self.wall_flags = flags.map(|f| if &f == b"pp" { *b"ff" } else { f });
        self
    }

    /// The same box with tilt factors `(xy, xz, yz)`.
    pub fn with_tilt(mut self, tilt: [f64; 3]) -> Self {
        self.tilt = tilt;
        self
    }

    /// A cube `[0, edge)^3`, periodic on every axis.
    pub fn periodic_cube(edge: f64) -> Self {
        SimBox::new([0.0; 3], [edge; 3], [true; 3])
    }

    /// `(lx, ly, lz)`: the lengths of the untilted box.
    pub fn lengths(&self) -> [f64; 3] {
        [0, 1, 2].map(|a| self.hi[a] - self.lo[a])
    }

    pub fn volume(&self) -> f64 {
        self.lengths().iter().product()
    }

    pub fn fully_periodic(&self) -> bool {
        self.periodic.iter().all(|&p| p)
    }

    pub fn is_tilted(&self) -> bool {
        self.tilt.iter().any(|&t| t != 0.0)
    }

    /// The same periodic cell with its tilt factors reduced to |xy|, |xz| ≤ lx/2 and
    /// |yz| ≤ ly/2 (LAMMPS' flip rule, `fix deform` "flip yes"): the edges b − k·a and
    /// c − m·b − j·a span the same lattice of images, so every periodic analysis is unchanged,
    /// but a shear of many strain units (xy = 4 lx, as `fix deform` writes with flips off) no
    /// longer needs images far along the tilted edges. `None` when the tilt is already reduced
    /// or an axis is not periodic (a tilted box with walls is refused by the reader).
    pub fn reduced(&self) -> Option<SimBox> {
        if !self.is_tilted() || !self.periodic.iter().all(|&p| p) {
            return None;
        }
        let [lx, ly, _] = self.lengths();
        let [mut xy, mut xz, mut yz] = self.tilt;
        // c − m·b first: it moves xz by m·xy; then c − j·a, then b − k·a.
        let m = (yz / ly).round();
        yz -= m * ly;
        xz -= m * xy;
        xz -= (xz / lx).round() * lx;
        xy -= (xy / lx).round() * lx;
        let tilt = [xy, xz, yz];
        (tilt != self.tilt).then(|| SimBox {
            tilt,
            ..self.clone()
        })
    }

    /// The edge vectors `a`, `b`, `c` (rows).
    pub fn edge_vectors(&self) -> [[f64; 3]; 3] {
        let [lx, ly, lz] = self.lengths();
        let [xy, xz, yz] = self.tilt;
        [[lx, 0.0, 0.0], [xy, ly, 0.0], [xz, yz, lz]]
    }

    /// Fractional coordinates `s` of `p`: `p = lo + s_a a + s_b b + s_c c` (the inverse of the
    /// upper-triangular cell matrix, solved from z down).
    pub fn to_fractional(&self, p: [f64; 3]) -> [f64; 3] {
        let [lx, ly, lz] = self.lengths();
        let [xy, xz, yz] = self.tilt;
        let d = [p[0] - self.lo[0], p[1] - self.lo[1], p[2] - self.lo[2]];
        let sc = d[2] / lz;
        let sb = (d[1] - yz * sc) / ly;
        let sa = (d[0] - xy * sb - xz * sc) / lx;
        [sa, sb, sc]
    }

    /// The point with fractional coordinates `s` (see [`SimBox::to_fractional`]).
    pub fn from_fractional(&self, s: [f64; 3]) -> [f64; 3] {
        let [lx, ly, lz] = self.lengths();
        let [xy, xz, yz] = self.tilt;
        [
            self.lo[0] + s[0] * lx + s[1] * xy + s[2] * xz,
            self.lo[1] + s[1] * ly + s[2] * yz,
            self.lo[2] + s[2] * lz,
        ]
    }

    /// Distance between the two faces of the cell that a periodic shift along edge `axis`
    /// crosses (`V / |other two edges' cross product|`): a point within `r` of the cell has
    /// fractional coordinate `s_axis` within `r / spacing` of `[0, 1]`. Equal to the edge length
    /// for an orthogonal box.
    pub fn face_spacing(&self, axis: usize) -> f64 {
        let e = self.edge_vectors();
        let (u, v) = match axis {
            0 => (e[1], e[2]),
            1 => (e[2], e[0]),
            _ => (e[0], e[1]),
        };
        let c = [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ];
        self.volume() / (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt()
    }

    /// Maps a position into the primary cell along periodic axes; other axes are left alone.
    ///
    /// Dumps hold coordinates slightly outside the box between neighbour rebuilds, and
    /// unwrapped (`xu`) coordinates anywhere, so every reader wraps. A tilted box wraps in
    /// fractional coordinates.
    pub fn wrap(&self, mut p: [f64; 3]) -> [f64; 3] {
        if self.is_tilted() {
            let mut s = self.to_fractional(p);
            for a in 0..3 {
                if self.periodic[a] {
                    s[a] = s[a].rem_euclid(1.0);
                    if s[a] >= 1.0 {
                        s[a] = 0.0;
                    }
                }
            }
            return self.from_fractional(s);
        }
        for a in 0..3 {
            // Inside already (nearly every atom of a dump): kept bit for bit, and the slow
            // floating-point remainder is skipped.
            if self.periodic[a] && !(p[a] >= self.lo[a] && p[a] < self.hi[a]) {
                let l = self.hi[a] - self.lo[a];
                let mut x = self.lo[a] + (p[a] - self.lo[a]).rem_euclid(l);
                // rem_euclid can round up to exactly l for tiny negative offsets.
                if x >= self.hi[a] {
                    x = self.lo[a];
                }
                p[a] = x;
            }
        }
        p
    }

    /// Minimum-image separation vector `b - a` of an orthogonal box (periodic axes folded into
    /// `[-L/2, L/2]`); for a tilted box, folded in fractional coordinates, which is the
    /// shortest image only within the cell's inscribed sphere (the analyses use explicit images
    /// instead).
    pub fn minimum_image(&self, a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
        if self.is_tilted() {
            let sa = self.to_fractional(a);
            let sb = self.to_fractional(b);
            let mut ds = [0, 1, 2].map(|k| sb[k] - sa[k]);
            for k in 0..3 {
                if self.periodic[k] {
                    ds[k] -= ds[k].round();
                }
            }
            let e = self.edge_vectors();
            return [0, 1, 2].map(|c| ds[0] * e[0][c] + ds[1] * e[1][c] + ds[2] * e[2][c]);
        }
        let l = self.lengths();
        let mut d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        for k in 0..3 {
            if self.periodic[k] {
                d[k] -= l[k] * (d[k] / l[k]).round();
            }
        }
        d
    }

    /// The boundary flags as LAMMPS writes them, e.g. `pp pp ff`.
    pub fn flags_string(&self) -> String {
        (0..3)
            .map(|a| {
                if self.periodic[a] {
                    "pp".to_string()
                } else {
                    String::from_utf8_lossy(&self.wall_flags[a]).into_owned()
                }
            })
            .collect::<Vec<_>>()
            .join(" ")
    }
}

/// One snapshot: particles with id, optional type, position and radius, in file order.
#[derive(Clone, Debug)]
pub struct Frame {
    /// The file the frame came from (or a description for synthetic frames).
    pub source: String,
    /// The frame's index within its file, counting from 0.
    pub index_in_file: usize,
    pub timestep: u64,
    pub simbox: SimBox,
    pub ids: Vec<u64>,
    pub types: Option<Vec<i64>>,
    /// Centres, wrapped into the box along periodic axes (file length units). Owned, or
    /// borrowed from a NumPy array by the Python package.
    pub positions: Buffer<[f64; 3]>,
    /// Radii (file length units), all > 0.
    pub radii: Buffer<f64>,
    /// The 1-based line of the first particle's row in a text file, the others following in
    /// file order (particle k on line `first_row_line + k`), so that a message about one
    /// particle can point at it; `None` for binary files and arrays.
    pub first_row_line: Option<usize>,
}

impl Frame {
    /// A frame with ids 1..=N and no types, positions wrapped into the box.
    pub fn new(simbox: SimBox, positions: Vec<[f64; 3]>, radii: Vec<f64>) -> Self {
        let positions = positions
            .into_iter()
            .map(|p| simbox.wrap(p))
            .collect::<Buffer<_>>();
        let n = positions.len() as u64;
        Frame {
            source: "synthetic".into(),
            index_in_file: 0,
            timestep: 0,
            simbox,
            ids: (1..=n).collect(),
            types: None,
            positions,
            radii: radii.into(),
            first_row_line: None,
        }
    }

    /// The frame in its reduced cell ([`SimBox::reduced`]), positions wrapped into it, or
    /// `None` when the cell is reduced already. Rows keep their file order.
    pub fn with_reduced_cell(&self) -> Option<Frame> {
        let simbox = self.simbox.reduced()?;
        let positions = self.positions.iter().map(|&p| simbox.wrap(p)).collect();
        Some(Frame {
            source: self.source.clone(),
            index_in_file: self.index_in_file,
            timestep: self.timestep,
            simbox,
            ids: self.ids.clone(),
            types: self.types.clone(),
            positions,
            radii: self.radii.clone(),
            first_row_line: self.first_row_line,
        })
    }

    pub fn len(&self) -> usize {
        self.positions.len()
    }

    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Mean diameter `d = 2 <r>`: the length unit of every `…_over_d` output and of `…d` lengths.
    pub fn mean_diameter(&self) -> f64 {
        2.0 * self.radii.iter().sum::<f64>() / self.radii.len() as f64
    }

    /// The largest radius over the smallest.
    pub fn radius_spread(&self) -> f64 {
        let (lo, hi) = self
            .radii
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(lo, hi), &r| {
                (lo.min(r), hi.max(r))
            });
        hi / lo
    }

    /// Whether the radii span more than [`SEVERAL_SIZES`]: the contact peaks of the size pairs
    /// then lie at different r, so that g(r)'s first minimum can fall between two of them, and
    /// a bond cutoff in mean diameters misses the largest spheres' shells.
    pub fn has_several_sizes(&self) -> bool {
        self.radius_spread() > SEVERAL_SIZES
    }

    pub fn max_radius(&self) -> f64 {
        self.radii.iter().cloned().fold(0.0, f64::max)
    }

    /// Number density `rho = N / V` (per file length unit cubed).
    pub fn number_density(&self) -> f64 {
        self.len() as f64 / self.simbox.volume()
    }

    /// Nominal volume fraction `phi = sum(4/3 pi r^3) / V`.
    ///
    /// Overlapping spheres count their lens volumes twice, so for compressed packings this
    /// exceeds the truly filled fraction (docs/reference.md §2).
    pub fn phi_nominal(&self) -> f64 {
        let vs: f64 =
            self.radii.iter().map(|r| r * r * r).sum::<f64>() * 4.0 / 3.0 * std::f64::consts::PI;
        vs / self.simbox.volume()
    }
}

/// Radii spread wider than this (largest over smallest) make a frame one of several sizes
/// ([`Frame::has_several_sizes`]).
pub const SEVERAL_SIZES: f64 = 1.05;

/// A length as a user gives it: in file units, or in mean diameters of the frame (`1.2d`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum Length {
    /// File length units (metres for LIGGGHTS `units si`).
    Absolute(f64),
    /// Multiples of the frame's mean diameter.
    Diameters(f64),
}

impl Length {
    /// The length in file units for a frame of mean diameter `d`.
    pub fn resolve(self, d: f64) -> f64 {
        match self {
            Length::Absolute(v) => v,
            Length::Diameters(v) => v * d,
        }
    }
}

impl fmt::Display for Length {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Length::Absolute(v) => write!(f, "{v}"),
            Length::Diameters(v) => write!(f, "{v}d"),
        }
    }
}

impl Length {
    /// A number in file units, or in mean diameters with a `d` suffix, of any sign (a
    /// coordinate); `None` when it is not a number.
    pub fn parse_any(s: &str) -> Option<Length> {
        let t = s.trim();
        let (num, diam) = match t.strip_suffix('d') {
            Some(n) => (n, true),
            None => (t, false),
        };
        let v: f64 = num.trim().parse().ok()?;
        Some(if diam {
            Length::Diameters(v)
        } else {
            Length::Absolute(v)
        })
    }

    fn value(self) -> f64 {
        match self {
            Length::Absolute(v) | Length::Diameters(v) => v,
        }
    }
}

impl std::str::FromStr for Length {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let l = Length::parse_any(s).ok_or_else(|| {
            format!("'{s}' is not a length: expected a number in file units (e.g. 4.8e-5) or in mean diameters (e.g. 1.2d)")
        })?;
        let v = l.value();
        if !(v > 0.0 && v.is_finite()) {
            return Err(format!("length '{s}' must be positive and finite"));
        }
        Ok(l)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_puts_points_in_box_and_handles_round_up() {
        let b = SimBox::new([0.0; 3], [1.0, 2.0, 3.0], [true, true, false]);
        let p = b.wrap([1.25, -0.5, 7.0]);
        assert!((p[0] - 0.25).abs() < 1e-15 && (p[1] - 1.5).abs() < 1e-15 && p[2] == 7.0);
        let q = b.wrap([-1e-18, 0.0, 0.0]);
        assert!(q[0] >= 0.0 && q[0] < 1.0);
    }

    #[test]
    fn minimum_image_folds_periodic_axes_only() {
        let b = SimBox::new([0.0; 3], [1.0; 3], [true, false, true]);
        let d = b.minimum_image([0.05, 0.05, 0.05], [0.95, 0.95, 0.5]);
        assert!((d[0] + 0.1).abs() < 1e-12);
        assert!((d[1] - 0.9).abs() < 1e-12);
        assert!((d[2] - 0.45).abs() < 1e-12);
    }

    #[test]
    fn fractional_coordinates_round_trip_and_wrap_by_edge_vectors() {
        let b =
            SimBox::new([1.0, -2.0, 0.5], [5.0, 2.0, 3.5], [true; 3]).with_tilt([1.5, -0.7, 0.9]);
        let p = [2.3, 0.4, 1.9];
        let s = b.to_fractional(p);
        let q = b.from_fractional(s);
        for k in 0..3 {
            assert!((p[k] - q[k]).abs() < 1e-13);
        }
        // A shift by b + c - a is a period: it wraps back onto the same point.
        let e = b.edge_vectors();
        let shifted = [0, 1, 2].map(|k| p[k] + e[1][k] + e[2][k] - e[0][k]);
        let w = b.wrap(shifted);
        let wp = b.wrap(p);
        for k in 0..3 {
            assert!((w[k] - wp[k]).abs() < 1e-12, "{w:?} {wp:?}");
        }
        assert!(b.to_fractional(w).iter().all(|&x| (0.0..1.0).contains(&x)));
        // Face spacings: lz for c (a and b lie in the xy plane), and V/|a x b| in general.
        assert!((b.face_spacing(2) - 3.0).abs() < 1e-12);
        let orth = SimBox::new([0.0; 3], [2.0, 3.0, 4.0], [true; 3]);
        assert_eq!([0, 1, 2].map(|a| orth.face_spacing(a)), [2.0, 3.0, 4.0]);
    }

    #[test]
    fn phi_of_one_sphere() {
        let f = Frame::new(SimBox::periodic_cube(2.0), vec![[1.0; 3]], vec![0.5]);
        let expect = 4.0 / 3.0 * std::f64::consts::PI * 0.125 / 8.0;
        assert!((f.phi_nominal() - expect).abs() < 1e-15);
        assert_eq!(f.mean_diameter(), 1.0);
    }

    #[test]
    fn lengths_parse_in_both_units() {
        assert_eq!("1.2d".parse::<Length>().unwrap(), Length::Diameters(1.2));
        assert_eq!("4e-5".parse::<Length>().unwrap(), Length::Absolute(4e-5));
        assert_eq!(Length::Diameters(3.0).resolve(2.0), 6.0);
        assert!("-1d".parse::<Length>().is_err());
        assert!("x".parse::<Length>().is_err());
    }
}
