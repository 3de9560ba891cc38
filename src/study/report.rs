//! `report.html`: one self-contained page of a study folder (what `granpack run` writes) — its
//! charts inline as SVG, the metrics table (sortable by a few lines of inline script), the
//! scene as run, the analysis settings with the definition of every column, the provenance and
//! where the time went. No network: no external script, style sheet, font or image, so the
//! file can be mailed to a colleague and opened anywhere.

use super::{RunTimings, StudyRecord, RUN_COLUMNS, STUDY_JSON};
use crate::io::atomic::write_text;
use crate::numbers::{count, sig};
use crate::plot::Table;
use crate::results::schema::{metric, Metric};
use anyhow::{bail, Context, Result};
use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The report's file name in a study folder.
pub const REPORT_HTML: &str = "report.html";

/// Metrics shown in the report's table, in this order, when metrics.csv has them (between
/// the study's φ and its warnings); the full table is metrics.csv beside the report.
const TABLE_METRICS: [Metric; 17] = [
    metric::PEAK_G,
    metric::PEAK_R_OVER_D,
    metric::FIRST_MIN_R_OVER_D,
    metric::CN_FIRST_MIN,
    metric::Z_MEAN,
    metric::MEAN_OVERLAP_OVER_D,
    metric::MAX_OVERLAP_OVER_D,
    metric::Q_MEAN.of_order(4),
    metric::Q_MEAN.of_order(6),
    metric::Q_GLOBAL.of_order(6),
    metric::PHI_VORONOI,
    metric::LOCAL_PHI_SD,
    metric::Z_NON_RATTLER,
    metric::RATTLER_FRACTION,
    metric::FABRIC_ANISOTROPY,
    metric::PRESSURE,
    metric::Q_OVER_P,
];

/// Columns of the first row that are settings of the analysis (the same in every row).
const SETTING_COLUMNS: [Metric; 7] = [
    metric::RDF_R_MAX_OVER_D,
    metric::RDF_DR_OVER_D,
    metric::RDF_REGION,
    metric::CONTACT_TOLERANCE,
    metric::Q_NEIGHBOURS,
    metric::Q_CUTOFF_OVER_D,
    metric::REGION,
];

/// What [`write_report`] wrote.
#[derive(Debug)]
pub struct ReportWritten {
    pub path: PathBuf,
    pub bytes: usize,
    pub charts: usize,
}

/// Writes `<dir>/report.html` (or `out`) from the study folder `dir`: its `metrics.csv`
/// (required), `charts/*.svg`, `study.json` and the runs' `run.json`/`timings.json` (each
/// optional: the page says what it could not find).
pub fn write_report(dir: &Path, out: Option<&Path>) -> Result<ReportWritten> {
    let (html, charts) = render_report(dir)?;
    let path = out.map_or_else(|| dir.join(REPORT_HTML), Path::to_path_buf);
    write_text(&path, &html)?;
    Ok(ReportWritten {
        path,
        bytes: html.len(),
        charts,
    })
}

/// The page, and how many charts it embeds.
pub fn render_report(dir: &Path) -> Result<(String, usize)> {
    let metrics_path = dir.join("metrics.csv");
    if !metrics_path.is_file() {
        bail!(
            "{}: no metrics.csv (expected a folder written by granpack run)",
            dir.display()
        );
    }
    let table = Table::read(&metrics_path)?;
    let record = match StudyRecord::read(dir) {
        Ok(r) => Some(r),
        Err(_) if !dir.join(STUDY_JSON).exists() => None,
        Err(e) => return Err(e),
    };
    let runs = read_runs(dir, &table, record.as_ref());
    let charts = read_charts(&dir.join("charts"))?;
    let name = std::fs::canonicalize(dir)
        .ok()
        .and_then(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
        .unwrap_or_else(|| dir.display().to_string());

    let mut h = String::with_capacity(1 << 20);
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>granpack study: {}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n",
        esc(&name)
    );
    let _ = writeln!(h, "<h1>granpack study: {}</h1>", esc(&name));
    lead(&mut h, &table, record.as_ref());
    h.push_str(
        "<nav><a href=\"#charts\">Charts</a> · <a href=\"#metrics\">Metrics</a> · \
         <a href=\"#scene\">Scene</a> · <a href=\"#analysis\">Analysis and definitions</a> · \
         <a href=\"#provenance\">Provenance</a> · <a href=\"#time\">Time</a></nav>\n",
    );
    charts_section(&mut h, &charts);
    metrics_section(&mut h, &table);
    scene_section(&mut h, dir, record.as_ref(), &runs);
    analysis_section(&mut h, &table, record.as_ref());
    provenance_section(&mut h, dir, record.as_ref(), &runs);
    time_section(&mut h, record.as_ref(), &runs);
    let _ = write!(h, "<script>{SORT_SCRIPT}</script>\n</body>\n</html>\n");
    Ok((h, charts.len()))
}

/// One run folder's reports, as far as they exist.
struct RunFiles {
    name: String,
    run_json: Option<serde_json::Value>,
    timings: Option<RunTimings>,
}

/// The runs of the table with their files. The study's record, when there is one, has the
/// timings of the invocation that wrote the page, reused runs marked as such (a run folder's
/// own timings.json is that of the invocation that made it).
fn read_runs(dir: &Path, table: &Table, record: Option<&StudyRecord>) -> Vec<RunFiles> {
    let Some(c) = table.column("run") else {
        return Vec::new();
    };
    let names: BTreeSet<&str> = table.rows.iter().map(|r| r[c].as_str()).collect();
    names
        .into_iter()
        .map(|name| {
            let run_dir = dir.join("runs").join(name);
            let json = |file: &str| {
                std::fs::read_to_string(run_dir.join(file))
                    .ok()
                    .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            };
            RunFiles {
                name: name.to_string(),
                run_json: json("run.json"),
                timings: record
                    .and_then(|r| r.runs.iter().find(|t| t.run == name).cloned())
                    .or_else(|| {
                        json(super::TIMINGS_JSON).and_then(|v| serde_json::from_value(v).ok())
                    }),
            }
        })
        .collect()
}

/// The SVG charts of `dir`, by file name with the g(r) curves last: (stem, svg text ready to
/// inline).
fn read_charts(dir: &Path) -> Result<Vec<(String, String)>> {
    let mut out = Vec::new();
    if !dir.is_dir() {
        return Ok(out);
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "svg"))
        .filter(|p| {
            !p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with('.'))
        })
        .collect();
    files.sort_by_key(|p| {
        let stem = p
            .file_stem()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned();
        (stem.starts_with("rdf_"), stem)
    });
    for f in files {
        let text =
            std::fs::read_to_string(&f).with_context(|| format!("reading {}", f.display()))?;
        let stem = f
            .file_stem()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned();
        out.push((stem, inline_svg(&text)));
    }
    Ok(out)
}

/// An SVG file as an element of the page: without its XML declaration, and without the
/// namespace attribute (an HTML parser puts `<svg>` in the SVG namespace itself), so that the
/// page names no URL at all.
fn inline_svg(text: &str) -> String {
    let start = text.find("<svg").unwrap_or(0);
    text[start..]
        .replacen(" xmlns=\"http://www.w3.org/2000/svg\"", "", 1)
        .trim_end()
        .to_string()
}

fn lead(h: &mut String, table: &Table, record: Option<&StudyRecord>) {
    let runs = distinct(table, "run").len();
    let n = distinct(table, "n");
    let mut parts = vec![format!("{}, {} rows", count(runs, "run"), table.rows.len())];
    if let Some(r) = record {
        let mut sweep = vec![count(r.models.len(), "model")];
        sweep.push(count(r.restitutions.len(), "restitution"));
        if !r.frictions.is_empty() {
            sweep.push(count(r.frictions.len(), "friction coefficient"));
        }
        if r.grow_every.len() > 1 {
            sweep.push(count(r.grow_every.len(), "growth interval"));
        }
        sweep.push(count(r.seeds.len(), "seed"));
        parts[0] = format!("{} ({})", count(runs, "run"), sweep.join(" × "));
        let reused = r.runs.iter().filter(|t| t.reused).count();
        if reused > 0 {
            parts[0] +=
                &format!(", {reused} of them reused from an earlier invocation (complete on disk)");
        }
        parts.push(format!("{} rows", table.rows.len()));
    }
    if !n.is_empty() {
        parts.push(format!("N = {} particles", n.join(", ")));
    }
    if let Some(r) = record {
        parts.push(format!(
            "engine {}, granpack {}, {}, {} s",
            r.engine,
            r.granpack_version,
            count(r.threads, "thread"),
            sig(r.wall_s, 3)
        ));
    }
    let _ = writeln!(h, "<p class=\"lead\">{}.</p>", esc(&parts.join("; ")));
    match record {
        None => h.push_str(
            "<p class=\"warn\">No study.json in this folder (not written by granpack run, or by \
             an older granpack): the sweep, provenance and study time are not known.</p>\n",
        ),
        Some(r) if !r.errors.is_empty() => {
            let _ = writeln!(
                h,
                "<div class=\"warn\"><p>{} failed (no rows in the table):</p><ul>",
                count(r.errors.len(), "run")
            );
            for e in &r.errors {
                let _ = writeln!(h, "<li><code>{}</code></li>", esc(e));
            }
            h.push_str("</ul></div>\n");
        }
        Some(_) => {}
    }
    if let Some(c) = table.column("warnings") {
        let flagged = table
            .rows
            .iter()
            .filter(|r| !r[c].trim().is_empty())
            .count();
        if flagged > 0 {
            let _ = writeln!(
                h,
                "<p class=\"warn\">{flagged} of {} rows carry regime warnings (column \
                 <code>warnings</code> of the table): those snapshots were taken outside the \
                 regime the simulator is checked in.</p>",
                table.rows.len()
            );
        }
    }
}

fn charts_section(h: &mut String, charts: &[(String, String)]) {
    h.push_str("<section id=\"charts\">\n<h2>Charts</h2>\n");
    if charts.is_empty() {
        h.push_str("<p class=\"warn\">No charts/*.svg in this folder.</p>\n");
    } else {
        h.push_str(
            "<p>Each point is the mean over seeds with its sample standard deviation as the \
             error bar; the same files are in <code>charts/</code> as PNG and SVG.</p>\n\
             <div class=\"grid\">\n",
        );
        for (stem, svg) in charts {
            // The chart's own title (an SVG from elsewhere has none: then its file name).
            let caption =
                crate::plot::svg_title(svg).unwrap_or_else(|| format!("charts/{stem}.svg"));
            let _ = writeln!(
                h,
                "<figure id=\"chart-{0}\">\n{svg}\n<figcaption>{1} <span class=\"file\">(charts/{0}.svg)</span></figcaption>\n</figure>",
                esc(stem),
                esc(&caption)
            );
        }
        h.push_str("</div>\n");
    }
    h.push_str("</section>\n");
}

fn metrics_section(h: &mut String, table: &Table) {
    h.push_str("<section id=\"metrics\">\n<h2>Metrics</h2>\n");
    // The run's identity columns that vary, then the headline metrics present.
    let mut shown: Vec<&str> = vec!["run"];
    for c in [
        "model",
        "restitution",
        "friction",
        "grow_every",
        "seed",
        "milestone",
    ] {
        if distinct(table, c).len() > 1 || c == "milestone" {
            shown.push(c);
        }
    }
    let metrics: Vec<String> = TABLE_METRICS.iter().map(|m| m.name()).collect();
    shown.push("phi");
    shown.extend(metrics.iter().map(String::as_str));
    shown.push("warnings");
    let shown: Vec<(&str, usize)> = shown
        .into_iter()
        .filter_map(|c| table.column(c).map(|k| (c, k)))
        .collect();
    let _ = writeln!(
        h,
        "<p>{} rows, {} of the {} columns of <code>metrics.csv</code> (beside this page: every \
         column, full precision). Click a column's name to sort by it; hover it for its \
         definition.</p>",
        table.rows.len(),
        shown.len(),
        table.header.len()
    );
    h.push_str("<div class=\"scroll\"><table class=\"sortable\">\n<thead><tr>");
    for (c, _) in &shown {
        let (unit, definition) = definition_of(c);
        let _ = write!(
            h,
            "<th title=\"{} [{}]\">{}</th>",
            esc(&definition),
            esc(&unit),
            esc(c)
        );
    }
    h.push_str("</tr></thead>\n<tbody>\n");
    for row in &table.rows {
        h.push_str("<tr>");
        for (_, k) in &shown {
            let cell = row[*k].as_str();
            match cell.parse::<f64>() {
                Ok(v) if v.is_finite() && !cell.trim().is_empty() => {
                    let _ = write!(h, "<td data-v=\"{}\">{}</td>", esc(cell), sig(v, 4));
                }
                _ => {
                    let _ = write!(h, "<td>{}</td>", esc(cell));
                }
            }
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</tbody></table></div>\n</section>\n");
}

fn scene_section(h: &mut String, dir: &Path, record: Option<&StudyRecord>, runs: &[RunFiles]) {
    h.push_str("<section id=\"scene\">\n<h2>Scene as run</h2>\n");
    let toml = match record {
        Some(r) => {
            let mut swept = vec!["contact.model", "material.restitution"];
            if !r.frictions.is_empty() {
                swept.push("contact.tangential");
                swept.push("contact.friction_coefficient");
            }
            swept.extend(["growth.grow_every", "seed"]);
            let _ = writeln!(
                h,
                "<p>The base scene; each run sets <code>{}</code> from the sweep: models {}, \
                 restitutions {}, {}growth intervals {} steps, seeds {}. Each run's own scene is \
                 <code>runs/&lt;run&gt;/scene.toml</code>.</p>",
                swept.join("</code>, <code>"),
                esc(&r.models.join(", ")),
                list(&r.restitutions),
                if r.frictions.is_empty() {
                    String::new()
                } else {
                    format!("friction coefficients {}, ", list(&r.frictions))
                },
                list(&r.grow_every),
                list(&r.seeds),
            );
            Some(r.base_scene.to_toml())
        }
        None => runs.first().and_then(|r| {
            h.push_str(
                "<p>The scene of the first run (no study.json: the sweep is unknown).</p>\n",
            );
            std::fs::read_to_string(dir.join("runs").join(&r.name).join("scene.toml")).ok()
        }),
    };
    match toml {
        Some(t) => {
            let _ = writeln!(h, "<pre>{}</pre>", esc(&t));
        }
        None => h.push_str("<p class=\"warn\">No scene found.</p>\n"),
    }
    h.push_str("</section>\n");
}

fn analysis_section(h: &mut String, table: &Table, record: Option<&StudyRecord>) {
    h.push_str("<section id=\"analysis\">\n<h2>Analysis settings and definitions</h2>\n");
    h.push_str("<table class=\"kv\">\n");
    for c in SETTING_COLUMNS.map(Metric::name) {
        let c = c.as_str();
        if let (Some(k), Some(row)) = (table.column(c), table.rows.first()) {
            let (unit, definition) = definition_of(c);
            let _ = writeln!(
                h,
                "<tr><th>{}</th><td>{} {}</td><td>{}</td></tr>",
                esc(c),
                esc(&row[k]),
                esc(if unit == "1" || unit == "text" {
                    ""
                } else {
                    &unit
                }),
                esc(&definition)
            );
        }
    }
    h.push_str("</table>\n");
    if let Some(r) = record {
        let _ = writeln!(
            h,
            "<details><summary>The settings as granpack records them</summary><pre>{}</pre></details>",
            esc(&serde_json::to_string_pretty(&r.analysis).unwrap_or_default())
        );
    }
    h.push_str(
        "<h3>Every column of metrics.csv</h3>\n<table class=\"defs\">\n\
         <thead><tr><th>column</th><th>unit</th><th>definition</th></tr></thead>\n<tbody>\n",
    );
    for c in &table.header {
        let (unit, definition) = definition_of(c);
        let _ = writeln!(
            h,
            "<tr><td><code>{}</code></td><td>{}</td><td>{}</td></tr>",
            esc(c),
            esc(&unit),
            esc(&definition)
        );
    }
    h.push_str(
        "</tbody></table>\n<p>Units: <code>d</code> is the frame's mean diameter, <code>1</code> \
         dimensionless, <code>file length</code> the snapshot's length unit (metres for \
         granpack's own snapshots).</p>\n</section>\n",
    );
}

fn provenance_section(h: &mut String, dir: &Path, record: Option<&StudyRecord>, runs: &[RunFiles]) {
    h.push_str("<section id=\"provenance\">\n<h2>Provenance</h2>\n<table class=\"kv\">\n");
    let mut row = |k: &str, v: String| {
        let _ = writeln!(h, "<tr><th>{}</th><td>{}</td></tr>", esc(k), esc(&v));
    };
    row("folder", dir.display().to_string());
    row(
        "report written by",
        format!("granpack {}", env!("CARGO_PKG_VERSION")),
    );
    if let Some(r) = record {
        row("study run by", format!("granpack {}", r.granpack_version));
        row(
            "engine",
            if r.engine_command.is_empty() {
                r.engine.clone()
            } else {
                format!("{} ({})", r.engine, r.engine_command.join(" "))
            },
        );
        row("threads", r.threads.to_string());
        row("seeds", list(&r.seeds));
    }
    let kernels: BTreeSet<String> = runs
        .iter()
        .filter_map(|r| {
            let j = r.run_json.as_ref()?;
            j["report"]["kernel"]
                .as_str()
                .or_else(|| j["lammps"].as_str())
                .map(String::from)
        })
        .collect();
    if !kernels.is_empty() {
        row(
            "kernels",
            kernels.into_iter().collect::<Vec<_>>().join("; "),
        );
    }
    h.push_str("</table>\n</section>\n");
}

/// Simulator stages of `run.json`'s counters, summed over runs.
const STAGES: [(&str, &str); 5] = [
    ("broad_phase_s", "neighbour lists (broad phase)"),
    ("contacts_s", "contact forces"),
    ("integrate_s", "integration"),
    ("grow_s", "growth events"),
    ("diagnostics_s", "diagnostics"),
];

fn time_section(h: &mut String, record: Option<&StudyRecord>, runs: &[RunFiles]) {
    h.push_str("<section id=\"time\">\n<h2>Where the time went</h2>\n");
    let timings: Vec<&RunTimings> = runs.iter().filter_map(|r| r.timings.as_ref()).collect();
    if timings.is_empty() {
        h.push_str(
            "<p class=\"warn\">No runs/*/timings.json: the runs' times are not known.</p>\n",
        );
        h.push_str("</section>\n");
        return;
    }
    let sum = |f: fn(&RunTimings) -> f64| timings.iter().map(|t| f(t)).sum::<f64>();
    let (wall, simulate, analyse, write) = (
        sum(|t| t.wall_s),
        sum(|t| t.simulate_s),
        sum(|t| t.analyse_s),
        sum(|t| t.write_s),
    );
    let reused = timings.iter().filter(|t| t.reused).count();
    if let Some(r) = record {
        let _ = writeln!(
            h,
            "<p>The study took {} s of wall-clock time on {}; its runs took {} s between \
             them (runs execute side by side){}.</p>",
            sig(r.wall_s, 3),
            count(r.threads, "thread"),
            sig(wall, 3),
            if reused > 0 {
                format!(
                    "; {reused} run(s) were complete on disk and reused, their seconds are those \
                     of the invocation that made them"
                )
            } else {
                String::new()
            }
        );
    }
    h.push_str(
        "<table class=\"kv\">\n<thead><tr><th>stage</th><th>s</th><th>share</th></tr></thead>\n",
    );
    let share = |s: f64| format!("{:.1} %", 100.0 * s / wall.max(1e-300));
    let _ = writeln!(
        h,
        "<tr><th>growing the packings</th><td>{}</td><td>{}</td></tr>",
        sig(simulate, 3),
        share(simulate)
    );
    for (key, label) in STAGES {
        let s: f64 = runs
            .iter()
            .filter_map(|r| r.run_json.as_ref()?["report"]["counters"][key].as_f64())
            .sum();
        if s > 0.0 {
            let _ = writeln!(
                h,
                "<tr class=\"sub\"><th>{label}</th><td>{}</td><td>{}</td></tr>",
                sig(s, 3),
                share(s)
            );
        }
    }
    for (label, s) in [
        ("analysing the snapshots", analyse),
        ("writing snapshots and tables", write),
    ] {
        let _ = writeln!(
            h,
            "<tr><th>{label}</th><td>{}</td><td>{}</td></tr>",
            sig(s, 3),
            share(s)
        );
    }
    h.push_str("</table>\n<details><summary>Per run</summary>\n<div class=\"scroll\"><table class=\"sortable\">\n");
    h.push_str(
        "<thead><tr><th>run</th><th>wall s</th><th>growing s</th><th>analysing s</th>\
         <th>writing s</th><th>steps</th><th>ns per particle-step</th><th>reused</th></tr></thead>\n<tbody>\n",
    );
    for r in runs {
        let Some(t) = &r.timings else { continue };
        let json = r.run_json.as_ref();
        let steps = json
            .and_then(|j| j["report"]["counters"]["steps"].as_u64())
            .map(|s| s.to_string())
            .unwrap_or_default();
        let ns = json
            .and_then(|j| j["ns_per_particle_step"].as_f64())
            .map(|v| sig(v, 3))
            .unwrap_or_default();
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{steps}</td><td>{ns}</td><td>{}</td></tr>",
            esc(&r.name),
            sig(t.wall_s, 3),
            sig(t.simulate_s, 3),
            sig(t.analyse_s, 3),
            sig(t.write_s, 3),
            if t.reused { "yes" } else { "" }
        );
    }
    h.push_str("</tbody></table></div></details>\n</section>\n");
}

/// The unit and definition of a study table column: the run columns' own, or the metric's
/// declaration in [`crate::results`].
fn definition_of(column: &str) -> (String, String) {
    if let Some(c) = RUN_COLUMNS.iter().find(|c| c.name == column) {
        return (c.unit.to_string(), c.definition.to_string());
    }
    match crate::results::column_named(column) {
        Some(c) => (c.field.unit.to_string(), c.field.definition.to_string()),
        None => ("?".to_string(), "(not a granpack column)".to_string()),
    }
}

fn distinct(table: &Table, column: &str) -> Vec<String> {
    let Some(c) = table.column(column) else {
        return Vec::new();
    };
    let set: BTreeSet<&str> = table.rows.iter().map(|r| r[c].as_str()).collect();
    set.into_iter().map(String::from).collect()
}

/// `3 seeds`, `1 model`.

fn list<T: std::fmt::Display>(values: &[T]) -> String {
    values
        .iter()
        .map(|v| v.to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// Text for HTML content and attribute values.
fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

const STYLE: &str = "
body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;margin:2rem auto;max-width:1500px;padding:0 1.5rem;color:#1a1a1a;line-height:1.45}
h1{font-size:1.7rem;margin-bottom:.3rem}h2{border-bottom:2px solid #0072b2;padding-bottom:.2rem;margin-top:2.5rem}
.lead{font-size:1.1rem;color:#333}.warn{background:#fff4e0;border-left:4px solid #e69f00;padding:.5rem .8rem}
nav{margin:1rem 0;color:#555}nav a{color:#0072b2}
.grid{display:grid;grid-template-columns:repeat(auto-fit,minmax(640px,1fr));gap:1rem}
figure{margin:0;border:1px solid #ddd;padding:.4rem;background:#fff}figure svg{width:100%;height:auto;display:block}
figcaption{font-size:.8rem;color:#666;text-align:center}
.scroll{overflow-x:auto;max-height:40rem;overflow-y:auto;border:1px solid #ddd}
table{border-collapse:collapse;font-size:.85rem}th,td{padding:.25rem .6rem;border-bottom:1px solid #eee;text-align:left}
table.sortable th{position:sticky;top:0;background:#f3f6fa;cursor:pointer;white-space:nowrap}
table.sortable th[data-dir=asc]::after{content:' ▲'}table.sortable th[data-dir=desc]::after{content:' ▼'}
table.sortable td{font-variant-numeric:tabular-nums;white-space:nowrap}
table.kv th{background:#f7f7f7;font-weight:600}tr.sub th{font-weight:400;padding-left:1.8rem}
table.defs td:first-child{white-space:nowrap}pre{background:#f7f7f7;padding:.8rem;overflow-x:auto;font-size:.85rem}
";

/// Click a header to sort its table by that column (numbers by value, text by collation);
/// click again to reverse. A link can carry a sort of the metrics table:
/// `report.html#sort=peak_g` (ascending) or `#sort=peak_g:desc`.
const SORT_SCRIPT: &str = "
function sortTable(table, th, asc) {
  var col = Array.prototype.indexOf.call(th.parentNode.children, th);
  table.querySelectorAll('th').forEach(function (o) { delete o.dataset.dir; });
  th.dataset.dir = asc ? 'asc' : 'desc';
  var body = table.tBodies[0], rows = Array.prototype.slice.call(body.rows);
  var key = function (r) { var c = r.cells[col], v = c.dataset.v !== undefined ? c.dataset.v : c.textContent, n = parseFloat(v); return isNaN(n) ? v : n; };
  rows.sort(function (a, b) {
    var x = key(a), y = key(b);
    var d = (typeof x === 'number' && typeof y === 'number') ? x - y : String(x).localeCompare(String(y));
    return asc ? d : -d;
  });
  rows.forEach(function (r) { body.appendChild(r); });
}
document.querySelectorAll('table.sortable').forEach(function (table) {
  table.querySelectorAll('th').forEach(function (th) {
    th.addEventListener('click', function () { sortTable(table, th, th.dataset.dir !== 'asc'); });
  });
});
var wanted = /^#sort=([^:]+)(?::(asc|desc))?$/.exec(decodeURIComponent(location.hash));
if (wanted) {
  var metrics = document.querySelector('#metrics table.sortable');
  var head = metrics && Array.prototype.find.call(metrics.querySelectorAll('th'), function (t) { return t.textContent === wanted[1]; });
  if (head) { sortTable(metrics, head, wanted[2] !== 'desc'); }
}
";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escaping_covers_markup_and_quotes() {
        assert_eq!(esc("a<b>&\"c'"), "a&lt;b&gt;&amp;&quot;c&#39;");
    }

    #[test]
    fn an_svg_is_inlined_without_declaration_or_namespace_url() {
        let s = inline_svg(
            "<?xml version=\"1.0\"?>\n<svg width=\"1\" xmlns=\"http://www.w3.org/2000/svg\">\n<text>x</text>\n</svg>\n",
        );
        assert_eq!(s, "<svg width=\"1\">\n<text>x</text>\n</svg>");
    }

    #[test]
    fn every_column_of_a_study_table_has_a_definition() {
        let layout = crate::results::Layout::orders(&[4, 6]);
        for c in super::super::table_header(&layout) {
            let (unit, definition) = definition_of(&c);
            assert!(unit != "?" && !definition.is_empty(), "{c}");
        }
    }

    #[test]
    fn a_folder_without_metrics_is_refused_with_its_name() {
        let dir = tempfile::tempdir().unwrap();
        let e = render_report(dir.path()).unwrap_err().to_string();
        assert!(
            e.contains("no metrics.csv") && e.contains("granpack run"),
            "{e}"
        );
    }
}
