//! `granpack run` end to end on a reduced sweep, and resuming it.

use std::path::Path;

fn run_sweep(out: &Path) -> String {
    let o = crate::granpack_cli()
        .args([
            "run",
            "--model",
            "hertz,hertz+sjkr",
            "--restitution",
            "0.5,1",
            "--grow-every",
            "20",
            "--seeds",
            "2",
            "--set",
            "particles.count=150",
            "--set",
            "growth.grow_steps=4000",
            "--set",
            "growth.alpha_target=0.4",
            "--set",
            "output.milestones=[0.2, 0.4]",
            "--out",
        ])
        .arg(out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{err}");
    err
}

#[test]
fn reduced_sweep_writes_table_charts_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path();
    let log = run_sweep(out);
    assert_eq!(log.matches(" done (").count(), 8, "{log}");
    // metrics.csv: 2 models × 2 e × 2 seeds × 2 milestones, with run and metric columns.
    let mut r = csv::Reader::from_path(out.join("metrics.csv")).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    for c in [
        "model",
        "restitution",
        "grow_every",
        "seed",
        "milestone",
        "step",
        "phi",
        "peak_g",
        "cn_first_min",
        "z_mean",
        "q6_mean",
        "q6_averaged_mean",
        "q6_global",
        "rdf_dr_over_d",
        "q_neighbours",
    ] {
        assert!(header.iter().any(|h| h == c), "missing column {c}");
    }
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
    assert_eq!(rows.len(), 16);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let mut keys: Vec<String> = rows
        .iter()
        .map(|x| {
            format!(
                "{}|{}|{}|{}",
                &x[col("model")],
                &x[col("restitution")],
                &x[col("seed")],
                &x[col("milestone")]
            )
        })
        .collect();
    keys.sort();
    keys.dedup();
    assert_eq!(keys.len(), 16, "every run × milestone once");
    for x in &rows {
        let phi: f64 = x[col("phi")].parse().unwrap();
        let m: f64 = x[col("milestone")].parse().unwrap();
        assert!(phi >= m * (1.0 - 1e-12) && phi < m + 0.02);
        assert_eq!(&x[col("n")], "150");
        assert!(x[col("peak_g")].parse::<f64>().unwrap() > 1.0);
    }
    // Charts: 4 metrics × 2 models + g(r) curves, each as PNG and SVG.
    let charts = out.join("charts");
    for stem in [
        "peak_g_hertz",
        "cn_first_min_hertz-sjkr",
        "q6_mean_hertz",
        "z_mean_hertz-sjkr",
        "rdf_curves",
    ] {
        let png = std::fs::read(charts.join(format!("{stem}.png"))).unwrap();
        assert_eq!(&png[..4], b"\x89PNG");
        let svg = std::fs::read_to_string(charts.join(format!("{stem}.svg"))).unwrap();
        assert!(svg.starts_with("<svg") || svg.contains("<svg"));
    }
    let svg = std::fs::read_to_string(charts.join("peak_g_hertz.svg")).unwrap();
    for needle in [
        "Peak of g(r), model = hertz",
        "mean ± sd of 2 seeds",
        "restitution = 0.5",
        "restitution = 1",
        "peak g(r), dr = 0.01 d",
        "volume fraction φ",
    ] {
        assert!(svg.contains(needle), "{needle}");
    }
    assert_eq!(std::fs::read_dir(&charts).unwrap().count(), 18);
    let table = std::fs::read(out.join("metrics.csv")).unwrap();

    // Resume: everything complete → nothing rerun, same table.
    let log = run_sweep(out);
    assert_eq!(log.matches("already complete, skipped").count(), 8, "{log}");
    assert_eq!(std::fs::read(out.join("metrics.csv")).unwrap(), table);

    // A run with a damaged or missing file is redone, and only that run.
    let runs = out.join("runs");
    let first = runs.join("hertz_e0.5_every20_seed1");
    let text = std::fs::read_to_string(first.join("metrics.csv")).unwrap();
    std::fs::write(first.join("metrics.csv"), &text[..text.len() / 2]).unwrap();
    std::fs::remove_file(
        runs.join("hertz+sjkr_e1_every20_seed2")
            .join("phi_0.4.dump"),
    )
    .unwrap();
    let log = run_sweep(out);
    assert_eq!(log.matches("already complete, skipped").count(), 6, "{log}");
    assert_eq!(log.matches(" done (").count(), 2, "{log}");
    assert_eq!(
        std::fs::read(out.join("metrics.csv")).unwrap(),
        table,
        "deterministic rerun"
    );
}

#[test]
fn plot_replots_a_saved_table_and_rejects_unknown_columns() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("m.csv");
    std::fs::write(&csv, "model,restitution,milestone,phi,peak_g,rdf_dr_over_d\nhertz,0.5,0.1,0.1,3,0.01\nhertz,0.5,0.2,0.2,5,0.01\n").unwrap();
    let out = dir.path().join("c");
    let o = crate::granpack_cli()
        .args(["plot"])
        .arg(&csv)
        .args(["--y", "peak_g", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("peak_g_hertz.png").is_file() && out.join("peak_g_hertz.svg").is_file());
    let o = crate::granpack_cli()
        .args(["plot"])
        .arg(&csv)
        .args(["--y", "nonsense", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("nonsense"));
}

#[test]
fn tradeoff_measures_every_knob_against_its_most_accurate_setting() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t");
    let o = crate::granpack_cli()
        .args([
            "tradeoff",
            "-q",
            "--seeds",
            "2",
            "--set",
            "particles.count=120",
            "--set",
            "growth.grow_steps=2000",
            "--set",
            "growth.grow_every=20",
            "--set",
            "growth.alpha_target=0.4",
            "--set",
            "output.milestones=[0.2, 0.4]",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut r = csv::Reader::from_path(out.join("tradeoff.csv")).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
    let col = |n: &str| header.iter().position(|h| h == n).unwrap();
    let knobs = [
        "timestep_s",
        "grow_every",
        "skin_diameters",
        "rdf_dr_over_d",
        "rdf_r_max_over_d",
        "q_neighbours",
        "frames",
    ];
    for k in knobs {
        let of: Vec<&csv::StringRecord> = rows.iter().filter(|x| &x[col("knob")] == k).collect();
        assert!(of.len() >= 3, "{k}: {} settings", of.len());
        assert_eq!(
            &of[0][col("reference")],
            "true",
            "{k}: the first is the reference"
        );
        for m in [
            "peak_g",
            "cn_first_min",
            "q6_mean",
            "z_mean",
            "mean_overlap_over_d",
        ] {
            assert_eq!(
                of[0][col(&format!("error_{m}"))].parse::<f64>().unwrap(),
                0.0
            );
            for x in &of {
                assert!(x[col(&format!("seed_sd_{m}"))].parse::<f64>().unwrap() >= 0.0);
            }
        }
        assert!(of
            .iter()
            .all(|x| x[col("seconds")].parse::<f64>().unwrap() > 0.0));
        assert!(out
            .join("charts")
            .join(format!("tradeoff_{k}.png"))
            .is_file());
    }
    // A coarser bin lowers the contact peak: a non-zero error, as it must be.
    let coarse = rows
        .iter()
        .find(|x| &x[col("knob")] == "rdf_dr_over_d" && &x[col("setting")] == "0.05")
        .unwrap();
    assert!(coarse[col("error_peak_g")].parse::<f64>().unwrap() > 0.0);
    let md = std::fs::read_to_string(out.join("tradeoff.md")).unwrap();
    assert!(md.contains("| knob | setting | time s |"));
}

#[test]
fn plot_overlays_an_analysed_study_from_its_summary_json() {
    let dir = tempfile::tempdir().unwrap();
    // "A LIGGGHTS study": the bundled LIGGGHTS-format dump, analysed with granpack analyse.
    let analysed = dir.path().join("liggghts");
    let o = crate::granpack_cli()
        .arg("analyse")
        .arg(format!("{}/fixtures/liggghts_dense_1000.dump", crate::ROOT))
        .args(["-q", "--out"])
        .arg(&analysed)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let ours = dir.path().join("m.csv");
    std::fs::write(&ours, "model,restitution,milestone,phi,z_mean,contact_tolerance\nhertz,0.5,0.5,0.5,3,1e-6\nhertz,0.5,0.6,0.6,5,1e-6\n").unwrap();
    let out = dir.path().join("c");
    let o = crate::granpack_cli()
        .arg("plot")
        .arg(&ours)
        .arg(analysed.join("summary.json"))
        .args(["--y", "z_mean", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let svg = std::fs::read_to_string(out.join("z_mean_hertz.svg")).unwrap();
    assert!(
        svg.contains("restitution = 0.5") && svg.contains("liggghts"),
        "both on one chart"
    );
    assert_eq!(
        std::fs::read_dir(&out).unwrap().count(),
        2,
        "one chart, PNG + SVG"
    );
}

#[test]
fn a_run_with_voronoi_rattlers_and_fabric_tables_and_charts_them() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path();
    let o = crate::granpack_cli()
        .args([
            "run",
            "--voronoi",
            "--rattlers",
            "--fabric",
            "--set",
            "particles.count=150",
            "--set",
            "growth.grow_steps=4000",
            "--set",
            "growth.alpha_target=0.4",
            "--set",
            "output.milestones=[0.2, 0.4]",
            "-q",
            "--out",
        ])
        .arg(out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut r = csv::Reader::from_path(out.join("metrics.csv")).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let col = |n: &str| {
        header
            .iter()
            .position(|h| h == n)
            .unwrap_or_else(|| panic!("{n}"))
    };
    let (phi, phi_v, zr) = (col("phi"), col("phi_voronoi"), col("z_non_rattler"));
    for row in r.records() {
        let row = row.unwrap();
        let (p, pv): (f64, f64) = (row[phi].parse().unwrap(), row[phi_v].parse().unwrap());
        // A periodic box: every cell unclipped, so φ_Voronoi is the packing fraction.
        assert!((pv - p).abs() < 1e-9, "φ {p} vs φ_Voronoi {pv}");
        // Below jamming every particle is a rattler: no non-rattler Z, and no chart of it.
        assert_eq!(&row[col("rattler_fraction")], "1.0");
        assert_eq!(&row[zr], "");
        // The fabric is defined wherever there are contacts.
        let contacts: f64 = row[col("fabric_contacts")].parse().unwrap();
        let anisotropy = row[col("fabric_anisotropy")].parse::<f64>();
        assert_eq!(contacts > 0.0, anisotropy.is_ok(), "{row:?}");
    }
    let charted = |name: &str| {
        std::fs::read_dir(out.join("charts"))
            .unwrap()
            .any(|e| e.unwrap().file_name().to_string_lossy().starts_with(name))
    };
    assert!(charted("phi_voronoi"), "no φ_Voronoi chart");
    assert!(charted("fabric_anisotropy"), "no fabric chart");
    assert!(
        !charted("z_non_rattler"),
        "a chart of a column without values"
    );
}

#[test]
fn a_run_that_writes_its_contacts_charts_the_load_the_analyser_finds_in_its_files() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("study");
    let sets = [
        "particles.count=150",
        "growth.grow_steps=4000",
        "growth.alpha_target=0.7",
        "output.milestones=[0.6, 0.7]",
        "output.contacts=true",
    ];
    let mut cmd = crate::granpack_cli();
    cmd.args([
        "run",
        "--model",
        "hertz",
        "--restitution",
        "0.5",
        "--seeds",
        "1",
    ]);
    for s in sets {
        cmd.args(["--set", s]);
    }
    let o = cmd.arg("-q").arg("--out").arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut r = csv::Reader::from_path(out.join("metrics.csv")).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let col = |n: &str| header.iter().position(|h| h == n).unwrap();
    let rows: Vec<csv::StringRecord> = r.records().map(Result::unwrap).collect();
    let last = rows.last().unwrap();
    let pressure: f64 = last[col("pressure")].parse().unwrap();
    assert!(pressure > 0.0, "{last:?}");
    // The same number from the files the run wrote, read back by the analyser.
    let run = out.join("runs").join(&last[col("run")]);
    let a = crate::granpack_cli()
        .arg("analyse")
        .arg(run.join("phi_0.7.dump"))
        .arg("--contacts")
        .arg(run.join("phi_0.7.contacts.dump"))
        .args(["--json", "-q"])
        .output()
        .unwrap();
    assert!(a.status.success(), "{}", String::from_utf8_lossy(&a.stderr));
    let v: serde_json::Value = serde_json::from_slice(&a.stdout).unwrap();
    assert_eq!(v["frames"][0]["load"]["pressure"].as_f64(), Some(pressure));
    for chart in ["pressure", "q_over_p"] {
        let file = out.join("charts").join(format!("{chart}_hertz.svg"));
        assert!(file.is_file(), "no {}", file.display());
    }
    // LAMMPS' deck writes no contact file: refused before the first run.
    let mut cmd = crate::granpack_cli();
    cmd.args([
        "run",
        "--engine",
        "lammps",
        "--set",
        "output.contacts=true",
        "--out",
    ]);
    let o = cmd.arg(dir.path().join("lammps")).output().unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("output.contacts"), "{err}");
    assert!(!dir.path().join("lammps").join("runs").exists());
}
