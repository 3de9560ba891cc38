//! Radical Voronoi cells, regions of interest and rattlers through the whole analysis:
//! cells that tile periodic, walled and tilted boxes at every density; a dense packing carved
//! into a cylinder inside a mostly empty box, analysed with and without `--region`; and a
//! lattice with a known chain of rattlers.

use granpack::analysis::frame::FrameAnalysis;
use granpack::analysis::rdf::{Bins, RdfSettings};
use granpack::analysis::region::Region;
use granpack::analysis::settings::AnalysisSettings;
use granpack::analysis::Length;
use granpack::io::{write_dump_frame, NumberStyle};
use granpack::synth::{dense_random_packing, ideal_gas, lattice, Lattice};
use granpack::{Frame, SimBox};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::process::Command;

fn with_voronoi() -> AnalysisSettings {
    // A short g(r), so that small walled boxes still have centres.
    AnalysisSettings {
        voronoi: true,
        rdf: RdfSettings {
            r_max: Length::Diameters(1.5),
            bins: Bins::Count(50),
            centres: None,
            precision: Default::default(),
            edge: Default::default(),
        },
        ..Default::default()
    }
}

fn volumes(f: &Frame) -> Vec<f64> {
    let a = FrameAnalysis::compute(f, &with_voronoi()).unwrap();
    a.particles.voronoi.unwrap().volume
}

fn assert_tiles(f: &Frame, what: &str) {
    let v = volumes(f);
    let sum: f64 = v.iter().sum();
    let box_v = f.simbox.volume();
    assert!(
        ((sum - box_v) / box_v).abs() < 1e-10,
        "{what}: Σ V = {sum} vs box {box_v} (rel {:e})",
        (sum - box_v) / box_v
    );
    assert!(v.iter().all(|&x| x > 0.0), "{what}: empty cell");
}

/// Radii scaled by factors in [lo, 1]: a polydisperse packing without new overlaps.
fn polydisperse(mut f: Frame, lo: f64, seed: u64) -> Frame {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let r: Vec<f64> = f
        .radii
        .iter()
        .map(|&r| r * rng.random_range(lo..=1.0))
        .collect();
    f.radii = r.into();
    f
}

#[test]
fn cells_tile_the_box_from_dilute_to_dense_and_polydisperse() {
    // φ 0.05 (ideal gas of d = 1), 0.3 and 0.6 (relaxed dense packings), 0.74 (FCC), each
    // also polydisperse.
    let gas = ideal_gas(800, SimBox::periodic_cube(20.3), 0.5, 4);
    let mid = dense_random_packing(800, 0.3, 5, 50);
    let dense = dense_random_packing(800, 0.6, 6, 200);
    let fcc = lattice(Lattice::Fcc, [4, 4, 4], [0.3, 0.1, 0.2]);
    for (f, name) in [(gas, "gas"), (mid, "0.3"), (dense, "0.6"), (fcc, "fcc")] {
        assert_tiles(&f, name);
        assert_tiles(
            &polydisperse(f.clone(), 0.5, 9),
            &format!("{name} polydisperse"),
        );
        // Walls on some axes, then all.
        for periodic in [[true, true, false], [false; 3]] {
            let mut w = f.clone();
            w.simbox.periodic = periodic;
            assert_tiles(&w, &format!("{name} walls {periodic:?}"));
        }
    }
}

#[test]
fn cells_tile_the_box_with_a_thirty_fold_size_range_and_overlaps() {
    // Radii 0.05 to 1.5 placed at random: spheres overlap, some centres lie outside their own
    // cell (a face with h < 0) and a small sphere inside a big one can have no cell at all.
    let mut f = ideal_gas(1500, SimBox::periodic_cube(12.0), 0.5, 11);
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    f.radii = (0..f.len())
        .map(|_| rng.random_range(0.05..=1.5))
        .collect::<Vec<f64>>()
        .into();
    for periodic in [[true; 3], [false; 3]] {
        f.simbox.periodic = periodic;
        let v = volumes(&f);
        let (sum, box_v) = (v.iter().sum::<f64>(), f.simbox.volume());
        assert!(
            (sum - box_v).abs() < 1e-10 * box_v,
            "{periodic:?}: Σ V = {sum} vs {box_v}"
        );
        assert!(v.iter().all(|&x| x >= 0.0));
    }
}

#[test]
fn cells_tile_a_tilted_box() {
    let mut f = dense_random_packing(600, 0.55, 7, 100);
    let l = f.simbox.lengths()[0];
    let b = f.simbox.clone().with_tilt([0.3 * l, -0.2 * l, 0.1 * l]);
    f.positions = f.positions.iter().map(|&p| b.wrap(p)).collect();
    f.simbox = b;
    assert_tiles(&polydisperse(f, 0.6, 3), "tilted");
}

#[test]
fn local_phi_of_a_lattice_is_its_packing_fraction() {
    let f = lattice(Lattice::Bcc, [3, 3, 3], [0.0; 3]);
    let a = FrameAnalysis::compute(&f, &with_voronoi()).unwrap();
    let v = a.voronoi.unwrap();
    let exact = std::f64::consts::PI * 3f64.sqrt() / 8.0;
    assert!((v.phi_voronoi - exact).abs() < 1e-12);
    assert!((v.local_phi_mean - exact).abs() < 1e-12);
    assert!(v.local_phi_sd < 1e-12);
    assert_eq!(v.k_gamma, None, "no spread, no k");
}

/// A dense random packing carved into a cylinder (axis z through the middle of its cube,
/// radius half the cube, height the cube) and placed in a walled box three cube edges wide and
/// tall: 27 times the cube, more than 30 times the cylinder.
fn packing_in_a_cylinder() -> (Frame, f64, f64) {
    let src = dense_random_packing(6000, 0.58, 11, 300);
    let l = src.simbox.lengths()[0];
    let radius = l / 2.0;
    let mut pos = Vec::new();
    for p in src.positions.iter() {
        let (dx, dy) = (p[0] - l / 2.0, p[1] - l / 2.0);
        if dx * dx + dy * dy <= radius * radius {
            pos.push([p[0] + l, p[1] + l, p[2] + l]);
        }
    }
    let n = pos.len();
    let b = SimBox::new([0.0; 3], [3.0 * l; 3], [false; 3]);
    (Frame::new(b, pos, vec![0.5; n]), l, radius)
}

fn write(f: &Frame, name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("granpack-test-regions-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    let mut out = std::fs::File::create(&path).unwrap();
    write_dump_frame(&mut out, f, None, None, NumberStyle::Full).unwrap();
    path
}

#[test]
fn a_cylinder_region_gives_the_packing_its_own_density() {
    let (f, l, radius) = packing_in_a_cylinder();
    // The region: the cylinder, 1 d in from its side and ends (its surface layer is ordered
    // and, cut from a periodic packing, has half-spheres missing).
    let spec = format!(
        "cylinder:z,{},{},{},{},{}",
        1.5 * l,
        1.5 * l,
        radius - 1.0,
        l + 1.0,
        2.0 * l - 1.0
    );
    let region: Region = spec.parse().unwrap();
    let mut s = AnalysisSettings {
        region: Some(region),
        ..Default::default()
    };
    s.rdf = RdfSettings {
        r_max: Length::Diameters(3.0),
        bins: Bins::Width(Length::Diameters(0.02)),
        centres: None,
        precision: Default::default(),
        edge: Default::default(),
    };
    let a = FrameAnalysis::compute(&f, &s).unwrap();
    assert!(a.warnings.is_empty(), "{:?}", a.warnings);
    let r = a.region.as_ref().unwrap();
    // φ of the region against the packing it was cut from (0.58, counted by centres).
    assert!((r.phi - 0.58).abs() < 0.02, "region φ {}", r.phi);
    // g between 2 d and 3 d: 1 within its statistical error (a few per cent here).
    let g = a.rdf.g();
    let (lo, hi) = ((2.0 / 0.02) as usize, (3.0 / 0.02) as usize);
    let counts: u64 = a.rdf.counts[lo..hi].iter().sum();
    let ideal: f64 = a.rdf.ideal[lo..hi].iter().sum();
    let mean = counts as f64 / ideal;
    let err = 3.0 / (counts as f64).sqrt() + 0.02;
    assert!((mean - 1.0).abs() < err, "g over 2-3 d = {mean} ± {err}");
    assert!(
        g[lo..hi].iter().all(|&x| x > 0.6 && x < 1.4),
        "{:?}",
        &g[lo..hi]
    );
    // The contact peak is the real one, near r = d.
    assert!((a.rdf_metrics.peak_r_over_d - 1.0).abs() < 0.05);

    // The command line, with and without the region.
    let path = write(&f, "cylinder.dump");
    let bin = env!("CARGO_BIN_EXE_granpack");
    let plain = Command::new(bin)
        .args(["analyse", path.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert!(plain.status.success());
    let stderr = String::from_utf8_lossy(&plain.stderr);
    assert!(
        stderr.contains("warning") && stderr.contains("--region"),
        "no warning without a region: {stderr}"
    );
    let v_plain: serde_json::Value = serde_json::from_slice(&plain.stdout).unwrap();
    let before = &v_plain["frames"][0];
    assert!(before["warnings"].as_array().is_some_and(|w| !w.is_empty()));
    let with = Command::new(bin)
        .args([
            "analyse",
            path.to_str().unwrap(),
            "--json",
            "--region",
            &spec,
        ])
        .output()
        .unwrap();
    assert!(with.status.success());
    assert!(
        !String::from_utf8_lossy(&with.stderr).contains("warning"),
        "{}",
        String::from_utf8_lossy(&with.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&with.stdout).unwrap();
    let frame = &v["frames"][0];
    assert_eq!(frame["region"]["region"], spec.as_str());
    assert_eq!(v["settings"]["region"], spec.as_str());
    assert!(frame["region"]["particles"].as_u64().unwrap() > 1000);
    // The same region as an intersection: the cylinder over the whole box height, cut to the
    // same ends by a slab. Every number is the same; only the region's name differs.
    let combined = format!(
        "cylinder:z,{},{},{},-1e9,1e9 & box:-1e9,1e9,-1e9,1e9,{},{}",
        1.5 * l,
        1.5 * l,
        radius - 1.0,
        l + 1.0,
        2.0 * l - 1.0
    );
    let out = Command::new(bin)
        .args([
            "analyse",
            path.to_str().unwrap(),
            "--json",
            "--region",
            &combined,
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v2: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let f2 = &v2["frames"][0];
    let unnamed = |v: &serde_json::Value| {
        let mut v = v.clone();
        v["rdf"]["region"] = serde_json::Value::Null;
        v
    };
    let (a2, a1) = (unnamed(f2), unnamed(frame));
    for key in ["rdf", "contacts", "steinhardt"] {
        assert_eq!(a2[key], a1[key], "{key}");
    }
    for key in ["particles", "volume", "phi"] {
        assert_eq!(f2["region"][key], frame["region"][key], "{key}");
    }
    assert!(f2["region"]["region"].as_str().unwrap().contains('&'));
    eprintln!(
        "cylinder: without --region peak r/d {} g_peak {} cn {}; with: peak r/d {} g_peak {} cn {} region φ {}",
        before["rdf"]["peak_r_over_d"],
        before["rdf"]["peak_g"],
        before["rdf"]["cn_first_min"],
        frame["rdf"]["peak_r_over_d"],
        frame["rdf"]["peak_g"],
        frame["rdf"]["cn_first_min"],
        frame["region"]["phi"]
    );
}

#[test]
fn rattlers_are_removed_recursively() {
    // Simple cubic, spacing = diameter 1, periodic 5×5×5: Z = 6 everywhere. Removing three
    // neighbours of A = (2,2,2) leaves it 3 contacts; removing two of B = (3,2,2)'s leaves B
    // 4, one of them A: B becomes a rattler only once A is gone. Every other particle keeps
    // at least 4 after both are gone.
    let removed = [[1, 2, 2], [2, 1, 2], [2, 2, 1], [3, 1, 2], [3, 2, 1]];
    let mut pos = Vec::new();
    for z in 0..5 {
        for y in 0..5 {
            for x in 0..5 {
                if !removed.contains(&[x, y, z]) {
                    pos.push([x as f64 + 0.25, y as f64 + 0.25, z as f64 + 0.25]);
                }
            }
        }
    }
    let n = pos.len();
    let f = Frame::new(SimBox::periodic_cube(5.0), pos.clone(), vec![0.5; n]);
    let s = AnalysisSettings {
        rattlers: Some(4),
        ..Default::default()
    };
    let a = FrameAnalysis::compute(&f, &s).unwrap();
    let flagged: Vec<[f64; 3]> = (0..n)
        .filter(|&i| a.particles.rattler.as_ref().unwrap()[i])
        .map(|i| pos[i])
        .collect();
    assert_eq!(flagged, vec![[2.25, 2.25, 2.25], [3.25, 2.25, 2.25]]);
    let r = a.rattlers.unwrap();
    assert!((r.rattler_fraction - 2.0 / n as f64).abs() < 1e-15);
    // Z over the rest, counted by brute force: contacts between non-rattlers.
    let is_r = |p: &[f64; 3]| flagged.contains(p);
    let mut bonds = 0usize;
    for i in 0..n {
        if is_r(&pos[i]) {
            continue;
        }
        for j in 0..n {
            if i == j || is_r(&pos[j]) {
                continue;
            }
            let d2: f64 = (0..3)
                .map(|k| {
                    let mut d = pos[i][k] - pos[j][k];
                    d -= 5.0 * (d / 5.0).round();
                    d * d
                })
                .sum();
            bonds += (d2 <= 1.0 + 1e-9) as usize;
        }
    }
    let z = bonds as f64 / (n - 2) as f64;
    assert!(
        (r.z_non_rattler - z).abs() < 1e-12,
        "{} vs {z}",
        r.z_non_rattler
    );
    assert!((r.delta_z - (z - 6.0)).abs() < 1e-12);
}

#[test]
fn xi_puts_the_contact_peak_at_one_for_every_size_pair() {
    // Bidisperse: radii 0.5 and 0.3, half each, relaxed to φ 0.62 (overlaps below 1e-3).
    let radii: Vec<f64> = (0..3000)
        .map(|i| if i % 2 == 0 { 0.5 } else { 0.3 })
        .collect();
    let f = granpack::synth::dense_random_packing_of(radii, 0.62, 3, 400);
    let s = AnalysisSettings {
        xi: granpack::analysis::settings::XiFrames::Every(granpack::analysis::xi::XiSettings {
            classes: Some(granpack::analysis::xi::SizeClasses::Auto),
            ..Default::default()
        }),
        ..Default::default()
    };
    let a = FrameAnalysis::compute(&f, &s).unwrap();
    let x = a.xi.as_ref().unwrap();
    assert_eq!(x.classes.len(), 2);
    assert_eq!(x.pairs.len(), 4);
    for (ca, cb, r, z) in &x.pairs {
        let m = r.metrics();
        assert!(
            (m.peak_r - 1.0).abs() <= 0.01,
            "class pair {ca}-{cb}: peak at ξ = {}",
            m.peak_r
        );
        assert!(*z >= 0.0);
    }
    // In r/d the size pairs smear the contact peak; in ξ it is sharp.
    let all = x.all.metrics();
    assert!((all.peak_r - 1.0).abs() <= 0.01, "{}", all.peak_r);
    // Contacts per class pair add up to each class's Z, and those to the frame's.
    let zs: f64 = x
        .classes
        .iter()
        .map(|c| c.z_mean * c.particles as f64)
        .sum::<f64>()
        / f.len() as f64;
    assert!(
        (zs - a.contacts.z_mean).abs() < 1e-12,
        "{zs} vs {}",
        a.contacts.z_mean
    );
}

#[test]
fn xi_of_an_ideal_gas_is_one() {
    // Polydisperse ideal gas: g(ξ) = 1 on average at every ξ (the normalisation is exact).
    let mut f = ideal_gas(20000, SimBox::periodic_cube(30.0), 0.5, 8);
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let r: Vec<f64> = (0..f.len()).map(|_| rng.random_range(0.2..0.8)).collect();
    f.radii = r.into();
    let s = AnalysisSettings {
        xi: granpack::analysis::settings::XiFrames::Every(granpack::analysis::xi::XiSettings {
            dxi: 0.1,
            classes: Some(granpack::analysis::xi::SizeClasses::Edges(vec![0.4, 0.6])),
            ..Default::default()
        }),
        ..Default::default()
    };
    let a = FrameAnalysis::compute(&f, &s).unwrap();
    let x = a.xi.unwrap();
    for (ca, cb, r, _) in x
        .pairs
        .iter()
        .chain(std::iter::once(&(9, 9, x.all.clone(), 0.0)))
    {
        let counts: u64 = r.counts[5..].iter().sum();
        let ideal: f64 = r.ideal[5..].iter().sum();
        let ratio = counts as f64 / ideal;
        assert!(
            (ratio - 1.0).abs() < 4.0 / (counts as f64).sqrt() + 0.002,
            "{ca}-{cb}: {ratio} over {counts} pairs"
        );
    }
}

#[test]
fn averaged_w_of_a_bravais_lattice_is_its_w() {
    // Every site of a Bravais lattice has the same q_lm, so the averaged q̄_lm equal them and
    // ŵ of the average is ŵ itself: FCC ŵ4 = −0.159317, ŵ6 = −0.013161 (Steinhardt 1983).
    let f = lattice(Lattice::Fcc, [3, 3, 3], [0.1, 0.2, 0.3]);
    let mut s = AnalysisSettings::default();
    s.steinhardt.wigner = true;
    let a = FrameAnalysis::compute(&f, &s).unwrap();
    for ((l, avg), o) in a.particles.averaged_w.iter().zip(&a.particles.orders) {
        let w = o.3.as_ref().unwrap();
        for i in 0..f.len() {
            assert!((avg[i] - w[i]).abs() < 1e-12, "l = {l}");
        }
    }
    let w4 = a.steinhardt.orders[0].averaged_w_mean.unwrap();
    let w6 = a.steinhardt.orders[1].averaged_w_mean.unwrap();
    assert!(
        (w4 + 0.159317).abs() < 1e-6 && (w6 + 0.013161).abs() < 1e-6,
        "{w4} {w6}"
    );
}

#[test]
fn voronoi_neighbours_are_the_first_shell_of_lattices() {
    // Face-sharing neighbours: FCC 12, BCC 14 (8 + 6), SC 6; Q4, Q6 of docs/reference.md §4.
    for (kind, reps, bonds, q4, q6) in [
        (Lattice::Fcc, [3, 3, 3], 12.0, 0.19094, 0.57452),
        (Lattice::Bcc, [3, 3, 3], 14.0, 0.03637, 0.51069),
        (Lattice::Sc, [4, 4, 4], 6.0, 0.76376, 0.35355),
    ] {
        let f = lattice(kind, reps, [0.05, 0.1, 0.15]);
        let mut s = AnalysisSettings::default();
        s.steinhardt.rule = "voronoi".parse().unwrap();
        let a = FrameAnalysis::compute(&f, &s).unwrap();
        assert!(
            (a.steinhardt.mean_neighbours - bonds).abs() < 1e-12,
            "{kind:?}"
        );
        let o = &a.steinhardt.orders;
        assert!((o[0].mean.unwrap() - q4).abs() < 1e-5, "{kind:?} q4");
        assert!((o[1].mean.unwrap() - q6).abs() < 1e-5, "{kind:?} q6");
    }
    // The truncated octahedron of edge e has 6 squares (e² each) and 8 hexagons (3√3/2 e²): a
    // square is 1/(6 + 12√3) = 0.037 of the surface, a hexagon 0.097. min_area = 0.05 drops the
    // squares (the 6 second neighbours) and keeps the 8 nearest.
    let f = lattice(Lattice::Bcc, [3, 3, 3], [0.0; 3]);
    let mut s = AnalysisSettings::default();
    s.steinhardt.rule = "voronoi:min_area=0.05".parse().unwrap();
    let a = FrameAnalysis::compute(&f, &s).unwrap();
    assert!((a.steinhardt.mean_neighbours - 8.0).abs() < 1e-12);
    assert!((a.steinhardt.orders[1].mean.unwrap() - 0.62854).abs() < 1e-5);
    assert!("voronoi:min_area=1.5"
        .parse::<granpack::analysis::steinhardt::NeighbourRule>()
        .is_err());
}

/// q_l of bond directions `n` with weights `w` by the addition theorem,
/// q_l² = Σ_f Σ_g w_f w_g P_l(n_f · n_g) / (Σ w)², which needs no spherical harmonic.
fn q_by_addition_theorem(l: usize, n: &[[f64; 3]], w: &[f64]) -> f64 {
    let p = |x: f64| match l {
        4 => (35.0 * x.powi(4) - 30.0 * x * x + 3.0) / 8.0,
        6 => (231.0 * x.powi(6) - 315.0 * x.powi(4) + 105.0 * x * x - 5.0) / 16.0,
        _ => unreachable!(),
    };
    let total: f64 = w.iter().sum();
    let mut s = 0.0;
    for (a, wa) in n.iter().zip(w) {
        for (b, wb) in n.iter().zip(w) {
            s += wa * wb * p(a[0] * b[0] + a[1] * b[1] + a[2] * b[2]);
        }
    }
    s.sqrt() / total
}

#[test]
fn face_area_weighted_order_of_bcc_is_the_minkowski_value() {
    // The BCC cell, a truncated octahedron of edge e: 8 hexagons (3√3/2 e²) towards
    // (±1, ±1, ±1)/√3 and 6 squares (e²) along the axes. Weighted by area (Mickel et al. 2013),
    // q_l follows from those normals and areas alone.
    let mut normals = Vec::new();
    let mut areas = Vec::new();
    let t = 1.0 / 3f64.sqrt();
    for k in 0..8 {
        let s = |b: usize| if k >> b & 1 == 1 { t } else { -t };
        normals.push([s(0), s(1), s(2)]);
        areas.push(1.5 * 3f64.sqrt());
    }
    for a in 0..3 {
        for sign in [-1.0, 1.0] {
            let mut n = [0.0; 3];
            n[a] = sign;
            normals.push(n);
            areas.push(1.0);
        }
    }
    let f = lattice(Lattice::Bcc, [3, 3, 3], [0.05, 0.1, 0.15]);
    let mut s = AnalysisSettings::default();
    s.steinhardt.rule = "voronoi:weighted".parse().unwrap();
    assert_eq!(s.steinhardt.rule.to_string(), "voronoi:weighted");
    let a = FrameAnalysis::compute(&f, &s).unwrap();
    for (k, l) in [(0, 4), (1, 6)] {
        let expect = q_by_addition_theorem(l, &normals, &areas);
        let q = &a.particles.orders[k].1;
        for (i, v) in q.iter().enumerate() {
            assert!((v - expect).abs() < 1e-10, "q{l} of {i}: {v} vs {expect}");
        }
        // Unweighted, the same 14 directions count alike.
        let plain = q_by_addition_theorem(l, &normals, &[1.0; 14]);
        let o = &a.steinhardt.orders[k];
        assert!((o.global.unwrap() - expect).abs() < 1e-10, "Q{l}");
        assert!(
            (plain - [0.03637, 0.51069][k]).abs() < 1e-5,
            "q{l} unweighted {plain}"
        );
        assert!((expect - plain).abs() > 1e-3, "weights change q{l}");
    }
    // FCC: 12 equal faces, so the weights change nothing.
    let f = lattice(Lattice::Fcc, [3, 3, 3], [0.05, 0.1, 0.15]);
    let mut s = AnalysisSettings::default();
    s.steinhardt.rule = "voronoi:min_area=0.01,weighted".parse().unwrap();
    assert_eq!(
        s.steinhardt.rule.to_string(),
        "voronoi:min_area=0.01,weighted"
    );
    let a = FrameAnalysis::compute(&f, &s).unwrap();
    assert!((a.steinhardt.orders[1].mean.unwrap() - 0.57452).abs() < 1e-5);
    assert!("voronoi:heavy"
        .parse::<granpack::analysis::steinhardt::NeighbourRule>()
        .is_err());
}

#[test]
fn a_region_larger_than_a_periodic_box_is_the_box_once() {
    // A cylinder of radius 50 around a periodic box 10 wide holds every point of it once: the
    // same φ and g(r) as the whole box (a region's volume once counted the disc's 7.85e4).
    let f = lattice(Lattice::Sc, [10, 10, 10], [0.1, 0.2, 0.3]);
    assert!(f.simbox.periodic.iter().all(|&p| p));
    let whole = FrameAnalysis::compute(&f, &AnalysisSettings::default()).unwrap();
    for spec in ["cylinder:z,5,5,50,0,10", "box:-5,15,-5,15,-5,15"] {
        let settings = AnalysisSettings {
            region: Some(spec.parse::<Region>().unwrap()),
            ..Default::default()
        };
        let a = FrameAnalysis::compute(&f, &settings).unwrap();
        let reg = a.region.as_ref().unwrap();
        assert!(
            (reg.volume - f.simbox.volume()).abs() < 1e-9,
            "{spec}: {}",
            reg.volume
        );
        let phi_box = std::f64::consts::PI / 6.0;
        assert!((reg.phi - phi_box).abs() < 1e-12, "{spec}: φ {}", reg.phi);
        let (g, g_whole) = (a.rdf.g(), whole.rdf.g());
        for (k, (x, y)) in g.iter().zip(&g_whole).enumerate() {
            assert!(
                (x - y).abs() <= 1e-9 * y.abs().max(1.0),
                "{spec}: bin {k}: {x} vs {y}"
            );
        }
    }
}
