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
//! tolerance `1e-6` for `0.000001`, `0.000000` for `-0.000000`, no `;` after the last order).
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
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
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
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_granpack"))
        .arg("metrics")
        .output()
        .unwrap();
    assert!(o.status.success());
    let table = String::from_utf8(o.stdout).unwrap();
    assert!(table.contains("| `rdf.peak_g` | `peak_g` | 1 |"), "{table}");
    let page = std::fs::read_to_string(repo.join("docs/metrics.md")).unwrap();
    assert!(
        page.ends_with(&table),
        "docs/metrics.md is out of date: rewrite its table with `granpack metrics`"
    );
}
