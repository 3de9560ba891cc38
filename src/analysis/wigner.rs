//! Wigner 3j symbols, for the third-order invariant ŵ_l of Steinhardt et al. (1983).

/// ln n!
fn ln_fact(n: i64) -> f64 {
    (1..=n).map(|k| (k as f64).ln()).sum()
}

/// The Wigner 3j symbol (j1 j2 j3; m1 m2 m3) for integer arguments, by the Racah formula
/// (e.g. Edmonds, *Angular Momentum in Quantum Mechanics*, eq. 3.7.3), summed in logarithms
/// so that l up to ~50 is safe.
pub fn wigner_3j(j1: i64, j2: i64, j3: i64, m1: i64, m2: i64, m3: i64) -> f64 {
    if m1 + m2 + m3 != 0 || m1.abs() > j1 || m2.abs() > j2 || m3.abs() > j3 {
        return 0.0;
    }
    if j3 < (j1 - j2).abs() || j3 > j1 + j2 {
        return 0.0;
    }
    let tri = ln_fact(j1 + j2 - j3) + ln_fact(j1 - j2 + j3) + ln_fact(-j1 + j2 + j3)
        - ln_fact(j1 + j2 + j3 + 1);
    let pre = 0.5
        * (tri
            + ln_fact(j1 + m1)
            + ln_fact(j1 - m1)
            + ln_fact(j2 + m2)
            + ln_fact(j2 - m2)
            + ln_fact(j3 + m3)
            + ln_fact(j3 - m3));
    let kmin = 0.max(j2 - j3 - m1).max(j1 - j3 + m2);
    let kmax = (j1 + j2 - j3).min(j1 - m1).min(j2 + m2);
    let mut sum = 0.0;
    for k in kmin..=kmax {
        let den = ln_fact(k)
            + ln_fact(j3 - j2 + k + m1)
            + ln_fact(j3 - j1 + k - m2)
            + ln_fact(j1 + j2 - j3 - k)
            + ln_fact(j1 - k - m1)
            + ln_fact(j2 - k + m2);
        let term = (pre - den).exp();
        sum += if k % 2 == 0 { term } else { -term };
    }
    let phase = if (j1 - j2 - m3).rem_euclid(2) == 0 {
        1.0
    } else {
        -1.0
    };
    phase * sum
}

/// The non-zero (m1, m2, m3, (l l l; m1 m2 m3)) with m1 + m2 + m3 = 0, for ŵ_l.
pub fn w_coefficients(l: usize) -> Vec<(i64, i64, i64, f64)> {
    let l = l as i64;
    let mut out = Vec::new();
    for m1 in -l..=l {
        for m2 in -l..=l {
            let m3 = -m1 - m2;
            if m3.abs() <= l {
                let c = wigner_3j(l, l, l, m1, m2, m3);
                if c != 0.0 {
                    out.push((m1, m2, m3, c));
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn known_values() {
        // (2 2 2; 0 0 0) = -sqrt(2/35); (1 1 0; 1 -1 0) = 1/sqrt(3); (1 1 1; 1 -1 0) = 1/sqrt(6)
        assert_relative_eq!(
            wigner_3j(2, 2, 2, 0, 0, 0),
            -(2.0f64 / 35.0).sqrt(),
            epsilon = 1e-14
        );
        assert_relative_eq!(
            wigner_3j(1, 1, 0, 1, -1, 0),
            1.0 / 3f64.sqrt(),
            epsilon = 1e-14
        );
        assert_relative_eq!(
            wigner_3j(1, 1, 1, 1, -1, 0),
            1.0 / 6f64.sqrt(),
            epsilon = 1e-14
        );
        assert_eq!(wigner_3j(1, 1, 1, 0, 0, 0), 0.0);
    }

    #[test]
    fn orthogonality() {
        // sum_{m1,m2} (j1 j2 j3; m1 m2 m3)^2 = 1/(2 j3 + 1) for each allowed m3.
        for l in [4i64, 6] {
            for m3 in -l..=l {
                let mut s = 0.0;
                for m1 in -l..=l {
                    let m2 = -m1 - m3;
                    if m2.abs() <= l {
                        s += wigner_3j(l, l, l, m1, m2, m3).powi(2);
                    }
                }
                assert_relative_eq!(s, 1.0 / (2 * l + 1) as f64, epsilon = 1e-13);
            }
        }
    }
}
