//! Dump reading: every accepted variant gives the same frame; every bad input gives an error
//! naming the file, the line and what was expected.

use granpack::io::{DumpError, DumpReader, ReadOptions};
use granpack::Frame;
use std::io::Write;

const GOOD: &str = "ITEM: TIMESTEP
49950
ITEM: NUMBER OF ATOMS
3
ITEM: BOX BOUNDS pp pp pp
0 0.000694586
0 0.000694586
0 0.000694586
ITEM: ATOMS id type x y z vx vy vz radius 
882 1 0.000418699 1.18503e-05 5.74631e-05 0.104724 0.032641 0.263816 4e-05 
17 1 0.0001 0.0002 0.0003 0 0 0 4e-05 
5 2 0.0006 0.0005 0.0004 0 0 0 4e-05 
";

fn write_tmp(name: &str, text: &str) -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join(name);
    std::fs::File::create(&p)
        .unwrap()
        .write_all(text.as_bytes())
        .unwrap();
    (dir, p)
}

fn read_all(text: &str) -> Result<Vec<Frame>, DumpError> {
    read_all_with(text, ReadOptions::default())
}

fn read_all_with(text: &str, opts: ReadOptions) -> Result<Vec<Frame>, DumpError> {
    let (_d, p) = write_tmp("case.dump", text);
    let mut r = DumpReader::open(&p, opts)?;
    let mut out = Vec::new();
    while let Some(f) = r.next_frame()? {
        out.push(f);
    }
    Ok(out)
}

fn err_of(text: &str) -> DumpError {
    match read_all(text) {
        Ok(f) => panic!("expected an error, read {} frames", f.len()),
        Err(e) => e,
    }
}

fn assert_err(text: &str, line: usize, needle: &str) -> DumpError {
    let e = err_of(text);
    let msg = e.to_string();
    assert!(msg.contains("case.dump"), "message names the file: {msg}");
    assert_eq!(e.line, line, "line of: {msg}");
    assert!(
        msg.contains(needle),
        "message '{msg}' should contain '{needle}'"
    );
    e
}

#[test]
fn reads_liggghts_frame_with_trailing_spaces_and_g_numbers() {
    let f = read_all(GOOD).unwrap();
    assert_eq!(f.len(), 1);
    let f = &f[0];
    assert_eq!(f.timestep, 49950);
    assert_eq!(f.ids, vec![882, 17, 5]);
    assert_eq!(f.types.as_ref().unwrap(), &vec![1, 1, 2]);
    assert_eq!(f.positions[0], [0.000418699, 1.18503e-05, 5.74631e-05]);
    assert_eq!(f.radii, vec![4e-5; 3]);
    assert!(f.simbox.fully_periodic());
}

fn same_frame(a: &Frame, b: &Frame) {
    assert_eq!(a.ids, b.ids);
    for (p, q) in a.positions.iter().zip(&b.positions) {
        for k in 0..3 {
            assert!((p[k] - q[k]).abs() < 1e-15, "{p:?} vs {q:?}");
        }
    }
    for (r, s) in a.radii.iter().zip(&b.radii) {
        assert!((r - s).abs() < 1e-18);
    }
}

#[test]
fn accepts_every_column_variant() {
    let base = &read_all(GOOD).unwrap()[0];
    let l = 0.000694586;
    // Reordered columns, diameter, extra columns, no type, a LABEL section, UNITS/TIME sections.
    let reordered = GOOD
        .replace(
            "id type x y z vx vy vz radius ",
            "radius z c_ke id y f_1[2] x",
        )
        .replace(
            "882 1 0.000418699 1.18503e-05 5.74631e-05 0.104724 0.032641 0.263816 4e-05 ",
            "4e-05 5.74631e-05 1 882 1.18503e-05 7 0.000418699",
        )
        .replace(
            "17 1 0.0001 0.0002 0.0003 0 0 0 4e-05 ",
            "4e-05 0.0003 1 17 0.0002 7 0.0001",
        )
        .replace(
            "5 2 0.0006 0.0005 0.0004 0 0 0 4e-05 ",
            "4e-05 0.0004 1 5 0.0005 7 0.0006",
        );
    let f = read_all(&reordered).unwrap();
    same_frame(base, &f[0]);
    assert!(f[0].types.is_none());
    let diam = GOOD
        .replace("radius ", "diameter ")
        .replace(" 4e-05 ", " 8e-05 ");
    same_frame(base, &read_all(&diam).unwrap()[0]);
    let labelled = format!(
        "ITEM: UNITS\nsi\nITEM: TIME\n0.1\n{}",
        GOOD.replace(
            "ITEM: NUMBER OF ATOMS",
            "ITEM: LABEL\nsome label\nITEM: NUMBER OF ATOMS"
        )
    );
    same_frame(base, &read_all(&labelled).unwrap()[0]);
    // Scaled coordinates.
    let scaled = format!(
        "ITEM: TIMESTEP\n1\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS pp pp pp\n0 {l}\n0 {l}\n0 {l}\nITEM: ATOMS id xs ys zs radius\n882 {} {} {} 4e-05\n",
        0.000418699 / l, 1.18503e-05 / l, 5.74631e-05 / l
    );
    let s = &read_all(&scaled).unwrap()[0];
    for k in 0..3 {
        assert!((s.positions[0][k] - base.positions[0][k]).abs() < 1e-15);
    }
    // Unwrapped and slightly-outside coordinates are wrapped into the box.
    let outside = GOOD
        .replace(
            "882 1 0.000418699 ",
            &format!("882 1 {} ", 0.000418699 + 2.0 * l),
        )
        .replace(" 0.0001 0.0002", " -0.000594586 0.0002");
    let o = &read_all(&outside.replace(" x y z ", " xu yu zu ")).unwrap()[0];
    assert!((o.positions[0][0] - 0.000418699).abs() < 1e-15);
    assert!((o.positions[1][0] - 0.0001).abs() < 1e-15);
    // gzip.
    let dir = tempfile::tempdir().unwrap();
    let gz = dir.path().join("f.dump.gz");
    let mut enc = flate2::write::GzEncoder::new(
        std::fs::File::create(&gz).unwrap(),
        flate2::Compression::fast(),
    );
    enc.write_all(GOOD.repeat(2).as_bytes()).unwrap();
    enc.finish().unwrap();
    let mut r = DumpReader::open(&gz, ReadOptions::default()).unwrap();
    same_frame(base, &r.next_frame().unwrap().unwrap());
    same_frame(base, &r.next_frame().unwrap().unwrap());
    assert!(r.next_frame().unwrap().is_none());
    // dump atom without size, with --radius.
    let atom = GOOD
        .replace(" vx vy vz radius ", "")
        .replace(" 0.104724 0.032641 0.263816 4e-05 ", "")
        .replace(" 0 0 0 4e-05 ", "");
    same_frame(
        base,
        &read_all_with(
            &atom,
            ReadOptions {
                radius_override: Some(4e-5),
                ..Default::default()
            },
        )
        .unwrap()[0],
    );
}

#[test]
fn mixed_boundaries_and_zero_tilt_triclinic_are_read() {
    let mixed = GOOD.replace("pp pp pp", "pp pp fm");
    let f = &read_all(&mixed).unwrap()[0];
    assert_eq!(f.simbox.periodic, [true, true, false]);
    let tri = GOOD
        .replace("BOX BOUNDS pp pp pp", "BOX BOUNDS xy xz yz pp pp pp")
        .replace("0 0.000694586\n", "0 0.000694586 0\n");
    let f = &read_all(&tri).unwrap()[0];
    assert_eq!(f.simbox.hi, [0.000694586; 3]);
}

#[test]
fn duplicated_column_takes_the_first_with_a_warning() {
    let dup = GOOD
        .replace("vx vy vz radius ", "vx vy radius radius")
        .replace("0.263816 4e-05", "4e-05 9");
    let (_d, p) = write_tmp("case.dump", &dup.replace("0 0 0 4e-05", "0 0 4e-05 9"));
    let mut r = DumpReader::open(&p, ReadOptions::default()).unwrap();
    let f = r.next_frame().unwrap().unwrap();
    assert_eq!(f.radii, vec![4e-5; 3]);
    assert!(
        r.warnings
            .iter()
            .any(|w| w.contains("'radius' appears 2 times")),
        "{:?}",
        r.warnings
    );
}

#[test]
fn bad_inputs_name_file_line_and_expectation() {
    // 1. NUMBER OF ATOMS smaller than the atom lines.
    assert_err(
        &GOOD.replace("ATOMS\n3", "ATOMS\n2"),
        12,
        "more atom lines than NUMBER OF ATOMS",
    );
    // 2. larger, with another frame after it.
    let two = format!("{}{}", GOOD.replace("ATOMS\n3", "ATOMS\n4"), GOOD);
    assert_err(
        &two,
        13,
        "NUMBER OF ATOMS (line 4) says 4, but frame 0 has only 3 atom lines",
    );
    // 2b. absurdly larger (a corrupt header): the same message, no attempt to hold 10¹² atoms.
    assert_err(
        &GOOD.replace("ATOMS\n3", "ATOMS\n1000000000000"),
        12,
        "says 1000000000000, found 3 atom lines (truncated frame)",
    );
    // 3. a truncated last frame keeps the frames before it.
    let cut = format!("{GOOD}{}", &GOOD[..GOOD.len() - 30]);
    let (_d, p) = write_tmp("case.dump", &cut);
    let mut r = DumpReader::open(&p, ReadOptions::default()).unwrap();
    assert!(r.next_frame().unwrap().is_some());
    let e = r.next_frame().unwrap_err();
    assert!(
        e.truncated && e.to_string().contains("frame 1") && e.to_string().contains("truncated"),
        "{e}"
    );
    // 4. no position column; 5. no size column.
    assert_err(
        &GOOD.replace(" x y z ", " a b c "),
        9,
        "no position columns",
    );
    assert_err(&GOOD.replace("radius ", "mass "), 9, "no size column");
    // 6. non-numeric, NaN, inf.
    assert_err(
        &GOOD.replace("0.0001 0.0002", "0.0001 abc"),
        11,
        "expected a finite number for 'y', found 'abc'",
    );
    assert_err(
        &GOOD.replace("0.0001 0.0002", "0.0001 nan"),
        11,
        "found 'nan'",
    );
    assert_err(
        &GOOD.replace("0.0001 0.0002", "0.0001 inf"),
        11,
        "found 'inf'",
    );
    // 7. non-positive radius.
    assert_err(
        &GOOD.replace("0 0 0 4e-05 \n5", "0 0 0 0 \n5"),
        11,
        "non-positive particle size",
    );
    assert_err(
        &GOOD.replace("0 0 0 4e-05 \n5", "0 0 0 -4e-05 \n5"),
        11,
        "non-positive particle size",
    );
    // 8. duplicate ids.
    assert_err(
        &GOOD.replace("\n17 1", "\n882 1"),
        11,
        "duplicate atom id 882 (also on line 10)",
    );
    // 9. an empty frame is read as a frame of no atoms (the analysis skips it); the
    // following frame is read as usual.
    let empty = GOOD
        .replace("ATOMS\n3", "ATOMS\n0")
        .split("882 1")
        .next()
        .unwrap()
        .to_string();
    let frames = read_all(&format!("{empty}{GOOD}")).unwrap();
    assert_eq!(frames.len(), 2);
    assert!(frames[0].is_empty());
    assert_eq!(frames[1].len(), 3);
    // 10. zero and negative box lengths.
    assert_err(
        &GOOD.replace("0 0.000694586\nITEM", "0.1 0.1\nITEM"),
        8,
        "box length along z is 0",
    );
    assert_err(
        &GOOD.replacen("0 0.000694586", "0 -1", 1),
        6,
        "box length along x is -1",
    );
    // 11. empty and non-dump files.
    assert_err("", 0, "empty file");
    assert_err("\n\n", 0, "empty file");
    // A table's header (read as one, which stores no box) and text that is no format.
    assert_err(
        "x y z\n1 2 3\n",
        1,
        "a delimited table (header 'x y z') stores no box",
    );
    assert_err(
        "hello world\n1 2 3\n",
        1,
        "not a format granpack reads: found 'hello world'",
    );
    // 12. wrong number of values on a line.
    assert_err(
        &GOOD.replace("0.0001 0.0002 0.0003 0 0 0", "0.0001 0.0002 0.0003 0 0"),
        11,
        "expected 9 values",
    );
    // 13. a tilted box with walls is refused, never read as orthogonal (a fully periodic
    // tilted box is read: tests/tilted.rs).
    let tri = GOOD
        .replace("BOX BOUNDS pp pp pp", "BOX BOUNDS xy xz yz pp pp ff")
        .replacen("0 0.000694586\n", "0 0.000694586 1e-5\n", 1)
        .replace("0 0.000694586\n", "0 0.000694586 0\n");
    assert_err(&tri, 5, "tilted box");
    // 14. bad boundary flags and bad box lines.
    assert_err(
        &GOOD.replace("pp pp pp", "pp pq pp"),
        5,
        "boundary flag 'pq'",
    );
    assert_err(
        &GOOD.replacen("0 0.000694586", "0 zz", 1),
        6,
        "expected 2 finite numbers",
    );
    // 15. header value missing.
    assert_err(
        &GOOD.replace("49950\n", ""),
        2,
        "expected the value of 'ITEM: TIMESTEP'",
    );
}
