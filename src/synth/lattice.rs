//! Ideal lattices in periodic boxes, and rotated finite clusters cut from them.

use crate::frame::{Frame, SimBox};
use rand::Rng;
use serde::Serialize;

/// Crystal structures with nearest-neighbour distance 1 (spheres of radius 1/2 touching).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Lattice {
    Fcc,
    /// Ideal c/a = sqrt(8/3).
    Hcp,
    Bcc,
    Sc,
}

impl Lattice {
    /// Orthorhombic cell edges and basis, in units of the nearest-neighbour distance.
    fn cell(self) -> ([f64; 3], Vec<[f64; 3]>) {
        match self {
            Lattice::Fcc => {
                let a = 2f64.sqrt();
                (
                    [a; 3],
                    vec![
                        [0.0, 0.0, 0.0],
                        [0.5, 0.5, 0.0],
                        [0.5, 0.0, 0.5],
                        [0.0, 0.5, 0.5],
                    ]
                    .into_iter()
                    .map(|p: [f64; 3]| p.map(|x| x * a))
                    .collect(),
                )
            }
            Lattice::Hcp => {
                let (a, b, c) = (1.0, 3f64.sqrt(), (8.0f64 / 3.0).sqrt());
                (
                    [a, b, c],
                    vec![
                        [0.0, 0.0, 0.0],
                        [a / 2.0, b / 2.0, 0.0],
                        [a / 2.0, b / 6.0, c / 2.0],
                        [0.0, 2.0 * b / 3.0, c / 2.0],
                    ],
                )
            }
            Lattice::Bcc => {
                let a = 2.0 / 3f64.sqrt();
                ([a; 3], vec![[0.0; 3], [a / 2.0; 3]])
            }
            Lattice::Sc => ([1.0; 3], vec![[0.0; 3]]),
        }
    }
}

/// `reps` unit cells along each axis, periodic, shifted by `offset`; radius 1/2.
pub fn lattice(kind: Lattice, reps: [usize; 3], offset: [f64; 3]) -> Frame {
    let (edge, basis) = kind.cell();
    let mut pos = Vec::new();
    for k in 0..reps[2] {
        for j in 0..reps[1] {
            for i in 0..reps[0] {
                for b in &basis {
                    pos.push([
                        b[0] + i as f64 * edge[0] + offset[0],
                        b[1] + j as f64 * edge[1] + offset[1],
                        b[2] + k as f64 * edge[2] + offset[2],
                    ]);
                }
            }
        }
    }
    let simbox = SimBox::new(
        [0.0; 3],
        [0, 1, 2].map(|a| edge[a] * reps[a] as f64),
        [true; 3],
    );
    let n = pos.len();
    let mut f = Frame::new(simbox, pos, vec![0.5; n]);
    f.source = format!("{kind:?} lattice {}x{}x{}", reps[0], reps[1], reps[2]);
    f
}

/// A uniformly random rotation matrix (Shoemake's quaternion method).
pub fn random_rotation(rng: &mut impl Rng) -> [[f64; 3]; 3] {
    let (u1, u2, u3): (f64, f64, f64) = (rng.random(), rng.random(), rng.random());
    let tau = std::f64::consts::TAU;
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    let (w, x, y, z) = (
        a * (tau * u2).sin(),
        a * (tau * u2).cos(),
        b * (tau * u3).sin(),
        b * (tau * u3).cos(),
    );
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - z * w),
            2.0 * (x * z + y * w),
        ],
        [
            2.0 * (x * y + z * w),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - x * w),
        ],
        [
            2.0 * (x * z - y * w),
            2.0 * (y * z + x * w),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

fn rotate(m: &[[f64; 3]; 3], p: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|r| m[r][0] * p[0] + m[r][1] * p[1] + m[r][2] * p[2])
}

/// A finite cluster in a large non-periodic box: one lattice site (first particle) and every
/// site within `radius` of it, rotated by `rotation` and moved by `offset`.
pub fn cluster(kind: Lattice, radius: f64, rotation: &[[f64; 3]; 3], offset: [f64; 3]) -> Frame {
    let big = lattice(kind, [8, 8, 8], [0.0; 3]);
    let l = big.simbox.lengths();
    // The site nearest the middle of the block, so the shell is complete.
    let mid = l.map(|x| x / 2.0);
    let dist = |p: &[f64; 3], q: &[f64; 3]| {
        ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
    };
    let centre = *big
        .positions
        .iter()
        .min_by(|a, b| dist(a, &mid).total_cmp(&dist(b, &mid)))
        .unwrap();
    let mut rel: Vec<[f64; 3]> = big
        .positions
        .iter()
        .filter(|p| dist(p, &centre) <= radius)
        .map(|p| [p[0] - centre[0], p[1] - centre[1], p[2] - centre[2]])
        .collect();
    rel.sort_by(|a, b| dist(a, &[0.0; 3]).total_cmp(&dist(b, &[0.0; 3])));
    placed_cluster(rel, rotation, offset)
}

/// The 13-particle icosahedral cluster: a centre and 12 neighbours at distance 1.
pub fn icosahedron(rotation: &[[f64; 3]; 3], offset: [f64; 3]) -> Frame {
    let g = (1.0 + 5f64.sqrt()) / 2.0;
    let norm = (1.0 + g * g).sqrt();
    let mut rel = vec![[0.0; 3]];
    for s1 in [-1.0, 1.0] {
        for s2 in [-1.0, 1.0] {
            let v = [0.0, s1, s2 * g];
            for k in 0..3 {
                rel.push([
                    v[k % 3] / norm,
                    v[(k + 1) % 3] / norm,
                    v[(k + 2) % 3] / norm,
                ]);
            }
        }
    }
    placed_cluster(rel, rotation, offset)
}

fn placed_cluster(rel: Vec<[f64; 3]>, rotation: &[[f64; 3]; 3], offset: [f64; 3]) -> Frame {
    let half = 20.0;
    let pos: Vec<[f64; 3]> = rel
        .iter()
        .map(|p| {
            let r = rotate(rotation, *p);
            [
                r[0] + offset[0] + half,
                r[1] + offset[1] + half,
                r[2] + offset[2] + half,
            ]
        })
        .collect();
    let n = pos.len();
    let mut f = Frame::new(
        SimBox::new([0.0; 3], [2.0 * half; 3], [false; 3]),
        pos,
        vec![0.5; n],
    );
    f.source = "cluster".into();
    f
}
