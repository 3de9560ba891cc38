//! Statistics of each metric over the frames of one analysis: the mean and its standard error
//! by block averaging, so that correlated frames (consecutive dumps of one run) are not
//! over-trusted.
//!
//! Blocking (Flyvbjerg & Petersen, J. Chem. Phys. 91, 461 (1989)): the n values are averaged
//! in blocks of b = 1, 2, 4, … consecutive frames (whole blocks only), and the standard error of
//! the mean at level b is s_b/√m over the m block means (s_b their sample standard deviation).
//! For independent frames every level estimates σ/√n; correlation makes the small-b levels too
//! small, rising to a plateau once blocks are longer than the correlation time. The reported
//! standard error is the largest over the levels with at least [`MIN_BLOCKS`] = 16 blocks (the
//! plateau; with fewer blocks the levels are too noisy and their maximum runs ~30 % high),
//! beside the naive b = 1 value. Fewer than 32 frames leave only b = 1.

use serde_json::{json, Value};

/// Fewest blocks a level needs to count.
pub const MIN_BLOCKS: usize = 16;

/// Columns of metrics.csv that identify a frame rather than measure it.
const IDENTITY: [&str; 4] = ["frame", "frame_in_file", "timestep", "n"];

/// The blocked standard error of the mean of `x`: (largest over the levels, naive b = 1, the
/// block length of the largest). None for fewer than two values.
pub fn blocked_standard_error(x: &[f64]) -> Option<(f64, f64, usize)> {
    if x.len() < 2 {
        return None;
    }
    let se_of = |means: &[f64]| {
        let m = means.len() as f64;
        let mean = means.iter().sum::<f64>() / m;
        let var = means.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (m - 1.0);
        (var / m).sqrt()
    };
    let naive = se_of(x);
    let (mut best, mut best_b) = (naive, 1);
    let mut b = 2;
    while x.len() / b >= MIN_BLOCKS {
        let means: Vec<f64> = x
            .chunks_exact(b)
            .map(|c| c.iter().sum::<f64>() / b as f64)
            .collect();
        let se = se_of(&means);
        if se > best {
            (best, best_b) = (se, b);
        }
        b *= 2;
    }
    Some((best, naive, best_b))
}

/// Mean and blocked standard error of every numeric metric of a metrics.csv (one row per
/// frame, in frame order) that is defined in every frame and not the same in all (settings
/// columns and constants carry no statistic); None with fewer than two frames.
pub fn frame_statistics(metrics_csv: &str) -> Option<Value> {
    let mut r = csv::Reader::from_reader(metrics_csv.as_bytes());
    let header: Vec<String> = r.headers().ok()?.iter().map(String::from).collect();
    let rows: Vec<Vec<String>> = r
        .records()
        .filter_map(|rec| rec.ok().map(|x| x.iter().map(String::from).collect()))
        .collect();
    if rows.len() < 2 {
        return None;
    }
    let mut columns = serde_json::Map::new();
    for (c, name) in header.iter().enumerate() {
        if IDENTITY.contains(&name.as_str()) {
            continue;
        }
        let values: Option<Vec<f64>> = rows
            .iter()
            .map(|row| {
                row.get(c)
                    .and_then(|v| v.parse::<f64>().ok())
                    .filter(|v| v.is_finite())
            })
            .collect();
        let Some(values) = values else { continue };
        // Settings (tolerance, bin width) and anything else the frames share are no statistic.
        if values.iter().all(|&v| v == values[0]) {
            continue;
        }
        let (se, naive, block) = blocked_standard_error(&values)?;
        columns.insert(
            name.clone(),
            json!({
                "mean": values.iter().sum::<f64>() / values.len() as f64,
                "standard_error": se,
                "naive_standard_error": naive,
                "block_frames": block,
            }),
        );
    }
    Some(json!({
        "frames": rows.len(),
        "definition": "per metrics.csv column defined in every frame and not the same in all: the mean over the frames and its standard error by block averaging (Flyvbjerg & Petersen 1989): the largest s_b/sqrt(m) over blocks of b = 1, 2, 4, ... consecutive frames with at least 16 blocks; naive_standard_error is b = 1",
        "columns": columns,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// An AR(1) series x_t = ρ x_{t−1} + √(1 − ρ²) ε_t of unit variance.
    fn ar1(n: usize, rho: f64, seed: u64) -> Vec<f64> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut normal = || {
            // Box–Muller.
            let (u, v): (f64, f64) = (rng.random(), rng.random());
            (-2.0 * (1.0 - u).ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
        };
        let mut x = normal();
        (0..n)
            .map(|_| {
                x = rho * x + (1.0 - rho * rho).sqrt() * normal();
                x
            })
            .collect()
    }

    #[test]
    fn blocking_recovers_the_standard_error_of_correlated_frames() {
        // Exact standard error of the mean of AR(1) for large n: σ/√n · √((1 + ρ)/(1 − ρ)).
        let n = 4096;
        // Measured: mean ratio 1.11 (ρ = 0) and 1.04 (ρ = 0.9), each series 0.92–1.29.
        for (rho, lo, hi) in [(0.0f64, 0.9, 1.25), (0.9, 0.9, 1.25)] {
            let exact = (1.0 / n as f64).sqrt() * ((1.0 + rho) / (1.0 - rho)).sqrt();
            let mut ratios = Vec::new();
            for seed in 0..8 {
                let (se, naive, _) = blocked_standard_error(&ar1(n, rho, seed)).unwrap();
                ratios.push(se / exact);
                if rho > 0.0 {
                    // The naive estimate misses the correlation by about √19 = 4.4.
                    assert!(naive < 0.4 * exact, "naive {naive} vs {exact}");
                }
            }
            let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
            assert!(
                mean > lo && mean < hi,
                "ρ = {rho}: blocked/exact = {ratios:?}"
            );
        }
        assert_eq!(blocked_standard_error(&[1.0]), None);
        let (se, naive, b) = blocked_standard_error(&[1.0, 3.0]).unwrap();
        assert_eq!((se, naive, b), (1.0, 1.0, 1));
    }

    #[test]
    fn statistics_cover_numeric_columns_and_skip_identities() {
        let csv = "frame,file,n,tol,z_mean,peak_g\n0,a,10,1e-6,6.0,3\n1,a,10,1e-6,6.5,\n2,a,10,1e-6,7.0,4\n";
        let s = frame_statistics(csv).unwrap();
        assert_eq!(s["frames"], 3);
        let c = s["columns"].as_object().unwrap();
        assert_eq!(c.keys().collect::<Vec<_>>(), ["z_mean"]);
        assert!((c["z_mean"]["mean"].as_f64().unwrap() - 6.5).abs() < 1e-15);
        assert!(
            (c["z_mean"]["naive_standard_error"].as_f64().unwrap() - 0.5 / 3f64.sqrt()).abs()
                < 1e-15
        );
        assert!(frame_statistics("frame,z_mean\n0,6\n").is_none());
    }
}
