//! A snapshot of a sphere packing: the box and the particles in it.
//!
//! Every analysis reads a [`Frame`]; the readers in [`crate::io`] produce them and the
//! synthetic builders in [`crate::synth`] make them for tests.

use serde::Serialize;

/// An orthogonal simulation box `[lo, hi)` per axis, each axis periodic or not.
///
/// Lengths are in the units of the file (SI metres for LIGGGHTS `units si`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SimBox {
    pub lo: [f64; 3],
    pub hi: [f64; 3],
    /// `true` for an axis written `pp` in the dump (periodic); `false` for `ff fs fm ss sm mm`.
    pub periodic: [bool; 3],
}

impl SimBox {
    pub fn new(lo: [f64; 3], hi: [f64; 3], periodic: [bool; 3]) -> Self {
        SimBox { lo, hi, periodic }
    }

    /// A cube `[0, edge)^3`, periodic on every axis.
    pub fn periodic_cube(edge: f64) -> Self {
        SimBox::new([0.0; 3], [edge; 3], [true; 3])
    }

    pub fn lengths(&self) -> [f64; 3] {
        [0, 1, 2].map(|a| self.hi[a] - self.lo[a])
    }

    pub fn volume(&self) -> f64 {
        self.lengths().iter().product()
    }

    pub fn fully_periodic(&self) -> bool {
        self.periodic.iter().all(|&p| p)
    }

    /// Maps a position into the primary cell along periodic axes; other axes are left alone.
    ///
    /// Dumps hold coordinates slightly outside the box between neighbour rebuilds, and
    /// unwrapped (`xu`) coordinates anywhere, so every reader wraps.
    pub fn wrap(&self, mut p: [f64; 3]) -> [f64; 3] {
        for a in 0..3 {
            if self.periodic[a] {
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

    /// Minimum-image separation vector `b - a` (periodic axes folded into `[-L/2, L/2]`).
    pub fn minimum_image(&self, a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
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
        self.periodic
            .iter()
            .map(|&p| if p { "pp" } else { "ff" })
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
    /// Centres, wrapped into the box along periodic axes (file length units).
    pub positions: Vec<[f64; 3]>,
    /// Radii (file length units), all > 0.
    pub radii: Vec<f64>,
}

impl Frame {
    /// A frame with ids 1..=N and no types, positions wrapped into the box.
    pub fn new(simbox: SimBox, positions: Vec<[f64; 3]>, radii: Vec<f64>) -> Self {
        let positions = positions
            .into_iter()
            .map(|p| simbox.wrap(p))
            .collect::<Vec<_>>();
        let n = positions.len() as u64;
        Frame {
            source: "synthetic".into(),
            index_in_file: 0,
            timestep: 0,
            simbox,
            ids: (1..=n).collect(),
            types: None,
            positions,
            radii,
        }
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
    /// exceeds the truly filled fraction (NOTES.md §2).
    pub fn phi_nominal(&self) -> f64 {
        let vs: f64 =
            self.radii.iter().map(|r| r * r * r).sum::<f64>() * 4.0 / 3.0 * std::f64::consts::PI;
        vs / self.simbox.volume()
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
    fn phi_of_one_sphere() {
        let f = Frame::new(SimBox::periodic_cube(2.0), vec![[1.0; 3]], vec![0.5]);
        let expect = 4.0 / 3.0 * std::f64::consts::PI * 0.125 / 8.0;
        assert!((f.phi_nominal() - expect).abs() < 1e-15);
        assert_eq!(f.mean_diameter(), 1.0);
    }
}
