//! The speed–accuracy trade, measured: for each knob that buys speed, the cost (wall time) and
//! the error of what users report — peak g(r), CN, mean Q6, Z, mean overlap, averaged over the
//! milestones — against the most accurate setting, beside the seed-to-seed spread of that
//! setting, so that an error below the noise shows as such.
//!
//! Simulator knobs (timestep at fixed physical growth time, growth interval, Verlet skin) run
//! the scene for several seeds each; their cost is the simulation time per run (run.json).
//! Analyser knobs (bin width, r_max, neighbour rule) re-analyse the snapshots of the scene's
//! own reference runs; their cost is the analysis time per snapshot. The frames knob averages
//! 1–8 frames of the relaxed final packing; its cost is the analysis time of those frames.

use super::Sweep;
use crate::analysis::frame::FrameAnalysis;
use crate::analysis::rdf::Bins;
use crate::analysis::settings::AnalysisSettings;
use crate::analysis::steinhardt::NeighbourRule;
use crate::analysis::Length;
use crate::io::atomic::write_text;
use crate::io::{DumpReader, ReadOptions};
use crate::neighbours::Precision;
use crate::plot::{render, Chart, Point, Series};
use crate::results::schema::{metric, Metric};
use crate::setting::Setting;
use crate::sim::output::snapshot_stem;
use crate::sim::{GrowthSchedule, Scene};
use anyhow::{bail, Context, Result};
use std::path::Path;
use std::time::Instant;

/// The reported quantities.
pub const METRICS: [Metric; 5] = [
    metric::PEAK_G,
    metric::CN_FIRST_MIN,
    metric::Q_MEAN.of_order(6),
    metric::Z_MEAN,
    metric::MEAN_OVERLAP_OVER_D,
];

#[derive(Clone, Debug)]
pub struct TradeoffRow {
    pub knob: String,
    pub setting: String,
    pub is_reference: bool,
    /// Seconds per run (simulator knobs) or per snapshot (analyser knobs).
    pub seconds: f64,
    /// Mean over milestones of |seed-mean(setting) − seed-mean(reference)|, per metric.
    pub error: [f64; 5],
    /// Mean over milestones of the seed-to-seed standard deviation of this setting.
    pub spread: [f64; 5],
}

/// Per milestone, per metric: (mean, sd) over seeds.
type Summary = Vec<[(f64, f64); 5]>;

fn summarise(values: &[Vec<[f64; 5]>]) -> Summary {
    // values[seed][milestone][metric]
    let milestones = values.first().map(|v| v.len()).unwrap_or(0);
    (0..milestones)
        .map(|m| {
            let mut out = [(0.0, 0.0); 5];
            for (k, o) in out.iter_mut().enumerate() {
                let xs: Vec<f64> = values
                    .iter()
                    .map(|s| s[m][k])
                    .filter(|x| x.is_finite())
                    .collect();
                let n = xs.len().max(1) as f64;
                let mean = xs.iter().sum::<f64>() / n;
                let sd = if xs.len() > 1 {
                    (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
                } else {
                    0.0
                };
                *o = (mean, sd);
            }
            out
        })
        .collect()
}

fn compare(s: &Summary, reference: &Summary) -> ([f64; 5], [f64; 5]) {
    let mut err = [0.0; 5];
    let mut spread = [0.0; 5];
    let n = s.len().min(reference.len()).max(1) as f64;
    for (a, r) in s.iter().zip(reference) {
        for k in 0..5 {
            err[k] += (a[k].0 - r[k].0).abs() / n;
            spread[k] += a[k].1 / n;
        }
    }
    (err, spread)
}

/// The row of one setting; the first setting of each knob becomes that knob's reference.
fn row(
    reference: &mut Option<(String, Summary)>,
    knob: &str,
    setting: &str,
    seconds: f64,
    summary: Summary,
) -> TradeoffRow {
    let is_reference = reference.as_ref().is_none_or(|r| r.0 != knob);
    if is_reference {
        *reference = Some((knob.to_string(), summary.clone()));
    }
    let (error, spread) = compare(&summary, &reference.as_ref().expect("set just above").1);
    TradeoffRow {
        knob: knob.to_string(),
        setting: setting.to_string(),
        is_reference,
        seconds,
        error,
        spread,
    }
}

fn metrics_of(a: &FrameAnalysis) -> [f64; 5] {
    METRICS.map(|m| m.column().number(a))
}

/// Runs one simulator setting (all seeds) and returns [seed][milestone][metric] and the mean
/// simulation seconds per run.
fn simulate(
    scene: &Scene,
    seeds: u64,
    analysis: &AnalysisSettings,
    dir: &Path,
) -> Result<(Vec<Vec<[f64; 5]>>, f64)> {
    let sweep = Sweep {
        base: scene.clone(),
        models: vec![scene.contact.model],
        restitutions: vec![scene.material.restitution],
        frictions: Vec::new(),
        grow_every: vec![scene.growth.grow_every],
        seeds,
        analysis: analysis.clone(),
        engine: super::StudyEngine::Builtin,
    };
    let result = sweep.execute(dir, &|_, _| {})?;
    if let Some(e) = result.errors.first() {
        anyhow::bail!("{e}");
    }
    let mut per_seed: Vec<Vec<[f64; 5]>> = Vec::new();
    let mut seconds = 0.0;
    for p in &result.points {
        let columns = METRICS.map(|m| result.values(p.seed, &m.name()));
        let milestones = columns[0].len();
        per_seed.push(
            (0..milestones)
                .map(|k| std::array::from_fn(|m| columns[m][k]))
                .collect(),
        );
        let run: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(
            dir.join("runs").join(p.name()).join("run.json"),
        )?)?;
        seconds += run["report"]["wall_s"].as_f64().unwrap_or(f64::NAN);
    }
    Ok((per_seed, seconds / result.points.len().max(1) as f64))
}

/// The snapshots `stems` of every seed's run of `scene` under `dir` (as `Sweep` lays them out):
/// [seed][stem].
fn read_snapshots(
    scene: &Scene,
    seeds: u64,
    dir: &Path,
    stems: &[String],
) -> Result<Vec<Vec<crate::frame::Frame>>> {
    (0..seeds)
        .map(|k| {
            let mut s = scene.clone();
            s.seed = scene.seed + k;
            let run = super::RunPoint {
                model: scene.contact.model,
                restitution: scene.material.restitution,
                friction: scene.contact.friction_in_effect(),
                grow_every: scene.growth.grow_every,
                seed: s.seed,
                scene: s,
            };
            stems
                .iter()
                .map(|stem| {
                    let path = dir
                        .join("runs")
                        .join(run.name())
                        .join(format!("{stem}.dump"));
                    let mut r = DumpReader::open(&path, ReadOptions::default())?;
                    r.next_frame()?
                        .with_context(|| format!("{}: no frame", path.display()))
                })
                .collect()
        })
        .collect()
}

pub struct TradeoffOptions {
    pub seeds: u64,
    pub analysis: AnalysisSettings,
    /// Sizes of the dense random packings [`measure_centres`] runs on (none: it is not run).
    pub centres_sizes: Vec<usize>,
}

/// The whole tradeoff, as `granpack tradeoff` and Python's `granpack.tradeoff` run it: the
/// settings checked before the first run, then [`measure`] and, with sizes, [`measure_centres`].
pub fn conduct(base: &Scene, opts: &TradeoffOptions, dir: &Path, log: &dyn Fn(&str)) -> Result<()> {
    if let Some(why) = base.takes_no_snapshot() {
        bail!("{why}: the tradeoff compares the metrics at the milestones");
    }
    if opts.centres_sizes.iter().any(|&n| n < 1000) {
        bail!(
            "{}: each size must be at least 1000 spheres",
            Setting::CentresSizes
        );
    }
    if opts.seeds == 0 {
        bail!("{} must be at least 1", Setting::Seeds);
    }
    let _lock = crate::io::atomic::prepare_output_dir(dir)?;
    measure(base, opts, dir, log)?;
    if !opts.centres_sizes.is_empty() {
        measure_centres(&opts.centres_sizes, opts.seeds, &opts.analysis, dir, log)?;
    }
    Ok(())
}

/// Measures every knob and writes tradeoff.csv, tradeoff.md and one chart per knob into `dir`.
pub fn measure(
    base: &Scene,
    opts: &TradeoffOptions,
    dir: &Path,
    log: &dyn Fn(&str),
) -> Result<Vec<TradeoffRow>> {
    if let Some(why) = base.takes_no_snapshot() {
        bail!("{why}: the tradeoff compares the metrics at the milestones");
    }
    let mut rows = Vec::new();
    let g = &base.growth;
    // Simulator: (knob, label, scene); the first of each knob is the most accurate.
    let mut sim_knobs: Vec<(&str, String, Scene)> = Vec::new();
    for factor in [0.5, 1.0, 2.0] {
        // Same physical growth time: steps and growth interval scale with 1/dt.
        let mut s = base.clone();
        s.growth.timestep_s = g.timestep_s * factor;
        s.growth.grow_steps = (g.grow_steps as f64 / factor).round() as u64;
        s.growth.grow_every = ((g.grow_every as f64 / factor).round() as u64).max(1);
        sim_knobs.push(("timestep_s", format!("{:e}", s.growth.timestep_s), s));
    }
    for every in [10u64, 25, 50, 100] {
        if g.grow_steps % every == 0 {
            let mut s = base.clone();
            s.growth.grow_every = every;
            sim_knobs.push(("grow_every", every.to_string(), s));
        }
    }
    for skin in [0.05, 0.1, 0.2, 0.4] {
        let mut s = base.clone();
        s.neighbours.skin_diameters = skin;
        sim_knobs.push(("skin_diameters", skin.to_string(), s));
    }
    let mut reference: Option<(String, Summary)> = None;
    let mut baseline_dir = None;
    for (knob, label, scene) in &sim_knobs {
        let problems = scene.problems();
        if !problems.is_empty() {
            log(&format!(
                "skipping {knob} = {label}: {}",
                problems.join("; ")
            ));
            continue;
        }
        let run_dir = dir.join("runs").join(format!("{knob}_{label}"));
        let (values, seconds) = simulate(scene, opts.seeds, &opts.analysis, &run_dir)?;
        if *scene == *base {
            baseline_dir = Some(run_dir.clone());
        }
        log(&format!("{knob} = {label}: {seconds:.3} s per run"));
        rows.push(row(
            &mut reference,
            knob,
            label,
            seconds,
            summarise(&values),
        ));
    }
    // Analyser knobs, on the snapshots of the base scene's runs.
    let base_dir = baseline_dir.context("the base scene itself must be among the settings")?;
    let schedule = GrowthSchedule::new(base);
    let stems: Vec<String> = schedule
        .milestones
        .iter()
        .map(|m| snapshot_stem(m.target))
        .collect();
    let frames = read_snapshots(base, opts.seeds, &base_dir, &stems)?;
    let mut ana_knobs: Vec<(String, String, AnalysisSettings)> = Vec::new();
    for dr in [0.0025, 0.005, 0.01, 0.02, 0.05] {
        let mut a = opts.analysis.clone();
        a.rdf.bins = Bins::Width(Length::Diameters(dr));
        ana_knobs.push((metric::RDF_DR_OVER_D.name(), dr.to_string(), a));
    }
    for r_max in [5.0, 3.0, 2.0, 1.5] {
        let mut a = opts.analysis.clone();
        a.rdf.r_max = Length::Diameters(r_max);
        ana_knobs.push((metric::RDF_R_MAX_OVER_D.name(), r_max.to_string(), a));
    }
    for (label, rule) in [
        ("cutoff:1.2d", NeighbourRule::Cutoff(Length::Diameters(1.2))),
        ("knn:12", NeighbourRule::Nearest(12)),
        ("first-min", NeighbourRule::FirstMin),
        ("contacts", NeighbourRule::Contacts),
    ] {
        let mut a = opts.analysis.clone();
        a.steinhardt.rule = rule;
        ana_knobs.push((metric::Q_NEIGHBOURS.name(), label.to_string(), a));
    }
    let mut reference: Option<(String, Summary)> = None;
    for (knob, label, settings) in &ana_knobs {
        let start = Instant::now();
        let mut values = Vec::new();
        for seed_frames in &frames {
            let mut v = Vec::new();
            for f in seed_frames {
                let a = FrameAnalysis::compute(f, settings)
                    .map_err(|e| anyhow::anyhow!("{knob} = {label}: {e}"))?;
                v.push(metrics_of(&a));
            }
            values.push(v);
        }
        let seconds = start.elapsed().as_secs_f64()
            / (frames.len() * schedule.milestones.len()).max(1) as f64;
        rows.push(row(
            &mut reference,
            knob,
            label,
            seconds,
            summarise(&values),
        ));
    }
    // Frames: g(r) summed and the other metrics averaged over the first K of 8 frames of the
    // relaxed final packing (2000 steps at the final radius, a frame every 250), K = 8 the
    // reference.
    let mut scene = base.clone();
    scene.growth.relax_steps = 2000;
    scene.output.relax_snapshot_every = 250;
    let frames_dir = dir.join("runs").join("frames");
    simulate(&scene, opts.seeds, &opts.analysis, &frames_dir)?;
    let stems: Vec<String> = (1..=super::relaxation_frames(&scene))
        .map(|i| format!("relaxed_{i}"))
        .collect();
    let relaxed = read_snapshots(&scene, opts.seeds, &frames_dir, &stems)?;
    let mut reference = None;
    for count in [8usize, 4, 2, 1] {
        let start = Instant::now();
        let mut values = Vec::new();
        for seed_frames in &relaxed {
            let analyses = seed_frames[..count.min(seed_frames.len())]
                .iter()
                .map(|f| {
                    FrameAnalysis::compute(f, &opts.analysis)
                        .map_err(|e| anyhow::anyhow!("frames: {e}"))
                })
                .collect::<Result<Vec<_>>>()?;
            let mut rdf = analyses[0].rdf.clone();
            for a in &analyses[1..] {
                rdf.add(&a.rdf).map_err(|e| anyhow::anyhow!(e))?;
            }
            let m = rdf.metrics();
            let mut v = [m.peak_g, m.cn_first_min, 0.0, 0.0, 0.0];
            for a in &analyses {
                let one = metrics_of(a);
                for k in 2..5 {
                    v[k] += one[k] / analyses.len() as f64;
                }
            }
            values.push(vec![v]);
        }
        let seconds = start.elapsed().as_secs_f64() / relaxed.len().max(1) as f64;
        rows.push(row(
            &mut reference,
            "frames",
            &count.to_string(),
            seconds,
            summarise(&values),
        ));
    }
    write_outputs(&rows, base, opts, dir)?;
    Ok(rows)
}

fn write_outputs(
    rows: &[TradeoffRow],
    base: &Scene,
    opts: &TradeoffOptions,
    dir: &Path,
) -> Result<()> {
    write_csv(
        &dir.join("tradeoff.csv"),
        ["knob", "setting", "reference", "seconds"],
        ("error", "seed_sd", &METRICS),
        &[],
        rows.iter().map(|r| {
            let head = [
                r.knob.clone(),
                r.setting.clone(),
                r.is_reference.to_string(),
                format!("{:.6}", r.seconds),
            ];
            let values = r.error.iter().chain(&r.spread).map(|e| format!("{e:.6}"));
            head.into_iter().chain(values).collect()
        }),
    )?;
    let mut md = format!(
        "Scene: {} spheres, {}, e = {}, {} seeds; errors are |mean over seeds − reference| averaged over the milestones (seed sd in brackets); time is per run (simulator) or per snapshot (analyser).\n\n",
        base.particles.count, base.contact.model, base.material.restitution, opts.seeds
    );
    md.push_str("| knob | setting | time s | peak g(r) | CN | mean Q6 | Z | mean δ/d |\n|---|---|---|---|---|---|---|---|\n");
    let num = three_digits;
    for r in rows {
        let cells: Vec<String> = (0..5)
            .map(|k| {
                if r.is_reference {
                    format!("reference ({})", num(r.spread[k]))
                } else {
                    format!("{} ({})", num(r.error[k]), num(r.spread[k]))
                }
            })
            .collect();
        md.push_str(&format!(
            "| {} | {} | {:.4} | {} |\n",
            r.knob,
            r.setting,
            r.seconds,
            cells.join(" | ")
        ));
    }
    write_text(&dir.join("tradeoff.md"), &md)?;
    // Error against time, one chart per knob, relative to the reference's spread so that the
    // five metrics share an axis: below 1 means below the seed-to-seed noise.
    let mut knobs: Vec<&str> = rows.iter().map(|r| r.knob.as_str()).collect();
    knobs.dedup();
    for knob in knobs {
        let group: Vec<&TradeoffRow> = rows.iter().filter(|r| r.knob == knob).collect();
        let reference = group
            .iter()
            .find(|r| r.is_reference)
            .expect("each knob has a reference");
        let series = METRICS
            .iter()
            .enumerate()
            .map(|(k, m)| {
                let mut points: Vec<Point> = group
                    .iter()
                    .map(|r| Point {
                        x: r.seconds,
                        mean: r.error[k] / reference.spread[k].max(1e-12),
                        sd: 0.0,
                        n: 1,
                    })
                    .collect();
                points.sort_by(|a, b| a.x.total_cmp(&b.x));
                Series {
                    reference: false,
                    curve: Vec::new(),
                    label: m.name(),
                    points,
                }
            })
            .collect();
        let chart = Chart {
            stem: format!("tradeoff_{knob}"),
            title: format!("Speed against accuracy: {}", knob_title(knob)),
            x_label: match knob {
                k if k.starts_with("rdf") || k.starts_with('q') => {
                    "analysis time per snapshot, s".into()
                }
                "frames" => "analysis time of the frames, s".into(),
                _ => "simulation time per run, s".into(),
            },
            y_label: "error / seed-to-seed sd of the reference".into(),
            series,
            connect: false,
            point_labels: {
                let mut g: Vec<&&TradeoffRow> = group.iter().collect();
                g.sort_by(|a, b| a.seconds.total_cmp(&b.seconds));
                g.iter().map(|r| format!(" {}", r.setting)).collect()
            },
            notes: Vec::new(),
            about: vec![
                format!("N = {} particles", base.particles.count),
                format!("errors over {} seeds", opts.seeds),
            ],
        };
        render(&chart, &dir.join("charts"))?;
    }
    Ok(())
}

/// A knob as a chart's title names it (the table keeps the key it is set by).
fn knob_title(knob: &str) -> &str {
    let is = |m: Metric| knob == m.name();
    match knob {
        "timestep_s" => "timestep (s)",
        "grow_every" => "growth interval (steps)",
        "skin_diameters" => "Verlet skin (diameters)",
        "frames" => "frames averaged",
        _ if is(metric::RDF_DR_OVER_D) => "g(r) bin width (d)",
        _ if is(metric::RDF_R_MAX_OVER_D) => "g(r) range r_max (d)",
        _ if is(metric::Q_NEIGHBOURS) => "bond-order neighbour rule",
        other => other,
    }
}

/// The metrics of the subsampled-centres rows: what `--centres` states an error for.
pub const CENTRES_METRICS: [Metric; 4] = [
    metric::PEAK_G,
    metric::CN_FIRST_MIN,
    metric::Z_MEAN,
    metric::Q_MEAN.of_order(6),
];

/// The shares of the subsampled-centres rows (after the exact reference).
pub const CENTRES_SHARES: [f64; 4] = [0.3, 0.1, 0.03, 0.01];

/// One row of the subsampled-centres trade: a share of centres (or `--fast`) on a packing of
/// `particles` spheres, against the exact analysis of the same packing.
#[derive(Clone, Debug)]
pub struct CentresRow {
    pub particles: usize,
    pub setting: String,
    /// Median analysis seconds per frame over the seeds (the frame in memory; no reading).
    pub seconds: f64,
    /// Per metric: mean over seeds of |estimate − exact|.
    pub error: [f64; 4],
    /// Per metric: mean over seeds of the stated standard error.
    pub stated: [f64; 4],
    /// Mean over seeds of the share of centres used.
    pub fraction: f64,
    /// With an f32 sweep: what rounding did to g(r)'s pairs.
    pub rounding: Option<crate::neighbours::RoundingTally>,
    /// Pairs g(r) counted (to put the rounding in proportion).
    pub pairs: u64,
}

fn stated_errors(a: &FrameAnalysis) -> [f64; 4] {
    let e = a.rdf.errors();
    let s = a.sample.as_ref();
    let q6 = s.and_then(|s| s.q_mean_se.iter().find(|(l, _)| *l == 6).and_then(|x| x.1));
    [
        e.as_ref().map_or(0.0, |e| e.peak_g),
        e.map_or(0.0, |e| e.cn_first_min),
        s.map_or(0.0, |s| s.z_mean_se),
        q6.unwrap_or(0.0),
    ]
}

/// Measures `--centres` (each of [`CENTRES_SHARES`], `seeds` centre seeds) and `--fast 0.05`
/// against the exact analysis on dense random packings of each size (φ 0.58, the packing of
/// `scripts/bench_large.sh`), and writes `tradeoff_centres.csv` and `tradeoff_centres.md`.
pub fn measure_centres(
    sizes: &[usize],
    seeds: u64,
    analysis: &AnalysisSettings,
    dir: &Path,
    log: &dyn Fn(&str),
) -> Result<Vec<CentresRow>> {
    use crate::analysis::rdf::{CentreSample, SampleSize};
    let mut base = analysis.clone();
    base.rdf.centres = None;
    if !base.steinhardt.ls.contains(&6) {
        base.steinhardt.ls.push(6);
    }
    let values = |a: &FrameAnalysis| CENTRES_METRICS.map(|m| m.column().number(a));
    let mut rows = Vec::new();
    for &n in sizes {
        log(&format!(
            "centres: generating a dense random packing of {n} spheres"
        ));
        let frame = crate::synth::dense_random_packing(n, 0.58, 1, 200);
        let timed = |s: &AnalysisSettings| -> Result<(FrameAnalysis, f64)> {
            let start = Instant::now();
            let a = FrameAnalysis::compute(&frame, s).map_err(|e| anyhow::anyhow!("{e}"))?;
            Ok((a, start.elapsed().as_secs_f64()))
        };
        // A deterministic setting, `seeds` times: its last result and median seconds.
        let repeated = |s: &AnalysisSettings| -> Result<(FrameAnalysis, f64)> {
            let mut times = Vec::new();
            let mut last = None;
            for _ in 0..seeds.max(1) {
                let (a, t) = timed(s)?;
                times.push(t);
                last = Some(a);
            }
            Ok((last.expect("at least one run"), median(&mut times)))
        };
        // One untimed run first: the first analysis in a process also pays for its page
        // faults and thread start-up, which would flatter every later setting.
        timed(&base)?;
        let (exact, exact_seconds) = repeated(&base)?;
        let truth = values(&exact);
        rows.push(CentresRow {
            particles: n,
            setting: "exact".into(),
            seconds: exact_seconds,
            error: [0.0; 4],
            stated: [0.0; 4],
            fraction: 1.0,
            rounding: None,
            pairs: exact.rdf.counts.iter().sum(),
        });
        let settings: Vec<(String, SampleSize)> = CENTRES_SHARES
            .iter()
            .map(|&f| (format!("--centres {f}"), SampleSize::Fraction(f)))
            .chain([("--fast 0.05".to_string(), SampleSize::ErrorBelow(0.05))])
            .collect();
        for (label, size) in settings {
            let (mut times, mut error, mut stated, mut fraction) =
                (Vec::new(), [0.0; 4], [0.0; 4], 0.0);
            for seed in 0..seeds.max(1) {
                let mut s = base.clone();
                s.rdf.centres = Some(CentreSample { size, seed });
                let (a, t) = timed(&s)?;
                times.push(t);
                let (v, se) = (values(&a), stated_errors(&a));
                for k in 0..4 {
                    error[k] += (v[k] - truth[k]).abs() / seeds.max(1) as f64;
                    stated[k] += se[k] / seeds.max(1) as f64;
                }
                fraction += a.rdf.errors().map_or(1.0, |e| e.fraction) / seeds.max(1) as f64;
            }
            let seconds = median(&mut times);
            log(&format!(
                "centres: N = {n}, {label}: {seconds:.3} s per frame"
            ));
            rows.push(CentresRow {
                particles: n,
                setting: label,
                seconds,
                error,
                stated,
                fraction,
                rounding: None,
                pairs: 0,
            });
        }
        // The f32 sweep: exact centres, so no stated error; the same packing each time.
        for precision in [Precision::F32, Precision::F32Exact] {
            let mut s = base.clone();
            s.rdf.precision = precision;
            let (a, seconds) = repeated(&s)?;
            let v = values(&a);
            let label = format!("--sweep-precision {}", precision.name());
            log(&format!(
                "centres: N = {n}, {label}: {seconds:.3} s per frame"
            ));
            rows.push(CentresRow {
                particles: n,
                setting: label,
                seconds,
                error: [0, 1, 2, 3].map(|k| (v[k] - truth[k]).abs()),
                stated: [0.0; 4],
                fraction: 1.0,
                rounding: a.rdf.rounding.map(|r| r.tally),
                pairs: a.rdf.counts.iter().sum(),
            });
        }
    }
    write_centres(&rows, seeds, dir)?;
    Ok(rows)
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Three significant digits whatever the scale (mean δ/d errors are ~1e-4).
fn three_digits(x: f64) -> String {
    if x == 0.0 {
        "0".to_string()
    } else if x.abs() >= 0.01 {
        format!("{x:.3}")
    } else {
        format!("{x:.2e}")
    }
}

/// A CSV table: the leading columns, then `error_<m>` and `<second>_<m>` for each metric m.
fn write_csv(
    path: &Path,
    leading: [&str; 4],
    (first, second, metrics): (&str, &str, &[Metric]),
    trailing: &[&str],
    rows: impl Iterator<Item = Vec<String>>,
) -> Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let head: Vec<String> = leading
        .iter()
        .map(|c| c.to_string())
        .chain(metrics.iter().map(|m| format!("{first}_{}", m.name())))
        .chain(metrics.iter().map(|m| format!("{second}_{}", m.name())))
        .chain(trailing.iter().map(|c| c.to_string()))
        .collect();
    w.write_record(&head)?;
    for rec in rows {
        w.write_record(&rec)?;
    }
    write_text(path, &String::from_utf8(w.into_inner()?)?)?;
    Ok(())
}

fn write_centres(rows: &[CentresRow], seeds: u64, dir: &Path) -> Result<()> {
    write_csv(
        &dir.join("tradeoff_centres.csv"),
        ["particles", "setting", "fraction", "seconds"],
        ("error", "stated_se", &CENTRES_METRICS),
        &["f32_edge_pairs", "f32_changed_pairs"],
        rows.iter().map(|r| {
            let head = [
                r.particles.to_string(),
                r.setting.clone(),
                format!("{:.6}", r.fraction),
                format!("{:.6}", r.seconds),
            ];
            let values = r.error.iter().chain(&r.stated).map(|e| format!("{e:.6e}"));
            let rounding = r.rounding.map_or([String::new(), String::new()], |t| {
                [t.edge.to_string(), t.changed.to_string()]
            });
            head.into_iter().chain(values).chain(rounding).collect()
        }),
    )?;
    let mut md = format!(
        "Dense random packings (φ 0.58); each setting over {seeds} centre seeds: time = median analysis seconds per frame (in memory), speed-up against exact, error = mean |estimate − exact| (mean stated standard error in brackets).\n\n| N | setting | share | time s | speed-up | peak g(r) | CN | Z | mean Q6 |\n|---|---|---|---|---|---|---|---|---|\n"
    );
    let num = three_digits;
    for r in rows {
        let exact = rows
            .iter()
            .find(|e| e.particles == r.particles && e.setting == "exact")
            .map_or(f64::NAN, |e| e.seconds);
        let cells: Vec<String> = (0..4)
            .map(|k| {
                if r.setting == "exact" {
                    "reference".to_string()
                } else if r.rounding.is_some() {
                    num(r.error[k])
                } else {
                    format!("{} ({})", num(r.error[k]), num(r.stated[k]))
                }
            })
            .collect();
        md.push_str(&format!(
            "| {} | {} | {:.3} | {:.3} | {:.1}× | {} |\n",
            r.particles,
            r.setting,
            r.fraction,
            r.seconds,
            exact / r.seconds,
            cells.join(" | ")
        ));
    }
    let f32_rows: Vec<&CentresRow> = rows.iter().filter(|r| r.rounding.is_some()).collect();
    if !f32_rows.is_empty() {
        md.push_str("\nf32 sweeps (every centre; bonds in f64): pairs within f32 rounding of a bin edge, and of those the pairs whose bin differs from f64 (f32-exact re-bins them; f32 keeps them where f32 puts them).\n\n| N | setting | edge pairs | share of pairs | changed pairs |\n|---|---|---|---|---|\n");
        for r in f32_rows {
            let t = r.rounding.expect("filtered");
            let changed = if r.setting.ends_with("f32-exact") {
                t.changed.to_string()
            } else {
                "(not computed)".to_string()
            };
            md.push_str(&format!(
                "| {} | {} | {} | {:.2e} | {} |\n",
                r.particles,
                r.setting,
                t.edge,
                t.edge as f64 / r.pairs.max(1) as f64,
                changed
            ));
        }
    }
    write_text(&dir.join("tradeoff_centres.md"), &md)
}
