//! What a new user tripped over on a first pass through every README command and a set of
//! extremes, each as the command they ran: sweeps, studies and scenes.

use assert_cmd::Command;
use std::path::Path;

fn granpack() -> Command {
    crate::granpack_cli()
}

/// A sweep small enough for a test: 150 spheres to φ 0.4 in 4000 steps, two milestones.
const SMALL: [&str; 8] = [
    "--set",
    "particles.count=150",
    "--set",
    "growth.grow_steps=4000",
    "--set",
    "growth.alpha_target=0.4",
    "--set",
    "output.milestones=[0.2, 0.4]",
];

fn run(args: &[&str], out: &Path) -> (bool, String) {
    let o = granpack()
        .arg("run")
        .args(["--grow-every", "20", "--model", "hertz"])
        .args(SMALL)
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn repeated_sweep_values_are_refused_before_any_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("study");
    for args in [
        ["--restitution", "0.5,0.5", "--seeds", "1"],
        ["--friction", "0.5,0.5", "--seeds", "1"],
        ["--friction", "0,-0", "--seeds", "1"],
    ] {
        let (ok, err) = run(&args, &out);
        assert!(
            !ok && err.contains("twice") && err.contains("give each value once"),
            "{err}"
        );
        assert!(!out.join("runs").exists(), "no run was started: {err}");
    }
}

#[test]
fn options_of_the_charts_and_scene_are_checked_before_the_first_step() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("study");
    let (ok, err) = run(
        &[
            "--restitution",
            "0.5",
            "--seeds",
            "1",
            "--rdf-run",
            "NOSUCH",
        ],
        &out,
    );
    assert!(
        !ok && err.contains("--rdf-run NOSUCH") && err.contains("hertz_e0.5_every20_seed1"),
        "{err}"
    );
    assert!(!out.exists(), "nothing was run: {err}");
    let (ok, err) = run(
        &[
            "--restitution",
            "0.5",
            "--seeds",
            "1",
            "--set",
            "output.milestones=[]",
        ],
        &out,
    );
    assert!(!ok && err.contains("output.milestones = []"), "{err}");
    assert!(!out.exists(), "{err}");
    let (ok, err) = run(
        &[
            "--restitution",
            "0.5",
            "--seeds",
            "1",
            "--engine",
            "lammps",
            "--lammps",
            "no-such-lmp",
        ],
        &out,
    );
    assert!(!ok && err.contains("`no-such-lmp` is not found"), "{err}");
    // `generate` with no milestone would step 50 000 times and write nothing.
    let o = granpack()
        .args(["generate", "-q", "--set", "output.milestones=[]", "--out"])
        .arg(dir.path().join("g"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("no snapshot"), "{err}");
    assert!(!dir.path().join("g").exists());
    // The tradeoff's packing sizes are checked before its first run, not after the last.
    let o = granpack()
        .args([
            "tradeoff",
            "-q",
            "--seeds",
            "1",
            "--centres-sizes",
            "10",
            "--out",
        ])
        .arg(dir.path().join("t"))
        .args(SMALL)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("--centres-sizes: each size must be at least 1000"),
        "{err}"
    );
    assert!(!dir.path().join("t").exists(), "{err}");
}

#[test]
fn a_resumed_study_says_in_its_report_which_runs_it_reused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("study");
    let args = ["--restitution", "0.5,1", "--seeds", "1", "-q"];
    assert!(run(&args, &out).0);
    let first = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        !first.contains("reused from an earlier invocation"),
        "nothing reused yet"
    );
    assert!(first.contains("2 runs ("), "plural");
    assert!(run(&args, &out).0);
    let page = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        page.contains("2 of them reused from an earlier invocation"),
        "lead"
    );
    assert!(
        page.contains("2 run(s) were complete on disk and reused"),
        "time section"
    );
    assert_eq!(
        page.matches("<td>yes</td></tr>").count(),
        2,
        "per-run table"
    );
    // Captions are the charts' titles, not their file names.
    assert!(
        page.contains("<figcaption>Peak of g(r), model = hertz <span"),
        "captions"
    );
}

#[test]
fn a_study_that_asks_for_xi_charts_g_of_xi_and_its_metrics() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("study");
    let (ok, err) = run(
        &[
            "--restitution", "0.5", "--seeds", "1", "-q", "--rdf-variable", "xi",
            "--set", "particles.radius_distribution={kind=\"discrete\", radii_m=[1.5e-6, 2.5e-6], fractions=[0.5, 0.5]}",
        ],
        &out,
    );
    assert!(ok, "{err}");
    let run_dir = out.join("runs/hertz_e0.5_every20_seed1");
    let xi = std::fs::read_to_string(run_dir.join("rdf_xi.csv")).unwrap();
    assert!(xi.starts_with("milestone,pair,xi_lo"), "{}", &xi[..60]);
    for stem in ["rdf_xi_curves", "xi_peak_g_hertz", "xi_cn_first_min_hertz"] {
        let svg = std::fs::read_to_string(out.join("charts").join(format!("{stem}.svg"))).unwrap();
        assert!(svg.contains("ξ"), "{stem}");
    }
    let svg = std::fs::read_to_string(out.join("charts/xi_peak_g_hertz.svg")).unwrap();
    assert!(svg.contains("<title>Peak of g(ξ), model = hertz</title>"));
}

#[test]
fn plot_refuses_a_column_asked_for_that_no_file_has() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("study");
    assert!(run(&["--restitution", "0.5", "--seeds", "1", "-q"], &out).0);
    for flag in ["--by", "--facet"] {
        let o = granpack()
            .arg("plot")
            .arg(out.join("metrics.csv"))
            .args([flag, "NOSUCH", "--out"])
            .arg(dir.path().join("charts"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && err.contains("no file has a column `NOSUCH`"),
            "{err}"
        );
    }
    // The defaults still suit a table without those columns (an analysis, one line).
    let o = granpack()
        .args([
            "plot",
            "fixtures/golden/three_frames/metrics.csv",
            "--x",
            "frame",
            "--out",
        ])
        .arg(dir.path().join("charts"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn generate_removes_the_snapshots_an_earlier_scene_left() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path();
    std::fs::write(out.join("phi_0.3.dump"), "an earlier scene").unwrap();
    std::fs::write(out.join("relaxed_2.json"), "{}").unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let o = granpack()
        .args([
            "generate",
            "--set",
            "output.milestones=[0.2]",
            "--set",
            "growth.alpha_target=0.2",
        ])
        .args([
            "--set",
            "particles.count=150",
            "--set",
            "growth.grow_steps=4000",
            "--out",
        ])
        .arg(out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("removed 2 snapshot file(s) of an earlier run"),
        "{err}"
    );
    assert!(!out.join("phi_0.3.dump").exists() && !out.join("relaxed_2.json").exists());
    assert!(out.join("phi_0.2.dump").exists() && out.join("notes.txt").exists());
}

fn schedule_error(args: &[&str]) -> String {
    let o = granpack().arg("schedule").args(args).output().unwrap();
    assert!(!o.status.success());
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn a_friction_coefficient_without_a_tangential_model_is_refused() {
    let e = schedule_error(&["--set", "contact.friction_coefficient=0.7"]);
    assert!(
        e.contains("no effect") && e.contains("contact.tangential = \"history\""),
        "{e}"
    );
    // Both named: as asked (a scene granpack writes names both, and reads back).
    let o = granpack()
        .args(["schedule", "--set", "contact.friction_coefficient=0.7"])
        .args(["--set", "contact.tangential=history"])
        .output()
        .unwrap();
    assert!(o.status.success());
}

#[test]
fn bad_scene_values_name_their_key_and_line_in_words() {
    let dir = tempfile::tempdir().unwrap();
    let e = schedule_error(&["--set", "particles.count=abc"]);
    assert!(
        e.contains("--set particles.count=abc: expected a whole number ≥ 0, not the text \"abc\""),
        "{e}"
    );
    let e = schedule_error(&["--set", "growth.grow_every=-3"]);
    assert!(e.contains("expected a whole number ≥ 0, not -3"), "{e}");
    let scene = dir.path().join("scene.toml");
    std::fs::write(&scene, "seed = 3\n\n[particles]\ncount = \"300\"\n").unwrap();
    let e = schedule_error(&[scene.to_str().unwrap()]);
    assert!(
        e.contains("scene.toml:4: particles.count: expected a whole number"),
        "{e}"
    );
    assert!(!e.contains("usize"), "{e}");
    std::fs::write(&scene, "[particles]\ncuont = 3\n").unwrap();
    let e = schedule_error(&[scene.to_str().unwrap()]);
    assert!(
        e.contains("scene.toml:2: particles.cuont: unknown key") && e.contains("count"),
        "{e}"
    );
    // A whole number written as a float is the number.
    let o = granpack()
        .args([
            "schedule",
            "--set",
            "particles.count=1e3",
            "--set",
            "growth.grow_every=5e1",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("1000 spheres"));
    let e = schedule_error(&["--set", "particles.count=300.5"]);
    assert!(e.contains("not 300.5"), "{e}");
}

#[test]
fn sweep_lists_take_negative_numbers_and_get_the_range_message() {
    let dir = tempfile::tempdir().unwrap();
    let (ok, err) = run(
        &["--friction", "-0.1", "--seeds", "1"],
        &dir.path().join("s"),
    );
    assert!(
        !ok && err.contains("contact.friction_coefficient = -0.1: expected a finite value ≥ 0"),
        "{err}"
    );
    assert!(!err.contains("unexpected argument"), "{err}");
    let (ok, err) = run(
        &["--restitution", "-0.5,0.5", "--seeds", "1"],
        &dir.path().join("s"),
    );
    assert!(!ok && err.contains("material.restitution = -0.5"), "{err}");
    for (flag, value) in [("--rmax", "-1"), ("--dr", "-0.01d"), ("--centres", "-1")] {
        let o = granpack()
            .args(["analyse", "fixtures/sc_4.dump", flag, value])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && !err.contains("-- "), "{flag}: {err}");
        assert!(err.contains(&format!("'{value}'")), "{flag}: {err}");
    }
}

#[test]
fn overlaps_beyond_hertz_range_warn_whatever_the_volume_fraction() {
    // φ 1.2: mean δ/d 0.14; the φ-dependent bound (0.2 there) never fired.
    let dir = tempfile::tempdir().unwrap();
    let o = granpack()
        .args([
            "generate",
            "-q",
            "--set",
            "growth.alpha_target=1.2",
            "--set",
            "particles.count=300",
        ])
        .args([
            "--set",
            "growth.grow_steps=20000",
            "--set",
            "growth.grow_every=20",
        ])
        .args(["--set", "output.milestones=[1.2]", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("warning: small strain: mean delta/d = 0.14"),
        "{err}"
    );
}

#[test]
fn the_study_table_definitions_hold_for_a_polydisperse_scene() {
    use granpack::study::RUN_COLUMNS;
    // The simulator's overlap is δ/(r_i + r_j), dimensionless like the analyser's twin.
    let sim = RUN_COLUMNS
        .iter()
        .find(|c| c.name == "sim_mean_overlap_over_d")
        .unwrap();
    let twin = granpack::results::column_named("mean_overlap_over_d").unwrap();
    assert_eq!(sim.unit, twin.field.unit);
    assert!(
        sim.definition.contains("δ/(r_i + r_j)"),
        "{}",
        sim.definition
    );
    // A 1:2 bidisperse bed at φ 0.7: the table's simulator overlap is the analyser's at
    // tolerance 0 (not δ over the mean diameter), and φ is Σ V_i / V.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("study");
    let (ok, err) = run(
        &[
            "--restitution", "0.5", "--seeds", "1", "-q", "--contact-tolerance", "0",
            "--set", "growth.alpha_target=0.7", "--set", "output.milestones=[0.7]",
            "--set", "growth.timestep_s=5e-8",
            "--set", "particles.radius_distribution={kind=\"discrete\", radii_m=[1e-6, 2e-6], fractions=[0.5, 0.5]}",
        ],
        &out,
    );
    assert!(ok, "{err}");
    let mut r = csv::Reader::from_path(out.join("metrics.csv")).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let row = r.records().next().unwrap().unwrap();
    let get = |name: &str| -> f64 {
        row[header.iter().position(|h| h == name).unwrap()]
            .parse()
            .unwrap()
    };
    let (sim, analysed) = (get("sim_mean_overlap_over_d"), get("mean_overlap_over_d"));
    assert!(
        (sim - analysed).abs() < 1e-9 * analysed,
        "{sim} vs {analysed}"
    );
    let meta: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("runs/hertz_e0.5_every20_seed1/phi_0.7.json")).unwrap(),
    )
    .unwrap();
    assert!(meta["volume_fraction_note"]
        .as_str()
        .unwrap()
        .contains("Σ (4/3)π r_i³ / V"));
    let phi = meta["volume_fraction"].as_f64().unwrap();
    assert!(
        (get("phi_nominal") - phi).abs() < 1e-12,
        "φ from the dump's radii and box"
    );
}

#[test]
fn the_manual_lists_the_particle_columns_as_written() {
    // It listed x, y, z, which only --positions writes.
    let readme =
        std::fs::read_to_string(format!("{}/docs/commands/analyse.md", crate::ROOT)).unwrap();
    let flat = readme.split_whitespace().collect::<Vec<_>>().join(" ");
    let lead = "`particles.csv` (a row per particle and frame: ";
    let at = flat.find(lead).unwrap() + lead.len();
    let listed = &flat[at..];
    let listed = &listed[..listed.find(';').unwrap()];
    let dir = tempfile::tempdir().unwrap();
    let o = granpack()
        .args(["analyse", "-q", "fixtures/sc_4.dump", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success());
    let header = std::fs::read_to_string(dir.path().join("particles.csv")).unwrap();
    let header = header
        .lines()
        .next()
        .unwrap()
        .replace("q4,q6", "q_l")
        .replace("avg_q4,avg_q6", "avg_q_l");
    assert_eq!(
        listed.replace(", ", ","),
        header,
        "docs/commands/analyse.md: {listed}"
    );
}

/// A bed: 2000 spheres of radius 0.3 in the lower fifth of a box 20 wide, walled along z.
fn write_bed(path: &Path) {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let mut text = String::from(
        "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n2000\nITEM: BOX BOUNDS pp pp fm\n0 20\n0 20\n0 20\nITEM: ATOMS id x y z radius\n",
    );
    for i in 0..2000 {
        let p: [f64; 3] = [
            20.0 * rng.random::<f64>(),
            20.0 * rng.random::<f64>(),
            4.0 * rng.random::<f64>(),
        ];
        text += &format!("{} {} {} {} 0.3\n", i + 1, p[0], p[1], p[2]);
    }
    std::fs::write(path, text).unwrap();
}

fn analyse(args: &[&str]) -> (bool, String, String) {
    let o = granpack().arg("analyse").args(args).output().unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn the_g_r_tail_warning_names_r_max_and_a_cause_that_fits() {
    // A dense periodic packing at r_max 1.2 d: the window lies inside the first shell.
    let (ok, _, err) = analyse(&["fixtures/dense_2000.dump", "--rmax", "1.2d", "-q"]);
    assert!(ok && !err.contains("averages"), "{err}");
    let dir = tempfile::tempdir().unwrap();
    let bed = dir.path().join("bed.dump");
    write_bed(&bed);
    let bed = bed.to_str().unwrap();
    let (_, _, err) = analyse(&[bed, "-q"]);
    assert!(err.contains("from r_max/2 = 0.9 to r_max = 1.8"), "{err}");
    assert!(err.contains("give the filled part with --region"), "{err}");
    // With a region given, the advice is not to give one.
    let (_, _, err) = analyse(&[bed, "-q", "--region", "box:0,20,0,20,0,10"]);
    assert!(
        err.contains("in the region box:0,20,0,20,0,10 averages"),
        "{err}"
    );
    assert!(
        err.contains("give a region that lies inside the filled part"),
        "{err}"
    );
    assert!(!err.contains("with --region"), "{err}");
    // The boundary flags come back as written.
    let (_, out, _) = analyse(&[bed]);
    assert!(out.contains("box pp pp fm"), "{out}");
}

#[test]
fn refusals_name_the_cause_that_sets_the_range() {
    let dir = tempfile::tempdir().unwrap();
    // Ten particles: Voronoi cells as large as the box.
    let gas = dir.path().join("gas10.dump");
    assert!(
        granpack()
            .args(["synth", "gas", "-q", "-n", "10", "--phi", "0.1", "-o"])
            .arg(&gas)
            .output()
            .unwrap()
            .stderr
            .is_empty(),
        "synth -q is silent"
    );
    let (ok, _, err) = analyse(&[gas.to_str().unwrap(), "--voronoi"]);
    assert!(
        !ok && err.contains("Voronoi cells of these 10 particles"),
        "{err}"
    );
    assert!(!err.contains("--rmax"), "{err}");
    let (ok, _, err) = analyse(&["fixtures/sc_4.dump", "--neighbours", "knn:1000"]);
    assert!(!ok && err.contains("k must be at most 63"), "{err}");
    // One diameter of 1.8e19 sets the mean diameter: the particle is named by its line.
    let text =
        std::fs::read_to_string(format!("{}/fixtures/walled_1500.dump", crate::ROOT)).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut row: Vec<String> = lines[58].split_whitespace().map(String::from).collect();
    *row.last_mut().unwrap() = "9e18".into();
    lines[58] = row.join(" ");
    let outlier = dir.path().join("outlier.dump");
    std::fs::write(&outlier, lines.join("\n")).unwrap();
    let (ok, _, err) = analyse(&[outlier.to_str().unwrap()]);
    assert!(
        !ok && err.contains("set by one particle") && err.contains("(line 59 of"),
        "{err}"
    );
    // Random bytes taken for spheres: numbers in exponent form, not a thousand digits.
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let bytes: Vec<u8> = (0..3200).map(|_| rng.random()).collect();
    let noise = dir.path().join("noise.xyzd");
    std::fs::write(&noise, bytes).unwrap();
    let (ok, _, err) = analyse(&[noise.to_str().unwrap(), "--box", "10"]);
    assert!(!ok && err.lines().all(|l| l.len() < 400), "{err}");
}

#[test]
fn smaller_first_use_defects() {
    // Bin wider than the range: refused before any file is read.
    let (ok, _, err) = analyse(&["no-such-file.dump", "--rmax", "3d", "--dr", "5d"]);
    assert!(
        !ok && err.contains("--dr: the g(r) bin width is wider than r_max"),
        "{err}"
    );
    // A range with no pair in it has no peak (not "peak 0.0000 at 0.005").
    let (ok, out, _) = analyse(&["fixtures/gas_1000.dump", "--rmax", "0.01d"]);
    assert!(ok && out.contains("peak - at r/d = -"), "{out}");
    // No "-0.000000", no ";" after the last order.
    let (_, out, _) = analyse(&["fixtures/fcc_4.dump"]);
    assert!(
        !out.contains("-0.000000") && out.lines().all(|l| !l.ends_with(';')),
        "{out}"
    );
    // --rattlers takes an optional count: a file after it is named as such.
    let (ok, _, err) = analyse(&["--rattlers", "fixtures/sc_4.dump"]);
    assert!(
        !ok && err.contains("is not a number of contacts") && !err.contains("invalid digit"),
        "{err}"
    );
    // Sampled values carry their standard errors on screen too.
    let (ok, out, _) = analyse(&["fixtures/dense_2000.dump", "--centres", "0.3"]);
    assert!(ok && out.matches(" ± ").count() >= 5, "{out}");
}

#[test]
fn frames_are_counted_in_timestep_order_across_files() {
    let dir = tempfile::tempdir().unwrap();
    let text =
        std::fs::read_to_string(format!("{}/fixtures/three_frames.dump", crate::ROOT)).unwrap();
    let first = &text[..text[1..].find("ITEM: TIMESTEP").unwrap() + 1];
    let with_step = |t: u64| {
        let mut lines: Vec<&str> = first.lines().collect();
        let step = t.to_string();
        lines[1] = &step;
        lines.join("\n") + "\n"
    };
    for t in [0u64, 5000, 18000] {
        std::fs::write(dir.path().join(format!("dump.{t}.liggghts")), with_step(t)).unwrap();
    }
    // As a shell glob gives them: names sorted as text.
    let mut files: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().path().display().to_string())
        .collect();
    files.sort();
    assert!(files[1].ends_with("dump.18000.liggghts"));
    let mut args: Vec<&str> = files.iter().map(String::as_str).collect();
    args.extend(["--json", "-q", "--frames", "1"]);
    let (ok, out, err) = analyse(&args);
    assert!(ok, "{err}");
    assert!(err.contains("read in timestep order"), "{err}");
    let summary: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(
        summary["frames"][0]["timestep"], 5000,
        "frame 1 in time order"
    );
    // Within one file, timesteps that run backwards are said.
    let back = dir.path().join("back.dump");
    std::fs::write(&back, with_step(100) + &with_step(50)).unwrap();
    let (ok, _, err) = analyse(&[back.to_str().unwrap(), "-q"]);
    assert!(
        ok && err.contains("timesteps go backwards") && err.contains("timestep 50 after 100"),
        "{err}"
    );
}

#[test]
fn a_second_run_into_the_same_folder_is_refused_and_the_first_finishes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    // A run long enough to still be writing when the second starts.
    let mut first = crate::granpack_process()
        .args([
            "generate",
            "-q",
            "--set",
            "growth.grow_steps=400000",
            "--set",
            "growth.grow_every=50",
        ])
        .arg("--out")
        .arg(&out)
        .spawn()
        .unwrap();
    let lock = out.join(granpack::io::atomic::LOCK_FILE);
    let t = std::time::Instant::now();
    while !lock.exists() && t.elapsed().as_secs() < 20 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let (ok, _, err) = analyse(&["fixtures/sc_4.dump", "-q", "--out", out.to_str().unwrap()]);
    assert!(
        !ok && err.contains("is in use by another granpack") && err.contains("generate"),
        "{err}"
    );
    let status = first.wait().unwrap();
    assert!(status.success());
    assert!(
        out.join("phi_0.8.dump").is_file() && !lock.exists(),
        "the first run finished whole"
    );
    // Once it is done, the folder is free again.
    let (ok, _, err) = analyse(&["fixtures/sc_4.dump", "-q", "--out", out.to_str().unwrap()]);
    assert!(ok, "{err}");
}

#[test]
fn ctrl_c_writes_the_frames_done_and_exits_130() {
    let dir = tempfile::tempdir().unwrap();
    let one = dir.path().join("one.dump");
    assert!(granpack()
        .args(["synth", "gas", "-q", "-n", "200000", "--phi", "0.3", "-o"])
        .arg(&one)
        .output()
        .unwrap()
        .status
        .success());
    let frame = std::fs::read(&one).unwrap();
    let six = dir.path().join("six.dump");
    std::fs::write(&six, frame.repeat(6)).unwrap();
    let out = dir.path().join("out");
    let child = crate::granpack_process()
        .args(["analyse", "-q", "--voronoi"])
        .arg(&six)
        .arg("--out")
        .arg(&out)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Once the first frame's rows are being written, the second frame is under way.
    let started = |d: &Path| {
        std::fs::read_dir(d).ok().is_some_and(|entries| {
            entries.flatten().any(|e| {
                let name = e.file_name().to_string_lossy().into_owned();
                name.starts_with(".particles.csv.") && e.metadata().is_ok_and(|m| m.len() > 0)
            })
        })
    };
    while !started(&out) {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let status = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    let done: usize = err
        .split("interrupted: ")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|k| k.parse().ok())
        .unwrap_or_else(|| panic!("{err}"));
    assert!((1..6).contains(&done), "{err}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["frames"].as_array().unwrap().len(), done);
    assert_eq!(summary["complete"], false);
    let rows = std::fs::read_to_string(out.join("metrics.csv"))
        .unwrap()
        .lines()
        .count();
    assert_eq!(rows, done + 1, "a row per frame done");
    // Nothing half-written, no temporary, the folder released.
    let left: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}
