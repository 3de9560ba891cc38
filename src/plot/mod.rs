//! Metric-versus-volume-fraction charts from metrics tables (granpack's own `metrics.csv` of a
//! study, or the `metrics.csv` of `granpack analyse` on a LIGGGHTS study), as PNG and SVG.
//!
//! The data a chart shows is built first ([`metric_charts`], [`rdf_chart`]) and rendered
//! afterwards ([`render`]), so tests check the points and error bars, not pixels.

mod rose;

pub use rose::{render_rose, rose_chart, Rose, RoseBin};

use crate::results::schema::metric;
use anyhow::{bail, Context, Result};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A CSV table with named columns.
#[derive(Clone, Debug)]
pub struct Table {
    pub source: String,
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

impl Table {
    /// A metrics table: a CSV with a header, or the `summary.json` of `granpack analyse`
    /// (its frames become rows with the columns of the analyser's metrics.csv).
    pub fn read(path: &Path) -> Result<Table> {
        if path.extension().is_some_and(|e| e == "json") {
            return Table::from_summary_json(path);
        }
        let mut r =
            csv::Reader::from_path(path).with_context(|| format!("reading {}", path.display()))?;
        let header = r.headers()?.iter().map(String::from).collect();
        let rows = r
            .records()
            .enumerate()
            .map(|(k, rec)| {
                rec.map(|x| x.iter().map(String::from).collect())
                    .with_context(|| format!("{}: row {}", path.display(), k + 2))
            })
            .collect::<Result<_>>()?;
        Ok(Table {
            source: path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default(),
            header,
            rows,
        })
    }

    fn from_summary_json(path: &Path) -> Result<Table> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let v: serde_json::Value =
            serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?;
        let frames = v["frames"].as_array().with_context(|| {
            format!(
                "{}: no `frames` array (expected a summary.json of granpack analyse)",
                path.display()
            )
        })?;
        let ls: Vec<usize> = v["settings"]["l"]
            .as_array()
            .map(|a| {
                a.iter()
                    .filter_map(|x| x.as_u64().map(|l| l as usize))
                    .collect()
            })
            .unwrap_or_else(|| vec![4, 6]);
        let layout = crate::results::Layout::of_record(
            &ls,
            frames.first().unwrap_or(&serde_json::Value::Null),
        );
        Ok(Table {
            source: path
                .parent()
                .and_then(|p| p.file_name())
                .or(path.file_stem())
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default(),
            header: crate::results::metrics_header(&layout),
            rows: frames
                .iter()
                .map(|f| crate::results::metrics_row(f, &layout))
                .collect(),
        })
    }

    pub fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    fn first_value(&self, name: &str) -> Option<&str> {
        let c = self.column(name)?;
        self.rows.first().map(|r| r[c].as_str())
    }
}

/// One point: the mean over seeds with its sample standard deviation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Point {
    pub x: f64,
    pub mean: f64,
    pub sd: f64,
    pub n: usize,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub label: String,
    pub points: Vec<Point>,
    /// An overlaid reference (a table without the `by` column, e.g. an analysed LIGGGHTS
    /// packing): drawn after every other series, in black with hollow squares, and listed
    /// first in the legend under its file or folder name.
    pub reference: bool,
    /// A curve drawn in the series' colour as a thin line (e.g. a fit beside its histogram).
    pub curve: Vec<(f64, f64)>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Chart {
    /// File name without extension.
    pub stem: String,
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// Join each series' points with a line (false for scatter charts such as the tradeoff).
    pub connect: bool,
    /// Text beside each point of the first series (e.g. the setting it was measured at).
    pub point_labels: Vec<String>,
    /// Free text at data coordinates, e.g. which curve is which in an offset plot.
    pub notes: Vec<Note>,
    /// What the chart averages, one short line each (e.g. `N = 1000 particles`, `mean ± sd of
    /// 3 seeds`, `1 frame per run and φ`), written above the legend.
    pub about: Vec<String>,
}

/// Text at data coordinates (x, y): its upper left corner there, or its lower right corner
/// (a label just above the right end of a curve, which must stay inside the plot).
#[derive(Clone, Debug, PartialEq)]
pub struct Note {
    pub x: f64,
    pub y: f64,
    pub text: String,
    pub right_aligned: bool,
}

/// Axis label of a column, with the definition it depends on taken from the table.
pub fn axis_label(table: &Table, column: &str) -> String {
    let v = |c: &str| {
        let raw = table.first_value(c).unwrap_or("?");
        // 0.010000000000000002 → 0.01: labels show what was asked for, not round-off.
        raw.parse::<f64>()
            .map(crate::numbers::human)
            .unwrap_or_else(|_| raw.to_string())
    };
    // The simulator's φ (a study's run column) is the same Σ V_i / V as phi_nominal.
    let metric = if column == "phi" {
        metric::PHI_NOMINAL.as_str()
    } else {
        column
    };
    crate::results::column_named(metric)
        .and_then(|c| c.label(&v))
        .unwrap_or_else(|| column.to_string())
}

fn parse(cell: &str) -> Option<f64> {
    cell.trim().parse::<f64>().ok().filter(|v| v.is_finite())
}

/// One chart per (facet value, y column): x against y, one series per `by` value, each point
/// the mean ± standard deviation over the rows that share facet, series and x (the seeds).
/// With `x = phi` rows are grouped by their milestone column when the table has one, so runs
/// whose exact φ differs in the last digits still share a point. A table without the `by` or
/// `facet` column is one series (or facet) named after its file, so an analysed LIGGGHTS study
/// overlays granpack's runs.
pub fn metric_charts(
    tables: &[Table],
    x: &str,
    ys: &[String],
    by: &str,
    facet: &str,
) -> Result<Vec<Chart>> {
    type Key = (String, String, String); // facet, series, x group
    let mut charts = Vec::new();
    for y in ys {
        let mut groups: BTreeMap<Key, Vec<(f64, f64)>> = BTreeMap::new();
        // Labels of series that come from tables without the `by` column (overlaid references),
        // when some other table has it: an overlay stands out only against a sweep.
        let mut references: std::collections::BTreeSet<String> = Default::default();
        let against_a_sweep = tables.iter().any(|t| t.column(by).is_some());
        let mut seen_y = false;
        // Per facet: the particle counts of the rows charted, and whether the rows averaged at
        // a point are seeds (a study's runs, one frame each) or frames of one analysis.
        let mut particles: BTreeMap<String, std::collections::BTreeSet<u64>> = BTreeMap::new();
        let mut seeded: BTreeMap<String, bool> = BTreeMap::new();
        for t in tables {
            let (Some(xc), Some(yc)) = (
                t.column(x).or_else(|| {
                    (x == "phi")
                        .then(|| t.column(metric::PHI_NOMINAL.as_str()))
                        .flatten()
                }),
                t.column(y),
            ) else {
                continue;
            };
            seen_y = true;
            let group_col = if x == "phi" {
                t.column("milestone")
            } else {
                None
            };
            // A table without the facet column (an analysed LIGGGHTS study) is drawn in every
            // facet's chart, so that it overlays each of granpack's models.
            let facets: Vec<String> = if t.column(facet).is_some() {
                Vec::new()
            } else {
                let mut all: Vec<String> = tables
                    .iter()
                    .filter_map(|o| o.column(facet).map(|c| (o, c)))
                    .flat_map(|(o, c)| o.rows.iter().map(move |r| r[c].clone()))
                    .collect();
                all.sort();
                all.dedup();
                if all.is_empty() {
                    vec![String::new()]
                } else {
                    all
                }
            };
            for row in &t.rows {
                let (Some(xv), Some(yv)) = (parse(&row[xc]), parse(&row[yc])) else {
                    continue;
                };
                let s = match t.column(by) {
                    Some(c) => format!("{} = {}", symbol(by), row[c]),
                    None => {
                        if against_a_sweep {
                            references.insert(t.source.clone());
                        }
                        t.source.clone()
                    }
                };
                let g = group_col
                    .map(|c| row[c].clone())
                    .unwrap_or_else(|| format!("{xv:.6e}"));
                let n = t
                    .column("n")
                    .and_then(|c| row[c].trim().parse::<u64>().ok());
                let row_facets = match t.column(facet) {
                    Some(c) => vec![row[c].clone()],
                    None => facets.clone(),
                };
                for f in row_facets {
                    particles.entry(f.clone()).or_default().extend(n);
                    *seeded.entry(f).or_default() |= t.column("seed").is_some();
                }
                if t.column(facet).is_none() {
                    for f in &facets {
                        groups
                            .entry((f.clone(), s.clone(), g.clone()))
                            .or_default()
                            .push((xv, yv));
                    }
                    continue;
                }
                let f = t.column(facet).map(|c| row[c].clone()).unwrap_or_default();
                groups.entry((f, s, g)).or_default().push((xv, yv));
            }
        }
        if !seen_y {
            bail!("no table has a column `{y}` (and `{x}`)");
        }
        let mut by_facet: BTreeMap<String, BTreeMap<String, Vec<Point>>> = BTreeMap::new();
        for ((f, s, _), values) in groups {
            let n = values.len();
            let xm = values.iter().map(|v| v.0).sum::<f64>() / n as f64;
            let mean = values.iter().map(|v| v.1).sum::<f64>() / n as f64;
            let sd = if n > 1 {
                (values.iter().map(|v| (v.1 - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
            } else {
                0.0
            };
            by_facet
                .entry(f)
                .or_default()
                .entry(s)
                .or_default()
                .push(Point { x: xm, mean, sd, n });
        }
        let label_table = tables
            .iter()
            .find(|t| t.column(y).is_some())
            .expect("seen_y");
        for (f, series) in by_facet {
            let mut series: Vec<Series> = series
                .into_iter()
                .map(|(label, mut points)| {
                    points.sort_by(|a, b| a.x.total_cmp(&b.x));
                    let reference = references.contains(&label);
                    Series {
                        label,
                        points,
                        reference,
                        curve: Vec::new(),
                    }
                })
                .collect();
            series.sort_by(|a, b| {
                let (ka, kb) = (natural(&a.label), natural(&b.label));
                a.reference
                    .cmp(&b.reference)
                    .then(ka.0.cmp(&kb.0))
                    .then(ka.1.total_cmp(&kb.1))
                    .then(a.label.cmp(&b.label))
            });
            let facet_text = if f.is_empty() {
                String::new()
            } else {
                format!("{facet} = {f}")
            };
            let seeds = series
                .iter()
                .flat_map(|s| &s.points)
                .map(|p| p.n)
                .max()
                .unwrap_or(0);
            let mut about = averaging_notes(
                particles.get(&f),
                seeds,
                seeded.get(&f).copied().unwrap_or(false),
            );
            about.extend(constant_sweep_notes(tables, by, facet));
            about.extend(coincident_note(&series));
            charts.push(Chart {
                stem: sanitize(&if f.is_empty() {
                    y.clone()
                } else {
                    format!("{y}_{f}")
                }),
                title: format!(
                    "{}{}",
                    short_name(y),
                    if facet_text.is_empty() {
                        String::new()
                    } else {
                        format!(", {facet_text}")
                    },
                ),
                x_label: axis_label(label_table, x),
                y_label: axis_label(label_table, y),
                series,
                connect: true,
                point_labels: Vec::new(),
                notes: Vec::new(),
                about,
            });
        }
    }
    Ok(charts)
}

/// The lines of [`Chart::about`]: how many particles the charted frames hold, and what each
/// point averages (`count` rows: seeds of a study, one frame per run, or frames of one
/// analysis).
fn averaging_notes(
    particles: Option<&std::collections::BTreeSet<u64>>,
    count: usize,
    seeded: bool,
) -> Vec<String> {
    let mut out = Vec::new();
    match particles.map(|p| (p.first(), p.last())) {
        Some((Some(a), Some(b))) if a == b => out.push(format!("N = {a} particles")),
        Some((Some(a), Some(b))) => out.push(format!("N = {a}–{b} particles")),
        _ => {}
    }
    match (seeded, count) {
        (true, 1) => out.push("1 run, 1 frame per φ".to_string()),
        (true, k) => {
            out.push(format!("mean ± sd of {k} seeds"));
            out.push("1 frame per run and φ".to_string());
        }
        (false, 1) => out.push("1 frame per point".to_string()),
        (false, k) => out.push(format!("mean ± sd of {k} frames")),
    }
    out
}

/// How a swept column is named in a legend: its symbol where it has one (μ for the friction
/// coefficient), else its name.
fn symbol(column: &str) -> &str {
    match column {
        "friction" => "μ",
        other => other,
    }
}

/// The study columns a chart's lines may differ in, with how a chart names a single value.
const SWEEP_COLUMNS: [&str; 3] = ["restitution", "friction", "grow_every"];

/// One line per swept column that neither draws the lines nor splits the charts and has one
/// value over the tables (e.g. `μ = 0.5` in a sweep over restitution at one friction): a chart
/// names every setting its points share.
fn constant_sweep_notes(tables: &[Table], by: &str, facet: &str) -> Vec<String> {
    let mut out = Vec::new();
    for column in SWEEP_COLUMNS.iter().filter(|c| **c != by && **c != facet) {
        let mut values: Vec<&str> = tables
            .iter()
            .filter_map(|t| t.column(column).map(|c| (t, c)))
            .flat_map(|(t, c)| t.rows.iter().map(move |r| r[c].as_str()))
            .filter(|v| !v.is_empty())
            .collect();
        values.sort_unstable();
        values.dedup();
        if let [one] = values[..] {
            out.push(match *column {
                "friction" if parse(one) == Some(0.0) => "μ = 0 (frictionless)".to_string(),
                "grow_every" => format!("growth every {one} steps"),
                c => format!("{} = {one}", symbol(c)),
            });
        }
    }
    out
}

/// Share of a chart's y range within which two series are drawn on top of each other (a line
/// 4 px wide on a plot some 650 px high).
const COINCIDENT_SHARE: f64 = 0.01;

/// A line naming the series that lie on top of each other — at every x they share, means
/// within [`COINCIDENT_SHARE`] of the y range — so that a reader knows the last drawn hides the
/// others; `None` when every series can be seen.
fn coincident_note(series: &[Series]) -> Option<String> {
    let (lo, hi) = series
        .iter()
        .flat_map(|s| &s.points)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| {
            (l.min(p.mean), h.max(p.mean))
        });
    let tolerance = COINCIDENT_SHARE * (hi - lo);
    let together = |a: &Series, b: &Series| {
        let mut shared = 0;
        for p in &a.points {
            if let Some(q) = b.points.iter().find(|q| q.x == p.x) {
                shared += 1;
                if (p.mean - q.mean).abs() > tolerance {
                    return false;
                }
            }
        }
        shared > 0
    };
    let mut hidden: Vec<&str> = Vec::new();
    for (k, a) in series.iter().enumerate() {
        if series
            .iter()
            .enumerate()
            .any(|(j, b)| j != k && together(a, b))
        {
            hidden.push(&a.label);
        }
    }
    if hidden.len() < 2 {
        return None;
    }
    // "restitution = 0.1", "restitution = 0.3" → "restitution = 0.1, 0.3".
    let prefix = hidden[0].split_once(" = ").map(|p| p.0);
    let list = match prefix {
        Some(p) if hidden.iter().all(|h| h.starts_with(&format!("{p} = "))) => format!(
            "{p} = {}",
            hidden
                .iter()
                .map(|h| &h[p.len() + 3..])
                .collect::<Vec<_>>()
                .join(", ")
        ),
        _ => hidden.join(", "),
    };
    Some(format!("on top of each other: {list}"))
}

/// Sort key that orders "restitution = 0.1" < "= 0.5" < "= 1" numerically.
fn natural(label: &str) -> (String, f64) {
    let num = label
        .rsplit(' ')
        .next()
        .and_then(|s| s.parse::<f64>().ok())
        .unwrap_or(f64::NAN);
    (
        label
            .rsplit_once(' ')
            .map(|p| p.0.to_string())
            .unwrap_or_default(),
        num,
    )
}

fn short_name(column: &str) -> String {
    crate::results::column_named(column)
        .and_then(|c| c.title())
        .unwrap_or_else(|| column.to_string())
}

fn sanitize(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '.' || c == '_' || c == '-' {
                c
            } else {
                '-'
            }
        })
        .collect()
}

/// g(r) against r/d of every milestone of one run, from its `rdf.csv`.
pub fn rdf_chart(rdf_csv: &Path, run_name: &str) -> Result<Chart> {
    milestone_curves(
        rdf_csv,
        &Curves {
            x: "r_over_d",
            only: None,
            stem: "rdf_curves",
            title: format!("g(r) at each milestone, {run_name}"),
            x_label: "r/d".into(),
            y_name: "g(r)",
        },
    )
}

/// g(ξ) (ξ = r_ij/(r_i + r_j), all pairs) against ξ of every milestone of one run, from its
/// `rdf_xi.csv`: the distance variable whose contact peak sits at 1 for any two sizes.
pub fn xi_chart(rdf_xi_csv: &Path, run_name: &str) -> Result<Chart> {
    milestone_curves(
        rdf_xi_csv,
        &Curves {
            x: "xi_mid",
            only: Some(("pair", "all")),
            stem: "rdf_xi_curves",
            title: format!("g(ξ) at each milestone, {run_name}"),
            x_label: "ξ = r_ij / (r_i + r_j)".into(),
            y_name: "g(ξ)",
        },
    )
}

/// The solid fraction φ of each slice (or shell) against its middle, one line per frame, from
/// an analysis' `profile.csv` (`granpack analyse --profile … --out DIR`): φ(z) above a floor,
/// or φ against the distance from a cylinder's axis (the wall effect).
pub fn profile_chart(profile_csv: &Path, title: &str) -> Result<Chart> {
    let t = Table::read(profile_csv)?;
    let (Some(fc), Some(ac), Some(lc), Some(hc), Some(pc)) = (
        t.column("frame"),
        t.column("axis"),
        t.column("lo"),
        t.column("hi"),
        t.column("phi"),
    ) else {
        bail!(
            "{}: expected columns frame, axis, lo, hi, phi",
            profile_csv.display()
        );
    };
    let mut series: BTreeMap<u64, Vec<Point>> = BTreeMap::new();
    for row in &t.rows {
        if let (Some(lo), Some(hi), Some(phi)) = (parse(&row[lc]), parse(&row[hc]), parse(&row[pc]))
        {
            let frame = row[fc].parse().unwrap_or(u64::MAX);
            series.entry(frame).or_default().push(Point {
                x: (lo + hi) / 2.0,
                mean: phi,
                sd: 0.0,
                n: 1,
            });
        }
    }
    let axis = t.rows.first().map(|r| r[ac].clone()).unwrap_or_default();
    let x_label = match axis.strip_prefix("radial ") {
        Some(a) => format!("distance from the {a} axis (file length)"),
        None => format!("{axis} (file length), slice middle"),
    };
    Ok(Chart {
        stem: "profile".into(),
        title: title.to_string(),
        x_label,
        y_label: "solid fraction φ (exact sphere volume in the slice)".into(),
        series: series
            .into_iter()
            .map(|(frame, points)| Series {
                label: format!("frame {frame}"),
                points,
                reference: false,
                curve: Vec::new(),
            })
            .collect(),
        connect: true,
        point_labels: Vec::new(),
        notes: Vec::new(),
        about: Vec::new(),
    })
}

/// P(f/⟨f⟩) on log-linear axes, one colour per frame, from an analysis'
/// `force_distribution.csv` (`granpack analyse --contacts … --out DIR`): log₁₀ of each bin's
/// density as dots, and the exponential tail's fit over the same bins as a line, straight on
/// these axes (slope −β/ln 10). Empty bins have no logarithm and are left out.
pub fn force_distribution_chart(csv: &Path, title: &str) -> Result<Chart> {
    let t = Table::read(csv)?;
    let col = |name: &str| {
        t.column(name)
            .with_context(|| format!("{}: no column {name}", csv.display()))
    };
    let (fc, lc, hc, dc, tc, bc) = (
        col("frame")?,
        col("f_over_mean_lo")?,
        col("f_over_mean_hi")?,
        col("density")?,
        col("tail_fit")?,
        col("tail_beta")?,
    );
    type Curves = (Vec<Point>, Vec<(f64, f64)>, String);
    let mut by: BTreeMap<u64, Curves> = BTreeMap::new();
    for row in &t.rows {
        let e = by.entry(row[fc].parse().unwrap_or(u64::MAX)).or_default();
        let (Some(lo), Some(hi)) = (parse(&row[lc]), parse(&row[hc])) else {
            continue;
        };
        let x = (lo + hi) / 2.0;
        if let Some(d) = parse(&row[dc]).filter(|d| *d > 0.0) {
            e.0.push(Point {
                x,
                mean: d.log10(),
                sd: 0.0,
                n: 1,
            });
        }
        if let Some(fit) = parse(&row[tc]).filter(|v| *v > 0.0) {
            e.1.push((x, fit.log10()));
        }
        e.2 = row[bc].clone();
    }
    let series = by
        .into_iter()
        .map(|(frame, (points, curve, beta))| Series {
            label: match parse(&beta) {
                Some(b) => format!("frame {frame}, β = {b:.2}"),
                None => format!("frame {frame}, no tail"),
            },
            points,
            reference: false,
            curve,
        })
        .collect();
    Ok(Chart {
        stem: "force_distribution".into(),
        title: title.to_string(),
        x_label: "f / ⟨f⟩ (normal force over its mean), bin middle".into(),
        y_label: "log₁₀ P(f/⟨f⟩) (dots); exponential tail fit (lines)".into(),
        series,
        connect: false,
        point_labels: Vec::new(),
        notes: Vec::new(),
        about: vec!["bins of 0.1 ⟨f⟩".to_string()],
    })
}

/// What [`milestone_curves`] draws from a file of one run's histograms.
struct Curves {
    /// The x column.
    x: &'static str,
    /// Only the rows whose column (first) has this value (second).
    only: Option<(&'static str, &'static str)>,
    stem: &'static str,
    title: String,
    x_label: String,
    y_name: &'static str,
}

/// One curve per milestone of a run's `milestone,…,g` file, on one axis: curve k is raised by
/// k·[`RDF_OFFSET`] and cut at [`RDF_CLIP`] above its baseline, so that the contact peaks (g of
/// 10–40 when dense) do not flatten the second-peak structure (the split at √3 d and 2 d); each
/// curve's φ is written at its right end, inside the plot, and its true peak beside the cut.
fn milestone_curves(path: &Path, what: &Curves) -> Result<Chart> {
    let t = Table::read(path)?;
    let (Some(mc), Some(xc), Some(gc)) = (t.column("milestone"), t.column(what.x), t.column("g"))
    else {
        bail!(
            "{}: expected columns milestone, {}, g",
            path.display(),
            what.x
        );
    };
    let keep = what.only.map(|(c, v)| (t.column(c), v));
    let mut series: BTreeMap<String, Vec<Point>> = BTreeMap::new();
    for row in &t.rows {
        if let Some((c, v)) = keep {
            if c.is_none_or(|c| row[c] != v) {
                continue;
            }
        }
        if let (Some(x), Some(g)) = (parse(&row[xc]), parse(&row[gc])) {
            series.entry(row[mc].clone()).or_default().push(Point {
                x,
                mean: g,
                sd: 0.0,
                n: 1,
            });
        }
    }
    let mut series: Vec<(f64, String, Vec<Point>)> = series
        .into_iter()
        .map(|(m, points)| (parse(&m).unwrap_or(f64::NAN), m, points))
        .collect();
    series.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut notes = Vec::new();
    let mut out = Vec::new();
    for (k, (_, m, points)) in series.into_iter().enumerate() {
        let base = k as f64 * RDF_OFFSET;
        let peak = points
            .iter()
            .copied()
            .fold(None::<Point>, |best, p| match best {
                Some(b) if b.mean >= p.mean => Some(b),
                _ => Some(p),
            });
        if let Some(last) = points.last() {
            notes.push(Note {
                x: last.x,
                y: base + last.mean.min(RDF_CLIP) + 0.45,
                text: format!("φ = {m}"),
                right_aligned: true,
            });
        }
        if let Some(p) = peak.filter(|p| p.mean > RDF_CLIP) {
            notes.push(Note {
                // Left of the peak, where every curve is flat at its baseline, so that the note
                // cannot be read as another curve's.
                x: p.x - 0.45,
                y: base + 1.6,
                text: format!("peak {:.1}", p.mean),
                right_aligned: false,
            });
        }
        out.push(Series {
            reference: false,
            curve: Vec::new(),
            label: format!("φ = {m}"),
            points: points
                .into_iter()
                .map(|p| Point {
                    mean: base + p.mean.min(RDF_CLIP),
                    ..p
                })
                .collect(),
        });
    }
    Ok(Chart {
        stem: what.stem.into(),
        title: what.title.clone(),
        x_label: what.x_label.clone(),
        y_label: format!(
            "{}, curve k raised by {RDF_OFFSET}·k, cut at {RDF_CLIP}",
            what.y_name
        ),
        series: out,
        connect: true,
        point_labels: Vec::new(),
        notes,
        about: milestone_notes(path),
    })
}

/// The local-φ distribution of every milestone of one run, from its `local_phi.csv` (written
/// with `--voronoi`): the histogram as dots, the k-Gamma fit of the cell volumes as a line in
/// the same colour, k in the legend.
pub fn local_phi_chart(csv: &Path, run_name: &str) -> Result<Chart> {
    let t = Table::read(csv)?;
    let col = |name: &str| {
        t.column(name)
            .with_context(|| format!("{}: no column {name}", csv.display()))
    };
    let (mc, xc, dc, fc, kc, bc) = (
        col("milestone")?,
        col("local_phi")?,
        col("density")?,
        col("k_gamma_density")?,
        col(metric::K_GAMMA.as_str())?,
        col("below_v_min_fraction")?,
    );
    type Curves = (Vec<Point>, Vec<(f64, f64)>, String, String);
    let mut by: BTreeMap<String, Curves> = BTreeMap::new();
    for row in &t.rows {
        let e = by.entry(row[mc].clone()).or_default();
        if let (Some(x), Some(d)) = (parse(&row[xc]), parse(&row[dc])) {
            e.0.push(Point {
                x,
                mean: d,
                sd: 0.0,
                n: 1,
            });
            if let Some(f) = parse(&row[fc]) {
                e.1.push((x, f));
            }
        }
        e.2 = row[kc].clone();
        e.3 = row[bc].clone();
    }
    let mut series: Vec<(f64, Series)> = by
        .into_iter()
        .map(|(m, (points, curve, k, below))| {
            let k = match (parse(&k), parse(&below)) {
                (Some(k), _) if !curve.is_empty() => format!("k = {k:.1}"),
                (_, Some(b)) if b > 0.0 => "no fit".to_string(),
                _ => "k undefined".to_string(),
            };
            (
                parse(&m).unwrap_or(f64::NAN),
                Series {
                    label: format!("φ = {m}, {k}"),
                    points,
                    reference: false,
                    curve,
                },
            )
        })
        .collect();
    series.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut about = milestone_notes(csv);
    if series.iter().any(|s| s.1.label.ends_with("no fit")) {
        // The k-Gamma form starts at v_min: overlapping spheres have smaller cells.
        about.push("no fit: >1 % cells < v_min".to_string());
    }
    Ok(Chart {
        stem: "local_phi_distribution".into(),
        title: format!("Local φ at each milestone, {run_name}"),
        x_label: "local φ = sphere volume / radical Voronoi cell volume".into(),
        y_label: "probability density (dots); k-Gamma fit (lines)".into(),
        series: series.into_iter().map(|s| s.1).collect(),
        connect: false,
        point_labels: Vec::new(),
        notes: Vec::new(),
        about,
    })
}

/// [`Chart::about`] of a chart of one run's milestones: its particle counts (from the run's own
/// `metrics.csv` beside `file`), one frame per milestone.
fn milestone_notes(file: &Path) -> Vec<String> {
    let counts: std::collections::BTreeSet<u64> = file
        .parent()
        .map(|d| d.join("metrics.csv"))
        .filter(|p| p.is_file())
        .and_then(|p| Table::read(&p).ok())
        .and_then(|m| {
            let c = m.column("n")?;
            Some(m.rows.iter().filter_map(|r| r[c].parse().ok()).collect())
        })
        .unwrap_or_default();
    let mut about = averaging_notes(Some(&counts), 1, false);
    about.pop();
    about.push("1 frame per milestone".to_string());
    about
}

/// Vertical step between the g(r) curves of [`rdf_chart`].
pub const RDF_OFFSET: f64 = 2.5;
/// Height above its baseline at which a g(r) curve of [`rdf_chart`] is cut.
pub const RDF_CLIP: f64 = 4.0;

/// Okabe–Ito (distinguishable with the common colour-vision deficiencies), with grey in place
/// of its yellow, which is too faint on white, and Tol's wine in place of its black, which
/// marks the overlaid references.
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(230, 159, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(213, 94, 0),
    RGBColor(136, 34, 85),
    RGBColor(120, 120, 120),
];

/// Height of the strip above the plot that holds the title, px.
const TITLE_HEIGHT: u32 = 64;

/// Characters of a note line that fit the legend column at its font size.
const ABOUT_CHARS: usize = 28;

/// `line` cut at spaces into lines of at most `width` characters (a longer word stays whole).
fn wrap(line: &str, width: usize) -> Vec<String> {
    let mut out = Vec::new();
    let mut current = String::new();
    for word in line.split(' ') {
        let len = current.chars().count() + word.chars().count();
        if !current.is_empty() && len + 1 > width {
            out.push(std::mem::take(&mut current));
        }
        if !current.is_empty() {
            current.push(' ');
        }
        current.push_str(word);
    }
    out.push(current);
    out
}

static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
            .unwrap_or_else(|_| panic!("the bundled DejaVu Sans font is valid"));
    });
}

/// Writes `<dir>/<stem>.png` and `<dir>/<stem>.svg`; returns both paths.
pub fn render(chart: &Chart, dir: &Path) -> Result<[PathBuf; 2]> {
    render_files(
        (&chart.stem, &chart.title, (1400, 900)),
        dir,
        |a| draw(chart, a),
        |a| draw(chart, a),
    )
}

/// `<dir>/<stem>.png` and `.svg` of `size` px drawn by `png` and `svg` (one drawing for two
/// backends), each to a temporary name renamed when whole, the SVG with `title` as its title.
fn render_files(
    (stem, title, size): (&str, &str, (u32, u32)),
    dir: &Path,
    png_draw: impl FnOnce(DrawingArea<BitMapBackend, plotters::coord::Shift>) -> Result<()>,
    svg_draw: impl FnOnce(DrawingArea<SVGBackend, plotters::coord::Shift>) -> Result<()>,
) -> Result<[PathBuf; 2]> {
    register_font();
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let png = dir.join(format!("{stem}.png"));
    let svg = dir.join(format!("{stem}.svg"));
    // Drawn to temporary names and renamed, as every output.
    let tmp_png = dir.join(format!(".{stem}.tmp.png"));
    let tmp_svg = dir.join(format!(".{stem}.tmp.svg"));
    {
        let root = BitMapBackend::new(&tmp_png, size).into_drawing_area();
        png_draw(root).with_context(|| format!("drawing {}", png.display()))?;
    }
    {
        let root = SVGBackend::new(&tmp_svg, size).into_drawing_area();
        svg_draw(root).with_context(|| format!("drawing {}", svg.display()))?;
    }
    titled_svg(&tmp_svg, title)?;
    std::fs::rename(&tmp_png, &png)?;
    std::fs::rename(&tmp_svg, &svg)?;
    Ok([png, svg])
}

/// Puts the chart's title into the SVG as its `<title>` (what a browser shows on hover and a
/// screen reader reads; the report takes its captions from it).
fn titled_svg(path: &Path, title: &str) -> Result<()> {
    let text = std::fs::read_to_string(path)?;
    let Some(open) = text.find("<svg") else {
        bail!("{}: no <svg> element", path.display());
    };
    let end = open + text[open..].find('>').context("an unclosed <svg")? + 1;
    let escaped = title
        .replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;");
    let titled = format!("{}\n<title>{escaped}</title>{}", &text[..end], &text[end..]);
    std::fs::write(path, titled)?;
    Ok(())
}

/// The `<title>` of an SVG that [`render`] wrote, unescaped.
pub fn svg_title(svg: &str) -> Option<String> {
    let start = svg.find("<title>")? + "<title>".len();
    let end = start + svg[start..].find("</title>")?;
    Some(
        svg[start..end]
            .replace("&lt;", "<")
            .replace("&gt;", ">")
            .replace("&amp;", "&"),
    )
}

fn draw<DB: DrawingBackend>(
    chart: &Chart,
    root: DrawingArea<DB, plotters::coord::Shift>,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| anyhow::anyhow!("{e:?}"))?;
    // The legend gets its own column right of the plot, so it never covers data.
    let (width, _) = root.dim_in_pixel();
    let legend_width = 360u32;
    let (plot_area, legend_area) = root.split_horizontally(width.saturating_sub(legend_width));
    // The title in a strip of its own: a caption of the chart builder sits flush on the plot,
    // where the top tick's label reaches into it.
    let (title_area, plot_area) = plot_area.split_vertically(TITLE_HEIGHT);
    let (title_width, _) = title_area.dim_in_pixel();
    title_area
        .draw(&Text::new(
            chart.title.clone(),
            (title_width as i32 / 2, 16),
            ("sans-serif", 36)
                .into_font()
                .color(&BLACK)
                .pos(Pos::new(HPos::Center, VPos::Top)),
        ))
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let pts = chart.series.iter().flat_map(|s| &s.points);
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for p in pts {
        x0 = x0.min(p.x);
        x1 = x1.max(p.x);
        y0 = y0.min(p.mean - p.sd);
        y1 = y1.max(p.mean + p.sd);
    }
    for &(x, y) in chart.series.iter().flat_map(|s| &s.curve) {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if !x0.is_finite() {
        bail!("chart `{}` has no data", chart.stem);
    }
    let pad = |a: f64, b: f64| {
        let w = if b > a { b - a } else { a.abs().max(1.0) };
        (a - 0.05 * w, b + 0.05 * w)
    };
    let (x0, x1) = pad(x0, x1);
    let (y0, y1) = pad(y0, y1);
    let mut c = ChartBuilder::on(&plot_area)
        .margin(24)
        .x_label_area_size(90)
        .y_label_area_size(120)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    // Few ticks with short labels, so that no label runs into the next.
    let tick = |v: &f64| {
        let a = v.abs();
        if a == 0.0 {
            "0".to_string()
        } else if (1e-3..1e4).contains(&a) {
            let digits = (2 - a.log10().floor() as i32).max(0) as usize;
            let t = format!("{v:.digits$}");
            if t.contains('.') {
                t.trim_end_matches('0').trim_end_matches('.').to_string()
            } else {
                t
            }
        } else {
            format!("{v:.1e}")
        }
    };
    c.configure_mesh()
        .x_labels(7)
        .y_labels(8)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .x_desc(&chart.x_label)
        .y_desc(&chart.y_label)
        .label_style(("sans-serif", 30))
        .axis_desc_style(("sans-serif", 31))
        .bold_line_style(RGBColor(225, 225, 225))
        .light_line_style(TRANSPARENT)
        .draw()
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    // Error bars of series that share x values are spread apart by a fraction of the axis
    // (the lines keep the true x) so that no bar hides another.
    let dodge_step = 0.006 * (x1 - x0);
    let n_series = chart.series.len() as f64;
    // Wrapped so that no line of the notes runs out of the legend column.
    let about: Vec<String> = chart
        .about
        .iter()
        .flat_map(|l| wrap(l, ABOUT_CHARS))
        .collect();
    // Colours in series order; references (overlaid files) in black, which no sweep line uses.
    let mut colours = Vec::with_capacity(chart.series.len());
    let mut palette_index = 0;
    for s in &chart.series {
        colours.push(if s.reference {
            BLACK
        } else {
            palette_index += 1;
            PALETTE[(palette_index - 1) % PALETTE.len()]
        });
    }
    // References are drawn first, dashed, so that a sweep line they coincide with stays
    // visible on top; they are listed first in the legend.
    let references = chart.series.iter().filter(|s| s.reference).count();
    let order = (0..chart.series.len())
        .filter(|&k| chart.series[k].reference)
        .chain((0..chart.series.len()).filter(|&k| !chart.series[k].reference));
    for k in order {
        let s = &chart.series[k];
        let colour = colours[k];
        let dodge = (k as f64 - (n_series - 1.0) / 2.0) * dodge_step;
        let style = ShapeStyle::from(&colour).stroke_width(if s.reference { 3 } else { 4 });
        if chart.connect && s.reference {
            c.draw_series(DashedLineSeries::new(
                s.points.iter().map(|p| (p.x, p.mean)),
                14,
                10,
                style,
            ))
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        } else if chart.connect {
            c.draw_series(LineSeries::new(
                s.points.iter().map(|p| (p.x, p.mean)),
                style,
            ))
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        }
        if !s.curve.is_empty() {
            c.draw_series(LineSeries::new(
                s.curve.iter().copied(),
                ShapeStyle::from(&colour).stroke_width(3),
            ))
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        }
        if k == 0 {
            for (p, text) in s.points.iter().zip(&chart.point_labels) {
                c.draw_series(std::iter::once(Text::new(
                    text.clone(),
                    (p.x, p.mean),
                    ("sans-serif", 24).into_font().color(&RGBColor(60, 60, 60)),
                )))
                .map_err(|e| anyhow::anyhow!("{e:?}"))?;
            }
        }
        let slot = if s.reference {
            k - (chart.series.len() - references)
        } else {
            k + references
        };
        let y = 40 * (slot + about.len().max(1)) as i32 + 50;
        // The legend shows what the chart draws: a square for a reference, a line for a
        // connected series, a dot for a scatter.
        if s.reference {
            legend_area
                .draw(&Rectangle::new([(18, y - 10), (38, y + 10)], style))
                .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        } else if chart.connect {
            legend_area
                .draw(&PathElement::new(
                    vec![(8, y), (48, y)],
                    ShapeStyle::from(&colour).stroke_width(4),
                ))
                .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        } else {
            legend_area
                .draw(&Circle::new((28, y), 8, colour.filled()))
                .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        }
        legend_area
            .draw(&Text::new(
                s.label.clone(),
                (58, y - 14),
                ("sans-serif", 27),
            ))
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        if s.points.iter().any(|p| p.sd > 0.0) {
            c.draw_series(s.points.iter().map(|p| {
                ErrorBar::new_vertical(
                    p.x + dodge,
                    p.mean - p.sd,
                    p.mean,
                    p.mean + p.sd,
                    ShapeStyle::from(&colour).stroke_width(3),
                    10,
                )
            }))
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        }
        if s.reference {
            // Hollow squares, larger than the sweep's dots, so that a single point shows.
            c.draw_series(s.points.iter().map(|p| {
                EmptyElement::at((p.x, p.mean)) + Rectangle::new([(-12, -12), (12, 12)], style)
            }))
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        } else if s.points.len() < 40 || !chart.connect {
            let radius = if chart.connect { 8 } else { 5 };
            c.draw_series(
                s.points
                    .iter()
                    .map(|p| Circle::new((p.x, p.mean), radius, colour.filled())),
            )
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        }
    }
    for (k, line) in about.iter().enumerate() {
        legend_area
            .draw(&Text::new(
                line.clone(),
                (8, 8 + 30 * k as i32),
                ("sans-serif", 24).into_font().color(&RGBColor(60, 60, 60)),
            ))
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    }
    for note in &chart.notes {
        let anchor = if note.right_aligned {
            Pos::new(HPos::Right, VPos::Bottom)
        } else {
            Pos::new(HPos::Left, VPos::Top)
        };
        let style = ("sans-serif", 24)
            .into_font()
            .color(&RGBColor(40, 40, 40))
            .pos(anchor);
        c.draw_series(std::iter::once(Text::new(
            note.text.clone(),
            (note.x, note.y),
            style,
        )))
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    }
    root.present().map_err(|e| anyhow::anyhow!("{e:?}"))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(source: &str, header: &str, rows: &[&str]) -> Table {
        Table {
            source: source.into(),
            header: header.split(',').map(String::from).collect(),
            rows: rows
                .iter()
                .map(|r| r.split(',').map(String::from).collect())
                .collect(),
        }
    }

    #[test]
    fn points_are_means_and_sample_deviations_over_seeds() {
        let t = table(
            "metrics",
            "model,restitution,seed,milestone,phi,peak_g,rdf_dr_over_d",
            &[
                "hertz,0.5,1,0.1,0.1003,2.0,0.010000000000000002",
                "hertz,0.5,2,0.1,0.1003,4.0,0.01",
                "hertz,0.5,1,0.2,0.2004,6.0,0.01",
                "hertz,0.5,2,0.2,0.2004,10.0,0.01",
                "hertz,1,1,0.1,0.1003,1.0,0.01",
                "hertz+sjkr,0.5,1,0.1,0.1003,7.0,0.01",
            ],
        );
        let charts =
            metric_charts(&[t], "phi", &["peak_g".into()], "restitution", "model").unwrap();
        assert_eq!(charts.len(), 2, "one chart per model");
        let hertz = &charts[0];
        assert_eq!(hertz.stem, "peak_g_hertz");
        assert_eq!(hertz.y_label, "peak g(r), dr = 0.01 d");
        assert!(hertz.title.contains("model = hertz") && !hertz.title.contains("seeds"));
        assert_eq!(
            hertz.about.iter().filter(|a| a.contains("2 seeds")).count(),
            1
        );
        let labels: Vec<&str> = hertz.series.iter().map(|s| s.label.as_str()).collect();
        assert_eq!(labels, ["restitution = 0.5", "restitution = 1"]);
        let p = &hertz.series[0].points;
        assert_eq!(p.len(), 2);
        assert_eq!((p[0].x, p[0].mean, p[0].n), (0.1003, 3.0, 2));
        assert!((p[0].sd - 2f64.sqrt()).abs() < 1e-12);
        assert_eq!((p[1].mean, p[1].sd), (8.0, 8f64.sqrt()));
        assert_eq!(hertz.series[1].points[0].sd, 0.0);
        assert_eq!(charts[1].stem, "peak_g_hertz-sjkr");
        assert_eq!(charts[1].series[0].points[0].mean, 7.0);
    }

    #[test]
    fn an_analysed_study_without_sweep_columns_is_one_line_named_after_its_file() {
        let ours = table(
            "metrics",
            "model,restitution,milestone,phi,z_mean",
            &["hertz,1,0.5,0.5,3"],
        );
        let liggghts = table(
            "liggghts",
            "frame,phi_nominal,z_mean,contact_tolerance",
            &["0,0.5,4", "1,0.6,5"],
        );
        let charts = metric_charts(
            &[ours, liggghts],
            "phi",
            &["z_mean".into()],
            "restitution",
            "model",
        )
        .unwrap();
        // The LIGGGHTS table has no model column: it is overlaid on the model's chart.
        assert_eq!(charts.len(), 1);
        let all: Vec<(&str, usize)> = charts[0]
            .series
            .iter()
            .map(|s| (s.label.as_str(), s.points.len()))
            .collect();
        assert!(all.contains(&("liggghts", 2)), "{all:?}");
        assert!(all.contains(&("restitution = 1", 1)), "{all:?}");
        // The overlay is the reference, and comes after the sweep's series (drawn last).
        let last = charts[0].series.last().unwrap();
        assert!(last.reference && last.label == "liggghts");
        assert!(charts[0].series.iter().filter(|s| s.reference).count() == 1);
        assert!(metric_charts(
            &[table("x", "a", &["1"])],
            "phi",
            &["peak_g".into()],
            "r",
            "m"
        )
        .is_err());
    }

    #[test]
    fn charts_say_how_many_particles_and_what_each_point_averages() {
        let study = table(
            "metrics",
            "model,restitution,seed,milestone,phi,n,z_mean",
            &[
                "hertz,0.5,1,0.5,0.5,1000,4",
                "hertz,0.5,2,0.5,0.5,1000,5",
                "hertz,0.5,3,0.5,0.5,1000,6",
            ],
        );
        let c =
            &metric_charts(&[study], "phi", &["z_mean".into()], "restitution", "model").unwrap()[0];
        assert_eq!(
            c.about,
            [
                "N = 1000 particles",
                "mean ± sd of 3 seeds",
                "1 frame per run and φ"
            ]
        );
        // An analysis' frames (no seed column) of two sizes, two frames at one φ.
        let frames = table(
            "bed",
            "frame,phi_nominal,n,z_mean",
            &["0,0.6,500,4", "1,0.6,800,5"],
        );
        let c = &metric_charts(&[frames], "phi", &["z_mean".into()], "restitution", "model")
            .unwrap()[0];
        assert_eq!(c.about, ["N = 500–800 particles", "mean ± sd of 2 frames"]);
    }

    #[test]
    fn rendered_files_are_png_and_svg_with_title_axes_and_series() {
        let dir = tempfile::tempdir().unwrap();
        let chart = Chart {
            stem: "c".into(),
            title: "Mean Q6, model = hertz".into(),
            x_label: "volume fraction φ".into(),
            y_label: "mean Q6".into(),
            series: vec![Series {
                label: "restitution = 0.5".into(),
                points: vec![
                    Point {
                        x: 0.1,
                        mean: 0.5,
                        sd: 0.01,
                        n: 3,
                    },
                    Point {
                        x: 0.2,
                        mean: 0.45,
                        sd: 0.02,
                        n: 3,
                    },
                ],
                reference: false,
                curve: Vec::new(),
            }],
            connect: true,
            point_labels: vec!["first".into(), "second".into()],
            notes: Vec::new(),
            about: vec!["N = 1000 particles".into()],
        };
        let [png, svg] = render(&chart, dir.path()).unwrap();
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        let text = std::fs::read_to_string(&svg).unwrap();
        for needle in [
            "<svg",
            "Mean Q6, model = hertz",
            "volume fraction φ",
            "mean Q6",
            "restitution = 0.5",
            "first",
            "second",
            "N = 1000 particles",
        ] {
            assert!(text.contains(needle), "{needle}");
        }
        let names: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names.len(), 2, "no temporaries: {names:?}");
    }

    #[test]
    fn an_overlaid_reference_is_drawn_first_dashed_in_black_and_listed_first() {
        let dir = tempfile::tempdir().unwrap();
        let point = |x: f64, mean: f64| Point {
            x,
            mean,
            sd: 0.0,
            n: 1,
        };
        let chart = Chart {
            stem: "overlay".into(),
            title: "Z".into(),
            x_label: "φ".into(),
            y_label: "Z".into(),
            series: vec![
                Series {
                    label: "restitution = 0.5".into(),
                    points: vec![point(0.6, 5.0), point(0.8, 9.0)],
                    reference: false,
                    curve: Vec::new(),
                },
                Series {
                    label: "liggghts-bed".into(),
                    points: vec![point(0.6, 5.0), point(0.8, 8.0)],
                    reference: true,
                    curve: Vec::new(),
                },
            ],
            connect: true,
            point_labels: Vec::new(),
            notes: Vec::new(),
            about: Vec::new(),
        };
        let [_, svg] = render(&chart, dir.path()).unwrap();
        let text = std::fs::read_to_string(&svg).unwrap();
        let blue = "#0072B2";
        let black = "#000000";
        // The reference's dashed line (several black polylines) comes before the sweep's line,
        // so that a sweep line it coincides with is drawn over it; its hollow square too.
        let first_blue = text.find(blue).expect("the sweep's colour");
        let dashes = text
            .match_indices("<polyline")
            .filter(|&(i, _)| {
                let tag = text[i..].split('>').next().unwrap();
                tag.contains(black) && tag.contains("stroke-width=\"3\"")
            })
            .filter(|&(i, _)| i < first_blue)
            .count();
        assert!(
            dashes >= 3,
            "a dashed reference line under the sweep: {dashes}"
        );
        let squares: Vec<usize> = text
            .match_indices("<rect")
            .map(|(i, _)| i)
            .filter(|&i| text[i..].split('>').next().unwrap().contains(black))
            .collect();
        assert!(
            squares.len() >= 2,
            "legend square and data square: {squares:?}"
        );
        let square = text[*squares.last().unwrap()..].split('>').next().unwrap();
        assert!(square.contains("fill=\"none\""), "hollow: {square}");
        assert!(
            !PALETTE.contains(&BLACK),
            "no sweep line is drawn in the references' black"
        );
        // The legend lists the reference above the sweep's series.
        let y_of = |label: &str| -> f64 {
            let at = text.find(&format!(">\n{label}\n<")).unwrap();
            let tag = &text[text[..at].rfind("<text").unwrap()..at];
            let y = tag.split("y=\"").nth(1).unwrap();
            y[..y.find('"').unwrap()].parse().unwrap()
        };
        assert!(y_of("liggghts-bed") < y_of("restitution = 0.5"));
    }

    #[test]
    fn local_phi_histograms_carry_their_fit_or_say_why_not() {
        let dir = tempfile::tempdir().unwrap();
        let csv = dir.path().join("local_phi.csv");
        std::fs::write(
            &csv,
            "milestone,local_phi,density,k_gamma_density,k_gamma,below_v_min_fraction\n\
             0.8,0.805,50,,3.2,0.4\n0.8,0.815,50,,3.2,0.4\n\
             0.5,0.495,40,35,12.25,0\n0.5,0.505,60,62,12.25,0\n",
        )
        .unwrap();
        std::fs::write(dir.path().join("metrics.csv"), "n,phi\n700,0.5\n700,0.8\n").unwrap();
        let c = local_phi_chart(&csv, "run").unwrap();
        let labels: Vec<&str> = c.series.iter().map(|s| s.label.as_str()).collect();
        assert_eq!(labels, ["φ = 0.5, k = 12.2", "φ = 0.8, no fit"]);
        assert_eq!(c.series[0].curve, vec![(0.495, 35.0), (0.505, 62.0)]);
        assert_eq!(c.series[0].points[1].mean, 60.0);
        assert!(c.series[1].curve.is_empty());
        assert!(!c.connect, "histograms are dots");
        assert_eq!(c.about[0], "N = 700 particles");
        assert!(c.about.iter().any(|a| a.contains("v_min")));
        let [_, svg] = render(&c, dir.path()).unwrap();
        let text = std::fs::read_to_string(svg).unwrap();
        assert!(text.contains("<polyline") && text.contains("k = 12.2"));
    }

    #[test]
    fn rdf_curves_are_offset_cut_and_labelled_so_each_can_be_read() {
        let dir = tempfile::tempdir().unwrap();
        let csv = dir.path().join("rdf.csv");
        // Two milestones, written out of order: a dense one with a contact peak of 40 and a
        // split second peak, a dilute one below the cut.
        std::fs::write(
            &csv,
            "milestone,r_over_d,g\n0.8,0.9,0\n0.8,1.0,40\n0.8,1.73,2.2\n0.8,2.0,1.9\n0.8,3.0,1.0\n0.1,1.0,3.0\n0.1,3.0,1.0\n",
        )
        .unwrap();
        let chart = rdf_chart(&csv, "run").unwrap();
        let labels: Vec<&str> = chart.series.iter().map(|s| s.label.as_str()).collect();
        assert_eq!(
            labels,
            ["φ = 0.1", "φ = 0.8"],
            "ascending φ from the bottom"
        );
        let means = |k: usize| {
            chart.series[k]
                .points
                .iter()
                .map(|p| p.mean)
                .collect::<Vec<_>>()
        };
        assert_eq!(means(0), vec![3.0, 1.0]);
        // Raised by one offset; the peak cut at RDF_CLIP; the second-peak values untouched.
        assert_eq!(
            means(1),
            vec![
                RDF_OFFSET,
                RDF_OFFSET + RDF_CLIP,
                RDF_OFFSET + 2.2,
                RDF_OFFSET + 1.9,
                RDF_OFFSET + 1.0
            ]
        );
        let notes: Vec<&str> = chart.notes.iter().map(|n| n.text.as_str()).collect();
        // Each curve's φ ends at the curve's right end, inside the plot.
        for n in chart.notes.iter().filter(|n| n.text.starts_with("φ")) {
            assert!(n.right_aligned && n.x == 3.0, "{n:?}");
        }
        assert!(
            notes.contains(&"φ = 0.8") && notes.contains(&"φ = 0.1"),
            "{notes:?}"
        );
        assert!(
            notes.contains(&"peak 40.0"),
            "the cut peak's value is written: {notes:?}"
        );
        assert!(
            !notes.iter().any(|n| n.starts_with("peak 3")),
            "no note for an uncut peak"
        );
        let [_, svg] = render(&chart, dir.path()).unwrap();
        let text = std::fs::read_to_string(svg).unwrap();
        assert!(text.contains("peak 40.0") && text.contains("cut at 4"));
    }

    #[test]
    fn a_chart_names_the_settings_its_points_share_and_the_lines_that_hide_each_other() {
        let t = table(
            "metrics",
            "model,restitution,friction,grow_every,seed,milestone,phi,q6_mean",
            &[
                "hertz,0.1,0.5,50,1,0.1,0.1,0.80",
                "hertz,0.1,0.5,50,2,0.1,0.1,0.82",
                "hertz,0.3,0.5,50,1,0.1,0.1,0.81",
                "hertz,0.3,0.5,50,2,0.1,0.1,0.81",
                "hertz,1,0.5,50,1,0.1,0.1,0.60",
                "hertz,1,0.5,50,2,0.1,0.1,0.62",
                "hertz,0.1,0.5,50,1,0.2,0.2,0.70",
                "hertz,0.1,0.5,50,2,0.2,0.2,0.70",
                "hertz,0.3,0.5,50,1,0.2,0.2,0.70",
                "hertz,0.3,0.5,50,2,0.2,0.2,0.7001",
                "hertz,1,0.5,50,1,0.2,0.2,0.50",
                "hertz,1,0.5,50,2,0.2,0.2,0.50",
            ],
        );
        let c = &metric_charts(
            &[t.clone()],
            "phi",
            &["q6_mean".into()],
            "restitution",
            "model",
        )
        .unwrap()[0];
        assert!(c.about.contains(&"μ = 0.5".to_string()), "{:?}", c.about);
        assert!(
            c.about.contains(&"growth every 50 steps".to_string()),
            "{:?}",
            c.about
        );
        assert!(
            c.about
                .contains(&"on top of each other: restitution = 0.1, 0.3".to_string()),
            "{:?}",
            c.about
        );
        assert_eq!(c.about.iter().filter(|a| a.contains("seeds")).count(), 1);
        // Lines by μ are labelled μ, and the single restitution is named instead.
        let mut by_mu = t.clone();
        for (k, row) in by_mu.rows.iter_mut().enumerate() {
            row[1] = "0.5".into();
            row[2] = if k % 4 < 2 { "0" } else { "0.5" }.into();
        }
        let c =
            &metric_charts(&[by_mu], "phi", &["q6_mean".into()], "friction", "model").unwrap()[0];
        let labels: Vec<&str> = c.series.iter().map(|s| s.label.as_str()).collect();
        assert_eq!(labels, ["μ = 0", "μ = 0.5"]);
        assert!(
            c.about.contains(&"restitution = 0.5".to_string()),
            "{:?}",
            c.about
        );
        // Lines that differ by more than a line's width are not named.
        let apart = table(
            "metrics",
            "model,restitution,seed,milestone,phi,q6_mean",
            &["hertz,0.1,1,0.1,0.1,0.8", "hertz,0.3,1,0.1,0.1,0.6"],
        );
        let c = &metric_charts(&[apart], "phi", &["q6_mean".into()], "restitution", "model")
            .unwrap()[0];
        assert!(
            !c.about.iter().any(|a| a.contains("on top")),
            "{:?}",
            c.about
        );
    }

    /// (y, font size, text) of each `<text>` of an SVG that plotters wrote.
    fn svg_texts(svg: &str) -> Vec<(f64, f64, String, String)> {
        svg.match_indices("<text ")
            .map(|(i, _)| {
                let tag = &svg[i..i + svg[i..].find('>').unwrap()];
                let attr = |name: &str| -> String {
                    let at = tag.find(&format!(" {name}=\"")).unwrap() + name.len() + 3;
                    tag[at..at + tag[at..].find('"').unwrap()].to_string()
                };
                let body_start = i + svg[i..].find('>').unwrap() + 1;
                let body = svg[body_start..body_start + svg[body_start..].find("</text>").unwrap()]
                    .trim()
                    .to_string();
                (
                    attr("y").parse().unwrap(),
                    attr("font-size").parse().unwrap(),
                    attr("text-anchor"),
                    body,
                )
            })
            .collect()
    }

    #[test]
    fn scatter_legends_show_dots_and_the_title_clears_the_top_tick() {
        let dir = tempfile::tempdir().unwrap();
        let point = |x: f64, mean: f64| Point {
            x,
            mean,
            sd: 0.0,
            n: 1,
        };
        let chart = Chart {
            stem: "scatter".into(),
            title: "Speed against accuracy: timestep (s)".into(),
            x_label: "s".into(),
            y_label: "error".into(),
            series: vec![Series {
                label: "peak g(r)".into(),
                points: vec![point(0.2, 13.0), point(0.4, 14.0), point(0.6, 1.0)],
                reference: false,
                curve: Vec::new(),
            }],
            connect: false,
            point_labels: Vec::new(),
            notes: Vec::new(),
            about: Vec::new(),
        };
        let [_, svg] = render(&chart, dir.path()).unwrap();
        let text = std::fs::read_to_string(svg).unwrap();
        assert_eq!(
            svg_title(&text).as_deref(),
            Some("Speed against accuracy: timestep (s)")
        );
        // No line in the legend column (x beyond the plot, 1400 - 360 px): a dot.
        let legend_lines = text
            .match_indices("<polyline")
            .filter(|&(i, _)| {
                let tag = text[i..].split('>').next().unwrap();
                let points = tag.split("points=\"").nth(1).unwrap();
                points
                    .split(',')
                    .next()
                    .unwrap()
                    .trim()
                    .parse::<f64>()
                    .unwrap()
                    >= 1040.0
            })
            .count();
        assert_eq!(legend_lines, 0);
        assert_eq!(
            text.matches("<circle").count(),
            4,
            "three points and the legend's dot"
        );
        // The title's lower edge lies above the top tick label's upper edge.
        let texts = svg_texts(&text);
        let title = texts.iter().find(|t| t.3 == chart.title).unwrap();
        let top_tick = texts
            .iter()
            .filter(|t| t.2 == "end")
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .unwrap();
        assert!(
            title.0 + title.1 < top_tick.0 - top_tick.1 / 2.0,
            "{title:?} {top_tick:?}"
        );
    }

    #[test]
    fn a_profile_is_charted_per_frame_against_the_slice_middles() {
        let dir = tempfile::tempdir().unwrap();
        let csv = dir.path().join("profile.csv");
        std::fs::write(
            &csv,
            format!(
                "{}\n0,radial z,0,0.5,0.2,1,1,,,\n0,radial z,0.5,1,0.6,2,1,,,\n1,radial z,0,0.5,0.3,1,1,,,\n",
                crate::results::PROFILE_CSV_HEADER
            ),
        )
        .unwrap();
        let c = profile_chart(&csv, "bed").unwrap();
        assert_eq!(c.series.len(), 2);
        let xs: Vec<f64> = c.series[0].points.iter().map(|p| p.x).collect();
        assert_eq!(xs, vec![0.25, 0.75]);
        assert_eq!(c.series[1].points[0].mean, 0.3);
        assert!(c.x_label.starts_with("distance from the z axis"));
    }

    #[test]
    fn g_of_xi_curves_are_charted_from_the_all_pairs_rows() {
        let dir = tempfile::tempdir().unwrap();
        let csv = dir.path().join("rdf_xi.csv");
        std::fs::write(
            &csv,
            "milestone,pair,xi_lo,xi_hi,xi_mid,pairs_ordered,ideal_pairs,g,n_xi\n\
             0.6,all,0.99,1.01,1.0,10,1,12,0\n0.6,all,1.49,1.51,1.5,1,1,1.0,0\n\
             0.6,0-1,0.99,1.01,1.0,10,1,30,0\n",
        )
        .unwrap();
        let c = xi_chart(&csv, "run").unwrap();
        assert_eq!(c.series.len(), 1);
        let means: Vec<f64> = c.series[0].points.iter().map(|p| p.mean).collect();
        assert_eq!(
            means,
            vec![RDF_CLIP, 1.0],
            "the class pair's rows are left out"
        );
        assert!(c.x_label.starts_with("ξ") && c.title.starts_with("g(ξ)"));
        assert!(c.notes.iter().any(|n| n.text == "peak 12.0"));
    }
}
