//! Contact fabric: how the contacts of a packing are oriented.
//!
//! The definitions are those of LAMMPS `compute fabric` (its manual page, after Ouadfel &
//! Rothenburg, Mech. Mater. 33, 201 (2001)), so that a granpack number and a LAMMPS number of
//! the same packing compare one to one. Over the N_c contacts, with n the unit vector along the
//! branch x_i − x_j and ℓ = |x_i − x_j|:
//! - the fabric φ = (1/N_c) Σ n⊗n (trace 1; I/3 when the normals are isotropic);
//! - its anisotropy a^c = (15/2)(φ − I/3), LAMMPS' `contact` tensor: the second-order term of the
//!   density of contact normals E(n) = (1 + a^c:nn)/4π;
//! - the branch anisotropy a^ℓ = 15/(2 tr D) (D − (tr D/3) I), D = (1/N_c) Σ n⊗n ℓ/(1 + a^c:nn),
//!   LAMMPS' `branch` tensor: how the mean branch length varies with direction;
//! - with forces, f_n the normal force (positive when it pushes the two apart) and f_t the
//!   tangential force's magnitude: the normal-force anisotropy 15/(2 tr X_n) (X_n − (tr X_n/3) I)
//!   and the tangential one 5/tr X_n (X_t − (tr X_t/3) I), X_n = (1/N_c) Σ n⊗n f_n/(1 + a^c:nn) and
//!   X_t likewise with f_t: LAMMPS' `force/normal` and `force/tangential`, in which the
//!   tangential force enters by its magnitude along n⊗n, as LAMMPS sums it.
//!
//! A scalar anisotropy a = √((2/3) a:a) condenses each: for the axisymmetric a = a diag(1, −½, −½)
//! of Ouadfel & Rothenburg's E(n) = (1 + a P₂(cos θ))/4π it gives back a.
//!
//! Sums run over contact ends: each analysed particle's branches to the particles it touches,
//! so that a contact between two analysed particles counts once per end and N_c is half the
//! ends. Over a whole frame that is LAMMPS' sum over contacts; in a region, a contact with a
//! particle outside counts ½. The ends are summed in fixed blocks of particles, in order, so
//! the result has the same bits at any thread count.

use rayon::prelude::*;
use serde::Serialize;

/// A symmetric 3×3 tensor in LAMMPS' order: xx, yy, zz, xy, xz, yz.
pub type Sym = [f64; 6];

/// What the contacts' orientation is.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Fabric {
    /// N_c: half the contact ends summed (whole contacts over a frame; see the module).
    pub contacts: f64,
    /// φ = ⟨n⊗n⟩.
    pub fabric: Sym,
    /// a^c = (15/2)(φ − I/3), LAMMPS `compute fabric … contact`.
    pub contact_tensor: Sym,
    /// a^ℓ, LAMMPS `compute fabric … branch`.
    pub branch_tensor: Sym,
    /// φ's principal values (descending) and axes.
    pub principal: Principal,
    /// √((2/3) a^c:a^c).
    pub anisotropy: f64,
    /// √((2/3) a^ℓ:a^ℓ).
    pub branch_anisotropy: f64,
    /// With forces: LAMMPS `compute fabric … force/normal` and `force/tangential`.
    pub normal_force_tensor: Option<Sym>,
    pub tangential_force_tensor: Option<Sym>,
    /// The normals' density per solid angle over the isotropic one, E(θ)·4π, in
    /// [`ORIENTATION_BINS`] bins of |n_z| = |cos θ| from 0 (horizontal normals) to 1 (vertical):
    /// bins of equal solid angle, so that an isotropic fabric has 1 in each.
    pub orientation: [f64; ORIENTATION_BINS],
}

/// Bins of the normals' orientation: 18 of |cos θ| (θ from the z axis), 1/18 each.
pub const ORIENTATION_BINS: usize = 18;

/// The bin of a unit normal's |n_z|.
fn orientation_bin(n: [f64; 3]) -> usize {
    ((n[2].abs() * ORIENTATION_BINS as f64) as usize).min(ORIENTATION_BINS - 1)
}

/// What the second-order fabric predicts for [`Fabric::orientation`]'s bin `k`: the mean over
/// the bin (and the azimuth) of 1 + a_c : n⊗n, Ouadfel & Rothenburg's (2001) E(n) =
/// (1 + a_c : n⊗n)/4π. With c = cos θ the azimuthal mean of n⊗n : a is
/// a_zz c² + (a_xx + a_yy)(1 − c²)/2, whose mean of c² over [c₀, c₁] is (c₀² + c₀c₁ + c₁²)/3.
pub fn orientation_of_tensor(a_c: &Sym, k: usize) -> f64 {
    let (c0, c1) = (
        k as f64 / ORIENTATION_BINS as f64,
        (k + 1) as f64 / ORIENTATION_BINS as f64,
    );
    let c2 = (c0 * c0 + c0 * c1 + c1 * c1) / 3.0;
    1.0 + a_c[2] * c2 + 0.5 * (a_c[0] + a_c[1]) * (1.0 - c2)
}

/// One end of a contact, seen from the particle it belongs to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct End {
    /// x_i − x_j, from the partner's centre to this particle's (file length units).
    pub branch: [f64; 3],
    /// The normal force f_n (positive pushing apart) and the tangential force's magnitude f_t,
    /// when the contact's forces are known (file force units).
    pub forces: Option<(f64, f64)>,
}

impl End {
    pub fn geometric(branch: [f64; 3]) -> End {
        End {
            branch,
            forces: None,
        }
    }
}

/// The eigenvalues of a symmetric tensor, largest first, each with its unit axis.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Principal {
    pub values: [f64; 3],
    /// `axes[k]` belongs to `values[k]`; its largest component is positive, so that the same
    /// tensor always gives the same axes.
    pub axes: [[f64; 3]; 3],
}

/// Particles per block of the sums; fixed, so that the sums do not depend on the threads.
const BLOCK: usize = 4096;

/// The fabric of the contact ends `ends(k, visit)` gives for items 0 ≤ k < n (particles, or
/// contacts): it calls `visit(end, count)` for `count` ends alike (1 for one particle's end,
/// 2 for a contact seen from both its particles), and nothing for what is not analysed. It is
/// called twice per item, as a^c weighs the second sums. With no contact every value is NaN;
/// the force tensors are there when every end has its forces.
pub fn fabric(n: usize, ends: impl Fn(usize, &mut dyn FnMut(End, f64)) + Sync) -> Fabric {
    let first = blocked_sum(n, |r, acc: &mut Sums| {
        ends(r, &mut |e, count| {
            acc.count += count;
            acc.forced += if e.forces.is_some() { count } else { 0.0 };
            let n = unit(e.branch);
            add_to(&mut acc.tensors[0], &outer(n), count);
            acc.orientation[orientation_bin(n)] += count;
        })
    });
    let ends_counted = first.count;
    let phi = scaled(&first.tensors[0], 1.0 / ends_counted);
    let a_c = scaled(&deviator(&phi), 15.0 / 2.0);
    let second = blocked_sum(n, |r, acc: &mut Sums| {
        ends(r, &mut |e, count| {
            let nn = outer(unit(e.branch));
            let weight = count / (1.0 + contract(&a_c, &nn));
            add_to(&mut acc.tensors[0], &nn, norm(e.branch) * weight);
            if let Some((f_n, f_t)) = e.forces {
                add_to(&mut acc.tensors[1], &nn, f_n * weight);
                add_to(&mut acc.tensors[2], &nn, f_t * weight);
            }
        })
    });
    let [d, x_n, x_t] = second.tensors.map(|t| scaled(&t, 1.0 / ends_counted));
    let a_l = scaled(&deviator(&d), 15.0 / (2.0 * trace(&d)));
    let forced = first.count > 0.0 && first.forced == first.count;
    Fabric {
        normal_force_tensor: forced.then(|| scaled(&deviator(&x_n), 15.0 / (2.0 * trace(&x_n)))),
        tangential_force_tensor: forced.then(|| scaled(&deviator(&x_t), 5.0 / trace(&x_n))),
        contacts: ends_counted / 2.0,
        fabric: phi,
        contact_tensor: a_c,
        branch_tensor: a_l,
        principal: principal(&phi),
        anisotropy: scalar_anisotropy(&a_c),
        branch_anisotropy: scalar_anisotropy(&a_l),
        orientation: first
            .orientation
            .map(|c| c * ORIENTATION_BINS as f64 / ends_counted),
    }
}

/// What a pass over the ends sums: how many, how many with forces, and up to three tensors.
#[derive(Default)]
struct Sums {
    /// Ends, as counts in f64 (exact below 2^53).
    count: f64,
    forced: f64,
    tensors: [Sym; 3],
    orientation: [f64; ORIENTATION_BINS],
}

/// `visit` over particles 0..n in blocks of [`BLOCK`], in parallel, and the blocks' sums added
/// in block order.
fn blocked_sum(n: usize, visit: impl Fn(usize, &mut Sums) + Sync) -> Sums {
    let blocks: Vec<Sums> = (0..n.div_ceil(BLOCK))
        .into_par_iter()
        .map(|b| {
            let mut acc = Sums::default();
            (b * BLOCK..((b + 1) * BLOCK).min(n)).for_each(|r| visit(r, &mut acc));
            acc
        })
        .collect();
    blocks.iter().fold(Sums::default(), |mut all, b| {
        all.count += b.count;
        all.forced += b.forced;
        for (a, x) in all.orientation.iter_mut().zip(&b.orientation) {
            *a += x;
        }
        for k in 0..3 {
            add_to(&mut all.tensors[k], &b.tensors[k], 1.0);
        }
        all
    })
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// v/|v|.
pub fn unit(v: [f64; 3]) -> [f64; 3] {
    let inv = 1.0 / norm(v);
    [v[0] * inv, v[1] * inv, v[2] * inv]
}

/// n⊗n.
pub fn outer(n: [f64; 3]) -> Sym {
    dyad(n, n)
}

/// a⊗b in the order xx, yy, zz, xy, xz, yz, with xy = a_x b_y (as LAMMPS tallies its virial;
/// the lower triangle of an asymmetric product is left out).
pub fn dyad(a: [f64; 3], b: [f64; 3]) -> Sym {
    [
        a[0] * b[0],
        a[1] * b[1],
        a[2] * b[2],
        a[0] * b[1],
        a[0] * b[2],
        a[1] * b[2],
    ]
}

fn add_to(acc: &mut Sym, t: &Sym, weight: f64) {
    acc.iter_mut().zip(t).for_each(|(a, x)| *a += weight * x);
}

fn scaled(t: &Sym, factor: f64) -> Sym {
    t.map(|x| x * factor)
}

pub fn trace(t: &Sym) -> f64 {
    t[0] + t[1] + t[2]
}

/// t − (tr t/3) I.
pub fn deviator(t: &Sym) -> Sym {
    let m = trace(t) / 3.0;
    [t[0] - m, t[1] - m, t[2] - m, t[3], t[4], t[5]]
}

/// The double contraction t:s of two symmetric tensors (off-diagonal terms twice).
pub fn contract(t: &Sym, s: &Sym) -> f64 {
    t[0] * s[0] + t[1] * s[1] + t[2] * s[2] + 2.0 * (t[3] * s[3] + t[4] * s[4] + t[5] * s[5])
}

/// √((2/3) a:a): a for the axisymmetric a diag(1, −½, −½).
pub fn scalar_anisotropy(a: &Sym) -> f64 {
    (2.0 / 3.0 * contract(a, a)).sqrt()
}

/// The eigenvalues and axes of a symmetric tensor, by cyclic Jacobi rotations (Golub & Van
/// Loan, *Matrix Computations*, §8.5): each rotation zeroes one off-diagonal entry, and the sweeps
/// converge quadratically. Deterministic: a fixed order of rotations and a fixed sign rule.
pub fn principal(t: &Sym) -> Principal {
    let mut a = [[t[0], t[3], t[4]], [t[3], t[1], t[5]], [t[4], t[5], t[2]]];
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let scale: f64 = t.iter().map(|x| x * x).sum();
    for _sweep in 0..32 {
        let off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
        if !(off > 1e-32 * scale) {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            rotate(&mut a, &mut v, p, q);
        }
    }
    let mut order = [0, 1, 2];
    order.sort_by(|&i, &j| a[j][j].total_cmp(&a[i][i]));
    let axis = |k: usize| {
        let mut e = [v[0][k], v[1][k], v[2][k]];
        let big = (0..3)
            .max_by(|&i, &j| e[i].abs().total_cmp(&e[j].abs()))
            .expect("three components");
        if e[big] < 0.0 {
            e = e.map(|x| -x);
        }
        e
    };
    Principal {
        values: order.map(|k| a[k][k]),
        axes: order.map(axis),
    }
}

/// One Jacobi rotation in the (p, q) plane that zeroes a[p][q]: a ← JᵀaJ, v ← vJ, updating
/// only the rows and columns it changes (Press et al., *Numerical Recipes*, §11.1).
fn rotate(a: &mut [[f64; 3]; 3], v: &mut [[f64; 3]; 3], p: usize, q: usize) {
    let apq = a[p][q];
    if apq == 0.0 {
        return;
    }
    let theta = (a[q][q] - a[p][p]) / (2.0 * apq);
    let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
    let c = 1.0 / (t * t + 1.0).sqrt();
    let s = t * c;
    let tau = s / (1.0 + c);
    a[p][p] -= t * apq;
    a[q][q] += t * apq;
    a[p][q] = 0.0;
    a[q][p] = 0.0;
    let r = 3 - p - q;
    let (g, h) = (a[r][p], a[r][q]);
    a[r][p] = g - s * (h + g * tau);
    a[r][q] = h + s * (g - h * tau);
    a[p][r] = a[r][p];
    a[q][r] = a[r][q];
    for row in v.iter_mut() {
        let (g, h) = (row[p], row[q]);
        row[p] = g - s * (h + g * tau);
        row[q] = h + s * (g - h * tau);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Contact ends from a list of branch vectors, all of particle 0.
    fn of(branches: &[[f64; 3]]) -> Fabric {
        fabric(1, |_, visit| {
            branches.iter().for_each(|&b| visit(End::geometric(b), 1.0))
        })
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * (1.0 + b.abs())
    }

    #[test]
    fn an_isotropic_packings_anisotropy_shrinks_as_one_over_the_root_of_its_contacts() {
        // N_c contacts of independent uniform normals, each seen from both ends (n and −n):
        // the deviator D = φ − I/3 has E[D:D] = (nn − I/3):(nn − I/3)/N_c = (2/3)/N_c, so
        // E[a²] = (2/3)(15/2)² E[D:D] = 25/N_c exactly. a²·N_c/25 is a mean of five squared
        // Gaussians (D's five free components) as N_c grows: over 200 seeds its mean has a
        // relative standard error of √(2/5)/√200 = 4.5 %, so ±15 % is 3.3 of them.
        use rand::{Rng, SeedableRng};
        for contacts in [100, 10_000] {
            let mut sum = 0.0;
            for seed in 0..200 {
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
                let mut ends = Vec::with_capacity(2 * contacts);
                for _ in 0..contacts {
                    // Uniform on the sphere (Archimedes): z uniform, azimuth uniform.
                    let z: f64 = rng.random_range(-1.0..1.0);
                    let t: f64 = rng.random_range(0.0..std::f64::consts::TAU);
                    let s = (1.0 - z * z).sqrt();
                    let n = [s * t.cos(), s * t.sin(), z];
                    ends.push(n);
                    ends.push(n.map(|c| -c));
                }
                let f = of(&ends);
                assert_eq!(f.contacts, contacts as f64);
                sum += f.anisotropy * f.anisotropy;
                let mean = f.orientation.iter().sum::<f64>() / ORIENTATION_BINS as f64;
                assert!(close(mean, 1.0), "{mean}");
            }
            let scaled = sum / 200.0 * contacts as f64 / 25.0;
            assert!(
                (scaled - 1.0).abs() < 0.15,
                "N_c = {contacts}: ⟨a²⟩ N_c / 25 = {scaled}"
            );
        }
    }

    #[test]
    fn a_column_of_contacts_has_the_uniaxial_tensors() {
        // Contacts along z only: φ = diag(0, 0, 1), a^c = (15/2) diag(−1/3, −1/3, 2/3); then
        // 1 + a^c:nn = 6, D = diag(0, 0, ℓ/6), tr D/3 = ℓ/18 and a^ℓ = (5/2) diag(−1, −1, 2).
        let f = of(&[[0.0, 0.0, 1.1], [0.0, 0.0, -1.1]]);
        assert_eq!(f.contacts, 1.0);
        assert_eq!(f.fabric, [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
        let expect_c = [-2.5, -2.5, 5.0, 0.0, 0.0, 0.0];
        let expect_l = [-2.5, -2.5, 5.0, 0.0, 0.0, 0.0];
        for k in 0..6 {
            assert!(close(f.contact_tensor[k], expect_c[k]), "{f:?}");
            assert!(close(f.branch_tensor[k], expect_l[k]), "{f:?}");
        }
        assert!(close(f.anisotropy, 5.0));
        assert_eq!(f.principal.values[0], 1.0);
        assert_eq!(f.principal.axes[0], [0.0, 0.0, 1.0]);
        // Every normal vertical: all of them in the last of 18 equal solid angles.
        let mut all_up = [0.0; ORIENTATION_BINS];
        all_up[ORIENTATION_BINS - 1] = 18.0;
        assert_eq!(f.orientation, all_up);
    }

    #[test]
    fn the_orientation_density_is_per_solid_angle_and_the_fabric_predicts_it() {
        // A cubic lattice: 4 of 6 ends horizontal (first bin), 2 vertical (last bin).
        let f = of(&[
            [1.0, 0.0, 0.0],
            [-1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
        ]);
        assert_eq!((f.orientation[0], f.orientation[17]), (12.0, 6.0));
        assert_eq!(f.orientation[1..17].iter().sum::<f64>(), 0.0);
        // No anisotropy predicts the isotropic 1 in every bin; a vertical column's a_c, bin by
        // bin, 1 + a_zz⟨c²⟩ + (a_xx + a_yy)(1 − ⟨c²⟩)/2.
        assert!((0..ORIENTATION_BINS).all(|k| close(orientation_of_tensor(&[0.0; 6], k), 1.0)));
        let a = [-2.5, -2.5, 5.0, 0.0, 0.0, 0.0];
        let mean: f64 = (0..ORIENTATION_BINS)
            .map(|k| orientation_of_tensor(&a, k))
            .sum::<f64>()
            / ORIENTATION_BINS as f64;
        // Over the sphere the prediction integrates to the isotropic 1, as a density must.
        assert!(close(mean, 1.0), "{mean}");
    }

    #[test]
    fn a_simple_cubic_lattice_is_isotropic_and_longer_bonds_show_in_the_branch_tensor() {
        // Six neighbours along ±x, ±y, ±z: φ = I/3, no anisotropy. With the z bonds 1.2 and the
        // others 1: D = diag(1, 1, 1.2)/3, so a^ℓ = 15/(2 · 3.2/3) (D − (3.2/9) I).
        let cube = |lz: f64| {
            of(&[
                [1.0, 0.0, 0.0],
                [-1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, -1.0, 0.0],
                [0.0, 0.0, lz],
                [0.0, 0.0, -lz],
            ])
        };
        let iso = cube(1.0);
        assert_eq!(iso.contacts, 3.0);
        for k in 0..6 {
            assert!(close(
                iso.fabric[k],
                [1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0, 0.0, 0.0, 0.0][k]
            ));
            assert!(close(iso.contact_tensor[k], 0.0));
            assert!(close(iso.branch_tensor[k], 0.0));
        }
        let long = cube(1.2);
        let (t, m) = (3.2 / 3.0, 3.2 / 9.0);
        let k = 15.0 / (2.0 * t);
        let expect = [
            k * (1.0 / 3.0 - m),
            k * (1.0 / 3.0 - m),
            k * (1.2 / 3.0 - m),
        ];
        for i in 0..3 {
            assert!(close(long.branch_tensor[i], expect[i]), "{long:?}");
        }
    }

    #[test]
    fn the_fabric_does_not_depend_on_the_branch_sign_or_length_and_sums_are_blocked() {
        // Many particles, beyond one block, each with one branch along a tilted direction.
        let dir = unit([1.0, 2.0, 3.0]);
        let n = 3 * BLOCK + 17;
        let f = fabric(n, |r, visit| {
            let s = if r % 2 == 0 { 1.0 } else { -2.5 };
            visit(End::geometric(dir.map(|x| x * s)), 1.0);
        });
        assert_eq!(f.contacts, n as f64 / 2.0);
        let nn = outer(dir);
        for k in 0..6 {
            assert!(close(f.fabric[k], nn[k]));
        }
        assert!(close(f.principal.values[0], 1.0));
        for i in 0..3 {
            assert!(close(f.principal.axes[0][i], dir[i]));
        }
    }

    #[test]
    fn without_contacts_every_value_is_undefined() {
        let f = fabric(10, |_, _| {});
        assert_eq!(f.contacts, 0.0);
        assert!(f.fabric.iter().all(|x| x.is_nan()) && f.anisotropy.is_nan());
    }

    #[test]
    fn jacobi_recovers_a_rotated_diagonal_tensor() {
        // R diag(3, 1, −2) Rᵀ for a rotation about (1, 1, 1) by 0.7 rad.
        let (c, s) = (0.7f64.cos(), 0.7f64.sin());
        let u = unit([1.0, 1.0, 1.0]);
        let r = |i: usize, j: usize| {
            let cross = [[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]];
            (if i == j { c } else { 0.0 }) + s * cross[i][j] + (1.0 - c) * u[i] * u[j]
        };
        let lambda = [3.0, 1.0, -2.0];
        let m = |i: usize, j: usize| (0..3).map(|k| r(i, k) * lambda[k] * r(j, k)).sum::<f64>();
        let t = [m(0, 0), m(1, 1), m(2, 2), m(0, 1), m(0, 2), m(1, 2)];
        let p = principal(&t);
        for k in 0..3 {
            assert!(close(p.values[k], lambda[k]), "{p:?}");
            let column = [r(0, k), r(1, k), r(2, k)];
            let dot: f64 = (0..3).map(|i| column[i] * p.axes[k][i]).sum();
            assert!(close(dot.abs(), 1.0), "{p:?}");
        }
    }
}
