use super::analyse::AnalysisOptions;
use super::generate::SceneArgs;
use crate::spelling::{say, spelled};
use anyhow::{bail, Context, Result};
use clap::Args;
use granpack::plot::{metric_charts, render, Table};
use granpack::results::schema::Metric;
use granpack::sim::ContactModel;
use granpack::study::conduct::{StudyPlan, DEFAULT_SEEDS, DEFAULT_Y};
use granpack::study::{StudyEngine, Sweep};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};

#[derive(Args, Debug)]
pub struct RunArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Contact models to sweep (comma separated): hertz, hertz+sjkr, hertz+sjkr2 [default:
    /// hertz,hertz+sjkr for a growth scene; a pour scene's own model].
    #[arg(long, value_delimiter = ',')]
    model: Vec<String>,
    /// Coefficients of restitution to sweep (comma separated, each in [0, 1]) [default:
    /// 0.1,0.3,0.5,0.7,1 for a growth scene; a pour scene's own restitution].
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    restitution: Vec<f64>,
    /// Friction coefficients μ to sweep (comma separated, each ≥ 0; 0 = frictionless,
    /// > 0 = `tangential history`). Without it every run keeps the scene's friction (none by
    /// default). With several values the charts draw one line per μ instead of per restitution.
    #[arg(
        long,
        value_delimiter = ',',
        value_name = "MU",
        allow_hyphen_values = true
    )]
    friction: Vec<f64>,
    /// Growth intervals (steps between growth events) to sweep, comma separated [default: 50;
    /// not for a pour scene, which does not grow].
    #[arg(long = "grow-every", value_delimiter = ',', allow_hyphen_values = true)]
    grow_every: Vec<u64>,
    /// Seeds per point (seed, seed + 1, …); charts show mean ± standard deviation.
    #[arg(long, default_value_t = DEFAULT_SEEDS)]
    seeds: u64,
    /// Output folder: metrics.csv, runs/<run>/ (snapshots, rdf.csv, metrics.csv), charts/.
    #[arg(long, short, value_name = "DIR", default_value = "granpack-run")]
    out: PathBuf,
    /// Run whose g(r) curves are charted (folder name under runs/; default: the first).
    #[arg(long, value_name = "RUN")]
    rdf_run: Option<String>,
    #[command(flatten)]
    analysis: AnalysisOptions,
    /// Engine that grows the packings: `granpack` (built in) or `lammps` (each run exported,
    /// run by --lammps under --launcher in its folder, its milestone dumps analysed here).
    #[arg(long, value_name = "ENGINE", default_value = "granpack")]
    engine: String,
    /// The LAMMPS command, with any arguments (split at spaces), e.g. `lmp` or `lmp -sf omp`.
    #[arg(long, value_name = "CMD", default_value = "lmp")]
    lammps: String,
    /// What runs the LAMMPS command, e.g. `mpirun -np 4` or `srun` (split at spaces).
    #[arg(long, value_name = "CMD", default_value = "")]
    launcher: String,
    /// No progress lines.
    #[arg(long, short)]
    quiet: bool,
}

pub fn parse_model(s: &str) -> Result<ContactModel> {
    s.parse().map_err(anyhow::Error::msg)
}

/// `--y`'s default: the study's default charts.
pub fn default_y() -> Vec<String> {
    DEFAULT_Y.map(Metric::name).to_vec()
}

impl RunArgs {
    /// The flags as the library's sweep and plan.
    fn study(&self) -> Result<(Sweep, StudyPlan)> {
        let sweep = Sweep {
            base: self.scene.load()?,
            models: self
                .model
                .iter()
                .map(|m| parse_model(m))
                .collect::<Result<_>>()?,
            restitutions: self.restitution.clone(),
            frictions: self.friction.clone(),
            grow_every: self.grow_every.clone(),
            seeds: self.seeds,
            analysis: self.analysis.settings()?,
            engine: StudyEngine::parse(&self.engine, &self.lammps, &self.launcher)?,
        };
        let plan = StudyPlan {
            out: self.out.clone(),
            rdf_run: self.rdf_run.clone(),
        };
        Ok((sweep, plan))
    }
}

pub fn run(a: RunArgs) -> Result<ExitCode> {
    let (sweep, plan) = a.study()?;
    let study = granpack::study::conduct::check(&sweep, &plan)?;
    if let (true, None, Some(region)) = (
        sweep.base.is_pour() && !a.quiet,
        &sweep.analysis.region,
        &sweep.effective_analysis().region,
    ) {
        say!("pour scene: each settled bed is analysed in the region {region} (the filled part from the floor to the free surface less 2 d; give --region to choose another)");
    }
    let total = study.runs.len();
    let done = AtomicUsize::new(0);
    let quiet = a.quiet;
    let started = std::time::Instant::now();
    let outcome = study.conduct(&|p, skipped| {
        let k = done.fetch_add(1, Ordering::SeqCst) + 1;
        if !quiet {
            say!(
                "[{k}/{total}] {} {} ({:.1} s)",
                p.name(),
                if skipped {
                    "already complete, skipped"
                } else {
                    "done"
                },
                started.elapsed().as_secs_f64()
            );
        }
    })?;
    let result = &outcome.sweep;
    if !quiet {
        say!(
            "{} ({} skipped as complete), {} rows in {}, {} charts in {}, report {} ({:.1} s)",
            granpack::numbers::count(result.runs, "run"),
            result.skipped,
            result.rows.len(),
            a.out.join("metrics.csv").display(),
            outcome.charts.len(),
            a.out.join("charts").display(),
            outcome.report.path.display(),
            started.elapsed().as_secs_f64()
        );
    }
    if !result.errors.is_empty() {
        for e in &result.errors {
            say!("error: {e}");
        }
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

#[derive(Args, Debug)]
pub struct PlotArgs {
    /// metrics.csv files (from `granpack run` or `granpack analyse --out`), overlaid.
    #[arg(required = true, value_name = "FILE")]
    files: Vec<PathBuf>,
    /// Column on the x axis.
    #[arg(long, default_value = "phi")]
    x: String,
    /// Columns to chart, one chart each (per facet), comma separated.
    #[arg(long, value_delimiter = ',', default_values_t = default_y())]
    y: Vec<String>,
    /// Column whose values are the lines of a chart (a file without it is one line); default
    /// `restitution`. A column given here must be in one of the files.
    #[arg(long, value_name = "COLUMN")]
    by: Option<String>,
    /// Column whose values get a chart each; default `model`. A column given here must be in
    /// one of the files.
    #[arg(long, value_name = "COLUMN")]
    facet: Option<String>,
    /// Folder for the PNG and SVG files.
    #[arg(long, short, value_name = "DIR", default_value = "charts")]
    out: PathBuf,
}

pub fn plot(a: PlotArgs) -> Result<ExitCode> {
    let tables = a
        .files
        .iter()
        .map(|f| Table::read(f))
        .collect::<Result<Vec<_>>>()?;
    // The defaults suit a study's table and are skipped where a file lacks them; a column
    // asked for by name must exist, or every run would be pooled into one line unawares.
    for (flag, given) in [("--by", &a.by), ("--facet", &a.facet)] {
        if let Some(c) = given {
            if !tables.iter().any(|t| t.column(c).is_some()) {
                bail!(
                    "{flag} {c}: no file has a column `{c}`; the columns of {} are {}",
                    a.files[0].display(),
                    tables[0].header.join(", ")
                );
            }
        }
    }
    let by = a.by.as_deref().unwrap_or("restitution");
    let facet = a.facet.as_deref().unwrap_or("model");
    let charts = metric_charts(&tables, &a.x, &a.y, by, facet)?;
    let _lock = granpack::io::atomic::prepare_output_dir(&a.out)?;
    for c in &charts {
        let [png, svg] = render(c, &a.out).with_context(|| format!("chart {}", c.stem))?;
        say!("{} {}", png.display(), svg.display());
    }
    Ok(ExitCode::SUCCESS)
}

#[derive(Args, Debug)]
pub struct ReportArgs {
    /// A folder written by `granpack run` (metrics.csv, charts/, runs/, study.json).
    #[arg(value_name = "DIR")]
    dir: PathBuf,
    /// Where to write the page (default: DIR/report.html).
    #[arg(long, short, value_name = "FILE")]
    out: Option<PathBuf>,
}

pub fn report(a: ReportArgs) -> Result<ExitCode> {
    let r = granpack::study::report::write_report(&a.dir, a.out.as_deref())?;
    say!(
        "{} ({} charts, {:.0} kB)",
        r.path.display(),
        r.charts,
        r.bytes as f64 / 1e3
    );
    Ok(ExitCode::SUCCESS)
}

#[derive(Args, Debug)]
pub struct TradeoffArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Seeds per setting (the seed-to-seed spread is reported beside each error).
    #[arg(long, default_value_t = DEFAULT_SEEDS)]
    seeds: u64,
    /// Output folder: tradeoff.csv, tradeoff.md, charts/, and the runs.
    #[arg(long, short, value_name = "DIR", default_value = "granpack-tradeoff")]
    out: PathBuf,
    #[command(flatten)]
    analysis: AnalysisOptions,
    /// Also measure --centres and --fast against the exact analysis on dense random packings of
    /// these sizes (e.g. 100000,1000000): tradeoff_centres.csv and .md.
    #[arg(long, value_name = "N,…", value_delimiter = ',')]
    centres_sizes: Vec<usize>,
    /// No progress lines.
    #[arg(long, short)]
    quiet: bool,
}

pub fn tradeoff(a: TradeoffArgs) -> Result<ExitCode> {
    let base = a.scene.load()?;
    let opts = granpack::study::tradeoff::TradeoffOptions {
        seeds: a.seeds,
        analysis: a.analysis.settings()?,
        centres_sizes: a.centres_sizes.clone(),
    };
    let quiet = a.quiet;
    granpack::study::tradeoff::conduct(&base, &opts, &a.out, &|m| {
        if !quiet {
            say!("{m}");
        }
    })?;
    if !quiet {
        for table in ["tradeoff.md", "tradeoff_centres.md"] {
            let path = a.out.join(table);
            if path.is_file() {
                eprint!("{}", spelled(std::fs::read_to_string(path)?));
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}
