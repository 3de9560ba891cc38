//! `--fast REL`: the cheapest subsample of centres (`--centres`) whose stated relative standard
//! error on peak g(r), CN, Z and every mean q_l is at most REL.
//!
//! A pilot analysis with m₀ = max([`PILOT_CENTRES`], N/200) centres gives each metric's value x
//! and standard error s₀ at f₀ = m₀/M. Both error models (the bootstrap of the g(r) numbers and
//! the sample-mean error of Z and q_l) scale with the sampled share f as √((1 − f)/f): a
//! bootstrap or sample-mean error is σ/√m times the finite-population factor √(1 − f), and
//! m = f M. So s(f) = s₀ √((1 − f) f₀ / (f (1 − f₀))), and s(f)/|x| ≤ REL/[`MARGIN`] holds for
//! f ≥ 1/(1 + c), c = (REL/(MARGIN r₀))² (1 − f₀)/f₀, r₀ = s₀/|x|. The chosen share is the
//! largest over the metrics (at least f₀); above [`EXACT_ABOVE`] the full-stencil sweep of a
//! subsample costs what the exact sweep does, so every centre is used (errors 0). The analysis
//! states its own errors; when one still exceeds REL (the pilot's error is itself an estimate),
//! that analysis is the next pilot, up to [`MAX_ROUNDS`] analyses, and a metric still above
//! REL after them is named in a warning.

use super::frame::{FastChoice, FrameAnalysis};
use super::rdf::{CentreSample, SampleSize};
use super::settings::{AnalysisError, AnalysisSettings, Cancel};
use crate::setting::Setting;

/// Fewest centres of the pilot: enough for its 20 error groups to hold 100 centres each.
pub const PILOT_CENTRES: u64 = 2000;
/// The chosen share aims at REL / MARGIN, so that the noise of the pilot's error estimate
/// (20 groups: ~16 % relative) rarely lifts the final error above REL.
pub const MARGIN: f64 = 1.25;
/// Above this share, every centre is used.
pub const EXACT_ABOVE: f64 = 0.5;
/// Most analyses after the pilot.
pub const MAX_ROUNDS: usize = 3;

/// The share f that brings a relative error r₀ at share f₀ down to `target` (see the module).
pub fn share_for(relative_se: f64, f0: f64, target: f64) -> f64 {
    if !(relative_se > 0.0) || f0 >= 1.0 {
        return f0;
    }
    let c = (target / relative_se).powi(2) * (1.0 - f0) / f0;
    (1.0 / (1.0 + c)).max(f0)
}

/// The relative error at share f of one that is r₀ at share f₀.
pub fn scaled_se(relative_se: f64, f0: f64, f: f64) -> f64 {
    if f >= 1.0 {
        return 0.0;
    }
    relative_se * ((1.0 - f) * f0 / (f * (1.0 - f0))).sqrt()
}

/// The largest share any of `metrics` (name, value, stated error at share `f_now`) needs to
/// reach the relative error `target`, at least `floor`, with the metric that needs it; None
/// when none needs more than `f_now`.
fn largest_share(
    metrics: &[(String, f64, f64)],
    f_now: f64,
    target: f64,
    floor: f64,
) -> Option<(f64, String)> {
    metrics
        .iter()
        .map(|(name, v, se)| (share_for(se / v.abs(), f_now, target).max(floor), name))
        .filter(|&(need, _)| need > f_now)
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(need, name)| (need, name.clone()))
}

/// The metrics `--fast` bounds, with value and stated error, of a subsampled analysis.
fn bounded(a: &FrameAnalysis) -> Vec<(String, f64, f64)> {
    let mut out = Vec::new();
    if let Some(e) = a.rdf.errors() {
        out.push(("peak_g".into(), a.rdf_metrics.peak_g, e.peak_g));
        out.push((
            "cn_first_min".into(),
            a.rdf_metrics.cn_first_min,
            e.cn_first_min,
        ));
    }
    if let Some(s) = &a.sample {
        out.push(("z_mean".into(), a.contacts.z_mean, s.z_mean_se));
        for (o, (l, se)) in a.steinhardt.orders.iter().zip(&s.q_mean_se) {
            if let (Some(v), Some(se)) = (o.mean, se) {
                out.push((format!("q{l}_mean"), v, *se));
            }
        }
    }
    // A relative error needs a value away from 0 (Z of a gas) and a defined error.
    out.retain(|(_, v, se)| v.abs() > 1e-12 && se.is_finite());
    out
}

/// Analyses `frame` with the share of centres `--fast threshold` asks for.
pub fn compute(
    frame: &crate::frame::Frame,
    settings: &AnalysisSettings,
    threshold: f64,
    seed: u64,
    cancel: &dyn Cancel,
) -> Result<FrameAnalysis, AnalysisError> {
    let with = |size| {
        let mut s = settings.clone();
        s.rdf.centres = Some(CentreSample { size, seed });
        s
    };
    let n = frame.len() as u64;
    let pilot_centres = PILOT_CENTRES.max(n / 200);
    let (fraction, pilot_used, limiting, pilot_errors): (
        f64,
        u64,
        String,
        Vec<(String, f64, f64)>,
    ) = if 2 * pilot_centres >= n {
        (
            1.0,
            0,
            "none (a small frame: all centres)".to_string(),
            Default::default(),
        )
    } else {
        let pilot = super::pipeline::run(frame, &with(SampleSize::Count(pilot_centres)), cancel)?;
        let f0 = pilot.rdf.errors().map_or(1.0, |e| e.fraction);
        let metrics = bounded(&pilot);
        let (mut f, limiting) = largest_share(&metrics, f0, threshold / MARGIN, 0.0)
            .unwrap_or((f0, String::from("none")));
        if f > EXACT_ABOVE {
            f = 1.0;
        }
        let relative = metrics
            .iter()
            .map(|(name, v, se)| (name.clone(), se / v.abs(), f0))
            .collect();
        (f, pilot.rdf.centres, limiting, relative)
    };
    // The pilot's errors are estimates too (CN's above all: its first minimum moves by whole
    // bins in a small sample), so a result whose stated error is still too large serves as the
    // next pilot, up to MAX_ROUNDS analyses.
    let (mut fraction, mut limiting, mut rounds) = (fraction, limiting, 0);
    let mut a = loop {
        rounds += 1;
        let a = super::pipeline::run(frame, &with(SampleSize::Fraction(fraction)), cancel)?;
        let f_now = a.rdf.errors().map_or(1.0, |e| e.fraction);
        let over: Vec<_> = bounded(&a)
            .into_iter()
            .filter(|(_, v, se)| se / v.abs() > threshold)
            .collect();
        let mut next = fraction;
        if let Some((need, name)) = largest_share(&over, f_now, threshold / MARGIN, 1.5 * f_now) {
            if need > next {
                (next, limiting) = (need, name);
            }
        }
        if next == fraction || rounds == MAX_ROUNDS {
            break a;
        }
        fraction = if next > EXACT_ABOVE { 1.0 } else { next };
    };
    for (name, v, se) in bounded(&a) {
        if se / v.abs() > threshold {
            a.warnings.push(format!(
                "{}: the stated relative error of {name} is {:.3} %, above the {:.3} % asked for after {rounds} analyses: use {} with a larger share",
                Setting::Fast.with(threshold),
                100.0 * se / v.abs(),
                100.0 * threshold,
                Setting::Centres
            ));
        }
    }
    let predicted = pilot_errors
        .into_iter()
        .map(|(name, r0, f0)| (name, scaled_se(r0, f0, fraction)))
        .collect();
    a.fast = Some(FastChoice {
        threshold,
        pilot_centres: pilot_used,
        fraction,
        limiting,
        predicted,
        rounds,
    });
    Ok(a)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_share_meets_the_target_exactly_on_the_error_model() {
        for (r0, f0, target) in [(0.05, 0.01, 0.01), (0.2, 0.002, 0.005), (0.01, 0.05, 0.02)] {
            let f = share_for(r0, f0, target);
            assert!(f >= f0 && f <= 1.0);
            if f > f0 {
                // Back through the model: the error at f is the target.
                assert!(
                    (scaled_se(r0, f0, f) - target).abs() < 1e-12 * target,
                    "{r0} {f0}"
                );
            } else {
                assert!(scaled_se(r0, f0, f0) <= target);
            }
        }
        // An error already below the target keeps the pilot's share; all centres have none.
        assert_eq!(share_for(0.001, 0.01, 0.01), 0.01);
        assert_eq!(scaled_se(0.3, 0.01, 1.0), 0.0);
        // The model itself: the error falls as sqrt((1 - f)/f), 1/sqrt(10) for f 0.01 -> ~0.1.
        let s = scaled_se(1.0, 0.01, 0.1);
        assert!((s - (0.9f64 / 0.1 * 0.01 / 0.99).sqrt()).abs() < 1e-15);
    }
}
