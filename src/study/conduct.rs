//! A whole study, as `granpack run` and Python's `granpack.run` do it: every setting checked
//! before the first step, the sweep run (or resumed), its default charts drawn and its report
//! written. Both front ends call [`check`] and [`Checked::conduct`]; they differ only in how
//! they show progress.

use super::report::{write_report, ReportWritten};
use super::{RunPoint, StudyEngine, Sweep, SweepResult, RDF_XI_CSV};
use crate::io::atomic::prepare_output_dir;
use crate::plot::{local_phi_chart, metric_charts, rdf_chart, render, xi_chart, Table};
use crate::results::schema::{metric, Metric};
use crate::setting::Setting;
use crate::sim::ContactModel;
use anyhow::{bail, Result};
use std::path::{Path, PathBuf};

/// The default charts' metrics: peak g(r), CN, mean Q6 and Z against φ, one chart per model.
pub const DEFAULT_Y: [Metric; 4] = [
    metric::PEAK_G,
    metric::CN_FIRST_MIN,
    metric::Q_MEAN.of_order(6),
    metric::Z_MEAN,
];

/// Charted too when the study has them: φ_Voronoi (Voronoi cells), non-rattler Z (rattler
/// removal), the contact peak and CN of g(ξ), the variable in which a polydisperse
/// packing's contact peak is sharp, the region's φ (a pour's bed), the fabric anisotropy, and
/// the mean stress and q/p of the contact forces (a scene that writes its contacts).
pub const OPTIONAL_Y: [Metric; 8] = [
    metric::PHI_VORONOI,
    metric::Z_NON_RATTLER,
    metric::FABRIC_ANISOTROPY,
    metric::PRESSURE,
    metric::Q_OVER_P,
    metric::XI_PEAK_G,
    metric::XI_CN_FIRST_MIN,
    metric::REGION_PHI,
];

/// What a study sweeps when it is not told: two models, five restitutions, one growth interval,
/// three seeds (the front ends' defaults).
pub const DEFAULT_MODELS: [ContactModel; 2] = [ContactModel::Hertz, ContactModel::HertzSjkr];
pub const DEFAULT_RESTITUTIONS: [f64; 5] = [0.1, 0.3, 0.5, 0.7, 1.0];
pub const DEFAULT_GROW_EVERY: [u64; 1] = [50];
pub const DEFAULT_SEEDS: u64 = 3;

/// Where a study goes, beside what it sweeps.
#[derive(Clone, Debug)]
pub struct StudyPlan {
    /// The study folder: metrics.csv, runs/<run>/, charts/, report.html, study.json.
    pub out: PathBuf,
    /// The run whose g(r) curves are charted (a folder name under runs/); None: the first.
    pub rdf_run: Option<String>,
}

/// What a study wrote.
#[derive(Debug)]
pub struct StudyOutcome {
    pub sweep: SweepResult,
    pub charts: Vec<PathBuf>,
    pub report: ReportWritten,
}

/// Checks everything the sweep, the charts and the engine need, and returns the study ready
/// to run ([`Checked::conduct`]): nothing is stepped before every setting is known to be usable.
pub fn check<'a>(sweep: &'a Sweep, plan: &'a StudyPlan) -> Result<Checked<'a>> {
    if sweep.base.is_pour()
        && sweep.analysis.region.is_none()
        && sweep.effective_analysis().region.is_none()
    {
        bail!(
            "the pour's gravity does not point toward the lower face of a fixed axis, so its bed has no floor to measure from: give {}",
            Setting::Region
        );
    }
    if let (true, None, Some(bed)) = (
        sweep.base.is_pour(),
        &sweep.analysis.region,
        &sweep.effective_analysis().region,
    ) {
        thick_enough(&sweep.base, bed)?;
    }
    if !sweep.analysis.steinhardt.ls.contains(&6) {
        bail!("a study charts mean Q6: keep 6 in {}", Setting::L);
    }
    if let StudyEngine::Lammps { lmp, launcher } = &sweep.engine {
        if sweep.base.output.contacts {
            bail!(
                "{}: output.contacts is written by the built-in engine only; for LAMMPS' contacts add its `dump local` to the exported deck and analyse them with `granpack analyse --contacts`",
                Setting::Engine.with("lammps")
            );
        }
        let Some(first) = lmp.first() else {
            bail!("{}: give the LAMMPS command, e.g. lmp", Setting::Lammps);
        };
        if sweep.base.is_pour() {
            // Every reason the scene has no deck, before the first run.
            crate::sim::export::export(&sweep.base, crate::sim::export::Engine::Lammps)
                .map_err(|e| anyhow::anyhow!("{}: {e}", Setting::Engine.with("lammps")))?;
        }
        for &m in &sweep.dimensions().0 {
            let pour = sweep.base.is_pour();
            crate::sim::export::model_has_deck(m, pour, crate::sim::export::Engine::Lammps)
                .map_err(|e| anyhow::anyhow!("{}: {e}", Setting::Engine.with("lammps")))?;
        }
        let program = launcher.first().unwrap_or(first);
        if !super::program_found(program) {
            bail!(
                "{}: the program `{program}` is not found (not a file and not on PATH); give it with {} or {}",
                Setting::Engine.with("lammps"),
                Setting::Lammps,
                Setting::Launcher
            );
        }
    }
    let points = sweep.points()?;
    if let Some(run) = &plan.rdf_run {
        if !points.iter().any(|p| &p.name() == run) {
            let names: Vec<String> = points.iter().map(|p| p.name()).collect();
            bail!(
                "{}: no run of this sweep has that name; its runs are {}",
                Setting::RdfRun.with(run),
                names.join(", ")
            );
        }
    }
    Ok(Checked {
        sweep,
        plan,
        runs: points,
    })
}

/// Whether a pour's spheres can make a bed deep enough for its bed region (the margin plus
/// the thinnest slab), refused before the first step when they cannot.
fn thick_enough(scene: &crate::sim::Scene, bed: &crate::analysis::region::Region) -> Result<()> {
    use crate::analysis::region::{Region, BED_MIN_THICKNESS_D};
    let parts = match bed {
        Region::Intersection(p) => p.as_slice(),
        one => std::slice::from_ref(one),
    };
    let Some((axis, margin)) = parts.iter().find_map(|p| match p {
        Region::Bed { axis, margin } => Some((*axis, *margin)),
        _ => None,
    }) else {
        return Ok(());
    };
    let d = 2.0 * scene.particles.radius_m;
    let need = margin.resolve(d) + BED_MIN_THICKNESS_D * d;
    match crate::sim::pour_scene::deepest_bed_m(scene, axis) {
        Some(deepest) if deepest < need => bail!(
            "the pour's {} spheres make a bed at most {:.2} d deep (at φ 0.64), and its region {bed} needs {:.2} d: pour more spheres, or give {}",
            scene.particles.count,
            deepest / d,
            need / d,
            Setting::Region
        ),
        _ => Ok(()),
    }
}

/// A study whose settings are all known to be usable, and its runs.
pub struct Checked<'a> {
    sweep: &'a Sweep,
    plan: &'a StudyPlan,
    pub runs: Vec<RunPoint>,
}

impl Checked<'_> {
    /// Runs the study into `plan.out`: the sweep (`on_done` is told of each run as it
    /// finishes, and whether it was skipped as complete), the default charts and the report.
    pub fn conduct(self, on_done: &(dyn Fn(&RunPoint, bool) + Sync)) -> Result<StudyOutcome> {
        let Checked { sweep, plan, runs } = self;
        // The study folder is this study's from the first step to the report.
        let _lock = prepare_output_dir(&plan.out)?;
        let result = sweep.execute(&plan.out, on_done)?;
        // A pour's beds are charted against μ, the lines by restitution; growth runs against
        // φ, the lines by whichever swept dimension has the most values.
        let (x, by) = if sweep.base.is_pour() {
            ("friction", "restitution")
        } else if sweep.frictions.len() > sweep.dimensions().1.len() {
            ("phi", "friction")
        } else {
            ("phi", "restitution")
        };
        let first = runs[0].name();
        let charts = write_default_charts(&plan.out, plan.rdf_run.as_deref(), &first, (x, by))?;
        let report = write_report(&plan.out, None)?;
        Ok(StudyOutcome {
            sweep: result,
            charts,
            report,
        })
    }
}

/// The default charts of a study folder, into its charts/: [`DEFAULT_Y`] and those of
/// [`OPTIONAL_Y`] the table has against φ, and the g(r), g(ξ) and local-φ curves of the run
/// asked for (an error when it has none) or else of the first (none when it failed).
fn write_default_charts(
    out: &Path,
    asked: Option<&str>,
    first: &str,
    (x, by): (&str, &str),
) -> Result<Vec<PathBuf>> {
    let table = Table::read(&out.join("metrics.csv"))?;
    let mut ys: Vec<String> = DEFAULT_Y.map(Metric::name).to_vec();
    for extra in OPTIONAL_Y.map(Metric::name) {
        if table.column(&extra).is_some() {
            ys.push(extra);
        }
    }
    let dir = out.join("charts");
    let _lock = prepare_output_dir(&dir)?;
    let mut files = Vec::new();
    for c in metric_charts(&[table], x, &ys, by, "model")? {
        files.extend(render(&c, &dir)?);
    }
    let run = asked.unwrap_or(first);
    let run_dir = out.join("runs").join(run);
    let rdf = run_dir.join("rdf.csv");
    if rdf.is_file() {
        files.extend(render(&rdf_chart(&rdf, run)?, &dir)?);
    } else if asked.is_some() {
        bail!("{}: no {}", Setting::RdfRun.with(run), rdf.display());
    }
    let rdf_xi = run_dir.join(RDF_XI_CSV);
    if rdf_xi.is_file() {
        files.extend(render(&xi_chart(&rdf_xi, run)?, &dir)?);
    }
    let local_phi = run_dir.join("local_phi.csv");
    if local_phi.is_file() {
        files.extend(render(&local_phi_chart(&local_phi, run)?, &dir)?);
    }
    Ok(files)
}
