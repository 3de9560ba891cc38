//! `granpack generate` and `granpack schedule` as a user runs them.

use assert_cmd::Command;
use serde_json::Value;
use std::path::Path;

fn granpack() -> Command {
    crate::granpack_cli()
}

fn run_ok(cmd: &mut Command) -> std::process::Output {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn generate_without_arguments_runs_the_reference_study() {
    let dir = tempfile::tempdir().unwrap();
    run_ok(granpack().args(["generate", "-q", "--out"]).arg(dir.path()));
    let mut names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let mut expected: Vec<String> = (1..=8)
        .flat_map(|i| [format!("phi_0.{i}.dump"), format!("phi_0.{i}.json")])
        .collect();
    expected.extend(["run.json".into(), "scene.toml".into()]);
    expected.sort();
    assert_eq!(names, expected, "no temporaries, nothing missing");
    for i in 1..=8 {
        let meta = json(&dir.path().join(format!("phi_0.{i}.json")));
        let phi = meta["volume_fraction"].as_f64().unwrap();
        let target = i as f64 / 10.0;
        assert!(
            phi >= target * (1.0 - 1e-12) && phi < target + 0.01,
            "{phi}"
        );
        for key in [
            "kinetic_energy_j",
            "elastic_energy_j",
            "contacts",
            "mean_overlap_over_diameter",
            "max_overlap_over_diameter",
            "max_speed_m_s",
            "dt_over_rayleigh_time",
            "dt_over_hertz_time",
        ] {
            assert!(meta["diagnostics"][key].is_number(), "{key}");
        }
        assert_eq!(meta["scene"]["particles"]["count"], 1000);
        // The reference study stays in the quasi-static regime at every milestone.
        assert_eq!(
            meta["diagnostics"]["warnings"],
            serde_json::json!([]),
            "φ 0.{i}"
        );
    }
    let report = json(&dir.path().join("run.json"));
    assert_eq!(report["report"]["warnings"], serde_json::json!([]));
    let last = json(&dir.path().join("phi_0.8.json"));
    assert!((last["volume_fraction"].as_f64().unwrap() - 0.8).abs() < 1e-12);
    assert_eq!(last["step"], 50_000);
    // The analyser reads the snapshot: 1000 spheres at φ 0.8 in a periodic box.
    let out = run_ok(
        granpack()
            .arg("analyse")
            .arg(dir.path().join("phi_0.8.dump"))
            .arg("--json"),
    );
    let summary: Value = serde_json::from_slice(&out.stdout).unwrap();
    let frame = &summary["frames"][0];
    assert_eq!(frame["n"], 1000);
    assert!((frame["phi_nominal"].as_f64().unwrap() - 0.8).abs() < 1e-9);
    // The analyser's contact count and overlaps are the simulator's own diagnostics.
    let (ours, sim) = (&frame["contacts"], &last["diagnostics"]);
    assert_eq!(ours["z_mean"], sim["contacts_per_particle"]);
    assert!(ours["z_mean"].as_f64().unwrap() > 6.0);
    let (a, b) = (
        ours["mean_overlap_over_d"].as_f64().unwrap(),
        sim["mean_overlap_over_diameter"].as_f64().unwrap(),
    );
    assert!((a / b - 1.0).abs() < 1e-9, "{a} vs {b}");
}

fn small_parallel_scene(dir: &Path) -> std::path::PathBuf {
    let scene = dir.join("scene.toml");
    std::fs::write(
        &scene,
        "seed = 3\n[particles]\ncount = 4500\ninitial_speed_m_s = 0.02\n[growth]\ngrow_steps = 3000\ngrow_every = 10\nalpha_target = 0.55\n[output]\nmilestones = [0.3, 0.55]\n[engine]\nparallel_min_particles = 1000\nparallel_min_pairs = 0\n",
    )
    .unwrap();
    scene
}

#[test]
fn snapshots_are_byte_identical_across_thread_counts_and_runs() {
    let dir = tempfile::tempdir().unwrap();
    let scene = small_parallel_scene(dir.path());
    let mut bytes = Vec::new();
    for (threads, name) in [("1", "a"), ("2", "b"), ("2", "c")] {
        let out = dir.path().join(name);
        run_ok(
            granpack()
                .args(["--threads", threads, "generate", "-q"])
                .arg(&scene)
                .arg("--out")
                .arg(&out),
        );
        let files: Vec<Vec<u8>> = ["phi_0.3.dump", "phi_0.55.dump", "phi_0.55.json"]
            .iter()
            .map(|f| std::fs::read(out.join(f)).unwrap())
            .collect();
        bytes.push(files);
    }
    assert_eq!(
        bytes[0], bytes[1],
        "1 thread vs 2 threads (serial vs parallel kernel)"
    );
    assert_eq!(bytes[1], bytes[2], "two runs");
    let text = String::from_utf8(bytes[0][1].clone()).unwrap();
    assert!(text.contains("ITEM: BOX BOUNDS pp pp pp"));
    assert!(text.contains("ITEM: ATOMS id type x y z vx vy vz radius"));
}

#[test]
fn schedule_reproduces_the_report_table() {
    for (every, events, rate) in [
        ("10", "5000", "1.000599326"),
        ("25", "2000", "1.001498988"),
        ("40", "1250", "1.002399460"),
        ("50", "1000", "1.003000224"),
        ("80", "625", "1.004804677"),
        ("100", "500", "1.006009449"),
    ] {
        let out =
            run_ok(granpack().args(["schedule", "--set", &format!("growth.grow_every={every}")]));
        let text = String::from_utf8(out.stdout).unwrap();
        assert!(text.contains(&format!("growth events {events} ")), "{text}");
        let printed: f64 = text
            .split("Rgrowrate ")
            .nth(1)
            .and_then(|t| t.split_whitespace().next())
            .unwrap()
            .parse()
            .unwrap();
        let rate: f64 = rate.parse().unwrap();
        assert!((printed - rate).abs() < 5e-10, "{printed} vs {rate}");
        assert!(text.contains(" 0.8 "), "{text}");
    }
}

#[test]
fn bad_scenes_are_refused_before_the_run_with_the_key_named() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "[particles]\ncuont = 10\n").unwrap();
    let out_dir = dir.path().join("o").display().to_string();
    let generate = |rest: &[&str]| -> Vec<String> {
        let mut v = vec!["generate".to_string(), "--out".into(), out_dir.clone()];
        v.extend(rest.iter().map(|s| s.to_string()));
        v
    };
    let bad = bad.display().to_string();
    for (args, needle) in [
        (generate(&[&bad]), "cuont"),
        (
            generate(&["--set", "material.restitution=2"]),
            "material.restitution",
        ),
        (generate(&["--set", "growth.timestep_s=1e-5"]), "Rayleigh"),
        (generate(&["no/such/scene.toml"]), "no/such/scene.toml"),
        (
            vec!["schedule".into(), "--set".into(), "nonsense".into()],
            "key=value",
        ),
    ] {
        let out = granpack().args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(1), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"));
    }
}

#[test]
fn a_run_that_blows_up_stops_clearly_and_keeps_earlier_snapshots() {
    let dir = tempfile::tempdir().unwrap();
    let out = granpack()
        .args([
            "generate",
            "-q",
            "--set",
            "particles.count=100",
            "--set",
            "growth.grow_steps=40",
            "--set",
            "growth.grow_every=1",
            "--set",
            "output.milestones=[0.0002, 0.8]",
            "--out",
        ])
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("stopped at step"), "{err}");
    assert!(dir.path().join("phi_0.0002.dump").exists());
    assert!(dir.path().join("run.json").exists());
    assert!(!dir.path().join("phi_0.8.dump").exists());
}

#[test]
fn a_run_that_leaves_the_quasi_static_regime_says_so() {
    // The physical time cut 1000-fold (dt 1e-10 s) to φ 0.05: the radii outgrow the contacts,
    // mean overlap 0.167 d. Both checks fire, on stderr, in run.json, in the snapshot's
    // diagnostics and in the study table; the run still finishes (exit 0).
    let dir = tempfile::tempdir().unwrap();
    let set = [
        "--set",
        "growth.timestep_s=1e-10",
        "--set",
        "growth.alpha_target=0.05",
        "--set",
        "output.milestones=[0.05]",
    ];
    let out = run_ok(
        granpack()
            .args(["generate", "-q"])
            .args(set)
            .arg("--out")
            .arg(dir.path()),
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("warning: overlap: mean delta/d = 0.16"),
        "{err}"
    );
    assert!(err.contains("warning: growth: the radii grow by"), "{err}");
    // Beyond 0.1 d Hertz's law is out of range whatever φ (here 0.05, far below jamming).
    assert!(
        err.contains("warning: small strain: mean delta/d = 0.16"),
        "{err}"
    );
    let meta = json(&dir.path().join("phi_0.05.json"));
    let w = meta["diagnostics"]["warnings"].as_array().unwrap();
    assert_eq!(w.len(), 3);
    assert_eq!(
        json(&dir.path().join("run.json"))["report"]["warnings"]
            .as_array()
            .unwrap()
            .len(),
        3
    );
    // A sweep shows which member is suspect.
    let study = dir.path().join("study");
    run_ok(
        granpack()
            .args([
                "run",
                "-q",
                "--model",
                "hertz",
                "--restitution",
                "0.5",
                "--seeds",
                "1",
            ])
            .args(set)
            .arg("--out")
            .arg(&study),
    );
    let table = std::fs::read_to_string(study.join("metrics.csv")).unwrap();
    let mut r = csv::Reader::from_reader(table.as_bytes());
    let col = r
        .headers()
        .unwrap()
        .iter()
        .position(|h| h == "warnings")
        .unwrap();
    let row = r.records().next().unwrap().unwrap();
    assert!(
        row[col].contains("overlap: ") && row[col].contains("; growth: "),
        "{}",
        &row[col]
    );
}

/// Words of a shell line: spaces split, single quotes group (all the manual's lines need).
fn shell_words(line: &str) -> Vec<String> {
    let mut words = Vec::new();
    let mut word = String::new();
    let mut quoted = false;
    for c in line.chars() {
        match c {
            '\'' => quoted = !quoted,
            ' ' if !quoted => {
                if !word.is_empty() {
                    words.push(std::mem::take(&mut word));
                }
            }
            _ => word.push(c),
        }
    }
    if !word.is_empty() {
        words.push(word);
    }
    words
}

#[test]
fn the_scene_examples_of_the_manual_run_without_a_warning() {
    // The lognormal example once warned (dt/T_Hertz 0.115) although `schedule` said nothing.
    let page = |p: &str| std::fs::read_to_string(format!("{}/{p}", crate::ROOT)).unwrap();
    let text = page("README.md") + &page("docs/commands/generate.md");
    let lines: Vec<&str> = text
        .lines()
        .filter(|l| l.starts_with("granpack generate --set"))
        .collect();
    assert!(lines.len() >= 2, "{lines:?}");
    for line in lines {
        let dir = tempfile::tempdir().unwrap();
        let words = shell_words(line);
        let out = run_ok(
            granpack()
                .args(&words[1..])
                .args(["-q", "--out"])
                .arg(dir.path()),
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("warning"), "{line}: {err}");
    }
    // What `schedule` can know of the timestep checks, it says.
    let out = run_ok(granpack().arg("schedule"));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("dt/T_Rayleigh 0.397 for the smallest initial sphere"),
        "{text}"
    );
}
