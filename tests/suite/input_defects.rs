//! The input defects a new user found (each reproduced as reported, each fixed): files that were
//! read wrong, accepted when they should be refused, or refused when they should be read.

use assert_cmd::Command;
use serde_json::Value;
use std::path::{Path, PathBuf};

fn granpack() -> Command {
    crate::granpack_cli()
}

fn fixture(name: &str) -> PathBuf {
    Path::new(crate::ROOT).join("fixtures").join(name)
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// The 64-sphere simple cubic fixture with line `line` (1-based) replaced.
fn sc4_with_line(line: usize, text: &str) -> String {
    let s = std::fs::read_to_string(fixture("sc_4.dump")).unwrap();
    s.lines()
        .enumerate()
        .map(|(k, l)| {
            if k + 1 == line {
                text.to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n"
}

struct Run {
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

fn analyse(args: &[&str], files: &[&Path]) -> Run {
    let out = granpack()
        .arg("analyse")
        .args(files)
        .args(args)
        .output()
        .unwrap();
    Run {
        code: out.status.code(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

fn assert_refused(run: &Run, needles: &[&str]) {
    assert_eq!(run.code, Some(1), "exit status; stderr: {}", run.stderr);
    assert!(!run.stderr.contains("panicked"), "{}", run.stderr);
    for n in needles {
        assert!(
            run.stderr.contains(n),
            "stderr should contain '{n}': {}",
            run.stderr
        );
    }
}

#[test]
fn defect_1_a_dump_without_id_column_is_numbered_in_file_order() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(
        dir.path(),
        "noid.dump",
        "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n3\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\nITEM: ATOMS type x y z radius\n1 0.1 0.1 0.1 0.05\n1 0.5 0.5 0.5 0.05\n2 0.8 0.2 0.3 0.05\n",
    );
    let out = dir.path().join("out");
    let run = analyse(&["-q", "--out", out.to_str().unwrap()], &[&p]);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    let table = std::fs::read_to_string(out.join("particles.csv")).unwrap();
    let ids: Vec<&str> = table
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap())
        .collect();
    assert_eq!(ids, ["1", "2", "3"]);
}

#[test]
fn defect_2_a_radius_near_the_largest_double_is_a_clear_error_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(
        dir.path(),
        "big.dump",
        &sc4_with_line(11, "2 1 1.1 0.2 0.3 0.0 0.0 0.0 1e308"),
    );
    assert_refused(
        &analyse(&["-q"], &[&p]),
        &["big.dump", "frame 0", "overflow"],
    );
    // Large enough to need billions of images, small enough not to overflow the mean.
    let p = write(
        dir.path(),
        "large.dump",
        &sc4_with_line(11, "2 1 1.1 0.2 0.3 0.0 0.0 0.0 1e10"),
    );
    let run = analyse(&["-q"], &[&p]);
    assert_refused(&run, &["large.dump", "frame 0"]);
}

#[test]
fn defect_3_boxes_whose_length_or_volume_overflows_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "wide.dump", &sc4_with_line(6, "-1e308 1e308"));
    assert_refused(&analyse(&["-q"], &[&p]), &["wide.dump:6", "overflows"]);
    let p = write(
        dir.path(),
        "huge.dump",
        &sc4_with_line(6, "0 1.7976931348623157e308"),
    );
    assert_refused(&analyse(&["-q"], &[&p]), &["huge.dump:5", "volume"]);
}

#[test]
fn defect_4_a_header_cut_at_the_end_of_a_file_is_a_truncated_frame() {
    let dir = tempfile::tempdir().unwrap();
    let good = std::fs::read_to_string(fixture("sc_4.dump")).unwrap();
    for (k, tail) in [
        "ITEM: TIMESTE",
        "ITEM:",
        "ITEM:\n",
        "ITEM: UNITS\n",
        "ITEM: TIMESTEP\n5\n",
    ]
    .iter()
    .enumerate()
    {
        let p = write(
            dir.path(),
            &format!("cut{k}.dump"),
            &format!("{good}{tail}"),
        );
        let out = dir.path().join(format!("out{k}"));
        let run = analyse(&["-q", "--out", out.to_str().unwrap()], &[&p]);
        assert_refused(&run, &[&format!("cut{k}.dump:"), "frame 1", "truncated"]);
        // The complete frame before it is kept and written.
        let s: Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(s["frames"].as_array().unwrap().len(), 1, "{tail:?}");
        assert_eq!(s["complete"], false);
    }
}

#[test]
fn defect_5_coincident_crowds_are_refused_before_any_pair_list_is_built() {
    let dir = tempfile::tempdir().unwrap();
    let n = 30_000;
    let mut text = format!("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS pp pp pp\n0 10\n0 10\n0 10\nITEM: ATOMS id type x y z radius\n");
    for i in 1..=n {
        text += &format!("{i} 1 5 5 5 0.5\n");
    }
    let p = write(dir.path(), "crowd.dump", &text);
    // Before the fix this took 10.6 GB and a minute; the refusal needs no pair at all.
    let run = analyse(&["-q"], &[&p]);
    assert_refused(
        &run,
        &[
            "crowd.dump",
            "frame 0",
            "30000 of 30000 particles",
            "coincident",
        ],
    );
    // A few coincident pairs in an ordinary frame are still analysed, with the warning.
    let p = write(
        dir.path(),
        "pair.dump",
        "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n3\nITEM: BOX BOUNDS pp pp pp\n0 10\n0 10\n0 10\nITEM: ATOMS id x y z radius\n1 5 5 5 0.5\n2 5 5 5 0.5\n3 2 2 2 0.5\n",
    );
    let run = analyse(&["-q"], &[&p]);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    assert!(run.stderr.contains("1 pairs of particles at distance 0"));
}

fn with_empty_first_frame(dir: &Path) -> PathBuf {
    let good = std::fs::read_to_string(fixture("sc_4.dump")).unwrap();
    let empty = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n0\nITEM: BOX BOUNDS pp pp pp\n0 4\n0 4\n0 4\nITEM: ATOMS id type x y z vx vy vz radius\n";
    write(
        dir,
        "poured.dump",
        &format!(
            "{empty}{}",
            good.replacen("TIMESTEP\n0", "TIMESTEP\n1000", 1)
        ),
    )
}

#[test]
fn defect_6_an_empty_frame_is_skipped_with_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    let p = with_empty_first_frame(dir.path());
    let run = analyse(&["--json"], &[&p]);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    assert!(
        run.stderr
            .contains("poured.dump: frame 0 (timestep 0) has no atoms; skipped"),
        "{}",
        run.stderr
    );
    let s: Value = serde_json::from_str(&run.stdout).unwrap();
    assert_eq!(s["frames"].as_array().unwrap().len(), 1);
    assert_eq!(s["frames"][0]["timestep"], 1000);
    let run = analyse(&["-q", "--frames", "1:"], &[&p]);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    assert!(!run.stderr.contains("no atoms"));
    // Only empty frames selected: an error that says so.
    let run = analyse(&["-q", "--frames", "0"], &[&p]);
    assert_refused(&run, &["no frame with atoms"]);
}

#[test]
fn defect_7_negative_frame_slices_work_as_written() {
    let f = fixture("three_frames.dump");
    for form in [
        vec!["--frames", "-2:"],
        vec!["--frames=-2:"],
        vec!["--frames", "-1"],
        vec!["--frames", "-3:-1:2"],
    ] {
        let mut args = form.clone();
        args.push("--json");
        let run = analyse(&args, &[&f]);
        assert_eq!(run.code, Some(0), "{form:?}: {}", run.stderr);
        let s: Value = serde_json::from_str(&run.stdout).unwrap();
        let want = match form.last().unwrap().trim_start_matches("--frames=") {
            "-2:" => 2,
            "-1" => 1,
            _ => 1,
        };
        assert_eq!(s["frames"].as_array().unwrap().len(), want, "{form:?}");
    }
}

#[test]
fn defect_8_the_smoothing_window_is_five_bins_at_the_default_bin_width() {
    let run = analyse(&["--json"], &[&fixture("liggghts_dense_1000.dump")]);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    let s: Value = serde_json::from_str(&run.stdout).unwrap();
    let rdf = &s["frames"][0]["rdf"];
    assert_eq!(rdf["smoothing_bins"], 5);
    assert!((rdf["smoothing_width_over_d"].as_f64().unwrap() - 0.05).abs() < 1e-12);
    let run = analyse(
        &["--json", "--dr", "0.02d"],
        &[&fixture("liggghts_dense_1000.dump")],
    );
    let s: Value = serde_json::from_str(&run.stdout).unwrap();
    assert_eq!(s["frames"][0]["rdf"]["smoothing_bins"], 3);
}

#[test]
fn defect_9_image_counts_in_messages_do_not_overflow() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(
        dir.path(),
        "r1e10.dump",
        &sc4_with_line(11, "2 1 1.1 0.2 0.3 0.0 0.0 0.0 1e10"),
    );
    let run = analyse(&["-q", "--neighbours", "knn:4"], &[&p]);
    assert_refused(&run, &["r1e10.dump"]);
    // Every number in the message is a plausible count: no wrapped 64-bit integers.
    for word in run.stderr.split(|c: char| !c.is_ascii_digit()) {
        assert!(
            word.len() < 16,
            "suspicious number {word} in: {}",
            run.stderr
        );
    }
}

#[test]
fn defect_10_a_rerun_removes_stale_temporaries_a_killed_run_left() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join(".rdf.csv.Ab3dE9.tmp"), "half").unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let run = analyse(
        &["-q", "--out", out.to_str().unwrap()],
        &[&fixture("sc_4.dump")],
    );
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    assert!(!out.join(".rdf.csv.Ab3dE9.tmp").exists());
    assert!(out.join("notes.txt").exists());
}

#[test]
fn defect_11_an_output_path_that_is_a_file_is_named_as_such() {
    let dir = tempfile::tempdir().unwrap();
    let f = write(dir.path(), "afile", "x");
    let run = analyse(
        &["-q", "--out", f.to_str().unwrap()],
        &[&fixture("sc_4.dump")],
    );
    assert_refused(&run, &["afile", "is a file, not a folder"]);
}

/// A centre beyond a wall cannot be: the frame is refused at the particle's line, naming the
/// face, or with `--outside drop` the particle is left out and counted.
#[test]
fn a_particle_beyond_a_wall_is_refused_at_its_line_or_dropped_and_counted() {
    let dir = tempfile::tempdir().unwrap();
    let mut text = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n28\nITEM: BOX BOUNDS pp pp ff\n0 3\n0 3\n0 10\nITEM: ATOMS id x y z radius\n".to_string();
    for i in 0..27 {
        text += &format!("{} {} {} {} 0.5\n", i + 1, i % 3, i / 3 % 3, 1 + i / 9);
    }
    text += "28 1.5 1.5 1e6 0.5\n";
    let p = write(dir.path(), "outsider.dump", &text);
    let run = analyse(&["-q"], &[&p]);
    assert_refused(
        &run,
        &[
            "outsider.dump:37",
            "particle 28",
            "non-periodic z faces",
            "--outside drop",
        ],
    );
    let run = analyse(&["--outside", "drop", "--json"], &[&p]);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    assert!(
        run.stderr
            .contains("left out 1 particles whose centres lie outside"),
        "{}",
        run.stderr
    );
    let v: serde_json::Value = serde_json::from_str(&run.stdout).unwrap();
    assert_eq!(v["frames"][0]["n"], 27);
}
