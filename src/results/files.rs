//! Result files of `granpack analyse`: metrics.csv, rdf.csv, particles.csv and the text summary
//! (summary.json is [`super::schema::frame_json`] records).
//!
//! Every number is written next to its definition (bin width, range, neighbour rule,
//! normalisation, tolerance), because the same packing gives different numbers under
//! different definitions (docs/reference.md §5).

use super::schema::{metrics_header, metrics_row};
use crate::analysis::frame::FrameAnalysis;
use crate::analysis::rdf::Rdf;
use serde_json::Value;
use std::io::{self, Write};

fn f(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        String::new()
    }
}

/// `v` with `decimals` decimals, or `-` where it is undefined (not finite).
use crate::numbers::fixed;

fn fo(v: Option<f64>) -> String {
    v.map_or_else(|| "-".into(), |x| fixed(x, 6))
}

pub const RDF_CSV_HEADER: &str = "frame,r_lo,r_hi,r_mid,r_over_d,pairs_ordered,ideal_pairs,g,n_r";

/// Rows of rdf.csv for one g(r); `frame` is the frame index or `all`.
pub fn write_rdf_rows<W: Write>(w: &mut W, frame: &str, r: &Rdf) -> io::Result<()> {
    write_histogram_rows(w, frame, r, true)
}

/// One row per bin: `prefix`, the bin's edges and middle (and middle / d when `over_d`), the
/// counts, the ideal counts, g and the running coordination.
fn write_histogram_rows<W: Write>(
    w: &mut W,
    prefix: &str,
    r: &Rdf,
    over_d: bool,
) -> io::Result<()> {
    let g = r.g();
    let n = r.running_coordination();
    for k in 0..r.bins() {
        write!(
            w,
            "{prefix},{},{},{},",
            f(r.r_lo(k)),
            f(r.r_hi(k)),
            f(r.r_mid(k))
        )?;
        if over_d {
            write!(w, "{},", f(r.r_mid(k) / r.mean_diameter))?;
        }
        writeln!(
            w,
            "{},{},{},{}",
            r.counts[k],
            f(r.ideal[k]),
            f(g[k]),
            f(n[k])
        )?;
    }
    Ok(())
}

/// Header of profile.csv: one row per frame and slice (lengths in file units; empty where a
/// slice has no particle).
pub const PROFILE_CSV_HEADER: &str =
    "frame,axis,lo,hi,phi,particles,number_density,z_mean,q6_mean,local_phi_mean";

/// Rows of profile.csv for one frame's profile.
pub fn write_profile_rows<W: Write>(
    w: &mut W,
    frame: &str,
    p: &crate::analysis::profile::Profile,
) -> io::Result<()> {
    let o = |v: Option<f64>| v.map(f).unwrap_or_default();
    for s in &p.slices {
        writeln!(
            w,
            "{frame},{},{},{},{},{},{},{},{},{}",
            p.axis,
            f(s.lo),
            f(s.hi),
            f(s.phi),
            s.particles,
            f(s.number_density),
            o(s.z_mean),
            o(s.q6_mean),
            o(s.local_phi_mean)
        )?;
    }
    Ok(())
}

/// Header of force_distribution.csv: each frame's P(f/⟨f⟩) bin by bin (f the normal force
/// of a contact), and the exponential tail's fit over the bin (empty below the mean).
pub const FORCES_CSV_HEADER: &str =
    "frame,f_over_mean_lo,f_over_mean_hi,density,tail_fit,tail_beta";

/// Rows of force_distribution.csv for one frame's distribution.
pub fn write_force_rows<W: Write>(
    w: &mut W,
    frame: &str,
    d: &crate::analysis::load::ForceDistribution,
) -> io::Result<()> {
    let o = |v: f64| if v.is_finite() { f(v) } else { String::new() };
    // Edges as k/10 rather than k·0.1, which prints 0.30000000000000004.
    let per_unit = (1.0 / d.bin_width).round();
    for (k, &p) in d.density.iter().enumerate() {
        writeln!(
            w,
            "{frame},{},{},{},{},{}",
            f(k as f64 / per_unit),
            f((k + 1) as f64 / per_unit),
            f(p),
            o(d.tail_fit(k)),
            o(d.tail_beta)
        )?;
    }
    Ok(())
}

/// Header of contact_orientation.csv: each frame's contact normals per solid angle over the
/// isotropic density, in bins of |n_z| (θ = arccos |n_z| from the z axis), and what the contact
/// anisotropy tensor predicts over each bin.
pub const ORIENTATION_CSV_HEADER: &str =
    "frame,nz_lo,nz_hi,theta_lo_deg,theta_hi_deg,density,fabric_prediction";

/// Rows of contact_orientation.csv for one frame's fabric.
pub fn write_orientation_rows<W: Write>(
    w: &mut W,
    frame: &str,
    fabric: &crate::analysis::fabric::Fabric,
) -> io::Result<()> {
    use crate::analysis::fabric::{orientation_of_tensor, ORIENTATION_BINS};
    let bins = ORIENTATION_BINS as f64;
    for (k, &d) in fabric.orientation.iter().enumerate() {
        let (lo, hi) = (k as f64 / bins, (k + 1) as f64 / bins);
        writeln!(
            w,
            "{frame},{},{},{},{},{},{}",
            f(lo),
            f(hi),
            f(hi.acos().to_degrees()),
            f(lo.acos().to_degrees()),
            f(d),
            f(orientation_of_tensor(&fabric.contact_tensor, k))
        )?;
    }
    Ok(())
}

/// Header of rdf_xi.csv: g(ξ) overall (`pair` = all) and per class pair (`a-b`, centre class a).
pub const XI_CSV_HEADER: &str = "frame,pair,xi_lo,xi_hi,xi_mid,pairs_ordered,ideal_pairs,g,n_xi";

/// Rows of rdf_xi.csv for one frame's g(ξ).
pub fn write_xi_rows<W: Write>(
    w: &mut W,
    frame: &str,
    x: &crate::analysis::xi::XiRdf,
) -> io::Result<()> {
    let all = std::iter::once(("all".to_string(), &x.all));
    let pairs = x.pairs.iter().map(|(a, b, r, _)| (format!("{a}-{b}"), r));
    for (name, r) in all.chain(pairs) {
        write_histogram_rows(w, &format!("{frame},{name}"), r, false)?;
    }
    Ok(())
}

/// particles.csv header for the orders `ls` ([`super::schema::PARTICLES`] after `frame`).
pub fn particles_header(layout: &super::schema::Layout, wigner: bool, positions: bool) -> String {
    let mut h = String::from("frame");
    for c in super::schema::particle_columns(layout, wigner, positions) {
        h.push(',');
        h.push_str(&c);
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
                    for (_, wv) in &p.averaged_w {
                        line.push(',');
                        push_f64(&mut line, wv[i]);
                    }
                    if let Some(k) = &p.in_region {
                        let _ = write!(line, ",{}", k[i] as u8);
                    }
                    if let Some(k) = &p.rattler {
                        let _ = write!(line, ",{}", k[i] as u8);
                    }
                    if let Some(v) = &p.voronoi {
                        line.push(',');
                        push_f64(&mut line, v.volume[i]);
                        line.push(',');
                        push_f64(&mut line, v.local_phi[i]);
                        let _ = write!(line, ",{},", v.faces[i]);
                        push_f64(&mut line, v.area[i]);
                        let _ = write!(line, ",{},{}", v.wall[i] as u8, v.surface[i] as u8);
                    }
                    if let Some(l) = &p.load {
                        line.push(',');
                        push_f64(&mut line, l.sigma1[i]);
                        let _ = write!(line, ",{}", l.chain[i]);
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

/// metrics.csv: one row per frame with every metric and its definition columns.
pub fn metrics_csv(records: &[Value], layout: &super::schema::Layout) -> String {
    let mut out = csv::Writer::from_writer(Vec::new());
    out.write_record(metrics_header(layout))
        .expect("in-memory csv");
    for r in records {
        out.write_record(metrics_row(r, layout))
            .expect("in-memory csv");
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
        "frame {index} ({} #{} timestep {}): N = {}, box {}, d = {}, phi_nominal = {}\n",
        i.file,
        i.frame_in_file,
        i.timestep,
        i.n,
        i.boundary,
        crate::numbers::human(d),
        fixed(i.phi_nominal, 5)
    );
    // Undefined values (a frame without pairs has no peak) print as `-`, never as NaN.
    let p4 = |v: f64| fixed(v, 4);
    if let Some(r) = &a.region {
        let here = if r.resolved == r.region {
            String::new()
        } else {
            format!(" (here {})", r.resolved)
        };
        s += &format!(
            "  region {}{here}: {} particles, volume {:.6e}, phi {}\n",
            r.region,
            r.particles,
            r.volume,
            fixed(r.phi, 5)
        );
    }
    // With --centres (or --fast) a value carries its standard error, as in the JSON.
    let errors = a.rdf.errors();
    let pm = |v: f64, se: Option<f64>| match se {
        Some(e) => format!("{} ± {}", p4(v), crate::numbers::sig(e, 2)),
        None => p4(v),
    };
    let leading_xi = a.xi.as_ref().filter(|x| x.leads);
    if let Some(x) = leading_xi {
        let m = x.all.metrics();
        s += &format!(
            "  g(xi) [dxi = {}, xi_max = {}, {}]: peak {} at xi = {}; first min {} at xi = {}; CN(xi < {}) = {} (led with: the radii span more than 1.05:1)\n",
            p4(x.all.dr), fixed(x.all.r_max, 3), x.all.region.description,
            p4(m.peak_g), p4(m.peak_r), p4(m.first_min_g), p4(m.first_min_r),
            p4(m.cn_cutoff_r_over_d), p4(m.cn_first_min)
        );
    }
    s += &format!(
        "  g(r){} [dr = {} d, r_max = {} d, {}]: peak {} at r/d = {}; first min {} at r/d = {}; CN(r < {} d) = {}\n",
        if leading_xi.is_some() { " by distance alone (its first minimum can fall between the size pairs' contact peaks)" } else { "" },
        p4(a.rdf.dr / d), fixed(a.rdf.r_max / d, 3), a.rdf.region.description,
        pm(m.peak_g, errors.as_ref().map(|e| e.peak_g)), p4(m.peak_r_over_d),
        pm(m.first_min_g, errors.as_ref().map(|e| e.first_min_g)),
        p4(m.first_min_r_over_d), p4(m.cn_cutoff_r_over_d),
        pm(m.cn_first_min, errors.as_ref().map(|e| e.cn_first_min))
    );
    let sample = a.sample.as_ref();
    s += &format!(
        "  contacts [tol {}]: Z = {}, no contact {}, overlap/d mean {} max {}\n",
        crate::numbers::human(a.contacts.tolerance),
        pm(a.contacts.z_mean, sample.map(|x| x.z_mean_se)),
        a.contacts.no_contact,
        fo(a.contacts.mean_overlap_over_d),
        fo(a.contacts.max_overlap_over_d)
    );
    let orders: Vec<String> = a
        .steinhardt
        .orders
        .iter()
        .map(|o| {
            let se = sample
                .and_then(|x| x.q_mean_se.iter().find(|(l, _)| *l == o.l))
                .and_then(|(_, e)| *e);
            let mean = match (o.mean, se) {
                (Some(q), Some(e)) => format!("{} ± {}", fixed(q, 6), crate::numbers::sig(e, 2)),
                _ => fo(o.mean),
            };
            format!(
                "q{l} mean {} avg {} global {}{} (undefined {})",
                mean,
                fo(o.averaged_mean),
                fo(o.global),
                o.w_mean
                    .map(|w| format!(" w{} {}", o.l, fixed(w, 6)))
                    .unwrap_or_default(),
                o.undefined,
                l = o.l
            )
        })
        .collect();
    s += &format!(
        "  Steinhardt [{}; {} neighbours/particle]: {}",
        a.steinhardt.neighbours,
        fixed(a.steinhardt.mean_neighbours, 3),
        orders.join("; ")
    );
    if let Some(r) = &a.rattlers {
        s += &format!(
            "\n  rattlers [< {} contacts, recursive]: fraction {}, Z non-rattler {}, delta Z {} (from the isostatic {})",
            r.z_min,
            fixed(r.rattler_fraction, 4),
            fixed(r.z_non_rattler, 4),
            fixed(r.delta_z, 4),
            r.z_isostatic
        );
    }
    if let Some(f) = &a.fabric {
        let axis = f.principal.axes[0].map(|x| fixed(x, 3)).join(", ");
        s += &format!(
            "\n  fabric [{} contacts]: principal values {}, major axis ({axis}), anisotropy {} (branch {})",
            fixed(f.contacts, 1),
            f.principal.values.map(|x| fixed(x, 4)).join(" "),
            fixed(f.anisotropy, 4),
            fixed(f.branch_anisotropy, 4)
        );
    }
    if let Some(l) = &a.load {
        s += &format!(
            "\n  load [{} contacts with a force, {} neighbour pairs without; V = {}]: p {}, q/p {}, <f_n> {}, tail beta {}, strong network {} of the contacts carrying {} of the force (anisotropy {})",
            fixed(l.contacts, 1),
            l.neighbour_pairs,
            l.volume_of,
            crate::numbers::sig(l.pressure, 6),
            fixed(l.q_over_p, 4),
            crate::numbers::sig(l.mean_normal_force, 6),
            fixed(l.force_distribution.tail_beta, 3),
            fixed(l.strong.contact_share, 3),
            fixed(l.strong.force_share, 3),
            fixed(l.strong.fabric.anisotropy, 4)
        );
    }
    if let Some(v) = &a.voronoi {
        s += &format!(
            "\n  Voronoi (radical) [{} cells, {} clipped by walls and {} open at a surface left out]: phi_Voronoi {}, local phi {} ± {}, k-Gamma {}",
            v.cells,
            v.wall_cells,
            v.surface_cells,
            fixed(v.phi_voronoi, 5),
            fixed(v.local_phi_mean, 4),
            fixed(v.local_phi_sd, 4),
            fo(v.k_gamma)
        );
    }
    if let Some(x) = &a.xi {
        let m = x.all.metrics();
        if !x.leads {
            s += &format!(
                "\n  g(xi) [dxi = {}]: peak {} at xi = {}; first min at xi = {}; CN = {}",
                x.all.dr,
                p4(m.peak_g),
                p4(m.peak_r),
                p4(m.first_min_r),
                p4(m.cn_first_min)
            );
        }
        for (ca, cb, r, z) in &x.pairs {
            let m = r.metrics();
            s += &format!(
                "\n    classes {ca}-{cb}: peak at xi = {}, Z = {}, CN = {}",
                p4(m.peak_r),
                fixed(*z, 4),
                p4(m.cn_first_min)
            );
        }
    }
    for w in &a.warnings {
        s += &format!("\n  WARNING: {w}");
    }
    if i.coincident_pairs > 0 {
        s += &format!("\n  WARNING: {} coincident pairs (distance 0); their bonds are left out of the bond order", i.coincident_pairs);
    }
    s.push('\n');
    s
}
