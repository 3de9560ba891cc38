//! Spherical harmonics Y_lm, orthonormal with the Condon–Shortley phase (the convention of
//! scipy's `sph_harm_y` and of Steinhardt et al., PRB 28, 784 (1983)).
//!
//! Computed by the standard stable recurrence for fully normalised associated Legendre
//! functions (e.g. Limpanuparb & Milthorpe, arXiv:1410.1748), with the factor sin^m(polar)
//! kept out of the recurrence and supplied as (u_x + i u_y)^m = sin^m(polar) e^{i m azimuth}.
//! That makes the poles exact (no division by sin(polar)) and needs no trigonometry for a
//! bond given as a vector.

use num_complex::Complex64;
use std::f64::consts::PI;

/// Recurrence coefficients for all 0 <= m <= l <= l_max.
#[derive(Clone, Debug)]
pub struct YlmTable {
    l_max: usize,
    /// p̃_mm / p̃_{m-1,m-1} = -sqrt((2m+1)/(2m))
    diag: Vec<f64>,
    /// a_lm = sqrt((4l² - 1)/(l² - m²)), indexed by [`index`].
    a: Vec<f64>,
    /// 1 / a_{l-1,m} at [`index`](l, m): the recurrence's divisor, inverted once here.
    inv_a_prev: Vec<f64>,
    /// sqrt(2m + 3), the first step off the diagonal.
    first: Vec<f64>,
}

/// Position of (l, m >= 0) in a packed triangular array.
#[inline]
pub fn index(l: usize, m: usize) -> usize {
    l * (l + 1) / 2 + m
}

impl YlmTable {
    pub fn new(l_max: usize) -> Self {
        let diag = (0..=l_max)
            .map(|m| {
                if m == 0 {
                    1.0
                } else {
                    -((2 * m + 1) as f64 / (2 * m) as f64).sqrt()
                }
            })
            .collect();
        let mut a = vec![0.0; index(l_max, l_max) + 1];
        for l in 1..=l_max {
            for m in 0..l {
                let (lf, mf) = (l as f64, m as f64);
                a[index(l, m)] = ((4.0 * lf * lf - 1.0) / (lf * lf - mf * mf)).sqrt();
            }
        }
        let mut inv_a_prev = vec![0.0; a.len()];
        for l in 2..=l_max {
            for m in 0..l - 1 {
                inv_a_prev[index(l, m)] = 1.0 / a[index(l - 1, m)];
            }
        }
        let first = (0..=l_max).map(|m| ((2 * m + 3) as f64).sqrt()).collect();
        YlmTable {
            l_max,
            diag,
            a,
            inv_a_prev,
            first,
        }
    }

    pub fn l_max(&self) -> usize {
        self.l_max
    }

    /// Fills `out[index(l, m)]` with Y_lm(u) for 0 <= m <= l <= l_max, `u` a unit vector.
    /// Negative m follow from Y_l,-m = (-1)^m conj(Y_lm).
    pub fn eval_unit(&self, u: [f64; 3], out: &mut [Complex64]) {
        let x = u[2];
        let e = Complex64::new(u[0], u[1]);
        let mut pmm = (0.25 / PI).sqrt();
        let mut em = Complex64::new(1.0, 0.0);
        for m in 0..=self.l_max {
            if m > 0 {
                pmm *= self.diag[m];
                em *= e;
            }
            out[index(m, m)] = em * pmm;
            if m == self.l_max {
                break;
            }
            let mut p_prev = pmm;
            let mut p = x * self.first[m] * pmm;
            out[index(m + 1, m)] = em * p;
            for l in m + 2..=self.l_max {
                let k = index(l, m);
                let next = self.a[k] * (x * p - p_prev * self.inv_a_prev[k]);
                p_prev = p;
                p = next;
                out[index(l, m)] = em * p;
            }
        }
    }
}

/// Every degree, for [`YlmTable::eval_lanes`].
pub const ALL_DEGREES: u64 = u64::MAX;

/// Bonds evaluated together by [`YlmTable::eval_lanes`].
pub const LANES: usize = 4;
pub type Lanes = [f64; LANES];

impl YlmTable {
    /// [`YlmTable::eval_unit`] for four unit vectors at once (`x`, `y`, `z` hold one component
    /// of each), filling `re[index(l, m)]` and `im[index(l, m)]` lane by lane.
    ///
    /// Each lane performs exactly the operations of `eval_unit` in the same order, so the
    /// values are bit-identical to it; the lanes are plain arrays so that the compiler maps
    /// them onto one SIMD register (AVX2 when the caller enables it).
    ///
    /// Only the degrees l whose bit is set in `degrees` are written (the recurrence runs
    /// through every l up to l_max; q4 and q6 need 12 of its 28 terms): the others keep what
    /// they held. [`ALL_DEGREES`] writes every term.
    #[inline(always)]
    pub fn eval_lanes(
        &self,
        degrees: u64,
        x: &Lanes,
        y: &Lanes,
        z: &Lanes,
        re: &mut [Lanes],
        im: &mut [Lanes],
    ) {
        let wanted = |l: usize| l >= 64 || degrees >> l & 1 == 1;
        let mut pmm = [(0.25 / PI).sqrt(); LANES];
        let mut em_re = [1.0; LANES];
        let mut em_im = [0.0; LANES];
        for m in 0..=self.l_max {
            if m > 0 {
                let diag = self.diag[m];
                for k in 0..LANES {
                    pmm[k] *= diag;
                    // em *= e with e = x + i y, as num-complex multiplies.
                    let (a, b) = (em_re[k], em_im[k]);
                    em_re[k] = a * x[k] - b * y[k];
                    em_im[k] = a * y[k] + b * x[k];
                }
            }
            let d = index(m, m);
            if wanted(m) {
                for k in 0..LANES {
                    re[d][k] = em_re[k] * pmm[k];
                    im[d][k] = em_im[k] * pmm[k];
                }
            }
            if m == self.l_max {
                break;
            }
            let first = self.first[m];
            let mut p_prev = pmm;
            let mut p = [0.0; LANES];
            let o = index(m + 1, m);
            for k in 0..LANES {
                p[k] = z[k] * first * pmm[k];
            }
            if wanted(m + 1) {
                for k in 0..LANES {
                    re[o][k] = em_re[k] * p[k];
                    im[o][k] = em_im[k] * p[k];
                }
            }
            for l in m + 2..=self.l_max {
                let i = index(l, m);
                let (a, inv) = (self.a[i], self.inv_a_prev[i]);
                for k in 0..LANES {
                    let next = a * (z[k] * p[k] - p_prev[k] * inv);
                    p_prev[k] = p[k];
                    p[k] = next;
                }
                if wanted(l) {
                    for k in 0..LANES {
                        re[i][k] = em_re[k] * p[k];
                        im[i][k] = em_im[k] * p[k];
                    }
                }
            }
        }
    }
}

/// Y_lm(polar, azimuth) for any |m| <= l: `polar` is the angle from +z in [0, π],
/// `azimuth` the angle from +x in the x-y plane. (scipy: `sph_harm_y(l, m, polar, azimuth)`.)
pub fn spherical_harmonic(l: usize, m: i64, polar: f64, azimuth: f64) -> Complex64 {
    assert!(m.unsigned_abs() as usize <= l, "|m| must not exceed l");
    let table = YlmTable::new(l);
    let mut out = vec![Complex64::new(0.0, 0.0); index(l, l) + 1];
    let s = polar.sin();
    table.eval_unit(
        [s * azimuth.cos(), s * azimuth.sin(), polar.cos()],
        &mut out,
    );
    let am = m.unsigned_abs() as usize;
    let y = out[index(l, am)];
    if m >= 0 {
        y
    } else if am % 2 == 0 {
        y.conj()
    } else {
        -y.conj()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn matches_closed_forms() {
        let (t, p) = (0.7f64, 1.9f64);
        let c = t.cos();
        let s = t.sin();
        let y20 = (5.0 / (16.0 * PI)).sqrt() * (3.0 * c * c - 1.0);
        assert_relative_eq!(spherical_harmonic(2, 0, t, p).re, y20, epsilon = 1e-14);
        // Y_2^1 = -sqrt(15/8π) sin cos e^{iφ}
        let y21 = Complex64::from_polar(-(15.0 / (8.0 * PI)).sqrt() * s * c, p);
        assert_relative_eq!(
            (spherical_harmonic(2, 1, t, p) - y21).norm(),
            0.0,
            epsilon = 1e-14
        );
        // Y_6^6 = (1/64) sqrt(3003/π) sin^6 e^{6iφ}
        let y66 = Complex64::from_polar((3003.0 / PI).sqrt() / 64.0 * s.powi(6), 6.0 * p);
        assert_relative_eq!(
            (spherical_harmonic(6, 6, t, p) - y66).norm(),
            0.0,
            epsilon = 1e-14
        );
        // Y_4^0 = 3/(16 sqrt π) (35 c^4 - 30 c^2 + 3)
        let y40 = 3.0 / (16.0 * PI.sqrt()) * (35.0 * c.powi(4) - 30.0 * c * c + 3.0);
        assert_relative_eq!(spherical_harmonic(4, 0, t, p).re, y40, epsilon = 1e-14);
        // Y_6^-3 = (-1)^3 conj(Y_6^3)
        let a = spherical_harmonic(6, -3, t, p);
        let b = spherical_harmonic(6, 3, t, p);
        assert_relative_eq!((a + b.conj()).norm(), 0.0, epsilon = 1e-15);
    }

    #[test]
    fn addition_theorem_holds_everywhere_including_poles() {
        // sum_m |Y_lm|^2 = (2l+1)/(4π) for every direction.
        let table = YlmTable::new(12);
        let mut out = vec![Complex64::new(0.0, 0.0); index(12, 12) + 1];
        for &(t, p) in &[
            (0.0, 0.0),
            (PI, 1.0),
            (1e-300, 2.0),
            (0.3, 0.2),
            (1.5707963, 4.0),
            (2.9, -1.0),
        ] {
            let s: f64 = t.sin();
            table.eval_unit([s * f64::cos(p), s * f64::sin(p), f64::cos(t)], &mut out);
            for l in 0..=12usize {
                let mut sum = out[index(l, 0)].norm_sqr();
                for m in 1..=l {
                    sum += 2.0 * out[index(l, m)].norm_sqr();
                }
                assert_relative_eq!(sum, (2 * l + 1) as f64 / (4.0 * PI), max_relative = 1e-12);
                assert!(out[index(l, 0)].re.is_finite());
            }
        }
        // The four-lane evaluator gives the same bits as the scalar one, lane by lane.
        let dirs: Vec<[f64; 3]> = [(0.0, 0.0), (PI, 1.0), (0.3, 0.2), (2.9, -1.0), (1.1, 2.2)]
            .iter()
            .map(|&(t, p): &(f64, f64)| [t.sin() * p.cos(), t.sin() * p.sin(), t.cos()])
            .collect();
        let mut re = vec![[0.0; LANES]; out.len()];
        let mut im = vec![[0.0; LANES]; out.len()];
        for w in dirs.windows(LANES) {
            let lane = |a: usize| [0, 1, 2, 3].map(|k| w[k][a]);
            table.eval_lanes(ALL_DEGREES, &lane(0), &lane(1), &lane(2), &mut re, &mut im);
            for (k, u) in w.iter().enumerate() {
                table.eval_unit(*u, &mut out);
                for (i, v) in out.iter().enumerate() {
                    assert_eq!(
                        (v.re.to_bits(), v.im.to_bits()),
                        (re[i][k].to_bits(), im[i][k].to_bits())
                    );
                }
            }
        }
        // At the north pole only m = 0 survives.
        table.eval_unit([0.0, 0.0, 1.0], &mut out);
        assert_eq!(out[index(6, 3)], Complex64::new(0.0, 0.0));
    }
}
