//! `--centres`: g(r) from a random subset of its centres, with bootstrap standard errors of what
//! is read off it. All centres give the exact g(r) with zero error; a subset's counts are those
//! of the weighted all-pairs sweep over the same centres; the choice depends on the seed only;
//! and over many seeds the stated error covers the exact value at about the stated rate and
//! matches the actual seed-to-seed spread.

use granpack::analysis::frame::FrameAnalysis;
use granpack::analysis::rdf::{Bins, CentreSample, Rdf, RdfSettings, SampleSize};
use granpack::analysis::settings::AnalysisSettings;
use granpack::analysis::Length;
use granpack::neighbours::Neighbours;
use granpack::synth::{dense_random_packing, ideal_gas};
use granpack::{Frame, SimBox};

fn settings(centres: Option<CentreSample>) -> RdfSettings {
    RdfSettings {
        r_max: Length::Diameters(3.0),
        bins: Bins::Width(Length::Diameters(0.02)),
        centres,
        precision: Default::default(),
        edge: Default::default(),
    }
}

fn sampled(f: f64, seed: u64) -> Option<CentreSample> {
    Some(CentreSample {
        size: SampleSize::Fraction(f),
        seed,
    })
}

/// Sample standard deviation (n − 1).
fn sample_sd(v: &[f64]) -> f64 {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
}

fn rdf(frame: &Frame, s: &RdfSettings) -> Rdf {
    let nb = Neighbours::build(frame, s.r_max.resolve(frame.mean_diameter())).unwrap();
    Rdf::compute(frame, &nb, s).unwrap()
}

#[test]
fn all_centres_are_the_exact_g_with_no_error_and_subsets_are_reproducible() {
    let frame = dense_random_packing(1500, 0.55, 4, 400);
    let exact = rdf(&frame, &settings(None));
    let all = rdf(&frame, &settings(sampled(1.0, 9)));
    assert_eq!(all.counts, exact.counts);
    assert_eq!(all.ideal, exact.ideal);
    assert_eq!(all.centres, exact.centres);
    let e = all.errors().unwrap();
    assert_eq!((e.peak_g, e.cn_first_min, e.fraction), (0.0, 0.0, 1.0));
    assert!(exact.errors().is_none());

    let a = rdf(&frame, &settings(sampled(0.2, 3)));
    assert_eq!(a.centres, 300);
    // The density is all particles' (not the subset's): ideal counts scale with the centres.
    for (x, y) in a.ideal.iter().zip(&exact.ideal) {
        assert!((x / y - 0.2).abs() < 1e-12);
    }
    // Same seed, same counts, on one thread or two; another seed, other centres.
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let b = one.install(|| rdf(&frame, &settings(sampled(0.2, 3))));
    assert_eq!(a.counts, b.counts);
    assert_eq!(a.errors(), b.errors());
    let c = rdf(&frame, &settings(sampled(0.2, 4)));
    assert_ne!(a.counts, c.counts);
    // A count instead of a fraction.
    let d = rdf(
        &frame,
        &settings(Some(CentreSample {
            size: SampleSize::Count(250),
            seed: 3,
        })),
    );
    assert_eq!(d.centres, 250);
    assert!(d.counts.iter().sum::<u64>() > 0);
}

#[test]
fn a_subset_of_an_ideal_gas_is_flat_and_its_counts_are_the_pairs_of_its_centres() {
    let frame = ideal_gas(4000, SimBox::new([0.0; 3], [16.0; 3], [true; 3]), 0.5, 5);
    let s = settings(sampled(0.1, 1));
    let r = rdf(&frame, &s);
    // g of the ideal gas is 1; from 400 centres the shells 1.5-3 d hold enough pairs to see it.
    let (lo, hi) = (75, 150);
    let counts: u64 = r.counts[lo..hi].iter().sum();
    let ideal: f64 = r.ideal[lo..hi].iter().sum();
    let g = counts as f64 / ideal;
    assert!((g - 1.0).abs() < 4.0 / (counts as f64).sqrt(), "g = {g}");
    // The groups of the error estimate partition the counts and the centres (that the counts
    // are the pairs of the chosen centres is the grid's unit test, against the weighted sweep).
    let sample = r.sample.as_ref().unwrap();
    let by_groups: u64 = sample.group_counts.iter().flatten().sum();
    assert_eq!(by_groups, r.counts.iter().sum::<u64>());
    assert_eq!(sample.group_centres.iter().sum::<u64>(), r.centres);
    assert_eq!(sample.eligible, 4000);
}

/// The coverage of the stated error: 200 seeds of a 15 % subset of an 8000-sphere random
/// packing (1200 centres). At 2 SE the normal rate is 95.4 %; the error is itself estimated
/// from 20 groups, so the test asks for 88 % for peak g and CN (measured: 94 % and 93.5 %) and
/// 80 % for the smoothed value at the minimum, which a noisier curve biases low (measured
/// 91.5 %). The stated error must also be the actual spread: the mean SE over seeds within a
/// factor 1.5 of the sample standard deviation of the estimates (measured: 0.139 vs 0.133 for
/// peak g, 0.57 vs 0.58 for CN, 0.0149 vs 0.0127 for g at the minimum).
#[test]
fn the_stated_error_covers_the_exact_value_at_the_stated_rate() {
    let frame = dense_random_packing(8000, 0.58, 1, 400);
    let exact = rdf(&frame, &settings(None)).metrics();
    let seeds = 200;
    let mut hits = [0usize; 3];
    let mut estimates = [vec![], vec![], vec![]];
    let mut stated = [0.0f64; 3];
    let nb = Neighbours::build(&frame, 3.0 * frame.mean_diameter()).unwrap();
    for seed in 0..seeds {
        let r = Rdf::compute(&frame, &nb, &settings(sampled(0.15, seed))).unwrap();
        let m = r.metrics();
        let e = r.errors().unwrap();
        for (k, (value, truth, se)) in [
            (m.peak_g, exact.peak_g, e.peak_g),
            (m.cn_first_min, exact.cn_first_min, e.cn_first_min),
            (m.first_min_g, exact.first_min_g, e.first_min_g),
        ]
        .into_iter()
        .enumerate()
        {
            hits[k] += usize::from((value - truth).abs() <= 2.0 * se);
            estimates[k].push(value);
            stated[k] += se / seeds as f64;
        }
    }
    let rate = hits.map(|h| h as f64 / seeds as f64);
    eprintln!(
        "coverage at 2 SE over {seeds} seeds: peak_g {}, cn {}, first_min_g {}",
        rate[0], rate[1], rate[2]
    );
    assert!(
        rate[0] >= 0.88 && rate[1] >= 0.88 && rate[2] >= 0.80,
        "{rate:?}"
    );
    for k in 0..3 {
        let sd = sample_sd(&estimates[k]);
        eprintln!("metric {k}: stated SE {} vs spread {sd}", stated[k]);
        assert!(
            stated[k] < 1.5 * sd && stated[k] > sd / 1.5,
            "metric {k}: stated {} vs spread {sd}",
            stated[k]
        );
    }
}

fn analysis(frame: &Frame, centres: Option<CentreSample>) -> FrameAnalysis {
    let s = AnalysisSettings {
        rdf: settings(centres),
        ..AnalysisSettings::default()
    };
    s.validate().unwrap();
    FrameAnalysis::compute(frame, &s).unwrap()
}

/// Contacts, Z and q_l under `--centres` are over a sample of the particles, from bonds the
/// centre sweep collected: with every particle sampled they are the exact numbers (with zero
/// error; only the averaged q̄_l, which needs every neighbour's bonds, is left out); a sample's
/// particle table holds the sampled particles alone, each with exactly its values in the full
/// analysis; rattler removal (a chain through all particles) is refused.
#[test]
fn particle_metrics_of_a_sample_are_the_sampled_particles_exact_values() {
    let frame = dense_random_packing(1500, 0.6, 4, 400);
    let exact = analysis(&frame, None);
    let all = analysis(&frame, sampled(1.0, 9));
    assert_eq!(all.contacts.z_mean, exact.contacts.z_mean);
    assert_eq!(all.contacts.pairs, exact.contacts.pairs);
    assert_eq!(all.contacts.no_contact, exact.contacts.no_contact);
    assert!(exact.contacts.z_mean > 4.0);
    let close = |a: Option<f64>, b: Option<f64>| (a.unwrap() - b.unwrap()).abs() < 1e-12;
    assert!(close(
        all.contacts.mean_overlap_over_d,
        exact.contacts.mean_overlap_over_d
    ));
    for (a, b) in all.steinhardt.orders.iter().zip(&exact.steinhardt.orders) {
        assert!(
            close(a.mean, b.mean) && close(a.global, b.global),
            "l = {}",
            a.l
        );
        assert!(a.averaged_mean.is_none() && b.averaged_mean.is_some());
    }
    assert_eq!(all.steinhardt.bonds, exact.steinhardt.bonds);
    let s = all.sample.as_ref().unwrap();
    assert_eq!((s.particles, s.eligible, s.z_mean_se), (1500, 1500, 0.0));
    assert!(s.q_mean_se.iter().all(|&(_, se)| se == Some(0.0)));
    assert!(exact.sample.is_none());

    let part = analysis(&frame, sampled(0.2, 3));
    let p = &part.particles;
    assert_eq!(p.ids.len(), 300);
    let row_of: std::collections::HashMap<u64, usize> = exact
        .particles
        .ids
        .iter()
        .enumerate()
        .map(|(k, &id)| (id, k))
        .collect();
    let (mut contacts, mut q6) = (0.0, 0.0);
    for (k, id) in p.ids.iter().enumerate() {
        let e = row_of[id];
        assert_eq!(p.contacts[k], exact.particles.contacts[e], "id {id}");
        assert_eq!(p.neighbours[k], exact.particles.neighbours[e], "id {id}");
        let (a, b) = (p.orders[1].1[k], exact.particles.orders[1].1[e]);
        assert!((a - b).abs() < 1e-12, "id {id}: q6 {a} vs {b}");
        contacts += p.contacts[k] as f64;
        q6 += a;
    }
    // The summaries are the means over the sampled rows.
    assert!((part.contacts.z_mean - contacts / 300.0).abs() < 1e-12);
    assert!((part.steinhardt.orders[1].mean.unwrap() - q6 / 300.0).abs() < 1e-12);
    // Same seed, same numbers on one thread.
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let again = one.install(|| analysis(&frame, sampled(0.2, 3)));
    assert_eq!(again.particles.ids, p.ids);
    assert_eq!(
        again.steinhardt.orders[1].mean,
        part.steinhardt.orders[1].mean
    );
    assert_eq!(
        again.sample.unwrap().z_mean_se,
        part.sample.unwrap().z_mean_se
    );

    let refused = AnalysisSettings {
        rdf: settings(sampled(0.2, 3)),
        rattlers: Some(4),
        ..AnalysisSettings::default()
    };
    assert_eq!(
        refused.validate(),
        Err(granpack::analysis::settings::SettingsError::RattlersWithCentres)
    );
}

/// The coverage of the particle means' stated error s/√m·√(1 − f): 200 seeds of a 15 % sample
/// of an 8000-sphere packing. The sample mean of m = 1200 values is close to normal, so 2 SE
/// should cover the exact mean in about 95 % of seeds (asked: 90 %; measured: Z 95 %, q4
/// 96.5 %, q6 92.5 %), and the mean stated SE should be the seeds' spread (within 20 %;
/// measured: 0.0378 vs 0.0397 for Z, 0.00184 vs 0.00175 for q4, 0.00155 vs 0.00172 for q6).
#[test]
fn the_particle_means_stated_error_covers_the_exact_mean() {
    let frame = dense_random_packing(8000, 0.6, 2, 400);
    let exact = analysis(&frame, None);
    let truth = [
        exact.contacts.z_mean,
        exact.steinhardt.orders[0].mean.unwrap(),
        exact.steinhardt.orders[1].mean.unwrap(),
    ];
    let seeds = 200;
    let mut hits = [0usize; 3];
    let mut estimates = [vec![], vec![], vec![]];
    let mut stated = [0.0f64; 3];
    for seed in 0..seeds {
        let a = analysis(&frame, sampled(0.15, seed));
        let s = a.sample.as_ref().unwrap();
        for (k, (value, se)) in [
            (a.contacts.z_mean, s.z_mean_se),
            (
                a.steinhardt.orders[0].mean.unwrap(),
                s.q_mean_se[0].1.unwrap(),
            ),
            (
                a.steinhardt.orders[1].mean.unwrap(),
                s.q_mean_se[1].1.unwrap(),
            ),
        ]
        .into_iter()
        .enumerate()
        {
            hits[k] += usize::from((value - truth[k]).abs() <= 2.0 * se);
            estimates[k].push(value);
            stated[k] += se / seeds as f64;
        }
    }
    let rate = hits.map(|h| h as f64 / seeds as f64);
    eprintln!(
        "coverage at 2 SE over {seeds} seeds: Z {}, q4 {}, q6 {}",
        rate[0], rate[1], rate[2]
    );
    assert!(rate.iter().all(|&r| r >= 0.90), "{rate:?}");
    for k in 0..3 {
        let sd = sample_sd(&estimates[k]);
        eprintln!("metric {k}: stated SE {} vs spread {sd}", stated[k]);
        assert!(
            stated[k] < 1.2 * sd && stated[k] > sd / 1.2,
            "metric {k}: stated {} vs spread {sd}",
            stated[k]
        );
    }
}

/// `--fast REL` chooses the share of centres from a pilot so that the stated relative errors of
/// peak g, CN, Z and the mean q_l are at most REL; a threshold finer than a subsample can give
/// takes every centre (the exact numbers, errors 0); thresholds outside (0, 1) are refused.
#[test]
fn fast_chooses_a_share_whose_stated_errors_meet_the_threshold() {
    use granpack::analysis::fast::PILOT_CENTRES;
    let frame = dense_random_packing(8000, 0.6, 3, 400);
    let fast = |t: f64| {
        analysis(
            &frame,
            Some(CentreSample {
                size: SampleSize::ErrorBelow(t),
                seed: 5,
            }),
        )
    };
    // CN's error is the largest (its first minimum moves by whole bins): about 4 % at a
    // quarter of 8000 spheres, so 10 % is a threshold a subsample can meet here.
    let a = fast(0.1);
    let choice = a.fast.as_ref().unwrap();
    assert_eq!(choice.pilot_centres, PILOT_CENTRES);
    assert!(choice.fraction > 0.0 && choice.fraction < 1.0, "{choice:?}");
    let e = a.rdf.errors().unwrap();
    assert!((e.fraction - choice.fraction).abs() < 1e-3);
    let s = a.sample.as_ref().unwrap();
    let relative = [
        e.peak_g / a.rdf_metrics.peak_g,
        e.cn_first_min / a.rdf_metrics.cn_first_min,
        s.z_mean_se / a.contacts.z_mean,
        s.q_mean_se[1].1.unwrap() / a.steinhardt.orders[1].mean.unwrap(),
    ];
    assert!(relative.iter().all(|&r| r <= 0.1), "{relative:?}");
    assert!(
        a.warnings.iter().all(|w| !w.contains("--fast")),
        "{:?}",
        a.warnings
    );
    assert!(
        choice.predicted.values().all(|&p| p <= 0.1 / 1.2),
        "{choice:?}"
    );
    // Deterministic: the same seed, the same choice and numbers.
    let b = fast(0.1);
    assert_eq!(b.fast.unwrap().fraction, choice.fraction);
    assert_eq!(b.rdf.counts, a.rdf.counts);

    let exact = analysis(&frame, None);
    let fine = fast(1e-4);
    assert_eq!(fine.fast.as_ref().unwrap().fraction, 1.0);
    assert_eq!(fine.rdf.counts, exact.rdf.counts);
    assert_eq!(fine.contacts.z_mean, exact.contacts.z_mean);
    assert_eq!(fine.rdf.errors().unwrap().peak_g, 0.0);

    for bad in [0.0, 1.0, -0.1, f64::NAN] {
        let s = AnalysisSettings {
            rdf: settings(Some(CentreSample {
                size: SampleSize::ErrorBelow(bad),
                seed: 0,
            })),
            ..AnalysisSettings::default()
        };
        assert_eq!(
            s.validate(),
            Err(granpack::analysis::settings::SettingsError::Fast)
        );
    }
}

/// On the command line: `--fast` says what it chose (stderr and summary.json) and refuses
/// `--centres` beside it.
#[test]
fn fast_on_the_command_line_reports_its_choice() {
    let dir = std::env::temp_dir().join(format!("granpack-fast-{}", std::process::id()));
    let file = dir.join("dense.dump");
    std::fs::create_dir_all(&dir).unwrap();
    let bin = env!("CARGO_BIN_EXE_granpack");
    let ok = std::process::Command::new(bin)
        .args([
            "synth", "dense", "-n", "6000", "--phi", "0.58", "--seed", "2", "-o",
        ])
        .arg(&file)
        .status()
        .unwrap();
    assert!(ok.success());
    let out = dir.join("out");
    let o = std::process::Command::new(bin)
        .arg("analyse")
        .arg(&file)
        .args(["--fast", "0.05", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(
        stderr.contains("--fast 0.05:") && stderr.contains("chose --centres"),
        "{stderr}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let fast = &summary["frames"][0]["fast"];
    assert_eq!(fast["threshold"], 0.05);
    assert!(fast["fraction"].as_f64().unwrap() > 0.0, "{fast}");
    let both = std::process::Command::new(bin)
        .arg("analyse")
        .arg(&file)
        .args(["--fast", "0.05", "--centres", "0.1"])
        .output()
        .unwrap();
    assert_eq!(both.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&both.stderr).contains("cannot be used with"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The tradeoff's subsampled-centres rows: the exact reference, one row per share and `--fast`,
/// each share used as asked, errors and stated errors defined, and both files written.
#[test]
fn the_tradeoff_measures_each_share_against_the_exact_analysis() {
    use granpack::study::tradeoff::{measure_centres, CENTRES_SHARES};
    let dir =
        std::env::temp_dir().join(format!("granpack-tradeoff-centres-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let rows = measure_centres(&[5000], 2, &AnalysisSettings::default(), &dir, &|_| {}).unwrap();
    assert_eq!(rows.len(), 4 + CENTRES_SHARES.len());
    assert_eq!(rows[0].setting, "exact");
    assert_eq!((rows[0].error, rows[0].fraction), ([0.0; 4], 1.0));
    for (r, f) in rows[1..].iter().zip(CENTRES_SHARES) {
        assert_eq!(r.setting, format!("--centres {f}"));
        assert!((r.fraction - f).abs() < 1e-3, "{r:?}");
        assert!(r
            .error
            .iter()
            .chain(&r.stated)
            .all(|x| x.is_finite() && *x >= 0.0));
        assert!(r.stated.iter().all(|&x| x > 0.0), "{r:?}");
    }
    assert_eq!(rows[rows.len() - 3].setting, "--fast 0.05");
    // The f32 sweeps: every centre, bonds in f64 (so Z and Q6 exact); f32-exact's g(r) is the
    // f64 one, so its peak and CN are exact too, and its changed pairs are among its edge pairs.
    let (f32s, exact32) = (&rows[rows.len() - 2], &rows[rows.len() - 1]);
    assert_eq!(f32s.setting, "--sweep-precision f32");
    assert_eq!(exact32.setting, "--sweep-precision f32-exact");
    assert_eq!((f32s.error[2], f32s.error[3]), (0.0, 0.0), "{f32s:?}");
    assert_eq!(exact32.error, [0.0; 4], "{exact32:?}");
    let (t, t32) = (exact32.rounding.unwrap(), f32s.rounding.unwrap());
    assert!(
        t.edge > 0 && t.edge == t32.edge && t.changed <= t.edge,
        "{t:?}"
    );
    assert_eq!(exact32.pairs, rows[0].pairs);
    let csv = std::fs::read_to_string(dir.join("tradeoff_centres.csv")).unwrap();
    assert_eq!(csv.lines().count(), rows.len() + 1);
    let md = std::fs::read_to_string(dir.join("tradeoff_centres.md")).unwrap();
    assert!(md.contains("| 5000 | --centres 0.1 |"), "{md}");
    assert!(
        md.contains("| 5000 | --sweep-precision f32-exact |"),
        "{md}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
