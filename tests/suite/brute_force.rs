//! g(r), coordination and neighbour queries against O(N²) references that loop over every
//! periodic image explicitly.

use granpack::analysis::frame::FrameAnalysis;
use granpack::analysis::rdf::{Bins, EdgeCorrection, Rdf, RdfSettings};
use granpack::analysis::settings::AnalysisSettings;
use granpack::analysis::Length;
use granpack::neighbours::{NeighbourList, Neighbours};
use granpack::synth::{dense_random_packing, ideal_gas, shuffle_frame};
use granpack::{Frame, SimBox};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Every (i, j, image) distance below `r_max`, with i a centre; i == j only for non-zero images.
fn brute_distances(f: &Frame, r_max: f64, centre: &dyn Fn(usize) -> bool) -> Vec<(usize, f64)> {
    let b = &f.simbox;
    let l = b.lengths();
    let k: [i64; 3] = [0, 1, 2].map(|a| {
        if b.periodic[a] {
            (r_max / l[a]).ceil() as i64 + 1
        } else {
            0
        }
    });
    let mut out = Vec::new();
    for i in 0..f.len() {
        if !centre(i) {
            continue;
        }
        for j in 0..f.len() {
            for sx in -k[0]..=k[0] {
                for sy in -k[1]..=k[1] {
                    for sz in -k[2]..=k[2] {
                        if i == j && sx == 0 && sy == 0 && sz == 0 {
                            continue;
                        }
                        let s = [sx as f64 * l[0], sy as f64 * l[1], sz as f64 * l[2]];
                        let pj = f.positions[j];
                        let d = [0, 1, 2].map(|a| (pj[a] + s[a]) - f.positions[i][a]);
                        let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                        if r < r_max {
                            out.push((i, r));
                        }
                    }
                }
            }
        }
    }
    out
}

fn random_frame(n: usize, lengths: [f64; 3], periodic: [bool; 3], seed: u64) -> Frame {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let pos = (0..n)
        .map(|_| [0, 1, 2].map(|a| rng.random::<f64>() * lengths[a]))
        .collect();
    let radii = (0..n).map(|_| 0.03 + 0.02 * rng.random::<f64>()).collect();
    Frame::new(SimBox::new([0.0; 3], lengths, periodic), pos, radii)
}

/// Both estimators against brute force: the guard one counts from the centres at least r_max
/// inside the walls, the isotropic one from every particle (its pairs all lie in the box, as
/// its window is the box); in a periodic box they are one.
fn check_rdf(f: &Frame, r_max: f64, bins: usize) {
    let b = &f.simbox;
    let guard = |i: usize| {
        (0..3).all(|a| {
            b.periodic[a]
                || (f.positions[i][a] >= b.lo[a] + r_max && f.positions[i][a] <= b.hi[a] - r_max)
        })
    };
    let every = |_: usize| true;
    let estimators: [(EdgeCorrection, &dyn Fn(usize) -> bool); 2] = [
        (EdgeCorrection::Guard, &guard),
        (EdgeCorrection::Isotropic, &every),
    ];
    for (edge, centre) in estimators {
        let settings = RdfSettings {
            r_max: Length::Absolute(r_max),
            bins: Bins::Count(bins),
            centres: None,
            precision: Default::default(),
            edge,
        };
        let nb = Neighbours::build(f, r_max).unwrap();
        let rdf = Rdf::compute(f, &nb, &settings).unwrap();
        let mut hist = vec![0u64; bins];
        let dr = r_max / bins as f64;
        for (_, r) in brute_distances(f, r_max, centre) {
            hist[((r / dr) as usize).min(bins - 1)] += 1;
        }
        assert_eq!(
            rdf.counts,
            hist,
            "{edge}: pair histogram differs from brute force ({}, r_max {r_max})",
            b.flags_string()
        );
        let nc = (0..f.len()).filter(|&i| centre(i)).count() as u64;
        assert_eq!(rdf.centres, nc, "{edge}");
    }
}

#[test]
fn rdf_matches_brute_force_in_periodic_mixed_and_walled_boxes() {
    let cases = [
        ([1.0, 1.0, 1.0], [true; 3], 0.3),
        ([1.0, 1.2, 0.9], [true; 3], 0.449), // just below half the shortest width
        ([1.0, 1.0, 1.0], [true; 3], 0.499),
        ([1.0, 1.0, 1.0], [true; 3], 0.8), // beyond half the box: several images
        ([1.0, 1.0, 2.0], [true, true, false], 0.3),
        ([1.5, 1.0, 1.0], [false, true, false], 0.25),
        ([1.2, 1.2, 1.2], [false; 3], 0.3),
    ];
    for (seed, (l, p, r)) in cases.iter().enumerate() {
        let f = random_frame(150, *l, *p, seed as u64);
        check_rdf(&f, *r, 37);
    }
}

#[test]
fn neighbour_queries_match_brute_force() {
    for (seed, periodic) in [[true; 3], [true, false, true], [false; 3]]
        .iter()
        .enumerate()
    {
        let mut f = random_frame(300, [1.0, 0.8, 1.1], *periodic, 100 + seed as u64);
        shuffle_frame(&mut f, 5);
        let cutoff = 0.17;
        let nb = Neighbours::build(&f, 0.4).unwrap();
        let all = brute_distances(&f, 0.4, &|_| true);
        // all within cutoff, per particle: from one tree query each, and from the g(r) sweep
        let tree_list = NeighbourList::within(&nb, cutoff).unwrap();
        let rdf_settings = RdfSettings {
            // Walls leave few centres at this range: the bonds of every particle must still come.
            r_max: Length::Absolute(0.3),
            bins: Bins::Count(40),
            centres: None,
            precision: Default::default(),
            edge: Default::default(),
        };
        let (swept_rdf, pairs) =
            Rdf::compute_with_pairs(&f, &nb, &rdf_settings, Some(cutoff), None, None).unwrap();
        let plain_rdf = Rdf::compute(&f, &nb, &rdf_settings).unwrap();
        assert_eq!(
            swept_rdf.counts, plain_rdf.counts,
            "collecting pairs changed g(r)"
        );
        let swept_list = NeighbourList::from_pairs(&nb, &pairs);
        for list in [&tree_list, &swept_list] {
            for i in 0..f.len() {
                let mut got: Vec<f64> = list
                    .of(nb.rank_of_particle(i))
                    .iter()
                    .map(|&q| {
                        let (a, b) = (
                            nb.points()[nb.point_of_rank(nb.rank_of_particle(i))],
                            nb.points()[q as usize],
                        );
                        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2))
                            .sqrt()
                    })
                    .collect();
                let mut want: Vec<f64> = all
                    .iter()
                    .filter(|(c, r)| *c == i && *r <= cutoff)
                    .map(|x| x.1)
                    .collect();
                got.sort_by(f64::total_cmp);
                want.sort_by(f64::total_cmp);
                assert_eq!(got.len(), want.len(), "neighbour count of particle {i}");
                for (g, w) in got.iter().zip(&want) {
                    assert!((g - w).abs() < 1e-12);
                }
            }
        }
        // k nearest: the k-th distance
        let k = 7;
        let knn = NeighbourList::nearest(&nb, k).unwrap();
        for i in 0..f.len() {
            let r = nb.rank_of_particle(i);
            assert_eq!(knn.of(r).len(), k);
            let mut want: Vec<f64> = all.iter().filter(|(c, _)| *c == i).map(|x| x.1).collect();
            want.sort_by(f64::total_cmp);
            let p = nb.points()[nb.point_of_rank(r)];
            let kth = knn
                .of(r)
                .iter()
                .map(|&q| {
                    let b = nb.points()[q as usize];
                    ((p[0] - b[0]).powi(2) + (p[1] - b[1]).powi(2) + (p[2] - b[2]).powi(2)).sqrt()
                })
                .fold(0.0, f64::max);
            assert!(
                (kth - want[k - 1]).abs() < 1e-12,
                "k-th neighbour distance of {i}"
            );
        }
        // contacts: |r_ij| <= (r_i + r_j)(1 + tol)
        let tol = 1e-6;
        let contacts = NeighbourList::contacts(&nb, tol, f.max_radius()).unwrap();
        for i in 0..f.len() {
            let want = (0..f.len())
                .filter(|&j| j != i)
                .filter(|&j| {
                    let d = f.simbox.minimum_image(f.positions[i], f.positions[j]);
                    let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                    r <= (f.radii[i] + f.radii[j]) * (1.0 + tol)
                })
                .count();
            assert_eq!(
                contacts.of(nb.rank_of_particle(i)).len(),
                want,
                "contacts of {i}"
            );
        }
    }
}

#[test]
fn coordination_number_equals_direct_count_below_first_minimum() {
    let f = dense_random_packing(800, 0.55, 2, 300);
    let a = FrameAnalysis::compute(&f, &AnalysisSettings::default()).unwrap();
    let rc = a.rdf_metrics.cn_cutoff_r;
    assert!(a.rdf_metrics.cn_cutoff_r_over_d > 1.2 && a.rdf_metrics.cn_cutoff_r_over_d < 1.6);
    let direct = brute_distances(&f, rc, &|_| true).len() as f64 / f.len() as f64;
    assert!(
        (a.rdf_metrics.cn_first_min - direct).abs() < 1e-12,
        "CN {} vs direct {direct}",
        a.rdf_metrics.cn_first_min
    );
    // And the integral form 4πρ∫r²g dr with ρ = (N-1)/V over whole bins gives the same number.
    let rho = (f.len() as f64 - 1.0) / f.simbox.volume();
    let g = a.rdf.g();
    let kmax = (rc / a.rdf.dr).round() as usize;
    let integral: f64 = (0..kmax)
        .map(|k| {
            g[k] * 4.0 / 3.0
                * std::f64::consts::PI
                * (a.rdf.r_hi(k).powi(3) - a.rdf.r_lo(k).powi(3))
        })
        .sum::<f64>()
        * rho;
    assert!((integral - direct).abs() < 1e-9);
}

#[test]
fn ideal_gas_gives_g_of_one_for_small_n() {
    // N = 12: the N/(N-1) factor would show as a 9% bias.
    let n = 12;
    let mut total: Option<Rdf> = None;
    let settings = RdfSettings {
        r_max: Length::Absolute(0.45),
        bins: Bins::Count(9),
        centres: None,
        precision: Default::default(),
        edge: Default::default(),
    };
    for seed in 0..3000 {
        let f = ideal_gas(n, SimBox::periodic_cube(1.0), 0.01, seed);
        let nb = Neighbours::build(&f, 0.45).unwrap();
        let r = Rdf::compute(&f, &nb, &settings).unwrap();
        match total.as_mut() {
            None => total = Some(r),
            Some(t) => t.add(&r).unwrap(),
        }
    }
    let t = total.unwrap();
    let counts: u64 = t.counts.iter().sum();
    let ideal: f64 = t.ideal.iter().sum();
    let g_all = counts as f64 / ideal;
    let sigma = 1.0 / (counts as f64).sqrt();
    assert!(
        (g_all - 1.0).abs() < 4.0 * sigma,
        "overall g = {g_all} ± {sigma}"
    );
    // Bin by bin, within 5 sigma (Poisson).
    for k in 2..t.bins() {
        let g = t.counts[k] as f64 / t.ideal[k];
        let s = 1.0 / (t.ideal[k]).sqrt();
        assert!((g - 1.0).abs() < 5.0 * s, "bin {k}: g = {g} ± {s}");
    }
}

#[test]
fn coincident_particles_are_flagged_not_nan() {
    let mut f = random_frame(50, [1.0; 3], [true; 3], 9);
    f.positions[3] = f.positions[7];
    let a = FrameAnalysis::compute(&f, &AnalysisSettings::default()).unwrap();
    assert_eq!(a.info.coincident_pairs, 1);
    assert_eq!(a.steinhardt.zero_length_bonds, 2);
    for o in &a.particles.orders {
        for v in o.1.iter().chain(o.2.iter()) {
            // NaN only where a particle has no neighbours at all.
            assert!(v.is_finite() || v.is_nan());
        }
    }
    assert!(a.rdf.g().iter().all(|g| g.is_finite()));
    assert!(a
        .steinhardt
        .orders
        .iter()
        .all(|o| o.mean.unwrap().is_finite()));
}

#[test]
fn result_does_not_depend_on_particle_order() {
    let f = dense_random_packing(500, 0.5, 4, 200);
    let mut g = f.clone();
    shuffle_frame(&mut g, 77);
    let s = AnalysisSettings::default();
    let (a, b) = (
        FrameAnalysis::compute(&f, &s).unwrap(),
        FrameAnalysis::compute(&g, &s).unwrap(),
    );
    assert_eq!(a.rdf.counts, b.rdf.counts);
    assert_eq!(a.contacts.pairs, b.contacts.pairs);
    let q = |x: &FrameAnalysis| x.steinhardt.orders[1].mean.unwrap();
    assert!((q(&a) - q(&b)).abs() < 1e-12);
}
