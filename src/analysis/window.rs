//! The isotropised set covariance of an observation window, for the edge-corrected g(r).
//!
//! A window W (a walled box, a box region, a cylinder) sees only part of every pair shell
//! around a particle near its faces. The translation/isotropic estimator keeps every particle
//! of W as a centre and weighs the pairs at distance r by
//!
//!   γ̄_W(r) = mean over unit vectors u of |W ∩ (W + r u)|,
//!
//! so that for N points of W the expected number of ordered pairs in a bin is
//! N(N−1)/|W|² · ∫_bin 4π r² γ̄_W(r) dr (Ohser 1983, Math. Operationsforsch. Stat. Ser. Stat.
//! 14, 63; Stoyan & Stoyan 1994, *Fractals, Random Shapes and Point Fields*, §15.3; Illian,
//! Penttinen, Stoyan & Stoyan 2008, *Statistical Analysis and Modelling of Spatial Point
//! Patterns*, §4.3.3). Both particles of a pair must lie in W: that is what makes γ̄ the
//! weight. A periodic axis has no faces: along it the window is its whole length, and a shift
//! leaves it whole.
//!
//! γ̄ is computed exactly up to quadrature: on the unit sphere |u_z| = t is uniform on [0, 1]
//! (Archimedes), so γ̄(r) = ∫₀¹ dt (2/π) ∫₀^{π/2} dφ γ(r u(t, φ)). For a box the φ-integral
//! has a closed form on the arc where every factor is positive; for a cylinder γ is the lens
//! area of two discs times the overlap along the axis, and only t is integrated. The t-integral
//! is split where a factor reaches zero and taken by Gauss–Legendre on each piece.

use rayon::prelude::*;
use std::f64::consts::PI;
use std::sync::{Arc, Mutex};

/// One axis of a window: its length, and whether it is periodic (no faces).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Side {
    pub length: f64,
    pub periodic: bool,
}

impl Side {
    /// |[0, L] ∩ [x, L + x]| for a shift x ≥ 0: L − x on a walled axis (0 beyond L), L on a
    /// periodic one.
    fn overlap(self, x: f64) -> f64 {
        if self.periodic {
            self.length
        } else {
            (self.length - x).max(0.0)
        }
    }
}

/// An observation window, in file length units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Window {
    /// A box of three sides.
    Box([Side; 3]),
    /// A cylinder of `radius` whose axis runs along `along`.
    Cylinder { radius: f64, along: Side },
}

/// Gauss–Legendre nodes and weights on [−1, 1] (32 points), computed once by Newton's method
/// on P₃₂ (Abramowitz & Stegun 25.4.29).
fn gauss_legendre() -> &'static [(f64, f64)] {
    static NODES: std::sync::OnceLock<Vec<(f64, f64)>> = std::sync::OnceLock::new();
    NODES.get_or_init(|| {
        const N: usize = 32;
        (0..N)
            .map(|i| {
                let mut x = (PI * (i as f64 + 0.75) / (N as f64 + 0.5)).cos();
                let mut dp = 0.0;
                for _ in 0..100 {
                    let (mut p0, mut p1) = (1.0, x);
                    for k in 2..=N {
                        let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                        p0 = p1;
                        p1 = p2;
                    }
                    dp = N as f64 * (x * p1 - p0) / (x * x - 1.0);
                    let step = p1 / dp;
                    x -= step;
                    if step.abs() < 1e-16 {
                        break;
                    }
                }
                (x, 2.0 / ((1.0 - x * x) * dp * dp))
            })
            .collect()
    })
}

/// ∫_a^b f by Gauss–Legendre on each piece between consecutive `cuts` (those inside (a, b)).
fn integrate(a: f64, b: f64, cuts: &[f64], f: impl Fn(f64) -> f64) -> f64 {
    let mut edges: Vec<f64> = std::iter::once(a)
        .chain(cuts.iter().copied().filter(|&c| c > a && c < b))
        .chain(std::iter::once(b))
        .collect();
    edges.sort_by(f64::total_cmp);
    let mut sum = 0.0;
    for w in edges.windows(2) {
        let (mid, half) = ((w[0] + w[1]) / 2.0, (w[1] - w[0]) / 2.0);
        for &(x, wt) in gauss_legendre() {
            sum += wt * half * f(mid + half * x);
        }
    }
    sum
}

/// The area common to two discs of radius `r` whose centres are `d` apart.
fn lens_area(r: f64, d: f64) -> f64 {
    if d >= 2.0 * r {
        return 0.0;
    }
    let h = d / (2.0 * r);
    2.0 * r * r * h.acos() - d / 2.0 * (4.0 * r * r - d * d).sqrt()
}

impl Window {
    /// |W|.
    pub fn volume(&self) -> f64 {
        match *self {
            Window::Box(s) => s.iter().map(|s| s.length).product(),
            Window::Cylinder { radius, along } => PI * radius * radius * along.length,
        }
    }

    /// γ̄_W(r): the mean over directions of the volume W shares with itself shifted by r.
    pub fn covariance(&self, r: f64) -> f64 {
        if r <= 0.0 {
            return self.volume();
        }
        match *self {
            Window::Box([x, y, z]) => {
                let kinks: Vec<f64> = [x, y]
                    .iter()
                    .filter(|s| !s.periodic)
                    .map(|s| s.length)
                    .collect();
                over_directions(r, z, &kinks, |rho| arc_mean(x, y, rho))
            }
            Window::Cylinder { radius, along } => {
                over_directions(r, along, &[2.0 * radius], |rho| lens_area(radius, rho))
            }
        }
    }

    /// ∫ 4π r² γ̄_W(r) dr over [r0, r1]: a bin's expected ordered pairs, times |W|²/(N(N−1)).
    pub fn shell_covariance(&self, r0: f64, r1: f64) -> f64 {
        integrate(r0, r1, &[], |r| 4.0 * PI * r * r * self.covariance(r))
    }

    /// [`Window::shell_covariance`] of the bins [k dr, (k + 1) dr), k < `bins`: computed once
    /// for the last few windows of the process and then shared, since the frames of a
    /// trajectory mostly share their window and a small frame's g(r) otherwise spends most of
    /// its time here (about 10 ms a frame). A pure function of its arguments, so a shared
    /// result is the same bits as a new one.
    pub fn shell_covariances(&self, dr: f64, bins: usize) -> Arc<Vec<f64>> {
        static CACHE: Remembered<(Window, u64, usize), Vec<f64>> = Mutex::new(Vec::new());
        remembered(&CACHE, (*self, dr.to_bits(), bins), || {
            (0..bins)
                .into_par_iter()
                .map(|k| self.shell_covariance(k as f64 * dr, (k + 1) as f64 * dr))
                .collect()
        })
    }

    /// [`Window::shell_table`], shared as [`Window::shell_covariances`] is.
    pub fn shared_shell_table(&self, reach: f64) -> Arc<ShellTable> {
        static CACHE: Remembered<(Window, u64), ShellTable> = Mutex::new(Vec::new());
        remembered(&CACHE, (*self, reach.to_bits()), || self.shell_table(reach))
    }

    /// [`Window::shell_covariance`] tabulated over [0, `reach`], for the many intervals g(ξ)
    /// asks for (every pair of sizes maps a ξ bin to its own r interval).
    pub fn shell_table(&self, reach: f64) -> ShellTable {
        let h = reach.max(f64::MIN_POSITIVE) / TABLE_STEPS as f64;
        let mut cumulative = Vec::with_capacity(TABLE_STEPS + 1);
        let mut acc = 0.0;
        cumulative.push(0.0);
        for k in 0..TABLE_STEPS {
            acc += self.shell_covariance(k as f64 * h, (k + 1) as f64 * h);
            cumulative.push(acc);
        }
        let slope = (0..=TABLE_STEPS)
            .map(|k| {
                let r = k as f64 * h;
                4.0 * PI * r * r * self.covariance(r)
            })
            .collect();
        ShellTable {
            h,
            cumulative,
            slope,
        }
    }
}

/// Results kept for this many windows (a study's or a trajectory's few distinct windows).
const REMEMBERED_WINDOWS: usize = 4;

/// The last [`REMEMBERED_WINDOWS`] results of a pure function, by argument.
type Remembered<K, V> = Mutex<Vec<(K, Arc<V>)>>;

/// The result for `key` from `cache`, or `make()` remembered in place of the oldest. `make`
/// runs outside the lock, so two threads may both compute a new key: the same value either way.
fn remembered<K: PartialEq, V>(
    cache: &Remembered<K, V>,
    key: K,
    make: impl FnOnce() -> V,
) -> Arc<V> {
    // A panic elsewhere while the lock was held leaves a list that is still whole.
    let lock = || {
        cache
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    };
    if let Some((_, v)) = lock().iter().find(|(k, _)| *k == key) {
        return v.clone();
    }
    let value = Arc::new(make());
    let mut list = lock();
    if list.len() == REMEMBERED_WINDOWS {
        list.remove(0);
    }
    list.push((key, value.clone()));
    value
}

/// Intervals of a [`ShellTable`]: 1024 give a relative error below 1e-6 on any bin of width
/// 0.01 (the test below; the largest error is in the first bins, where no pair of touching
/// spheres falls), at a few ms per frame.
const TABLE_STEPS: usize = 1024;

/// F(s) = ∫₀ˢ 4π r² γ̄_W(r) dr at equal steps, each step's integral by the quadrature of
/// [`Window::shell_covariance`], with its slope F′(s) = 4π s² γ̄_W(s): between nodes F is the
/// cubic Hermite interpolant of both, whose error falls as the step's fourth power.
pub struct ShellTable {
    h: f64,
    cumulative: Vec<f64>,
    slope: Vec<f64>,
}

impl ShellTable {
    /// ∫ 4π r² γ̄_W(r) dr over [r0, r1] (r1 at most the table's reach).
    pub fn shell(&self, r0: f64, r1: f64) -> f64 {
        self.at(r1) - self.at(r0)
    }

    fn at(&self, s: f64) -> f64 {
        let x = (s / self.h).clamp(0.0, TABLE_STEPS as f64);
        let k = (x as usize).min(TABLE_STEPS - 1);
        let t = x - k as f64;
        let (f0, f1) = (self.cumulative[k], self.cumulative[k + 1]);
        let (m0, m1) = (self.slope[k] * self.h, self.slope[k + 1] * self.h);
        let (t2, t3) = (t * t, t * t * t);
        (2.0 * t3 - 3.0 * t2 + 1.0) * f0
            + (t3 - 2.0 * t2 + t) * m0
            + (-2.0 * t3 + 3.0 * t2) * f1
            + (t3 - t2) * m1
    }
}

/// ∫₀¹ dt along.overlap(r t) · across(r √(1 − t²)): γ̄ of a window that is a cross-section
/// times a length, `across(ρ)` the cross-section's mean overlap with itself shifted by ρ
/// (which has kinks at the `kinks` values of ρ). Taken in θ, t = sin θ.
fn over_directions(r: f64, along: Side, kinks: &[f64], across: impl Fn(f64) -> f64) -> f64 {
    let top = if along.periodic {
        1.0
    } else {
        (along.length / r).min(1.0)
    };
    let cuts: Vec<f64> = kinks
        .iter()
        .filter(|&&k| k < r)
        .map(|k| (k / r).acos())
        .collect();
    integrate(0.0, top.asin(), &cuts, |th| {
        th.cos() * along.overlap(r * th.sin()) * across(r * th.cos())
    })
}

/// (2/π) ∫₀^{π/2} x.overlap(ρ cos φ) · y.overlap(ρ sin φ) dφ in closed form: with each factor
/// A − B·(cos or sin) (B = ρ on a walled axis, 0 on a periodic one), the antiderivative on the
/// arc where both are positive is A_x A_y φ + A_x B_y cos φ − A_y B_x sin φ + B_x B_y sin²φ / 2.
fn arc_mean(x: Side, y: Side, rho: f64) -> f64 {
    let (ax, bx) = (x.length, if x.periodic { 0.0 } else { rho });
    let (ay, by) = (y.length, if y.periodic { 0.0 } else { rho });
    // Along x the factor is positive for cos φ < ax/bx, along y for sin φ < ay/by.
    let from = if bx > ax { (ax / bx).acos() } else { 0.0 };
    let to = if by > ay { (ay / by).asin() } else { PI / 2.0 };
    if from >= to {
        return 0.0;
    }
    let f = |p: f64| {
        ax * ay * p + ax * by * p.cos() - ay * bx * p.sin() + bx * by * p.sin().powi(2) / 2.0
    };
    2.0 / PI * (f(to) - f(from))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn walled(length: f64) -> Side {
        Side {
            length,
            periodic: false,
        }
    }

    /// For r below every side the box's γ̄ is the polynomial abc − (r/2)(ab + bc + ca) +
    /// (2r²/3π)(a + b + c) − r³/4π (the sphere means ⟨|u_x|⟩ = 1/2, ⟨|u_x u_y|⟩ = 2/3π,
    /// ⟨|u_x u_y u_z|⟩ = 1/4π; Ohser & Mücklich 2000, *Statistical Analysis of
    /// Microstructures in Materials Science*, eq. 5.14).
    #[test]
    fn a_box_below_its_sides_has_the_closed_form() {
        let (a, b, c) = (3.0, 4.5, 2.2);
        let w = Window::Box([walled(a), walled(b), walled(c)]);
        for r in [0.1, 0.9, 2.1] {
            let exact = a * b * c - r / 2.0 * (a * b + b * c + c * a)
                + 2.0 * r * r / (3.0 * PI) * (a + b + c)
                - r.powi(3) / (4.0 * PI);
            assert!((w.covariance(r) / exact - 1.0).abs() < 1e-12, "r {r}");
        }
        // A periodic box is its own shift: γ̄ = V at every r.
        let p = Side {
            length: 2.0,
            periodic: true,
        };
        assert!((Window::Box([p; 3]).covariance(5.0) - 8.0).abs() < 1e-12);
    }

    /// A remembered result is made once per key, and the oldest key goes first.
    #[test]
    fn a_remembered_result_is_made_once_per_key() {
        let cache: Remembered<u32, u32> = Mutex::new(Vec::new());
        let made = std::cell::Cell::new(0);
        let get = |k: u32| {
            *remembered(&cache, k, || {
                made.set(made.get() + 1);
                k * 10
            })
        };
        assert_eq!((get(1), get(1)), (10, 10));
        assert_eq!(made.get(), 1);
        for k in 2..=REMEMBERED_WINDOWS as u32 + 1 {
            get(k);
        }
        assert_eq!(made.get(), REMEMBERED_WINDOWS + 1);
        get(REMEMBERED_WINDOWS as u32 + 1);
        assert_eq!(made.get(), REMEMBERED_WINDOWS + 1, "the newest is kept");
        get(1);
        assert_eq!(made.get(), REMEMBERED_WINDOWS + 2, "the oldest went first");
    }

    /// The shared bins and table are the bits a fresh computation gives.
    #[test]
    fn shared_covariances_equal_a_fresh_computation() {
        let w = Window::Box([walled(7.25), walled(6.5), walled(3.0)]);
        for _ in 0..2 {
            let shared = w.shell_covariances(0.01, 300);
            for (k, v) in shared.iter().enumerate() {
                let fresh = w.shell_covariance(k as f64 * 0.01, (k + 1) as f64 * 0.01);
                assert_eq!(v.to_bits(), fresh.to_bits(), "bin {k}");
            }
            assert_eq!(
                w.shared_shell_table(3.0).shell(0.5, 1.5).to_bits(),
                w.shell_table(3.0).shell(0.5, 1.5).to_bits()
            );
        }
    }

    /// Every shape's γ̄, beyond its thinnest side too, against Monte Carlo: |W| times the
    /// chance that x + r u lies in W for x uniform in W and u uniform on the sphere.
    #[test]
    fn covariances_match_monte_carlo() {
        let mut rng = ChaCha8Rng::seed_from_u64(26);
        let slab = Window::Box([
            Side {
                length: 10.0,
                periodic: true,
            },
            Side {
                length: 10.0,
                periodic: true,
            },
            walled(2.0),
        ]);
        let thin_box = Window::Box([walled(4.0), walled(4.0), walled(2.0)]);
        let cylinder = Window::Cylinder {
            radius: 2.5,
            along: walled(3.0),
        };
        let tube = Window::Cylinder {
            radius: 1.5,
            along: Side {
                length: 6.0,
                periodic: true,
            },
        };
        for w in [slab, thin_box, cylinder, tube] {
            for r in [0.5, 1.7, 3.0] {
                let n = 400_000;
                let mut hits = 0usize;
                for _ in 0..n {
                    let (x, y) = (sample_in(&w, &mut rng), direction(&mut rng));
                    let q = [x[0] + r * y[0], x[1] + r * y[1], x[2] + r * y[2]];
                    hits += inside(&w, q) as usize;
                }
                let p = hits as f64 / n as f64;
                let se = (p * (1.0 - p) / n as f64).sqrt().max(1e-9);
                let mc = p * w.volume();
                let exact = w.covariance(r);
                assert!(
                    (exact / w.volume() - p).abs() < 4.0 * se + 1e-3 * p,
                    "{w:?} r {r}: quadrature {exact}, Monte Carlo {mc} ± {}",
                    se * w.volume()
                );
            }
        }
    }

    fn direction(rng: &mut ChaCha8Rng) -> [f64; 3] {
        let t: f64 = rng.random::<f64>() * 2.0 - 1.0;
        let phi = rng.random::<f64>() * 2.0 * PI;
        let s = (1.0 - t * t).sqrt();
        [s * phi.cos(), s * phi.sin(), t]
    }

    /// A point uniform in W (a box from 0, a cylinder about the z axis from z = 0).
    fn sample_in(w: &Window, rng: &mut ChaCha8Rng) -> [f64; 3] {
        match *w {
            Window::Box(s) => [0, 1, 2].map(|a| rng.random::<f64>() * s[a].length),
            Window::Cylinder { radius, along } => loop {
                let p = [
                    (rng.random::<f64>() * 2.0 - 1.0) * radius,
                    (rng.random::<f64>() * 2.0 - 1.0) * radius,
                ];
                if p[0] * p[0] + p[1] * p[1] <= radius * radius {
                    break [p[0], p[1], rng.random::<f64>() * along.length];
                }
            },
        }
    }

    fn inside(w: &Window, q: [f64; 3]) -> bool {
        let within = |s: Side, x: f64| s.periodic || (0.0..=s.length).contains(&x);
        match *w {
            Window::Box(s) => (0..3).all(|a| within(s[a], q[a])),
            Window::Cylinder { radius, along } => {
                q[0] * q[0] + q[1] * q[1] <= radius * radius && within(along, q[2])
            }
        }
    }

    /// The table gives the direct quadrature's shell integrals, across the kinks of γ̄ too.
    #[test]
    fn the_shell_table_matches_the_direct_integral() {
        let w = Window::Box([walled(4.0), walled(4.0), walled(2.0)]);
        let c = Window::Cylinder {
            radius: 1.5,
            along: walled(3.0),
        };
        for w in [w, c] {
            let t = w.shell_table(3.6);
            for k in 0..300 {
                let (r0, r1) = (0.0117 * k as f64, 0.0117 * k as f64 + 0.01);
                let direct = w.shell_covariance(r0, r1);
                assert!(
                    (t.shell(r0, r1) - direct).abs() <= 1e-6 * direct.abs(),
                    "{w:?} [{r0}, {r1}]: table {} direct {direct}",
                    t.shell(r0, r1)
                );
            }
        }
    }

    /// A bin's integral is the ideal-gas shell for a window without faces.
    #[test]
    fn the_shell_integral_of_a_periodic_box_is_the_shell_volume_times_v() {
        let p = Side {
            length: 3.0,
            periodic: true,
        };
        let w = Window::Box([p; 3]);
        let (r0, r1) = (1.0f64, 1.03f64);
        let shell = 4.0 / 3.0 * PI * (r1.powi(3) - r0.powi(3));
        assert!((w.shell_covariance(r0, r1) / (27.0 * shell) - 1.0).abs() < 1e-13);
    }
}
