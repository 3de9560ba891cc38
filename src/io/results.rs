//! Result files of `granpack analyse`: summary.json, metrics.csv, rdf.csv, particles.csv.
//!
//! Every number is written next to its definition (bin width, range, neighbour rule,
//! normalisation, tolerance), because the same packing gives different numbers under
//! different definitions (docs/reference.md §5).

use crate::analysis::frame::FrameAnalysis;
use crate::analysis::rdf::Rdf;
use serde_json::{json, Value};
use std::io::{self, Write};

pub const RDF_NORMALISATION: &str = "g = H/(N_c * rho_nb * V_shell), H = ordered (centre, neighbour) pairs in the bin, V_shell = 4/3 pi (r_hi^3 - r_lo^3), rho_nb = (N_c/V_c)(N-1)/N (periodic box: N_c rho_nb = N(N-1)/V, as MDAnalysis InterRDF exclusion_block=(1,1))";
pub const CN_DEFINITION: &str = "cn_first_min = 4 pi rho_nb * integral_0^r_c r^2 g(r) dr = (pairs closer than r_c)/N_c, r_c = upper edge of the first-minimum bin";

fn num(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        Value::Null
    }
}

fn opt(v: Option<f64>) -> Value {
    v.map(num).unwrap_or(Value::Null)
}

/// The JSON record of one frame.
pub fn frame_json(index: usize, a: &FrameAnalysis) -> Value {
    let i = &a.info;
    let d = i.mean_diameter;
    let mut st = serde_json::Map::new();
    st.insert("neighbours".into(), json!(a.steinhardt.neighbours));
    st.insert("cutoff".into(), opt(a.steinhardt.cutoff));
    st.insert("cutoff_over_d".into(), opt(a.steinhardt.cutoff_over_d));
    st.insert("mean_neighbours".into(), num(a.steinhardt.mean_neighbours));
    st.insert("bonds".into(), json!(a.steinhardt.bonds));
    st.insert(
        "zero_length_bonds".into(),
        json!(a.steinhardt.zero_length_bonds),
    );
    st.insert("normalisation".into(), json!(a.steinhardt.normalisation));
    for o in &a.steinhardt.orders {
        st.insert(
            format!("q{}", o.l),
            json!({
                "mean": opt(o.mean),
                "averaged_mean": opt(o.averaged_mean),
                "global": opt(o.global),
                "w_mean": opt(o.w_mean),
                "undefined": o.undefined,
            }),
        );
    }
    json!({
        "frame": index,
        "file": i.file,
        "frame_in_file": i.frame_in_file,
        "timestep": i.timestep,
        "n": i.n,
        "boundary": i.boundary,
        "box_lo": i.box_lo,
        "box_hi": i.box_hi,
        "box_tilt": i.box_tilt,
        "volume": num(i.volume),
        "number_density": num(i.number_density),
        "mean_diameter": num(d),
        "phi_nominal": num(i.phi_nominal),
        "phi_definition": "sum(4/3 pi r^3)/V, overlaps counted twice",
        "coincident_pairs": i.coincident_pairs,
        "rdf": rdf_json(&a.rdf),
        "contacts": {
            "tolerance": a.contacts.tolerance,
            "definition": "contact when |r_ij| <= (r_i + r_j)(1 + tolerance); overlap over d = (r_i + r_j - |r_ij|)/(r_i + r_j)",
            "z_mean": num(a.contacts.z_mean),
            "pairs": a.contacts.pairs,
            "no_contact": a.contacts.no_contact,
            "mean_overlap_over_d": opt(a.contacts.mean_overlap_over_d),
            "max_overlap_over_d": opt(a.contacts.max_overlap_over_d),
        },
        "steinhardt": Value::Object(st),
    })
}

/// g(r) metrics with their definitions.
pub fn rdf_json(r: &Rdf) -> Value {
    let m = r.metrics();
    let d = r.mean_diameter;
    json!({
        "r_max": num(r.r_max),
        "r_max_over_d": num(r.r_max / d),
        "dr": num(r.dr),
        "dr_over_d": num(r.dr / d),
        "bins": r.bins(),
        "frames": r.frames,
        "centres": r.centres,
        "region": r.region.description,
        "region_volume": num(r.region.volume),
        "normalisation": RDF_NORMALISATION,
        "peak_g": num(m.peak_g),
        "peak_r": num(m.peak_r),
        "peak_r_over_d": num(m.peak_r_over_d),
        "first_min_g": num(m.first_min_g),
        "first_min_r": num(m.first_min_r),
        "first_min_r_over_d": num(m.first_min_r_over_d),
        "cn_first_min": num(m.cn_first_min),
        "cn_cutoff_r": num(m.cn_cutoff_r),
        "cn_cutoff_r_over_d": num(m.cn_cutoff_r_over_d),
        "cn_definition": CN_DEFINITION,
        "smoothing_bins": r.smoothing_bins(),
        "smoothing_width_over_d": num(r.smoothing_bins() as f64 * r.dr / d),
        "peak_definition": "located on g smoothed by a centred running mean over smoothing_bins bins (the odd number of bins closest to 0.05 d): peak = highest raw bin in the first run of smoothed g > 1; first minimum = lowest smoothed bin between the peak and where smoothed g next rises above 1 after falling below 1 (middle of a flat run); first_min_g is the smoothed value",
    })
}

fn f(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        String::new()
    }
}

/// `v` with `decimals` decimals, or `-` where it is undefined (not finite).
fn fixed(v: f64, decimals: usize) -> String {
    if v.is_finite() {
        format!("{v:.decimals$}")
    } else {
        "-".into()
    }
}

fn fo(v: Option<f64>) -> String {
    v.map(|x| format!("{x:.6}")).unwrap_or_else(|| "-".into())
}

pub const RDF_CSV_HEADER: &str = "frame,r_lo,r_hi,r_mid,r_over_d,pairs_ordered,ideal_pairs,g,n_r";

/// Rows of rdf.csv for one g(r); `frame` is the frame index or `all`.
pub fn write_rdf_rows<W: Write>(w: &mut W, frame: &str, r: &Rdf) -> io::Result<()> {
    let g = r.g();
    let n = r.running_coordination();
    for k in 0..r.bins() {
        writeln!(
            w,
            "{frame},{},{},{},{},{},{},{},{}",
            f(r.r_lo(k)),
            f(r.r_hi(k)),
            f(r.r_mid(k)),
            f(r.r_mid(k) / r.mean_diameter),
            r.counts[k],
            f(r.ideal[k]),
            f(g[k]),
            f(n[k])
        )?;
    }
    Ok(())
}

/// particles.csv header for the orders `ls`.
pub fn particles_header(ls: &[usize], wigner: bool, positions: bool) -> String {
    let mut h = String::from(if positions {
        "frame,id,type,x,y,z,radius,contacts,neighbours"
    } else {
        "frame,id,type,radius,contacts,neighbours"
    });
    for l in ls {
        h.push_str(&format!(",q{l}"));
    }
    for l in ls {
        h.push_str(&format!(",avg_q{l}"));
    }
    if wigner {
        for l in ls {
            h.push_str(&format!(",w{l}"));
        }
    }
    h
}

/// Appends `v` to `out` as the shortest round-trip decimal (empty for NaN: no value).
fn push_f64(out: &mut String, v: f64) {
    if v.is_finite() {
        out.push_str(ryu::Buffer::new().format_finite(v));
    }
}

/// particles.csv rows of one frame, formatted in parallel blocks and written in order.
pub fn write_particle_rows<W: Write + Send>(
    w: &mut W,
    index: usize,
    a: &FrameAnalysis,
    positions: bool,
) -> io::Result<()> {
    use rayon::prelude::*;
    use std::fmt::Write as _;
    let p = &a.particles;
    let n = p.ids.len();
    // Blocks of rows formatted in parallel, a window of them at a time, so the text held in
    // memory stays bounded (two windows, ~30 MB) however many particles there are.
    const ROWS: usize = 16384;
    const WINDOW: usize = 8;
    let n_blocks = n.div_ceil(ROWS);
    let format = |window: usize| -> Vec<String> {
        (window..(window + WINDOW).min(n_blocks))
            .into_par_iter()
            .map(|b| {
                let mut line = String::with_capacity(ROWS * 120);
                for i in b * ROWS..((b + 1) * ROWS).min(n) {
                    let _ = write!(line, "{index},{},", p.ids[i]);
                    if let Some(t) = &p.types {
                        let _ = write!(line, "{}", t[i]);
                    }
                    if positions {
                        for x in p.positions[i] {
                            line.push(',');
                            push_f64(&mut line, x);
                        }
                    }
                    line.push(',');
                    push_f64(&mut line, p.radii[i]);
                    let _ = write!(line, ",{},{}", p.contacts[i], p.neighbours[i]);
                    for o in &p.orders {
                        line.push(',');
                        push_f64(&mut line, o.1[i]);
                    }
                    for o in &p.orders {
                        line.push(',');
                        push_f64(&mut line, o.2[i]);
                    }
                    for o in &p.orders {
                        if let Some(wv) = &o.3 {
                            line.push(',');
                            push_f64(&mut line, wv[i]);
                        }
                    }
                    line.push('\n');
                }
                line
            })
            .collect()
    };
    let write = |w: &mut W, blocks: Vec<String>| -> io::Result<()> {
        blocks.iter().try_for_each(|b| w.write_all(b.as_bytes()))
    };
    // While one window is written, the next is formatted.
    let mut pending: Option<Vec<String>> = None;
    for window in (0..n_blocks).step_by(WINDOW) {
        let (written, next) = rayon::join(
            || pending.take().map_or(Ok(()), |b| write(w, b)),
            || format(window),
        );
        written?;
        pending = Some(next);
    }
    pending.map_or(Ok(()), |b| write(w, b))
}

/// The metric columns of metrics.csv (after any leading columns a caller adds).
pub fn metrics_header(ls: &[usize]) -> Vec<String> {
    let mut head = vec![
        "frame",
        "file",
        "frame_in_file",
        "timestep",
        "n",
        "boundary",
        "volume",
        "number_density",
        "mean_diameter",
        "phi_nominal",
        "rdf_r_max_over_d",
        "rdf_dr_over_d",
        "rdf_region",
        "peak_g",
        "peak_r_over_d",
        "first_min_g",
        "first_min_r_over_d",
        "cn_first_min",
        "cn_cutoff_r_over_d",
        "contact_tolerance",
        "z_mean",
        "no_contact",
        "mean_overlap_over_d",
        "max_overlap_over_d",
        "q_neighbours",
        "q_cutoff_over_d",
        "mean_neighbours",
    ]
    .into_iter()
    .map(String::from)
    .collect::<Vec<_>>();
    for l in ls {
        for s in ["mean", "averaged_mean", "global", "w_mean", "undefined"] {
            head.push(format!("q{l}_{s}"));
        }
    }
    head
}

/// One frame's metric cells, matching [`metrics_header`]; `r` is a [`frame_json`] record.
pub fn metrics_row(r: &Value, ls: &[usize]) -> Vec<String> {
    let cell = |v: &Value| match v {
        Value::Null => String::new(),
        Value::String(s) => s.clone(),
        other => other.to_string(),
    };
    let mut row: Vec<String> = [
        &r["frame"],
        &r["file"],
        &r["frame_in_file"],
        &r["timestep"],
        &r["n"],
        &r["boundary"],
        &r["volume"],
        &r["number_density"],
        &r["mean_diameter"],
        &r["phi_nominal"],
        &r["rdf"]["r_max_over_d"],
        &r["rdf"]["dr_over_d"],
        &r["rdf"]["region"],
        &r["rdf"]["peak_g"],
        &r["rdf"]["peak_r_over_d"],
        &r["rdf"]["first_min_g"],
        &r["rdf"]["first_min_r_over_d"],
        &r["rdf"]["cn_first_min"],
        &r["rdf"]["cn_cutoff_r_over_d"],
        &r["contacts"]["tolerance"],
        &r["contacts"]["z_mean"],
        &r["contacts"]["no_contact"],
        &r["contacts"]["mean_overlap_over_d"],
        &r["contacts"]["max_overlap_over_d"],
        &r["steinhardt"]["neighbours"],
        &r["steinhardt"]["cutoff_over_d"],
        &r["steinhardt"]["mean_neighbours"],
    ]
    .iter()
    .map(|v| cell(v))
    .collect();
    for l in ls {
        let q = &r["steinhardt"][format!("q{l}")];
        for s in ["mean", "averaged_mean", "global", "w_mean", "undefined"] {
            row.push(cell(&q[s]));
        }
    }
    row
}

/// metrics.csv: one row per frame with every metric and its definition columns.
pub fn metrics_csv(records: &[Value], ls: &[usize]) -> String {
    let mut out = csv::Writer::from_writer(Vec::new());
    out.write_record(metrics_header(ls)).expect("in-memory csv");
    for r in records {
        out.write_record(metrics_row(r, ls)).expect("in-memory csv");
    }
    String::from_utf8(out.into_inner().expect("in-memory csv")).expect("utf8")
}

/// A short human-readable summary of one frame.
/// The closing line of a multi-frame text summary: g(r) summed over the frames.
pub fn combined_text(c: &Rdf) -> String {
    let m = c.metrics();
    let p4 = |v: f64| fixed(v, 4);
    format!(
        "all {} frames: g(r) peak {} at r/d = {}; first min {} at r/d = {}; CN = {}\n",
        c.frames,
        p4(m.peak_g),
        p4(m.peak_r_over_d),
        p4(m.first_min_g),
        p4(m.first_min_r_over_d),
        p4(m.cn_first_min)
    )
}

pub fn frame_text(index: usize, a: &FrameAnalysis) -> String {
    let i = &a.info;
    let m = &a.rdf_metrics;
    let d = i.mean_diameter;
    let mut s = format!(
        "frame {index} ({} #{} timestep {}): N = {}, box {}, d = {:.6e}, phi_nominal = {:.5}\n",
        i.file, i.frame_in_file, i.timestep, i.n, i.boundary, d, i.phi_nominal
    );
    // Undefined values (a frame without pairs has no peak) print as `-`, never as NaN.
    let p4 = |v: f64| fixed(v, 4);
    s += &format!(
        "  g(r) [dr = {} d, r_max = {} d, {}]: peak {} at r/d = {}; first min {} at r/d = {}; CN(r < {} d) = {}\n",
        p4(a.rdf.dr / d), fixed(a.rdf.r_max / d, 3), a.rdf.region.description, p4(m.peak_g), p4(m.peak_r_over_d), p4(m.first_min_g),
        p4(m.first_min_r_over_d), p4(m.cn_cutoff_r_over_d), p4(m.cn_first_min)
    );
    s += &format!(
        "  contacts [tol {:e}]: Z = {:.4}, no contact {}, overlap/d mean {} max {}\n",
        a.contacts.tolerance,
        a.contacts.z_mean,
        a.contacts.no_contact,
        fo(a.contacts.mean_overlap_over_d),
        fo(a.contacts.max_overlap_over_d)
    );
    s += &format!(
        "  Steinhardt [{}; {:.3} neighbours/particle]:",
        a.steinhardt.neighbours, a.steinhardt.mean_neighbours
    );
    for o in &a.steinhardt.orders {
        s += &format!(
            " q{l} mean {} avg {} global {}{} (undefined {});",
            fo(o.mean),
            fo(o.averaged_mean),
            fo(o.global),
            o.w_mean
                .map(|w| format!(" w{} {}", o.l, fixed(w, 6)))
                .unwrap_or_default(),
            o.undefined,
            l = o.l
        );
    }
    if i.coincident_pairs > 0 {
        s += &format!("\n  WARNING: {} coincident pairs (distance 0); their bonds are left out of the bond order", i.coincident_pairs);
    }
    s.push('\n');
    s
}
