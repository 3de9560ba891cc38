//! Steinhardt order of ideal structures against the exact values of docs/reference.md §4.

use granpack::analysis::frame::FrameAnalysis;
use granpack::analysis::rdf::{Bins, RdfSettings};
use granpack::analysis::settings::AnalysisSettings;
use granpack::analysis::steinhardt::{NeighbourRule, SteinhardtSettings};
use granpack::analysis::Length;
use granpack::synth::{cluster, icosahedron, lattice, random_rotation, Lattice};
use granpack::{Frame, SimBox};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

struct Expect {
    q4: f64,
    q6: f64,
    w6: f64,
}

fn settings(cutoff: f64) -> AnalysisSettings {
    AnalysisSettings {
        rdf: RdfSettings {
            r_max: Length::Diameters(2.0),
            bins: Bins::Width(Length::Diameters(0.01)),
            centres: None,
            precision: Default::default(),
            edge: Default::default(),
        },
        steinhardt: SteinhardtSettings {
            ls: vec![4, 6],
            wigner: true,
            rule: NeighbourRule::Cutoff(Length::Absolute(cutoff)),
        },
        ..Default::default()
    }
}

/// (frame index of particle) -> (q4, q6, w6, neighbours)
fn orders_of(frame: &Frame, cutoff: f64, particle: usize) -> (f64, f64, f64, u32) {
    let a = FrameAnalysis::compute(frame, &settings(cutoff)).unwrap();
    let p = &a.particles;
    let q4 = p.orders[0].1[particle];
    let q6 = p.orders[1].1[particle];
    let w6 = p.orders[1].3.as_ref().unwrap()[particle];
    (q4, q6, w6, p.neighbours[particle])
}

fn cases() -> Vec<(Lattice, f64, usize, Expect)> {
    // (structure, cutoff in nearest-neighbour distances, neighbours, exact values)
    vec![
        (
            Lattice::Fcc,
            1.2,
            12,
            Expect {
                q4: 0.19094,
                q6: 0.57452,
                w6: -0.013161,
            },
        ),
        (
            Lattice::Hcp,
            1.2,
            12,
            Expect {
                q4: 0.09722,
                q6: 0.48476,
                w6: -0.012442,
            },
        ),
        (
            Lattice::Bcc,
            1.05,
            8,
            Expect {
                q4: 0.50918,
                q6: 0.62854,
                w6: 0.013161,
            },
        ),
        // BCC second shell at 2/sqrt(3) = 1.1547 nn distances; third at 1.633.
        (
            Lattice::Bcc,
            1.4,
            14,
            Expect {
                q4: 0.03637,
                q6: 0.51069,
                w6: 0.013161,
            },
        ),
        (
            Lattice::Sc,
            1.2,
            6,
            Expect {
                q4: 0.76376,
                q6: 0.35355,
                w6: 0.013161,
            },
        ),
    ]
}

fn close(a: f64, b: f64, what: &str) {
    assert!((a - b).abs() < 1e-5, "{what}: got {a}, exact {b}");
}

#[test]
fn periodic_lattices_give_exact_values_for_every_particle() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for (kind, cutoff, nb, e) in cases() {
        let offset = [
            rng.random::<f64>() * 3.0,
            rng.random::<f64>() * 3.0,
            -rng.random::<f64>(),
        ];
        let f = lattice(kind, [4, 4, 4], offset);
        let a = FrameAnalysis::compute(&f, &settings(cutoff)).unwrap();
        for i in 0..f.len() {
            assert_eq!(a.particles.neighbours[i], nb as u32, "{kind:?} neighbours");
            close(a.particles.orders[0].1[i], e.q4, &format!("{kind:?} q4"));
            close(a.particles.orders[1].1[i], e.q6, &format!("{kind:?} q6"));
            close(
                a.particles.orders[1].3.as_ref().unwrap()[i],
                e.w6,
                &format!("{kind:?} w6"),
            );
            // Every particle has the same environment, so the average and global values agree.
            close(
                a.particles.orders[1].2[i],
                e.q6,
                &format!("{kind:?} avg q6"),
            );
        }
        let s6 = &a.steinhardt.orders[1];
        close(s6.mean.unwrap(), e.q6, "mean q6");
        close(s6.global.unwrap(), e.q6, "global q6");
        assert_eq!(s6.undefined, 0);
    }
}

#[test]
fn rotated_clusters_give_exact_values_for_the_centre() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for (kind, cutoff, nb, e) in cases() {
        for _ in 0..5 {
            let rot = random_rotation(&mut rng);
            let off = [
                rng.random::<f64>() * 4.0 - 2.0,
                rng.random::<f64>() * 4.0 - 2.0,
                rng.random::<f64>() * 4.0 - 2.0,
            ];
            let f = cluster(kind, cutoff, &rot, off);
            assert_eq!(f.len(), nb + 1);
            let (q4, q6, w6, n) = orders_of(&f, cutoff, 0);
            assert_eq!(n, nb as u32);
            close(q4, e.q4, &format!("rotated {kind:?} q4"));
            close(q6, e.q6, &format!("rotated {kind:?} q6"));
            close(w6, e.w6, &format!("rotated {kind:?} w6"));
        }
    }
}

#[test]
fn icosahedron_gives_exact_values() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..5 {
        let f = icosahedron(
            &random_rotation(&mut rng),
            [rng.random(), rng.random(), rng.random()],
        );
        // Centre to vertex 1, vertex to vertex 1.0515: the cutoff takes the centre's 12 only
        // for the centre; its own value is what docs/reference.md tabulates.
        let (q4, q6, w6, n) = orders_of(&f, 1.02, 0);
        assert_eq!(n, 12);
        close(q4, 0.0, "icosahedron q4");
        close(q6, 0.66332, "icosahedron q6");
        close(w6, -0.169754, "icosahedron w6");
    }
}

#[test]
fn single_bond_gives_one_for_every_l() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..10 {
        let dir: [f64; 3] = [
            rng.random::<f64>() - 0.5,
            rng.random::<f64>() - 0.5,
            rng.random::<f64>() - 0.5,
        ];
        let norm = (dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]).sqrt();
        let p1 = [5.0, 5.0, 5.0];
        let p2 = [
            5.0 + dir[0] / norm,
            5.0 + dir[1] / norm,
            5.0 + dir[2] / norm,
        ];
        let f = Frame::new(
            SimBox::new([0.0; 3], [10.0; 3], [false; 3]),
            vec![p1, p2],
            vec![0.5, 0.5],
        );
        let mut s = settings(1.5);
        s.steinhardt.ls = vec![1, 2, 3, 4, 5, 6, 8, 12];
        s.rdf.r_max = Length::Absolute(2.0);
        let a = FrameAnalysis::compute(&f, &s).unwrap();
        for o in &a.particles.orders {
            close(o.1[0], 1.0, &format!("single bond q{}", o.0));
        }
    }
    // Along the pole exactly (polar angle 0): still 1, no NaN.
    let f = Frame::new(
        SimBox::new([0.0; 3], [10.0; 3], [false; 3]),
        vec![[5.0; 3], [5.0, 5.0, 6.0]],
        vec![0.5, 0.5],
    );
    let a = FrameAnalysis::compute(&f, &settings(1.5)).unwrap();
    close(a.particles.orders[1].1[0], 1.0, "polar bond q6");
}

#[test]
fn random_bonds_have_expected_q_squared() {
    // For N_b random bond directions E[q_l^2] = 1/N_b (docs/reference.md §4): a cluster of one centre and
    // N_b random neighbours on the unit sphere, many times.
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let nb = 10;
    let trials = 400;
    let mut sum = 0.0;
    for _ in 0..trials {
        let mut pos = vec![[20.0; 3]];
        for _ in 0..nb {
            let z: f64 = rng.random::<f64>() * 2.0 - 1.0;
            let phi: f64 = rng.random::<f64>() * std::f64::consts::TAU;
            let s = (1.0 - z * z).sqrt();
            pos.push([20.0 + s * phi.cos(), 20.0 + s * phi.sin(), 20.0 + z]);
        }
        let f = Frame::new(
            SimBox::new([0.0; 3], [40.0; 3], [false; 3]),
            pos,
            vec![0.05; nb + 1],
        );
        let mut s = settings(1.0 + 1e-9);
        s.rdf.r_max = Length::Absolute(2.5);
        let a = FrameAnalysis::compute(&f, &s).unwrap();
        assert_eq!(a.particles.neighbours[0], nb as u32);
        sum += a.particles.orders[1].1[0].powi(2);
    }
    let mean = sum / trials as f64;
    // Standard error of q6² for 10 bonds is about 0.1/sqrt(400) * ~1 = 0.005.
    assert!(
        (mean - 0.1).abs() < 0.02,
        "E[q6^2] = {mean}, expected 1/N_b = 0.1"
    );
}

#[test]
fn every_neighbour_rule_finds_the_fcc_shell() {
    // knn:12, contacts (touching spheres of diameter 1) and first-min all pick the 12 nearest.
    let f = lattice(Lattice::Fcc, [4, 4, 4], [0.3, 0.1, 0.7]);
    for rule in ["knn:12", "contacts", "first-min", "cutoff:1.2d"] {
        let mut s = settings(1.2);
        s.steinhardt.rule = rule.parse().unwrap();
        let a = FrameAnalysis::compute(&f, &s).unwrap();
        assert!(a.particles.neighbours.iter().all(|&n| n == 12), "{rule}");
        close(a.steinhardt.orders[1].mean.unwrap(), 0.57452, rule);
        close(a.steinhardt.orders[1].averaged_mean.unwrap(), 0.57452, rule);
    }
}

#[test]
fn particle_without_neighbours_has_no_value_and_is_counted() {
    // An FCC cluster plus one far-away particle.
    let mut f = cluster(
        Lattice::Fcc,
        1.2,
        &[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        [0.0; 3],
    );
    f.positions.push([2.0, 2.0, 2.0]);
    f.radii.push(0.5);
    f.ids.push(99);
    let a = FrameAnalysis::compute(&f, &settings(1.2)).unwrap();
    let last = f.len() - 1;
    assert_eq!(a.particles.neighbours[last], 0);
    assert!(a.particles.orders[1].1[last].is_nan() && a.particles.orders[1].2[last].is_nan());
    assert_eq!(a.steinhardt.orders[1].undefined, 1);
    let defined: Vec<f64> = a.particles.orders[1]
        .1
        .iter()
        .copied()
        .filter(|v| !v.is_nan())
        .collect();
    let mean = defined.iter().sum::<f64>() / defined.len() as f64;
    assert!((a.steinhardt.orders[1].mean.unwrap() - mean).abs() < 1e-15);
}
