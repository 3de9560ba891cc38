//! `granpack.run` and `granpack.tradeoff`: the library's study and tradeoff, called directly
//! (the command line is not involved), with the same checks, files and defaults as
//! `granpack run` and `granpack tradeoff`.

use crate::{analysis_error, analysis_options, interruptible, spelled};
use granpack::sim::{ContactModel, Scene};
use granpack::study::conduct::{StudyPlan, DEFAULT_SEEDS};
use granpack::study::{StudyEngine, Sweep};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// The scene file or built-in scene name `scene` (None: the reference scene) with the `set` overrides and
/// `seed` applied after it, as the command line's `SCENE --set K=V --seed N`.
pub(crate) fn scene_of(
    scene: Option<PathBuf>,
    seed: Option<u64>,
    set: Option<Vec<String>>,
) -> PyResult<Scene> {
    let mut overrides = set.unwrap_or_default();
    if let Some(s) = seed {
        overrides.push(format!("seed={s}"));
    }
    granpack::sim::builtin::load_scene(scene.as_deref(), &overrides)
        .map_err(|e| PyValueError::new_err(spelled(e)))
}

fn models(names: Option<Vec<String>>) -> PyResult<Vec<ContactModel>> {
    match names {
        // Empty: the defaults of the scene's kind (the library's `Sweep::dimensions`).
        None => Ok(Vec::new()),
        Some(v) => v
            .iter()
            .map(|m| {
                m.parse()
                    .map_err(|e: String| PyValueError::new_err(format!("model: {e}")))
            })
            .collect(),
    }
}

/// A sweep over a scene: every model × restitution × friction × growth interval × seed
/// generated, analysed (the analysis keyword arguments of `analyse`), gathered into
/// `out/metrics.csv`, charted into `out/charts/` and reported in `out/report.html`. Complete
/// runs of an earlier call with the same settings are reused. Returns what was written;
/// raises RuntimeError after writing when a run failed.
#[pyfunction]
#[pyo3(signature = (
    scene = None, *, seed = None, set = None, model = None, restitution = None,
    friction = None, grow_every = None, seeds = DEFAULT_SEEDS, out = PathBuf::from("granpack-run"),
    rdf_run = None, engine = "granpack", lammps = "lmp", launcher = "", threads = None,
    quiet = false, **options
))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn run<'py>(
    py: Python<'py>,
    scene: Option<PathBuf>,
    seed: Option<u64>,
    set: Option<Vec<String>>,
    model: Option<Vec<String>>,
    restitution: Option<Vec<f64>>,
    friction: Option<Vec<f64>>,
    grow_every: Option<Vec<u64>>,
    seeds: u64,
    out: PathBuf,
    rdf_run: Option<String>,
    engine: &str,
    lammps: &str,
    launcher: &str,
    threads: Option<usize>,
    quiet: bool,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let sweep = Sweep {
        base: scene_of(scene, seed, set)?,
        models: models(model)?,
        restitutions: restitution.unwrap_or_default(),
        frictions: friction.unwrap_or_default(),
        grow_every: grow_every.unwrap_or_default(),
        seeds,
        analysis: analysis_options(py, "run", options)?,
        engine: StudyEngine::parse(engine, lammps, launcher)
            .map_err(|e| PyValueError::new_err(spelled(e)))?,
    };
    let plan = StudyPlan { out, rdf_run };
    // Refused settings are ValueErrors, raised before the first step.
    let study = granpack::study::conduct::check(&sweep, &plan)
        .map_err(|e| PyValueError::new_err(spelled(format!("{e:#}"))))?;
    let outcome = interruptible(py, threads, |_| {
        study.conduct(&|p, skipped| {
            if !quiet {
                let what = if skipped {
                    "already complete, skipped"
                } else {
                    "done"
                };
                eprintln!("{} {what}", p.name());
            }
        })
    })?
    .map_err(|e| analysis_error(format!("{e:#}")))?;
    let s = &outcome.sweep;
    if !s.errors.is_empty() {
        return Err(PyRuntimeError::new_err(spelled(format!(
            "{} of {} runs failed (the others are written to {}): {}",
            s.errors.len(),
            s.runs,
            plan.out.display(),
            s.errors.join("; ")
        ))));
    }
    let d = PyDict::new(py);
    d.set_item("runs", s.runs)?;
    d.set_item("skipped", s.skipped)?;
    d.set_item("rows", s.rows.len())?;
    d.set_item("metrics", plan.out.join("metrics.csv"))?;
    d.set_item("charts", outcome.charts.clone())?;
    d.set_item("report", outcome.report.path.clone())?;
    Ok(d)
}

/// The speed–accuracy trade of every knob of a scene (timestep, growth interval, skin, bin
/// width, r_max, neighbour rule), each against its most accurate setting over `seeds` seeds:
/// `out/tradeoff.csv`, `out/tradeoff.md` and charts; with `centres_sizes`, also the sampled
/// analyses on dense random packings of those sizes. Returns the folder.
#[pyfunction]
#[pyo3(signature = (
    scene = None, *, seed = None, set = None, seeds = DEFAULT_SEEDS,
    out = PathBuf::from("granpack-tradeoff"), centres_sizes = None, threads = None,
    quiet = false, **options
))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn tradeoff<'py>(
    py: Python<'py>,
    scene: Option<PathBuf>,
    seed: Option<u64>,
    set: Option<Vec<String>>,
    seeds: u64,
    out: PathBuf,
    centres_sizes: Option<Vec<usize>>,
    threads: Option<usize>,
    quiet: bool,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<PathBuf> {
    let base = scene_of(scene, seed, set)?;
    let opts = granpack::study::tradeoff::TradeoffOptions {
        seeds,
        analysis: analysis_options(py, "tradeoff", options)?,
        centres_sizes: centres_sizes.unwrap_or_default(),
    };
    interruptible(py, threads, |_| {
        granpack::study::tradeoff::conduct(&base, &opts, &out, &|m| {
            if !quiet {
                eprintln!("{}", spelled(m));
            }
        })
    })?
    .map_err(|e| PyValueError::new_err(spelled(format!("{e:#}"))))?;
    Ok(out)
}
