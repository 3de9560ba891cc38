//! The command line as a user runs it.

use assert_cmd::Command;
use serde_json::Value;
use std::path::Path;

fn granpack() -> Command {
    crate::granpack_cli()
}

/// Runs `granpack analyse ARGS --json`, asserts success and returns the parsed summary.
fn analyse_json<I, S>(args: I) -> Value
where
    I: IntoIterator<Item = S>,
    S: AsRef<std::ffi::OsStr>,
{
    let out = granpack()
        .arg("analyse")
        .args(args)
        .arg("--json")
        .output()
        .unwrap();
    assert_success(&out);
    serde_json::from_slice(&out.stdout).unwrap()
}

/// Fails the test with the command's stderr unless it exited 0.
fn assert_success(out: &std::process::Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn fixture(name: &str) -> String {
    format!("{}/fixtures/{name}", crate::ROOT)
}

#[test]
fn analyse_prints_json_summary_with_definitions() {
    let v = analyse_json([fixture("liggghts_dense_1000.dump"), "--w".into()]);
    let f = &v["frames"][0];
    for key in [
        "file",
        "timestep",
        "n",
        "volume",
        "number_density",
        "mean_diameter",
        "phi_nominal",
    ] {
        assert!(!f[key].is_null(), "missing {key}");
    }
    for key in [
        "r_max",
        "dr",
        "normalisation",
        "peak_g",
        "peak_r_over_d",
        "first_min_g",
        "first_min_r_over_d",
        "cn_first_min",
    ] {
        assert!(!f["rdf"][key].is_null(), "missing rdf.{key}");
    }
    for key in [
        "tolerance",
        "z_mean",
        "no_contact",
        "mean_overlap_over_d",
        "max_overlap_over_d",
    ] {
        assert!(!f["contacts"][key].is_null(), "missing contacts.{key}");
    }
    assert_eq!(f["steinhardt"]["neighbours"], "cutoff:1.2d");
    for l in ["q4", "q6"] {
        for key in ["mean", "averaged_mean", "global", "undefined", "w_mean"] {
            assert!(
                !f["steinhardt"][l][key].is_null(),
                "missing steinhardt.{l}.{key}"
            );
        }
    }
    assert_eq!(f["n"], 1000);
    let d = f["mean_diameter"].as_f64().unwrap();
    assert!((d - 8e-5).abs() < 1e-12);
    assert!((f["phi_nominal"].as_f64().unwrap() - 0.58).abs() < 1e-4);
    assert!((f["rdf"]["dr"].as_f64().unwrap() / d - 0.01).abs() < 1e-9);
    // a dense packing: contact peak at r ≈ d, first minimum between 1.2 and 1.5 d
    let p = f["rdf"]["peak_r_over_d"].as_f64().unwrap();
    assert!((0.98..1.02).contains(&p), "peak at {p}");
    let m = f["rdf"]["first_min_r_over_d"].as_f64().unwrap();
    assert!((1.2..1.5).contains(&m), "first min at {m}");
}

#[test]
fn out_dir_holds_every_file_and_no_temporaries() {
    let dir = tempfile::tempdir().unwrap();
    let out = granpack()
        .args(["analyse", &fixture("three_frames.dump"), "--out"])
        .arg(dir.path())
        .args(["--frames", "0,2", "-q"])
        .output()
        .unwrap();
    assert_success(&out);
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    let mut sorted = names.clone();
    sorted.sort();
    assert_eq!(
        sorted,
        vec!["metrics.csv", "particles.csv", "rdf.csv", "summary.json"]
    );
    let metrics = std::fs::read_to_string(dir.path().join("metrics.csv")).unwrap();
    assert_eq!(metrics.lines().count(), 3, "header + 2 selected frames");
    assert!(metrics.lines().nth(2).unwrap().starts_with("2,"));
    let particles = std::fs::read_to_string(dir.path().join("particles.csv")).unwrap();
    assert!(particles.starts_with("frame,id,type,radius,contacts,neighbours,q4,q6,avg_q4,avg_q6\n"));
    assert_eq!(particles.lines().count(), 1 + 2 * 500);
    let rdf = std::fs::read_to_string(dir.path().join("rdf.csv")).unwrap();
    // 300 bins per frame plus the combined 'all' rows
    assert_eq!(rdf.lines().count(), 1 + 3 * 300);
    assert!(rdf.lines().last().unwrap().starts_with("all,"));
    let s: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(s["combined_rdf"]["frames"], 2);
    assert_eq!(s["complete"], true);
}

#[test]
fn truncated_file_keeps_earlier_frames_and_fails() {
    let dir = tempfile::tempdir().unwrap();
    let out = granpack()
        .args([
            "analyse",
            &fixture("bad/truncated_last_frame.dump"),
            "-q",
            "--rmax",
            "0.4",
            "--dr",
            "0.01",
            "--out",
        ])
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("truncated_last_frame.dump:23")
            && err.contains("frame 1")
            && err.contains("truncated"),
        "{err}"
    );
    assert!(
        err.contains("1 frame(s) before it were analysed and their results written"),
        "{err}"
    );
    let s: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(s["complete"], false);
    assert_eq!(s["frames"].as_array().unwrap().len(), 1);
    assert_eq!(s["frames"][0]["timestep"], 100);
}

#[test]
fn every_bad_fixture_fails_with_a_located_message() {
    let cases = [
        (
            "bad/duplicate_id.dump",
            "duplicate_id.dump:12: duplicate atom id 2",
        ),
        ("bad/empty.dump", "empty file"),
        (
            "bad/missing_radius.dump",
            "missing_radius.dump:9: no size column",
        ),
        (
            "bad/nan_coordinate.dump",
            "nan_coordinate.dump:11: expected a finite number for 'y'",
        ),
        (
            "bad/not_a_dump.csv",
            "not_a_dump.csv:1: a delimited table (header 'x,y,z') stores no box",
        ),
        (
            "bad/triclinic_tilted.dump",
            "triclinic_tilted.dump:5: tilted box (xy=0.1 xz=0.1 yz=0.1) with non-periodic axes",
        ),
        (
            "bad/wrong_atom_count.dump",
            "NUMBER OF ATOMS (line 4) says 4, found 3 atom lines",
        ),
        (
            "bad/zero_radius.dump",
            "zero_radius.dump:11: non-positive particle size",
        ),
    ];
    for (file, needle) in cases {
        let out = granpack()
            .args(["analyse", &fixture(file), "-q"])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1), "{file}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{file}: {err}");
        assert!(!err.contains("panicked"), "{file}: {err}");
    }
    let missing = granpack()
        .args(["analyse", "/nonexistent/x.dump", "-q"])
        .output()
        .unwrap();
    assert_eq!(missing.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("cannot open"));
    let usage = granpack()
        .args(["analyse", &fixture("fcc_4.dump"), "--neighbours", "near:3"])
        .output()
        .unwrap();
    assert_eq!(usage.status.code(), Some(2));
}

#[test]
fn walled_box_takes_every_particle_as_a_centre_and_says_so() {
    // The default: the box is the window, every particle a centre, the pairs weighted.
    let v = analyse_json([fixture("walled_1500.dump")]);
    let r = &v["frames"][0]["rdf"];
    let region = r["region"].as_str().unwrap();
    assert!(
        region.contains("every particle of the box with walls")
            && region.contains("isotropic edge correction"),
        "{region}"
    );
    assert_eq!(r["centres"].as_u64().unwrap(), 1500);
    assert_eq!(v["frames"][0]["boundary"], "pp pp ff");
    // The guard estimator, asked for: centres at least r_max inside the walls.
    let v = analyse_json([fixture("walled_1500.dump"), "--edge".into(), "guard".into()]);
    let r = &v["frames"][0]["rdf"];
    assert!(r["region"]
        .as_str()
        .unwrap()
        .contains("non-periodic faces (z)"));
    assert!(r["centres"].as_u64().unwrap() < 1500);
}

#[test]
fn lattice_fixture_reads_exact_q6_and_bins_agree_in_absolute_units() {
    let v = analyse_json([
        fixture("fcc_4.dump"),
        "--rmax".into(),
        "2".into(),
        "--dr".into(),
        "0.005".into(),
    ]);
    let q6 = v["frames"][0]["steinhardt"]["q6"]["mean"].as_f64().unwrap();
    assert!((q6 - 0.57452).abs() < 1e-5);
    assert_eq!(v["frames"][0]["rdf"]["bins"], 400);
}

#[test]
fn fixtures_are_reproducible() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("l.dump");
    let out = granpack()
        .args([
            "synth", "dense", "-n", "1000", "--phi", "0.58", "--seed", "1", "--scale", "8e-5",
            "--style", "liggghts", "-o",
        ])
        .arg(&p)
        .output()
        .unwrap();
    assert!(out.status.success());
    assert_eq!(
        std::fs::read(&p).unwrap(),
        std::fs::read(Path::new(&fixture("liggghts_dense_1000.dump"))).unwrap()
    );
}

#[test]
fn same_input_gives_same_bytes_with_one_and_two_threads() {
    let run = |threads: &str| {
        let dir = tempfile::tempdir().unwrap();
        let out = granpack()
            .args([
                "--threads",
                threads,
                "analyse",
                &fixture("dense_2000.dump"),
                "-q",
                "--w",
                "--out",
            ])
            .arg(dir.path())
            .output()
            .unwrap();
        assert!(out.status.success());
        ["rdf.csv", "particles.csv", "metrics.csv"]
            .map(|f| std::fs::read(dir.path().join(f)).unwrap())
    };
    assert_eq!(run("1"), run("2"));
}

#[test]
fn one_and_two_particle_frames_give_defined_or_empty_values_without_panic() {
    let dir = tempfile::tempdir().unwrap();
    let head = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS pp pp pp\n0 10\n0 10\n0 10\nITEM: ATOMS id x y z radius\n";
    let one = dir.path().join("one.dump");
    std::fs::write(&one, format!("{}1 5 5 5 0.5\n", head.replace("{n}", "1"))).unwrap();
    let two = dir.path().join("two.dump");
    std::fs::write(
        &two,
        format!("{}1 5 5 5 0.5\n2 5 5 5.9 0.5\n", head.replace("{n}", "2")),
    )
    .unwrap();
    let v = analyse_json([&one]);
    assert!(v["frames"][0]["rdf"]["peak_g"].is_null());
    assert_eq!(v["frames"][0]["steinhardt"]["q6"]["undefined"], 1);
    assert!(v["frames"][0]["steinhardt"]["q6"]["mean"].is_null());
    let v = analyse_json([&two]);
    // one bond: q_l = 1; one contact each with overlap 0.1 d
    assert!((v["frames"][0]["steinhardt"]["q6"]["mean"].as_f64().unwrap() - 1.0).abs() < 1e-12);
    assert!(
        (v["frames"][0]["contacts"]["mean_overlap_over_d"]
            .as_f64()
            .unwrap()
            - 0.1)
            .abs()
            < 1e-12
    );
    let out = granpack()
        .args(["analyse", "--neighbours", "first-min"])
        .arg(&one)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("too few particles"));
}

#[test]
fn coincident_particles_are_warned_about_on_stderr() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("same.dump");
    std::fs::write(
        &p,
        "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n3\nITEM: BOX BOUNDS pp pp pp\n0 10\n0 10\n0 10\nITEM: ATOMS id x y z radius\n1 5 5 5 0.5\n2 5 5 5 0.5\n3 2 2 2 0.5\n",
    )
    .unwrap();
    let out = granpack().args(["analyse", "-q"]).arg(&p).output().unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("1 pairs of particles at distance 0"));
}

/// `--profile`: the slices' exact solid fractions average to the crystal's φ, profile.csv holds
/// the summary's slices, and `--profile-range` limits them.
#[test]
fn a_profile_of_a_crystal_averages_to_its_phi_and_is_written_as_csv() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p");
    let o = granpack()
        .args([
            "analyse",
            "-q",
            &fixture("fcc_4.dump"),
            "--profile",
            "z:0.3d",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let f = &v["frames"][0];
    let slices = f["profile"]["slices"].as_array().unwrap();
    let (lo, hi) = (
        f["box_lo"][2].as_f64().unwrap(),
        f["box_hi"][2].as_f64().unwrap(),
    );
    let mean: f64 = slices
        .iter()
        .map(|s| {
            s["phi"].as_f64().unwrap() * (s["hi"].as_f64().unwrap() - s["lo"].as_f64().unwrap())
        })
        .sum::<f64>()
        / (hi - lo);
    assert!(
        (mean - f["phi_nominal"].as_f64().unwrap()).abs() < 1e-9,
        "{mean}"
    );
    let csv = std::fs::read_to_string(out.join("profile.csv")).unwrap();
    assert!(csv.starts_with("frame,axis,lo,hi,phi,"));
    assert_eq!(csv.lines().count(), slices.len() + 1);
    let o = granpack()
        .args([
            "analyse",
            "--json",
            &fixture("fcc_4.dump"),
            "--profile",
            "z:0.5d",
            "--profile-range",
            "1d,2d",
        ])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        v["frames"][0]["profile"]["slices"]
            .as_array()
            .unwrap()
            .len(),
        2
    );
    // Shells about the box's axis: out to the nearest face, their mean φ is the crystal's
    // within what the cylinder's edge cuts.
    let c = (hi - lo) / 2.0;
    let radial = format!("radial:z,{c},{c},0.25d");
    let o = granpack()
        .args([
            "analyse",
            "--json",
            &fixture("fcc_4.dump"),
            "--profile",
            &radial,
        ])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let p = &v["frames"][0]["profile"];
    assert_eq!(p["axis"], "radial z");
    let (mut solid, mut volume) = (0.0, 0.0);
    for s in p["slices"].as_array().unwrap() {
        let (a, b) = (s["lo"].as_f64().unwrap(), s["hi"].as_f64().unwrap());
        let v = std::f64::consts::PI * (b * b - a * a);
        solid += s["phi"].as_f64().unwrap() * v;
        volume += v;
    }
    let phi = f["phi_nominal"].as_f64().unwrap();
    assert!(
        (solid / volume - phi).abs() < 0.03,
        "{} against {phi}",
        solid / volume
    );
}
