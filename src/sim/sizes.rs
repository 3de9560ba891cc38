//! Particle size distributions of a scene (`[particles] radius_distribution`), the initial radii
//! they give, and their moments.
//!
//! Growth multiplies every radius by the same factor s_k (event k), so the distribution keeps
//! its shape and the nominal volume fraction is φ_k = s_k³ Σ(4/3)πb_i³/L³ with b_i the initial
//! radii: the schedule holds φ exactly whatever the sizes (docs/physics.md, "Polydisperse
//! growth").
//!
//! Sampling uses its own random stream of the scene's seed (ChaCha8, stream 1), so the
//! positions (stream 0) of a monodisperse scene are what they always were.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// How the initial radii are distributed. The default takes every radius from
/// `particles.radius_m`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum RadiusDistribution {
    /// Every sphere has `particles.radius_m`.
    #[default]
    Monodisperse,
    /// Radii `radii_m` (m) in number fractions `fractions` (summing to 1): N·f_k spheres of
    /// radius k, rounded by largest remainder so that the counts add up to N exactly, in a
    /// random (seeded) order.
    Discrete {
        radii_m: Vec<f64>,
        fractions: Vec<f64>,
    },
    /// ln r normal with median `median_m` (m) and standard deviation `sigma` (of ln r,
    /// dimensionless), optionally truncated to [min_m, max_m] (resampled, not clipped).
    Lognormal {
        median_m: f64,
        sigma: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        min_m: Option<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        max_m: Option<f64>,
    },
    /// r uniform on [min_m, max_m] (m).
    Uniform { min_m: f64, max_m: f64 },
}

/// Number of draws per sphere after which a truncated lognormal gives up (its window holds too
/// little of the distribution).
const MAX_DRAWS_PER_SPHERE: usize = 1000;

impl RadiusDistribution {
    pub fn is_monodisperse(&self) -> bool {
        matches!(self, RadiusDistribution::Monodisperse)
    }

    /// Every reason the distribution cannot be sampled, each naming its key.
    pub fn problems(&self) -> Vec<String> {
        let key = "particles.radius_distribution";
        let mut p = Vec::new();
        let positive = |p: &mut Vec<String>, name: &str, v: f64| {
            if !(v.is_finite() && v > 0.0) {
                p.push(format!(
                    "{key}.{name} = {v}: expected a finite value > 0 (m)"
                ));
            }
        };
        match self {
            RadiusDistribution::Monodisperse => {}
            RadiusDistribution::Discrete { radii_m, fractions } => {
                if radii_m.is_empty() || radii_m.len() != fractions.len() {
                    p.push(format!(
                        "{key}: radii_m ({}) and fractions ({}) must be non-empty and of the same length",
                        radii_m.len(),
                        fractions.len()
                    ));
                }
                for &r in radii_m {
                    positive(&mut p, "radii_m", r);
                }
                if fractions.iter().any(|f| !(f.is_finite() && *f >= 0.0)) {
                    p.push(format!("{key}.fractions: expected finite values ≥ 0"));
                }
                let sum: f64 = fractions.iter().sum();
                if (sum - 1.0).abs() > 1e-6 {
                    p.push(format!(
                        "{key}.fractions sum to {sum}: expected number fractions summing to 1"
                    ));
                }
            }
            RadiusDistribution::Lognormal {
                median_m,
                sigma,
                min_m,
                max_m,
            } => {
                positive(&mut p, "median_m", *median_m);
                if !(sigma.is_finite() && *sigma >= 0.0 && *sigma <= 2.0) {
                    p.push(format!(
                        "{key}.sigma = {sigma}: expected a value in [0, 2] (standard deviation of ln r)"
                    ));
                }
                if let Some(lo) = min_m {
                    positive(&mut p, "min_m", *lo);
                }
                if let Some(hi) = max_m {
                    positive(&mut p, "max_m", *hi);
                }
                let (lo, hi) = (min_m.unwrap_or(0.0), max_m.unwrap_or(f64::INFINITY));
                if lo >= hi {
                    p.push(format!("{key}: min_m = {lo} must be below max_m = {hi}"));
                }
            }
            RadiusDistribution::Uniform { min_m, max_m } => {
                positive(&mut p, "min_m", *min_m);
                positive(&mut p, "max_m", *max_m);
                if min_m > max_m {
                    p.push(format!(
                        "{key}: min_m = {min_m} must not exceed max_m = {max_m}"
                    ));
                }
            }
        }
        p
    }

    /// The initial radii of `count` spheres (m), in id order, from `seed`; `radius_m` is the
    /// monodisperse radius.
    pub fn sample(&self, count: usize, radius_m: f64, seed: u64) -> Result<Vec<f64>, String> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(1);
        match self {
            RadiusDistribution::Monodisperse => Ok(vec![radius_m; count]),
            RadiusDistribution::Discrete { radii_m, fractions } => {
                let counts = largest_remainder(fractions, count);
                let mut radii: Vec<f64> = radii_m
                    .iter()
                    .zip(&counts)
                    .flat_map(|(&r, &c)| std::iter::repeat_n(r, c))
                    .collect();
                // Fisher–Yates, so that the sizes are not sorted by id.
                for i in (1..radii.len()).rev() {
                    let j = rng.random_range(0..=i);
                    radii.swap(i, j);
                }
                Ok(radii)
            }
            RadiusDistribution::Lognormal {
                median_m,
                sigma,
                min_m,
                max_m,
            } => {
                let (lo, hi) = (min_m.unwrap_or(0.0), max_m.unwrap_or(f64::INFINITY));
                let mut radii = Vec::with_capacity(count);
                let mut draws = 0usize;
                while radii.len() < count {
                    draws += 1;
                    if draws > MAX_DRAWS_PER_SPHERE * count.max(1) {
                        return Err(format!(
                            "particles.radius_distribution: the window [{lo}, {hi}] m holds too little of the lognormal (median {median_m} m, sigma {sigma}); widen it"
                        ));
                    }
                    let r = median_m * (sigma * standard_normal(&mut rng)).exp();
                    if r >= lo && r <= hi {
                        radii.push(r);
                    }
                }
                Ok(radii)
            }
            RadiusDistribution::Uniform { min_m, max_m } => Ok((0..count)
                .map(|_| min_m + (max_m - min_m) * rng.random::<f64>())
                .collect()),
        }
    }
}

/// Counts N·f_k rounded down, the remaining spheres to the largest remainders (ties to the
/// first), so that they sum to N.
fn largest_remainder(fractions: &[f64], total: usize) -> Vec<usize> {
    let exact: Vec<f64> = fractions.iter().map(|f| f * total as f64).collect();
    let mut counts: Vec<usize> = exact.iter().map(|e| e.floor() as usize).collect();
    let assigned: usize = counts.iter().sum();
    let mut order: Vec<usize> = (0..fractions.len()).collect();
    order.sort_by(|&a, &b| {
        let ra = exact[a] - exact[a].floor();
        let rb = exact[b] - exact[b].floor();
        rb.total_cmp(&ra).then(a.cmp(&b))
    });
    for &k in order.iter().cycle().take(total.saturating_sub(assigned)) {
        counts[k] += 1;
    }
    counts
}

/// Box–Muller (one of the pair; the cosine branch), from two uniforms in (0, 1].
fn standard_normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1 = 1.0 - rng.random::<f64>();
    let u2 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Moments of a set of radii (m).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SizeSummary {
    pub count: usize,
    pub min_m: f64,
    pub max_m: f64,
    /// Number mean of r.
    pub mean_m: f64,
    /// Number standard deviation of r (population).
    pub sd_m: f64,
    /// Sauter mean radius Σr³/Σr² (the radius of the sphere with the packing's
    /// volume-to-surface ratio).
    pub sauter_mean_m: f64,
    /// max/min.
    pub size_ratio: f64,
}

impl SizeSummary {
    pub fn of(radii: &[f64]) -> SizeSummary {
        let n = radii.len().max(1) as f64;
        let (mut min, mut max) = (f64::INFINITY, 0.0f64);
        let (mut s1, mut s2, mut s3) = (0.0, 0.0, 0.0);
        for &r in radii {
            min = min.min(r);
            max = max.max(r);
            s1 += r;
            s2 += r * r;
            s3 += r * r * r;
        }
        let mean = s1 / n;
        SizeSummary {
            count: radii.len(),
            min_m: min,
            max_m: max,
            mean_m: mean,
            sd_m: (s2 / n - mean * mean).max(0.0).sqrt(),
            sauter_mean_m: if s2 > 0.0 { s3 / s2 } else { 0.0 },
            size_ratio: if min > 0.0 { max / min } else { f64::INFINITY },
        }
    }

    /// The same moments after every radius is multiplied by `scale`.
    pub fn scaled(&self, scale: f64) -> SizeSummary {
        SizeSummary {
            count: self.count,
            min_m: self.min_m * scale,
            max_m: self.max_m * scale,
            mean_m: self.mean_m * scale,
            sd_m: self.sd_m * scale,
            sauter_mean_m: self.sauter_mean_m * scale,
            size_ratio: self.size_ratio,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn discrete_counts_are_exact_and_shuffled() {
        let d = RadiusDistribution::Discrete {
            radii_m: vec![1e-3, 3e-3],
            fractions: vec![0.7, 0.3],
        };
        let r = d.sample(1001, 0.0, 5).unwrap();
        let small = r.iter().filter(|&&x| x == 1e-3).count();
        assert_eq!((small, r.len() - small), (701, 300));
        assert!(r[..100].contains(&3e-3) && r[..100].contains(&1e-3));
        assert_eq!(r, d.sample(1001, 0.0, 5).unwrap());
        assert_ne!(r, d.sample(1001, 0.0, 6).unwrap());
        assert_eq!(largest_remainder(&[1.0 / 3.0; 3], 10), vec![4, 3, 3]);
    }

    #[test]
    fn lognormal_and_uniform_moments() {
        // ln r ~ N(ln m, σ²): median m, E[r] = m·exp(σ²/2).
        let (m, s) = (2e-6, 0.3);
        let d = RadiusDistribution::Lognormal {
            median_m: m,
            sigma: s,
            min_m: None,
            max_m: None,
        };
        let r = d.sample(200_000, 0.0, 1).unwrap();
        let logs: Vec<f64> = r.iter().map(|x| x.ln()).collect();
        let mean_log = logs.iter().sum::<f64>() / logs.len() as f64;
        let sd_log =
            (logs.iter().map(|l| (l - mean_log).powi(2)).sum::<f64>() / logs.len() as f64).sqrt();
        // Standard errors: σ/√N = 6.7e-4 and σ/√(2N) = 4.7e-4.
        assert!((mean_log - m.ln()).abs() < 4e-3, "{mean_log}");
        assert!((sd_log - s).abs() < 3e-3, "{sd_log}");
        let sum = SizeSummary::of(&r);
        assert!((sum.mean_m / (m * (s * s / 2.0).exp()) - 1.0).abs() < 4e-3);
        // Truncation resamples inside the window.
        let t = RadiusDistribution::Lognormal {
            median_m: m,
            sigma: s,
            min_m: Some(1.5e-6),
            max_m: Some(3e-6),
        };
        let r = t.sample(10_000, 0.0, 1).unwrap();
        assert!(r.iter().all(|&x| (1.5e-6..=3e-6).contains(&x)));
        let u = RadiusDistribution::Uniform {
            min_m: 1.0,
            max_m: 3.0,
        };
        let s = SizeSummary::of(&u.sample(100_000, 0.0, 2).unwrap());
        // Mean 2, sd 2/√12 = 0.5774 (standard error 0.0018 of the mean).
        assert!((s.mean_m - 2.0).abs() < 0.01 && (s.sd_m - 0.5774).abs() < 0.01);
        assert!(s.min_m >= 1.0 && s.max_m <= 3.0);
    }

    #[test]
    fn summary_of_known_radii() {
        let s = SizeSummary::of(&[1.0, 1.0, 3.0, 3.0]);
        assert_eq!((s.mean_m, s.sd_m, s.size_ratio), (2.0, 1.0, 3.0));
        assert!((s.sauter_mean_m - 56.0 / 20.0).abs() < 1e-15);
        assert_eq!(s.scaled(2.0).mean_m, 4.0);
    }

    #[test]
    fn bad_distributions_name_their_keys() {
        let bad = RadiusDistribution::Discrete {
            radii_m: vec![1.0, -1.0],
            fractions: vec![0.5, 0.4],
        };
        let p = bad.problems().join("\n");
        assert!(p.contains("radii_m") && p.contains("sum to 0.9"), "{p}");
        let bad = RadiusDistribution::Uniform {
            min_m: 2.0,
            max_m: 1.0,
        };
        assert!(bad.problems()[0].contains("must not exceed"));
        let narrow = RadiusDistribution::Lognormal {
            median_m: 1.0,
            sigma: 0.01,
            min_m: Some(5.0),
            max_m: Some(6.0),
        };
        assert!(narrow.sample(10, 0.0, 1).unwrap_err().contains("widen"));
    }
}
