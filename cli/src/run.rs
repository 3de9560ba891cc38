use super::analyse::AnalysisOptions;
use super::generate::SceneArgs;
use crate::spelling::{say, spelled};
use anyhow::{bail, Context, Result};
use clap::Args;
use granpack::plot::{local_phi_chart, metric_charts, rdf_chart, render, Table};
use granpack::results::schema::{metric, Metric};
use granpack::sim::ContactModel;
use granpack::study::{StudyEngine, Sweep};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};

#[derive(Args, Debug)]
pub struct RunArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Contact models to sweep (comma separated): hertz, hertz+sjkr, hertz+sjkr2.
    #[arg(long, value_delimiter = ',', default_value = "hertz,hertz+sjkr")]
    model: Vec<String>,
    /// Coefficients of restitution to sweep (comma separated, each in [0, 1]).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0.1,0.3,0.5,0.7,1",
        allow_hyphen_values = true
    )]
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
    /// Growth intervals (steps between growth events) to sweep, comma separated.
    #[arg(
        long = "grow-every",
        value_delimiter = ',',
        default_value = "50",
        allow_hyphen_values = true
    )]
    grow_every: Vec<u64>,
    /// Seeds per point (seed, seed + 1, …); charts show mean ± standard deviation.
    #[arg(long, default_value_t = 3)]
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

/// The default charts: peak g(r), CN, mean Q6 and Z against φ, one per model.
pub fn default_y() -> Vec<String> {
    [
        metric::PEAK_G,
        metric::CN_FIRST_MIN,
        metric::Q_MEAN.of_order(6),
        metric::Z_MEAN,
    ]
    .map(Metric::name)
    .to_vec()
}

/// Charted too when the run has them: φ_Voronoi (`--voronoi`), non-rattler Z (`--rattlers`),
/// and the contact peak and CN of g(ξ) (`--rdf-variable xi`), the variable in which a
/// polydisperse packing's contact peak is sharp.
pub const OPTIONAL_Y: [Metric; 4] = [
    metric::PHI_VORONOI,
    metric::Z_NON_RATTLER,
    metric::XI_PEAK_G,
    metric::XI_CN_FIRST_MIN,
];

pub fn run(a: RunArgs) -> Result<ExitCode> {
    let base = a.scene.load()?;
    let analysis = a.analysis.settings()?;
    if !analysis.steinhardt.ls.contains(&6) {
        bail!("granpack run charts mean Q6: keep 6 in --l");
    }
    let sweep = Sweep {
        base,
        models: a
            .model
            .iter()
            .map(|m| parse_model(m))
            .collect::<Result<_>>()?,
        restitutions: a.restitution.clone(),
        frictions: a.friction.clone(),
        grow_every: a.grow_every.clone(),
        seeds: a.seeds,
        analysis,
        engine: match a.engine.trim() {
            "granpack" => StudyEngine::Builtin,
            "lammps" => StudyEngine::Lammps {
                lmp: a.lammps.split_whitespace().map(String::from).collect(),
                launcher: a.launcher.split_whitespace().map(String::from).collect(),
            },
            other => bail!("--engine {other}: expected granpack or lammps"),
        },
    };
    if let StudyEngine::Lammps { lmp, .. } = &sweep.engine {
        if lmp.is_empty() {
            bail!("--lammps: give the LAMMPS command, e.g. lmp");
        }
        if let Some(m) = sweep.models.iter().find(|m| **m != ContactModel::Hertz) {
            bail!(
                "--engine lammps: {}",
                granpack::sim::export::ExportError::Cohesive(*m)
            );
        }
    }
    let points = sweep.points()?;
    // Everything the charts need is checked here, before the first step.
    if let Some(run) = &a.rdf_run {
        if !points.iter().any(|p| &p.name() == run) {
            let names: Vec<String> = points.iter().map(|p| p.name()).collect();
            bail!(
                "--rdf-run {run}: no run of this sweep has that name; its runs are {}",
                names.join(", ")
            );
        }
    }
    if let StudyEngine::Lammps { lmp, launcher } = &sweep.engine {
        let program = launcher.first().unwrap_or(&lmp[0]);
        if !granpack::study::program_found(program) {
            bail!("--engine lammps: the program `{program}` is not found (not a file and not on PATH); give it with --lammps or --launcher");
        }
    }
    // The study folder is this run's from the first step to the report.
    let _lock = granpack::io::atomic::prepare_output_dir(&a.out)?;
    let total = points.len();
    let done = AtomicUsize::new(0);
    let quiet = a.quiet;
    let started = std::time::Instant::now();
    let result = sweep.execute(&a.out, &|p, skipped| {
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
    // The swept dimension with the most values draws the lines.
    let by = if a.friction.len() > a.restitution.len() {
        "friction"
    } else {
        "restitution"
    };
    let charts = write_default_charts(&a.out, a.rdf_run.as_deref(), &result.points[0].name(), by)?;
    let report = granpack::study::report::write_report(&a.out, None)?;
    if !quiet {
        say!(
            "{} ({} skipped as complete), {} rows in {}, {} charts in {}, report {} ({:.1} s)",
            granpack::numbers::count(result.runs, "run"),
            result.skipped,
            result.rows.len(),
            a.out.join("metrics.csv").display(),
            charts.len(),
            a.out.join("charts").display(),
            report.path.display(),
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

fn write_default_charts(
    out: &Path,
    rdf_run: Option<&str>,
    first: &str,
    by: &str,
) -> Result<Vec<PathBuf>> {
    let table = Table::read(&out.join("metrics.csv"))?;
    let mut ys = default_y();
    // The optional analyses' headline numbers, when the run computed them.
    for extra in OPTIONAL_Y.map(Metric::name) {
        if table.column(&extra).is_some() {
            ys.push(extra);
        }
    }
    let dir = out.join("charts");
    let _lock = granpack::io::atomic::prepare_output_dir(&dir)?;
    let mut files = Vec::new();
    for c in metric_charts(&[table], "phi", &ys, by, "model")? {
        files.extend(render(&c, &dir)?);
    }
    let run = rdf_run.unwrap_or(first);
    let rdf = out.join("runs").join(run).join("rdf.csv");
    if rdf.is_file() {
        files.extend(render(&rdf_chart(&rdf, run)?, &dir)?);
    } else if rdf_run.is_some() {
        bail!("--rdf-run {run}: no {}", rdf.display());
    }
    let rdf_xi = out.join("runs").join(run).join(granpack::study::RDF_XI_CSV);
    if rdf_xi.is_file() {
        files.extend(render(&granpack::plot::xi_chart(&rdf_xi, run)?, &dir)?);
    }
    let local_phi = out.join("runs").join(run).join("local_phi.csv");
    if local_phi.is_file() {
        files.extend(render(&local_phi_chart(&local_phi, run)?, &dir)?);
    }
    Ok(files)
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
    #[arg(long, default_value_t = 3)]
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
    let analysis = a.analysis.settings()?;
    let opts = granpack::study::tradeoff::TradeoffOptions {
        seeds: a.seeds,
        analysis,
    };
    let quiet = a.quiet;
    let _lock = granpack::io::atomic::prepare_output_dir(&a.out)?;
    granpack::study::tradeoff::measure(&base, &opts, &a.out, &|m| {
        if !quiet {
            say!("{m}");
        }
    })?;
    if !quiet {
        eprint!(
            "{}",
            spelled(std::fs::read_to_string(a.out.join("tradeoff.md"))?)
        );
    }
    if !a.centres_sizes.is_empty() {
        if a.centres_sizes.iter().any(|&n| n < 1000) {
            anyhow::bail!("--centres-sizes: each size must be at least 1000 spheres");
        }
        let analysis = a.analysis.settings()?;
        granpack::study::tradeoff::measure_centres(
            &a.centres_sizes,
            a.seeds,
            &analysis,
            &a.out,
            &|m| {
                if !quiet {
                    say!("{m}");
                }
            },
        )?;
        if !quiet {
            eprint!(
                "{}",
                std::fs::read_to_string(a.out.join("tradeoff_centres.md"))?
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
