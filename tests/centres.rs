//! `--centres`: g(r) from a random subset of its centres, with bootstrap standard errors of what
//! is read off it. All centres give the exact g(r) with zero error; a subset's counts are those
//! of the weighted all-pairs sweep over the same centres; the choice depends on the seed only;
//! and over many seeds the stated error covers the exact value at about the stated rate and
//! matches the actual seed-to-seed spread.

use granpack::analysis::rdf::{Bins, CentreSample, Rdf, RdfSettings, SampleSize};
use granpack::analysis::Length;
use granpack::neighbours::Neighbours;
use granpack::synth::{dense_random_packing, ideal_gas};
use granpack::{Frame, SimBox};

fn settings(centres: Option<CentreSample>) -> RdfSettings {
    RdfSettings {
        r_max: Length::Diameters(3.0),
        bins: Bins::Width(Length::Diameters(0.02)),
        centres,
    }
}

fn sampled(f: f64, seed: u64) -> Option<CentreSample> {
    Some(CentreSample {
        size: SampleSize::Fraction(f),
        seed,
    })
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
/// from 20 groups, so the test asks for 88 % for peak g and CN (measured: 93 % and 96.5 %) and
/// 80 % for the smoothed value at the minimum, which a noisier curve biases low (measured 87 %).
/// The stated error must also be the actual spread: the mean SE over seeds within a factor 1.5
/// of the sample standard deviation of the estimates (measured: 0.140 vs 0.150 for peak g,
/// 0.53 vs 0.47 for CN, 0.0153 vs 0.0139 for g at the minimum).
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
        let n = estimates[k].len() as f64;
        let mean = estimates[k].iter().sum::<f64>() / n;
        let sd = (estimates[k].iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        eprintln!("metric {k}: stated SE {} vs spread {sd}", stated[k]);
        assert!(
            stated[k] < 1.5 * sd && stated[k] > sd / 1.5,
            "metric {k}: stated {} vs spread {sd}",
            stated[k]
        );
    }
}
