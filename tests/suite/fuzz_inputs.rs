//! A mutation fuzzer over the reader and the whole analysis, in-process.
//!
//! Valid small dumps of every shape granpack reads (orthogonal, mixed and walled boxes,
//! triclinic headers, scaled and unwrapped coordinates, diameter columns, no id or type, extra
//! sections, several frames, `%g` numbers, CRLF, gzip, zstd, bzip2 and xz, LAMMPS binary dumps,
//! VTK, CSV tables, extended XYZ and `.xyzd` files) are mutated at random: bytes overwritten, lines
//! deleted, duplicated and swapped, digits flipped, garbage and non-UTF-8 bytes inserted, files
//! cut at a random byte, numbers replaced by 1e308, −0, nan, inf, huge or negative counts. Each
//! case goes through `analyse_files` exactly as `granpack analyse` runs it, and every output it
//! would write is formatted in memory. Asserted for every case:
//! - no panic;
//! - no NaN or infinity in any output (JSON, metrics.csv, rdf.csv, particles.csv, the text
//!   summary), and the quantities every frame has (N, volume, density, d, φ, Z) are numbers;
//! - every rejection names the file, and `file:line:` whenever it names a line.
//!
//! `GRANPACK_FUZZ_CASES` (default 100 000) and `GRANPACK_FUZZ_SEED` (default fixed) set the
//! run; `scripts/fuzz.sh` runs millions with fresh seeds. A failing input is written to
//! `target/fuzz-failures/`; every input that ever failed is kept in `fixtures/fuzz/` and
//! replayed first.

use granpack::analysis::batch::{analyse_files, BatchError, BatchOptions};
use granpack::analysis::rdf::Bins;
use granpack::analysis::settings::AnalysisSettings;
use granpack::analysis::steinhardt::NeighbourRule;
use granpack::analysis::Length;
use granpack::io::{format_g, FrameSelection, ReadOptions};
use granpack::results::{
    combined_text, frame_json, frame_text, metrics_csv, rdf_json, write_particle_rows,
    write_rdf_rows,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde_json::Value;
use std::io::Write;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

/// Cases per CI run. An analysed case costs 10–50 ms, most of it the edge correction's
/// window covariance tables, so 10⁵ cases had grown to about 400 s, the whole suite's critical
/// path; 2·10⁴ keep every corpus entry mutated about 50 times, and `scripts/fuzz.sh` runs
/// millions with fresh seeds.
const DEFAULT_CASES: usize = 20_000;
const DEFAULT_SEED: u64 = 0x6772_616e_7061_636b; // "granpack"

fn env_or<T: std::str::FromStr>(key: &str, default: T) -> T {
    std::env::var(key)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// A number as dumps write it: `%g` (6 significant digits) or full precision.
fn num(rng: &mut ChaCha8Rng, x: f64) -> String {
    if rng.random_bool(0.7) {
        format_g(x)
    } else {
        format!("{x}")
    }
}

/// One valid dump of a few atoms, in one of the shapes real files have.
fn valid_dump(rng: &mut ChaCha8Rng) -> Vec<u8> {
    let frames = rng.random_range(1..=3);
    let flags =
        ["pp pp pp", "pp pp ff", "ff ff ff", "pp ff fs", "mm ss pp"][rng.random_range(0..5)];
    let triclinic = rng.random_bool(0.15);
    let pos = [
        ("x", "y", "z"),
        ("xu", "yu", "zu"),
        ("xs", "ys", "zs"),
        ("xsu", "ysu", "zsu"),
    ][rng.random_range(0..4)];
    let size = if rng.random_bool(0.8) {
        "radius"
    } else {
        "diameter"
    };
    let with_id = rng.random_bool(0.85);
    let with_type = rng.random_bool(0.7);
    let extras = rng.random_bool(0.4);
    let edge = rng.random_range(7.0..11.0);
    let radius = rng.random_range(0.2..0.6);
    let mut out = String::new();
    for f in 0..frames {
        if rng.random_bool(0.1) {
            out += "ITEM: UNITS\nsi\n";
        }
        let n = if rng.random_bool(0.05) {
            0
        } else {
            rng.random_range(1..=14)
        };
        out += &format!("ITEM: TIMESTEP\n{}\n", 1000 * f);
        if rng.random_bool(0.1) {
            out += "ITEM: TIME\n0.001\n";
        }
        out += &format!("ITEM: NUMBER OF ATOMS\n{n}\n");
        if triclinic {
            out += &format!("ITEM: BOX BOUNDS xy xz yz {flags}\n");
            // Bounding-box values and tilts; the x bounds must hold the tilted cell.
            let t: Vec<f64> = (0..3)
                .map(|_| {
                    if rng.random_bool(0.5) {
                        rng.random_range(-0.5..0.5) * edge
                    } else {
                        0.0
                    }
                })
                .collect();
            let (xy, xz, yz) = (t[0], t[1], t[2]);
            let xlo = 0f64.min(xy).min(xz).min(xy + xz);
            let xhi = edge + 0f64.max(xy).max(xz).max(xy + xz);
            out += &format!("{} {} {}\n", num(rng, xlo), num(rng, xhi), num(rng, xy));
            out += &format!(
                "{} {} {}\n",
                num(rng, 0f64.min(yz)),
                num(rng, edge + 0f64.max(yz)),
                num(rng, xz)
            );
            out += &format!("0 {} {}\n", num(rng, edge), num(rng, yz));
        } else {
            out += &format!("ITEM: BOX BOUNDS {flags}\n");
            for _ in 0..3 {
                out += &format!("{} {}\n", num(rng, -0.5), num(rng, edge));
            }
        }
        let mut cols = Vec::new();
        if with_id {
            cols.push("id");
        }
        if with_type {
            cols.push("type");
        }
        cols.extend([pos.0, pos.1, pos.2]);
        if extras {
            cols.extend(["vx", "vy", "vz", "c_ke"]);
        }
        cols.push(size);
        out += &format!("ITEM: ATOMS {} \n", cols.join(" "));
        let mut ids: Vec<usize> = (1..=n).collect();
        for i in (1..ids.len()).rev() {
            ids.swap(i, rng.random_range(0..=i));
        }
        for &id in &ids {
            let mut row = Vec::new();
            if with_id {
                row.push(id.to_string());
            }
            if with_type {
                row.push(rng.random_range(1..=3).to_string());
            }
            for _ in 0..3 {
                let x: f64 = if pos.0.starts_with("xs") {
                    rng.random_range(-0.05..1.05)
                } else {
                    rng.random_range(-0.6..edge + 0.1)
                };
                row.push(num(rng, x));
            }
            if extras {
                for _ in 0..4 {
                    let v = rng.random_range(-1.0..1.0);
                    row.push(num(rng, v));
                }
            }
            let r = radius * rng.random_range(0.8..1.25);
            row.push(num(rng, if size == "radius" { r } else { 2.0 * r }));
            out += &row.join(" ");
            out += if rng.random_bool(0.5) { " \n" } else { "\n" };
        }
    }
    if rng.random_bool(0.1) {
        out = out.replace('\n', "\r\n");
    }
    out.into_bytes()
}

/// One valid LAMMPS binary dump (the layout of `src/io/binary.rs`, written independently here).
fn valid_binary(rng: &mut ChaCha8Rng) -> Vec<u8> {
    let mut out = Vec::new();
    let frames = rng.random_range(1..=2);
    let triclinic = rng.random_bool(0.3);
    let flags: [i32; 6] = if triclinic || rng.random_bool(0.5) {
        [0; 6]
    } else {
        [0, 0, 0, 0, 1, 1]
    };
    let edge = rng.random_range(7.0..11.0);
    for f in 0..frames {
        let n = rng.random_range(0..=12usize);
        out.extend((-10i64).to_le_bytes());
        out.extend(b"DUMPCUSTOM");
        out.extend(1i32.to_le_bytes());
        out.extend(2i32.to_le_bytes());
        out.extend((f as i64 * 100).to_le_bytes());
        out.extend((n as i64).to_le_bytes());
        out.extend((triclinic as i32).to_le_bytes());
        for c in flags {
            out.extend(c.to_le_bytes());
        }
        let tilt = if triclinic {
            [rng.random_range(-0.5..0.5) * edge, 0.0, 0.0]
        } else {
            [0.0; 3]
        };
        let xy = tilt[0];
        for v in [0f64.min(xy), edge + 0f64.max(xy), 0.0, edge, 0.0, edge] {
            out.extend(v.to_le_bytes());
        }
        if triclinic {
            for t in tilt {
                out.extend(t.to_le_bytes());
            }
        }
        out.extend(5i32.to_le_bytes());
        out.extend(2i32.to_le_bytes());
        out.extend(b"si");
        out.push(0);
        let cols = b"id x y z radius";
        out.extend((cols.len() as i32).to_le_bytes());
        out.extend(cols);
        let chunks = if n > 3 { 2 } else { 1 };
        out.extend((chunks as i32).to_le_bytes());
        let split = n / 2;
        let first = if chunks == 2 { split } else { n };
        for range in [0..first, split..n].into_iter().take(chunks) {
            out.extend(((range.len() * 5) as i32).to_le_bytes());
            for id in range {
                for v in [
                    (id + 1) as f64,
                    rng.random_range(0.0..edge),
                    rng.random_range(0.0..edge),
                    rng.random_range(0.0..edge),
                    rng.random_range(0.2..0.6),
                ] {
                    out.extend(v.to_le_bytes());
                }
            }
        }
    }
    out
}

/// A CSV table with a header (and a box from the options) or an extended XYZ file of one or
/// two frames: the formats of other codes' exports.
fn valid_table_or_xyz(rng: &mut ChaCha8Rng) -> Vec<u8> {
    let n = rng.random_range(1..=12usize);
    let row = |rng: &mut ChaCha8Rng| -> [f64; 4] {
        [
            rng.random_range(0.0..9.0),
            rng.random_range(0.0..9.0),
            rng.random_range(0.0..9.0),
            rng.random_range(0.2..0.6),
        ]
    };
    if rng.random_bool(0.5) {
        let mut t = String::from("id,x,y,z,radius,speed\n");
        for k in 0..n {
            let p = row(rng);
            t += &format!("{},{},{},{},{},0\n", k + 1, p[0], p[1], p[2], p[3]);
        }
        return t.into_bytes();
    }
    let mut t = String::new();
    for step in 0..rng.random_range(1..=2u64) {
        t += &format!("{n}\nLattice=\"9 0 0 0 9 0 0 0 9\" Properties=species:S:1:pos:R:3:radius:R:1:id:I:1 pbc=\"T T T\" Timestep={step}\n");
        for k in 0..n {
            let p = row(rng);
            t += &format!("C {} {} {} {} {}\n", p[0], p[1], p[2], p[3], k + 1);
        }
    }
    t.into_bytes()
}

/// A legacy VTK particle file (LIGGGHTS `dump custom/vtk` style) or a packing-generation
/// `.xyzd`: the formats without a box (the options give one in some cases).
fn valid_boxless(rng: &mut ChaCha8Rng) -> Vec<u8> {
    let n = rng.random_range(1..=12usize);
    let pts: Vec<[f64; 4]> = (0..n)
        .map(|_| {
            [
                rng.random_range(0.0..9.0),
                rng.random_range(0.0..9.0),
                rng.random_range(0.0..9.0),
                rng.random_range(0.2..0.6),
            ]
        })
        .collect();
    if rng.random_bool(0.4) {
        return pts
            .iter()
            .flat_map(|p| p.iter().flat_map(|v| v.to_le_bytes()))
            .collect();
    }
    let mut t = format!("# vtk DataFile Version 2.0\nGenerated by LIGGGHTS\nASCII\nDATASET POLYDATA\nPOINTS {n} float\n");
    for p in &pts {
        t += &format!("{} {} {}\n", p[0], p[1], p[2]);
    }
    t += &format!("VERTICES {n} {}\n", 2 * n);
    for k in 0..n {
        t += &format!("1 {k}\n");
    }
    t += &format!("POINT_DATA {n}\nSCALARS id int 1\nLOOKUP_TABLE default\n");
    for k in 0..n {
        t += &format!("{}\n", k + 1);
    }
    t += "SCALARS radius float 1\nLOOKUP_TABLE default\n";
    for p in &pts {
        t += &format!("{}\n", p[3]);
    }
    t.into_bytes()
}

const WEIRD_NUMBERS: &[&str] = &[
    "1e308",
    "-1e308",
    "1.7976931348623157e308",
    "-0",
    "0",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "1e-308",
    "4.9e-324",
    "99999999999999999999",
    "18446744073709551616",
    "-5",
    "-1",
    "1e20",
    "2147483648",
    "0x10",
    "1e",
    "--1",
    "+3",
    "",
];

fn line_spans(b: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut start = 0;
    for (i, &c) in b.iter().enumerate() {
        if c == b'\n' {
            spans.push((start, i + 1));
            start = i + 1;
        }
    }
    if start < b.len() {
        spans.push((start, b.len()));
    }
    spans
}

/// One random mutation of `b`.
fn mutate_once(rng: &mut ChaCha8Rng, b: &mut Vec<u8>) {
    if b.is_empty() {
        b.extend_from_slice(b"ITEM: TIMESTEP\n");
        return;
    }
    let lines = line_spans(b);
    match rng.random_range(0..11) {
        9 => {
            // a random byte (binary dumps: counts, codes, lengths)
            let at = rng.random_range(0..b.len());
            b[at] = rng.random();
        }
        10 => {
            // eight bytes become a weird double or a huge count
            if b.len() >= 8 {
                let at = rng.random_range(0..=b.len() - 8);
                let v: [u8; 8] = match rng.random_range(0..5) {
                    0 => f64::NAN.to_le_bytes(),
                    1 => f64::INFINITY.to_le_bytes(),
                    2 => 1e308f64.to_le_bytes(),
                    3 => (-1i64).to_le_bytes(),
                    _ => i64::MAX.to_le_bytes(),
                };
                b[at..at + 8].copy_from_slice(&v);
            }
        }
        0 => {
            // delete a line
            let (s, e) = lines[rng.random_range(0..lines.len())];
            b.drain(s..e);
        }
        1 => {
            // duplicate a line
            let (s, e) = lines[rng.random_range(0..lines.len())];
            let copy = b[s..e].to_vec();
            b.splice(e..e, copy);
        }
        2 => {
            // swap two lines
            let i = rng.random_range(0..lines.len());
            let j = rng.random_range(0..lines.len());
            let (a, z) = (i.min(j), i.max(j));
            if a != z {
                let la = b[lines[a].0..lines[a].1].to_vec();
                let lz = b[lines[z].0..lines[z].1].to_vec();
                b.splice(lines[z].0..lines[z].1, la);
                b.splice(lines[a].0..lines[a].1, lz);
            }
        }
        3 => {
            // flip a digit
            let digits: Vec<usize> = (0..b.len()).filter(|&i| b[i].is_ascii_digit()).collect();
            if let Some(&i) = digits.get(rng.random_range(0..digits.len().max(1))) {
                b[i] = b'0' + rng.random_range(0..10u8);
            }
        }
        4 => {
            // garbage, sometimes not UTF-8
            let at = rng.random_range(0..=b.len());
            let len = rng.random_range(1..8);
            let junk: Vec<u8> = (0..len)
                .map(|_| {
                    if rng.random_bool(0.5) {
                        rng.random_range(0x80..=0xff)
                    } else {
                        const BYTES: &[u8] = b" \tITEM:e.-+0123456789abc\n\r\0";
                        BYTES[rng.random_range(0..BYTES.len())]
                    }
                })
                .collect();
            b.splice(at..at, junk);
        }
        5 => {
            // cut at a random byte
            let at = rng.random_range(0..b.len());
            b.truncate(at);
        }
        6 | 7 => {
            // replace a number by a weird one
            let mut starts = Vec::new();
            let mut i = 0;
            while i < b.len() {
                if b[i].is_ascii_digit() || b[i] == b'-' {
                    let s = i;
                    while i < b.len() && !b[i].is_ascii_whitespace() {
                        i += 1;
                    }
                    starts.push((s, i));
                } else {
                    i += 1;
                }
            }
            if !starts.is_empty() {
                let (s, e) = starts[rng.random_range(0..starts.len())];
                let w = WEIRD_NUMBERS[rng.random_range(0..WEIRD_NUMBERS.len())];
                b.splice(s..e, w.bytes());
            }
        }
        _ => {
            // a huge, negative or off-by-some atom count (bytes, not text: the file may no
            // longer be UTF-8)
            let key = b"NUMBER OF ATOMS";
            if let Some(at) = b.windows(key.len()).position(|w| w == key) {
                if let Some(k) = b[at..].iter().position(|&c| c == b'\n') {
                    let ls = at + k + 1;
                    let le = b[ls..]
                        .iter()
                        .position(|&c| c == b'\n')
                        .map(|k| ls + k)
                        .unwrap_or(b.len());
                    let v = [
                        "1000000000000",
                        "-3",
                        "0",
                        "1",
                        "100",
                        "18446744073709551615",
                    ][rng.random_range(0..6)];
                    b.splice(ls..le, v.bytes());
                }
            }
        }
    }
}

fn compress(rng: &mut ChaCha8Rng, text: Vec<u8>) -> Vec<u8> {
    match rng.random_range(0..12) {
        0 => {
            let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
            e.write_all(&text).unwrap();
            e.finish().unwrap()
        }
        1 => ruzstd::encoding::compress_to_vec(
            &text[..],
            ruzstd::encoding::CompressionLevel::Fastest,
        ),
        2 => {
            let mut e = bzip2::write::BzEncoder::new(Vec::new(), bzip2::Compression::fast());
            e.write_all(&text).unwrap();
            e.finish().unwrap()
        }
        3 => {
            let mut out = Vec::new();
            lzma_rs::xz_compress(&mut &text[..], &mut out).unwrap();
            out
        }
        _ => text,
    }
}

/// The analysis settings a case runs with: mostly the defaults, sometimes other rules.
fn options(rng: &mut ChaCha8Rng) -> BatchOptions {
    let mut o = BatchOptions::default();
    o.settings = AnalysisSettings::default();
    o.settings.steinhardt.ls = vec![4, 6];
    o.settings.steinhardt.rule = match rng.random_range(0..10) {
        0 => NeighbourRule::Nearest(4),
        1 => NeighbourRule::FirstMin,
        2 => NeighbourRule::Contacts,
        _ => NeighbourRule::Cutoff(Length::Diameters(1.2)),
    };
    o.settings.steinhardt.wigner = rng.random_bool(0.2);
    // Fewer bins than the default 300 (formatting rdf.csv dominates a case), sometimes a
    // short range with a bin count instead of a width.
    o.settings.rdf.bins = Bins::Width(Length::Diameters(0.04));
    if rng.random_bool(0.2) {
        o.settings.rdf.r_max = Length::Diameters(1.5);
        o.settings.rdf.bins = Bins::Count(50);
    }
    o.frames = match rng.random_range(0..8) {
        0 => "-2:".parse().unwrap(),
        1 => "1:".parse().unwrap(),
        2 => "0,-1".parse().unwrap(),
        _ => FrameSelection::default(),
    };
    o.read = ReadOptions {
        radius_override: rng.random_bool(0.1).then_some(0.3),
        diameter_scale: rng.random_bool(0.1).then_some(1.0008),
        // A box for the formats that store none; dumps ignore it with a warning.
        simbox: rng
            .random_bool(0.3)
            .then(|| granpack::SimBox::periodic_cube(9.0)),
        outside: if rng.random_bool(0.3) {
            granpack::io::dump::Outside::Drop
        } else {
            granpack::io::dump::Outside::Refuse
        },
    };
    o
}

/// Fails unless the CSV text has no non-finite number in any cell.
fn check_csv(what: &str, text: &str) -> Result<(), String> {
    for line in text.lines() {
        for cell in line.split(',') {
            let c = cell.trim().to_ascii_lowercase();
            if c == "nan" || c.ends_with("inf") || c.contains("nan") && c.parse::<f64>().is_ok() {
                return Err(format!("{what}: non-finite cell '{cell}' in row '{line}'"));
            }
        }
    }
    Ok(())
}

fn check_text(what: &str, text: &str) -> Result<(), String> {
    for word in
        text.split(|c: char| c.is_whitespace() || c == ',' || c == ';' || c == '(' || c == ')')
    {
        let w = word.trim_matches(|c: char| c == '=' || c == ':');
        if w.eq_ignore_ascii_case("nan")
            || w.eq_ignore_ascii_case("inf")
            || w.eq_ignore_ascii_case("-inf")
        {
            return Err(format!("{what}: non-finite value '{word}' in: {text}"));
        }
    }
    Ok(())
}

/// The quantities every analysed frame has must be numbers in its record.
fn check_record(r: &Value) -> Result<(), String> {
    for path in [
        &["n"][..],
        &["volume"],
        &["number_density"],
        &["mean_diameter"],
        &["phi_nominal"],
        &["rdf", "r_max"],
        &["rdf", "dr"],
        &["rdf", "cn_first_min"],
        &["contacts", "z_mean"],
        &["steinhardt", "mean_neighbours"],
    ] {
        let mut v = r;
        for k in path {
            v = &v[*k];
        }
        if !v.is_number() {
            return Err(format!(
                "{} is {v}, expected a number, in {r}",
                path.join(".")
            ));
        }
    }
    for k in ["box_lo", "box_hi"] {
        if !r[k]
            .as_array()
            .is_some_and(|a| a.iter().all(Value::is_number))
        {
            return Err(format!("{k} is {}, expected three numbers", r[k]));
        }
    }
    Ok(())
}

/// Runs one input through the analysis as `granpack analyse --out` would, and checks it.
fn run_case(path: &Path, opts: &BatchOptions) -> Result<bool, String> {
    let name = path.display().to_string();
    let mut records = Vec::new();
    let mut problems: Vec<String> = Vec::new();
    let ls = opts.settings.steinhardt.ls.clone();
    let result = analyse_files(&[path.to_path_buf()], opts, &mut |_| {}, &mut |f| {
        let mut rdf = Vec::new();
        write_rdf_rows(&mut rdf, &f.index.to_string(), &f.analysis.rdf)?;
        let mut particles = Vec::new();
        write_particle_rows(&mut particles, f.index, f.analysis, true)?;
        let record = frame_json(f.index, f.analysis);
        for r in [
            check_csv("rdf.csv", &String::from_utf8_lossy(&rdf)),
            check_csv("particles.csv", &String::from_utf8_lossy(&particles)),
            check_text("summary text", &frame_text(f.index, f.analysis)),
            check_record(&record),
        ] {
            if let Err(e) = r {
                problems.push(e);
            }
        }
        records.push(record);
        Ok(())
    });
    if let Some(p) = problems.into_iter().next() {
        return Err(p);
    }
    check_csv(
        "metrics.csv",
        &metrics_csv(&records, &granpack::results::Layout::orders(&ls)),
    )?;
    if let Some(c) = &result.combined_rdf {
        check_text("combined g(r)", &combined_text(c))?;
        // JSON cannot hold a NaN; what must hold is that the defined metrics are numbers.
        if !rdf_json(c)["cn_first_min"].is_number() {
            return Err("combined g(r): cn_first_min is not a number".into());
        }
    }
    if let Some(e) = &result.error {
        let msg = e.to_string();
        if !msg.contains(&name) {
            return Err(format!("the rejection does not name the file: {msg}"));
        }
        if let BatchError::Input(d) = e {
            if d.line > 0 && !msg.contains(&format!("{name}:{}:", d.line)) {
                return Err(format!(
                    "the rejection names line {} but not as file:line: {msg}",
                    d.line
                ));
            }
            if d.message.trim().is_empty() {
                return Err("an empty rejection message".into());
            }
        }
        if msg.contains("panicked") {
            return Err(format!("a panic message in a rejection: {msg}"));
        }
    }
    Ok(result.error.is_some())
}

fn checked(path: &Path, opts: &BatchOptions) -> Result<bool, String> {
    match catch_unwind(AssertUnwindSafe(|| run_case(path, opts))) {
        Ok(r) => r,
        Err(p) => Err(format!(
            "panic: {}",
            p.downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default()
        )),
    }
}

fn regression_fixtures() -> Vec<PathBuf> {
    let dir = Path::new(crate::ROOT).join("fixtures/fuzz");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map(|d| d.flatten().map(|e| e.path()).collect())
        .unwrap_or_default();
    v.sort();
    v
}

/// Case `case` of a run: a corpus dump, mutated 0–3 times, perhaps compressed or damaged
/// after compression, and the settings to analyse it with. A function of (seed, case) alone.
/// The name a case is written under: raw doubles are `.xyzd` files only by their name.
fn case_extension(bytes: &[u8]) -> &'static str {
    let text_or_binary_dump = bytes.starts_with(b"# vtk")
        || bytes.iter().take(4096).all(|&c| c != 0)
        || bytes.get(8..18) == Some(b"DUMPCUSTOM".as_slice());
    if text_or_binary_dump {
        "dump"
    } else {
        "xyzd"
    }
}

fn make_case(corpus: &[Vec<u8>], seed: u64, case: usize) -> (Vec<u8>, BatchOptions) {
    let mut rng =
        ChaCha8Rng::seed_from_u64(seed ^ (case as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15));
    let mut bytes = corpus[rng.random_range(0..corpus.len())].clone();
    // One case in eight stays valid: the unmutated paths must pass too.
    let rounds = if rng.random_bool(0.125) {
        0
    } else {
        rng.random_range(1..=3)
    };
    for _ in 0..rounds {
        mutate_once(&mut rng, &mut bytes);
    }
    let mut bytes = compress(&mut rng, bytes);
    if rng.random_bool(0.02) && !bytes.is_empty() {
        // A damaged compressed stream.
        let at = rng.random_range(0..bytes.len());
        bytes.truncate(at.max(1));
    }
    (bytes, options(&mut rng))
}

#[test]
fn inputs_that_once_failed_still_pass() {
    let fixtures = regression_fixtures();
    assert!(
        !fixtures.is_empty(),
        "fixtures/fuzz holds the regression inputs"
    );
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for f in fixtures {
        for _ in 0..8 {
            let o = options(&mut rng);
            if let Err(e) = checked(&f, &o) {
                panic!("{}: {e}", f.display());
            }
        }
    }
}

#[test]
fn mutated_dumps_never_panic_leak_non_finite_numbers_or_go_unlocated() {
    let cases: usize = env_or("GRANPACK_FUZZ_CASES", DEFAULT_CASES);
    let seed: u64 = env_or("GRANPACK_FUZZ_SEED", DEFAULT_SEED);
    // Memory-backed when the machine has it: a case's file is written and read once.
    let shm = Path::new("/dev/shm");
    let dir = if shm.is_dir() {
        tempfile::tempdir_in(shm).unwrap()
    } else {
        tempfile::tempdir().unwrap()
    };
    let failures_dir = Path::new(crate::ROOT).join("target/fuzz-failures");
    // The corpus: valid dumps, made once from the seed.
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut corpus: Vec<Vec<u8>> = (0..256).map(|_| valid_dump(&mut rng)).collect();
    corpus.extend((0..64).map(|_| valid_binary(&mut rng)));
    corpus.extend((0..48).map(|_| valid_boxless(&mut rng)));
    corpus.extend((0..48).map(|_| valid_table_or_xyz(&mut rng)));
    // Quiet panics: each is caught and reported with its case below.
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let t0 = std::time::Instant::now();
    let rejected = std::sync::atomic::AtomicUsize::new(0);
    let failures: Vec<(usize, String, PathBuf)> = (0..cases)
        .into_par_iter()
        .with_min_len(64)
        .filter_map(|case| {
            // The case is made inside the catch as well: a panic anywhere is reported.
            let made = catch_unwind(|| make_case(&corpus, seed, case));
            let Ok((bytes, opts)) = made else {
                return Some((
                    case,
                    "panic while making the case".to_string(),
                    PathBuf::new(),
                ));
            };
            let thread = rayon::current_thread_index().unwrap_or(0);
            // Named before compression could hide what it is: the corpus entry decides.
            let path = dir
                .path()
                .join(format!("case-{thread}.{}", case_extension(&bytes)));
            std::fs::write(&path, &bytes).unwrap();
            let outcome = checked(&path, &opts);
            if outcome == Ok(true) {
                rejected.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            }
            outcome.err().map(|e| {
                let e = format!("{e} [{:?}]", opts);
                std::fs::create_dir_all(&failures_dir).unwrap();
                let keep = failures_dir.join(format!("seed{seed}-case{case}.dump"));
                std::fs::write(&keep, &bytes).unwrap();
                (case, e, keep)
            })
        })
        .collect();
    std::panic::set_hook(hook);
    eprintln!(
        "fuzz: {cases} cases ({} rejected with a message, the rest analysed), seed {seed}, {:.1} s, {} failures",
        rejected.into_inner(),
        t0.elapsed().as_secs_f64(),
        failures.len()
    );
    if !failures.is_empty() {
        let shown: Vec<String> = failures
            .iter()
            .take(12)
            .map(|(c, e, p)| format!("case {c} ({}): {e}", p.display()))
            .collect();
        panic!(
            "{} of {cases} cases failed:\n{}",
            failures.len(),
            shown.join("\n")
        );
    }
}

/// Contact files (`dump local`) mutated like the dumps, beside a valid atom dump of the same
/// timestep: never a panic, every rejection names its file (and line as `file:line:`), and the
/// load's text and record hold no non-finite number.
#[test]
fn mutated_contact_files_never_panic_and_name_their_file_and_line() {
    let cases: usize = env_or("GRANPACK_FUZZ_CASES", DEFAULT_CASES) / 50;
    let seed: u64 = env_or("GRANPACK_FUZZ_SEED", DEFAULT_SEED);
    let dir = tempfile::tempdir().unwrap();
    let (atoms, text) = crate::fabric::loaded_lattice(dir.path(), 100);
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let failures: Vec<String> = (0..cases)
        .into_par_iter()
        .filter_map(|case| {
            let mut rng =
                ChaCha8Rng::seed_from_u64(seed ^ (case as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15));
            let mut bytes = text.clone().into_bytes();
            for _ in 0..rng.random_range(0..=3) {
                mutate_once(&mut rng, &mut bytes);
            }
            let bytes = compress(&mut rng, bytes);
            let path = dir.path().join(format!("pairs-{case}.dump"));
            std::fs::write(&path, &bytes).unwrap();
            let mut options = BatchOptions {
                contacts: vec![path.clone()],
                contact_columns: crate::fabric::COLUMNS.parse().unwrap(),
                ..BatchOptions::default()
            };
            options.settings.contact_forces = true;
            options.settings.rdf.bins = Bins::Count(20);
            options.settings.rdf.r_max = Length::Diameters(1.5);
            let outcome = catch_unwind(AssertUnwindSafe(|| {
                let mut problems = Vec::new();
                let result = analyse_files(&[atoms.clone()], &options, &mut |_| {}, &mut |f| {
                    let record = frame_json(f.index, f.analysis);
                    problems
                        .extend(check_text("summary text", &frame_text(f.index, f.analysis)).err());
                    problems.extend(check_record(&record).err());
                    Ok(())
                });
                if let Some(e) = &result.error {
                    let msg = e.to_string();
                    let name = path.display().to_string();
                    if !msg.contains(&name) {
                        problems.push(format!(
                            "the rejection does not name the contact file: {msg}"
                        ));
                    }
                    if let BatchError::Input(d) = e {
                        if d.line > 0 && !msg.contains(&format!("{name}:{}:", d.line)) {
                            problems.push(format!("line {} not as file:line: {msg}", d.line));
                        }
                    }
                }
                problems
            }));
            let _ = std::fs::remove_file(&path);
            match outcome {
                Ok(p) => p.into_iter().next().map(|p| format!("case {case}: {p}")),
                Err(_) => Some(format!("case {case}: panic")),
            }
        })
        .collect();
    std::panic::set_hook(hook);
    assert!(
        failures.is_empty(),
        "{} failures, first: {}",
        failures.len(),
        failures[0]
    );
}
