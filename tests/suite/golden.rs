//! The CLI's result files are byte-identical to the ones in `fixtures/golden/`, written by
//! `scripts/golden.sh` before results were declared once in `granpack::results::schema`.
//!
//! Deliberate changes since: the chart titles of `q{l}_averaged_mean` and `q{l}_global`
//! (they read "Mean Q6_averaged" and "q4_global"); the `engine` column of `granpack run`'s
//! metrics.csv (`granpack` or `lammps`), second after `run`, and its `warnings` column (the
//! regime checks of `sim::regime`, empty for these runs); `frame_statistics` in the summaries
//! of multi-frame analyses (added, nothing else changed); the `friction` column (μ, 0 for
//! frictionless runs) after `restitution`, and the scene keys `particles.radius_distribution`,
//! `contact.tangential` and `contact.friction_coefficient` in the exported scenes and deck
//! headers (the decks' commands and every dump are unchanged); `rdf_curves.svg`, whose curves are
//! now raised by 2.5 per milestone, cut at 4 and labelled (φ, cut peak); every chart's lines above
//! its legend saying how many particles and what each point averages (`Chart::about`); numbers
//! a person reads written by `granpack::numbers` (no float noise: `d = 1` for `d = 1.000000e0`,
//! tolerance `1e-6` for `0.000001`, `0.000000` for `-0.000000`, no `;` after the last order);
//! charts with their title in the SVG's `<title>` and in a strip of its own above the plot (no
//! "mean ± sd" in it: the notes beside the legend say it once), the settings every point
//! shares and the series that hide each other named in those notes, the φ labels of
//! `rdf_curves.svg` right-aligned above each curve's end, references drawn dashed under the
//! sweep, and a wine colour where the palette had black.
//! To
//! accept a deliberate change, rerun
//! `scripts/golden.sh target/release/granpack fixtures/golden` and say why in the commit.

use std::path::{Path, PathBuf};

fn files(root: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p.strip_prefix(root).unwrap().to_path_buf());
            }
        }
    }
    out.sort();
    out
}

#[test]
fn cli_outputs_are_byte_identical_to_the_golden_files() {
    let repo = Path::new(crate::ROOT);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("golden");
    let status = std::process::Command::new("bash")
        .arg(repo.join("scripts/golden.sh"))
        .arg(env!("CARGO_BIN_EXE_granpack"))
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    let golden = repo.join("fixtures/golden");
    let (want, got) = (files(&golden), files(&out));
    assert_eq!(want, got, "the set of files differs");
    assert!(want.len() >= 20, "{} files", want.len());
    for f in want {
        let (a, b) = (
            std::fs::read(golden.join(&f)).unwrap(),
            std::fs::read(out.join(&f)).unwrap(),
        );
        assert!(a == b, "{} differs from fixtures/golden", f.display());
    }
}

#[test]
fn docs_metrics_page_is_the_schema() {
    let repo = Path::new(crate::ROOT);
    let o = crate::granpack_process().arg("metrics").output().unwrap();
    assert!(o.status.success());
    let table = String::from_utf8(o.stdout).unwrap();
    assert!(table.contains("| `rdf.peak_g` | `peak_g` | 1 |"), "{table}");
    let page = std::fs::read_to_string(repo.join("docs/metrics.md")).unwrap();
    assert!(
        page.ends_with(&table),
        "docs/metrics.md is out of date: rewrite its table with `granpack metrics`"
    );
}

/// One row of a tradeoff table: knob, setting, then (error, seed spread) per metric; an error
/// printed `reference` is 0.
fn tradeoff_rows(md: &str) -> Vec<(String, String, Vec<(f64, f64)>)> {
    md.lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| knob") && !l.starts_with("|---"))
        .map(|l| {
            let cells: Vec<&str> = l.trim_matches('|').split('|').map(str::trim).collect();
            let metrics = cells[3..]
                .iter()
                .map(|c| {
                    let (e, sd) = c.split_once(" (").expect("error (spread)");
                    let e = if e == "reference" {
                        0.0
                    } else {
                        e.parse().unwrap()
                    };
                    (e, sd.trim_end_matches(')').parse().unwrap())
                })
                .collect();
            (cells[0].to_string(), cells[1].to_string(), metrics)
        })
        .collect()
}

#[test]
fn the_committed_tradeoff_table_is_what_granpack_tradeoff_prints() {
    let repo = Path::new(crate::ROOT);
    let dir = tempfile::tempdir().unwrap();
    let status = crate::granpack_process()
        .args(["tradeoff", "-q", "--out"])
        .arg(dir.path())
        .status()
        .unwrap();
    assert!(status.success());
    let fresh = std::fs::read_to_string(dir.path().join("tradeoff.md")).unwrap();
    let page = std::fs::read_to_string(repo.join("docs/tradeoff.md")).unwrap();
    // Every cell as printed, but the times (column 3), which depend on the machine.
    let cells = |md: &str| -> Vec<Vec<String>> {
        md.lines()
            .filter(|l| l.starts_with("| "))
            .map(|l| {
                let mut c: Vec<String> = l
                    .trim_matches('|')
                    .split('|')
                    .map(|x| x.trim().to_string())
                    .collect();
                c.remove(2);
                c
            })
            .collect()
    };
    let table_of_page = &page[page.find("| knob").unwrap()..page.find("<!-- end of").unwrap()];
    assert_eq!(
        cells(table_of_page),
        cells(&fresh),
        "docs/tradeoff.md is stale: copy a fresh `granpack tradeoff`'s tradeoff.md into it"
    );
    // The recommendation's claims, against the fresh numbers. Metrics in table order: peak g,
    // CN, mean Q6, Z, mean δ/d.
    let rows = tradeoff_rows(&fresh);
    let of = |knob: &'static str| rows.iter().filter(move |r| r.0 == knob);
    for (_, setting, m) in of("timestep_s") {
        assert!(m.iter().all(|(e, sd)| e < sd), "timestep {setting}: {m:?}");
    }
    for (_, setting, m) in of("grow_every").filter(|r| r.1 == "50" || r.1 == "100") {
        assert!(
            m[0].0 > 4.0 * m[0].1 && m[3].0 > 4.0 * m[3].1,
            "grow_every {setting}: {m:?}"
        );
    }
    for (_, setting, m) in of("skin_diameters") {
        assert!(m.iter().all(|(e, _)| *e < 1e-8), "skin {setting}: {m:?}");
    }
    for (_, setting, m) in of("rdf_dr_over_d").skip(1) {
        assert!(
            m[0].0 > 5.0 * m[0].1,
            "dr {setting}: the peak moves far above the noise"
        );
        if setting.parse::<f64>().unwrap() <= 0.02 {
            assert!(
                m[1].0 < 0.8 && m[1].0 < 1.3 * m[1].1,
                "dr {setting}: CN {:?}",
                m[1]
            );
        }
    }
    for (_, setting, m) in of("rdf_r_max_over_d") {
        assert!(m.iter().all(|(e, _)| *e < 1e-12), "r_max {setting}: {m:?}");
    }
    for (_, setting, m) in of("q_neighbours").filter(|r| r.1 == "knn:12" || r.1 == "contacts") {
        assert!(
            m[2].0 > 40.0 * m[2].1,
            "neighbours {setting}: Q6 {:?}",
            m[2]
        );
    }
    let one_frame = &of("frames").find(|r| r.1 == "1").unwrap().2;
    assert!(
        one_frame.iter().all(|(e, sd)| e > sd),
        "frames 1: {one_frame:?}"
    );
}
