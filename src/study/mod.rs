//! A study: the cartesian product of contact models × restitutions × growth intervals × seeds
//! over one base scene, each run generated and its milestones analysed, gathered into one
//! metrics table (one row per run × milestone) that the charts of [`crate::plot`] read.
//!
//! Runs are independent, so they execute side by side on the available cores (each run's own
//! step stays serial below the scene's threading threshold, so results are those of a lone run).
//! A run is complete when its folder holds a `metrics.csv` with one row per milestone, every
//! snapshot it names, and a provenance file matching the current scene and analysis settings;
//! a rerun skips complete runs and redoes the rest.

use crate::analysis::frame::FrameAnalysis;
use crate::analysis::settings::AnalysisSettings;
use crate::cancel::NoCancel;
use crate::io::atomic::{prepare_output_dir, write_text};
use crate::results::{
    frame_json, metrics_header, metrics_row, write_rdf_rows, write_xi_rows, Layout, RDF_CSV_HEADER,
    XI_CSV_HEADER,
};
use crate::setting::Setting;
use crate::sim::output::{snapshot_stem, write_snapshot};
use crate::sim::scene::TangentialModel;
use crate::sim::{self, ContactModel, Diagnostics, Milestone, Observer, Scene, Stepper};
use anyhow::{bail, Result};
use rayon::prelude::*;

pub mod conduct;
pub mod report;
pub mod tradeoff;
use std::path::{Path, PathBuf};

/// What to sweep over one base scene.
#[derive(Clone, Debug)]
pub struct Sweep {
    pub base: Scene,
    /// Contact models (empty: [`conduct::DEFAULT_MODELS`] for growth, the scene's own model for
    /// a pour).
    pub models: Vec<ContactModel>,
    /// Restitutions (empty: [`conduct::DEFAULT_RESTITUTIONS`] for growth, the scene's own for a
    /// pour).
    pub restitutions: Vec<f64>,
    /// Friction coefficients μ to sweep (empty: the base scene's own friction). μ = 0 runs the
    /// frictionless kernel (`contact.tangential = "none"`), μ > 0 the `history` model.
    pub frictions: Vec<f64>,
    /// Growth intervals (empty: [`conduct::DEFAULT_GROW_EVERY`]; a pour does not grow and
    /// takes none).
    pub grow_every: Vec<u64>,
    /// Seeds base.seed, base.seed + 1, …
    pub seeds: u64,
    pub analysis: AnalysisSettings,
    pub engine: StudyEngine,
}

/// Which engine grows a study's packings.
#[derive(Clone, Debug, PartialEq, Default)]
pub enum StudyEngine {
    /// granpack's own simulator.
    #[default]
    Builtin,
    /// LAMMPS: each run exported ([`crate::sim::export`]) and run by the command `lmp` (program
    /// and arguments) under `launcher` (empty, or e.g. `mpirun -np 4`, `srun`).
    Lammps {
        lmp: Vec<String>,
        launcher: Vec<String>,
    },
}

impl StudyEngine {
    /// The engine named `engine` (`granpack` or `lammps`); for LAMMPS, the command `lmp` and
    /// its `launcher`, each split at spaces.
    pub fn parse(engine: &str, lmp: &str, launcher: &str) -> Result<StudyEngine> {
        let words = |s: &str| s.split_whitespace().map(String::from).collect();
        match engine.trim() {
            "granpack" => Ok(StudyEngine::Builtin),
            "lammps" => Ok(StudyEngine::Lammps {
                lmp: words(lmp),
                launcher: words(launcher),
            }),
            other => bail!(
                "{}: expected granpack or lammps",
                Setting::Engine.with(other)
            ),
        }
    }

    /// The `engine` column's value.
    pub fn name(&self) -> &'static str {
        match self {
            StudyEngine::Builtin => "granpack",
            StudyEngine::Lammps { .. } => "lammps",
        }
    }

    /// How a run folder records the engine (part of its provenance, so that a rerun with
    /// another engine or command redoes the run).
    fn provenance(&self) -> String {
        match self {
            StudyEngine::Builtin => String::new(),
            StudyEngine::Lammps { lmp, launcher } => format!(
                "# engine: lammps, command: {}\n",
                launcher
                    .iter()
                    .chain(lmp)
                    .cloned()
                    .collect::<Vec<_>>()
                    .join(" ")
            ),
        }
    }
}

/// One member of the sweep.
#[derive(Clone, Debug)]
pub struct RunPoint {
    pub model: ContactModel,
    pub restitution: f64,
    /// μ, 0 for frictionless runs.
    pub friction: f64,
    pub grow_every: u64,
    pub seed: u64,
    pub scene: Scene,
}

impl RunPoint {
    /// Folder name, e.g. `hertz+sjkr_e0.5_every50_seed2`, with `_mu0.5` after the restitution
    /// when the run has friction. A Hooke law's restitution follows from its stiffness and
    /// damping, which the sweep does not vary: its name has none (`hooke_mu0.5_seed1`).
    pub fn name(&self) -> String {
        let friction = if self.friction > 0.0 {
            format!("_mu{}", self.friction)
        } else {
            String::new()
        };
        let growth = if self.scene.is_pour() {
            String::new()
        } else {
            format!("_every{}", self.grow_every)
        };
        let restitution = if self.model == ContactModel::Hooke {
            String::new()
        } else {
            format!("_e{}", self.restitution)
        };
        format!(
            "{}{restitution}{friction}{growth}_seed{}",
            self.model.name(),
            self.seed
        )
    }
}

/// A column of the study table that is not one of the analyser's metrics: the run's identity
/// and the simulator's own diagnostics at the milestone.
pub struct RunColumn {
    pub name: &'static str,
    pub unit: &'static str,
    pub definition: &'static str,
}

const fn rc(name: &'static str, unit: &'static str, definition: &'static str) -> RunColumn {
    RunColumn {
        name,
        unit,
        definition,
    }
}

/// The columns that identify a run, before the analyser's metric columns.
pub const RUN_COLUMNS: [RunColumn; 16] = [
    rc("run", "text", "the run's folder under runs/: model, restitution, μ, growth interval, seed"),
    rc("engine", "text", "what grew the packing: granpack (the built-in simulator) or lammps"),
    rc("model", "text", "normal contact model: hertz, hertz+sjkr (simplified JKR cohesion), hertz+sjkr2"),
    rc("restitution", "1", "coefficient of restitution e of the normal damping"),
    rc("friction", "1", "Coulomb friction coefficient μ of the tangential history model (0: frictionless)"),
    rc("grow_every", "steps", "timesteps between two growth events (empty for a pour)"),
    rc("seed", "count", "random seed of the initial positions (and sizes)"),
    rc("milestone", "1", "the target volume fraction at which the snapshot was taken (`settled`: a pour's bed at rest)"),
    rc("step", "steps", "timestep of the snapshot"),
    rc("phi", "1", "volume fraction Σ (4/3)π r_i³ / V of the simulation box at the snapshot (overlaps counted twice)"),
    rc("sim_contacts_per_particle", "1", "the simulator's contacts (overlapping pairs) × 2 / N"),
    rc("sim_mean_overlap_over_d", "1", "mean over the simulator's contacts of δ/(r_i + r_j), δ = r_i + r_j − |x_i − x_j| the overlap (δ/d for equal spheres; the analyser's mean_overlap_over_d at contact tolerance 0)"),
    rc("sim_max_overlap_over_d", "1", "largest δ/(r_i + r_j) of the simulator's contacts"),
    rc("kinetic_energy_j", "J", "translational kinetic energy Σ m v²/2"),
    rc("elastic_energy_j", "J", "Hertz elastic energy Σ (8/15) Y* √R* δ^(5/2) over contacts (Y* the effective Young's modulus)"),
    rc("warnings", "text", "regime checks that failed at this milestone (empty: none)"),
];

pub fn table_header(layout: &Layout) -> Vec<String> {
    RUN_COLUMNS
        .iter()
        .map(|c| c.name.to_string())
        .chain(metrics_header(layout))
        .collect()
}

impl SweepResult {
    /// The number in column `name` of each row of the run with seed `seed` (NaN where empty).
    pub fn values(&self, seed: u64, name: &str) -> Vec<f64> {
        let col = |n: &str| self.header.iter().position(|h| h == n);
        let (Some(seed_col), Some(c)) = (col("seed"), col(name)) else {
            return Vec::new();
        };
        self.rows
            .iter()
            .filter(|r| r[seed_col] == seed.to_string())
            .map(|r| r[c].parse().unwrap_or(f64::NAN))
            .collect()
    }
}

impl Sweep {
    /// Every run of the sweep, each scene validated.
    pub fn points(&self) -> Result<Vec<RunPoint>> {
        if self.seeds == 0 {
            bail!("{} must be at least 1", Setting::Seeds);
        }
        let pour = self.base.is_pour();
        if pour && !self.grow_every.is_empty() {
            bail!(
                "{}: a pour scene does not grow; sweep its friction, restitution, model or seeds",
                Setting::GrowEvery
            );
        }
        let (models, restitutions, grow_every) = self.dimensions();
        repeated("models", &models)?;
        repeated("restitutions", &restitutions)?;
        repeated("friction coefficients", &self.frictions)?;
        repeated("growth intervals", &grow_every)?;
        let frictions: Vec<Option<f64>> = if self.frictions.is_empty() {
            vec![None]
        } else {
            self.frictions.iter().map(|&m| Some(m)).collect()
        };
        let mut points = Vec::new();
        for &model in &models {
            for &restitution in &restitutions {
                for &mu in &frictions {
                    for &grow_every in &grow_every {
                        for k in 0..self.seeds {
                            let mut scene = self.base.clone();
                            scene.contact.model = model;
                            if model != ContactModel::Hooke {
                                scene.material.restitution = restitution;
                            }
                            if let Some(mu) = mu {
                                // A frictional scene keeps its own law; μ > 0 turns on history.
                                let own = self.base.contact.tangential;
                                scene.contact.tangential = match (mu > 0.0, own.frictional()) {
                                    (false, _) => TangentialModel::None,
                                    (true, true) => own,
                                    (true, false) => TangentialModel::History,
                                };
                                scene.contact.friction_coefficient = mu;
                            }
                            if !pour {
                                scene.growth.grow_every = grow_every;
                            }
                            scene.seed = self.base.seed + k;
                            let mut problems = scene.problems();
                            problems.extend(scene.takes_no_snapshot());
                            if !problems.is_empty() {
                                bail!(
                                    "run {model} e = {restitution} mu = {} grow_every = {grow_every}: {}",
                                    mu.map_or("(scene)".to_string(), |m| m.to_string()),
                                    problems.join("; ")
                                );
                            }
                            let friction = scene.contact.friction_in_effect();
                            points.push(RunPoint {
                                model,
                                restitution: recorded_restitution(&scene),
                                friction,
                                grow_every,
                                seed: scene.seed,
                                scene,
                            });
                        }
                    }
                }
            }
        }
        Ok(points)
    }

    /// The models, restitutions and growth intervals swept, the defaults filled in (an empty
    /// list means the defaults of the scene's kind; see the fields).
    pub fn dimensions(&self) -> (Vec<ContactModel>, Vec<f64>, Vec<u64>) {
        // A Hooke scene's law is its own stiffnesses: the growth defaults would replace it.
        let own_law = self.base.is_pour() || self.base.contact.model == ContactModel::Hooke;
        let pour = self.base.is_pour();
        let or = |given: &[ContactModel], growth: &[ContactModel], own| match (given, own_law) {
            ([], true) => vec![own],
            ([], false) => growth.to_vec(),
            (g, _) => g.to_vec(),
        };
        let models = or(
            &self.models,
            &conduct::DEFAULT_MODELS,
            self.base.contact.model,
        );
        let restitutions = match (&self.restitutions[..], own_law) {
            ([], true) => vec![self.base.material.restitution],
            ([], false) => conduct::DEFAULT_RESTITUTIONS.to_vec(),
            (g, _) => g.to_vec(),
        };
        let grow_every = match (&self.grow_every[..], pour) {
            (_, true) => vec![self.base.growth.grow_every],
            ([], false) => conduct::DEFAULT_GROW_EVERY.to_vec(),
            (g, false) => g.to_vec(),
        };
        (models, restitutions, grow_every)
    }

    /// The analysis every run gets: the given settings, the load of the contacts when the scene
    /// writes them (`output.contacts`), and for a pour without `--region` the bed's region ([`crate::sim::pour_scene::bed_region`]), so that the bed, not the mostly
    /// empty box, is measured.
    pub fn effective_analysis(&self) -> AnalysisSettings {
        let mut a = self.analysis.clone();
        // A scene that records its contacts has its load analysed from them.
        a.contact_forces |= self.base.output.contacts;
        if self.base.is_pour() && a.region.is_none() {
            a.region = crate::sim::pour_scene::bed_region(&self.base).and_then(|r| r.parse().ok());
        }
        a
    }

    /// Runs (or resumes) the sweep into `dir`: `runs/<name>/…` and `metrics.csv`. Returns the
    /// table rows (header first) and how many runs were skipped as already complete.
    pub fn execute(
        &self,
        dir: &Path,
        on_done: &(dyn Fn(&RunPoint, bool) + Sync),
    ) -> Result<SweepResult> {
        let started = std::time::Instant::now();
        let points = self.points()?;
        let analysis = &self.effective_analysis();
        let layout = Layout::of(analysis);
        let _lock = prepare_output_dir(dir)?;
        let outcomes: Vec<Result<(Vec<Vec<String>>, bool, RunTimings)>> = points
            .par_iter()
            .map(|p| {
                let run_dir = dir.join("runs").join(p.name());
                let _run_lock = if run_dir.is_dir() {
                    Some(prepare_output_dir(&run_dir)?)
                } else {
                    None
                };
                let out = match complete_rows(&run_dir, p, &self.engine, analysis, &layout) {
                    Some(rows) => {
                        let timings = read_timings(&run_dir).unwrap_or_else(|| RunTimings {
                            run: p.name(),
                            ..Default::default()
                        });
                        (
                            rows,
                            true,
                            RunTimings {
                                reused: true,
                                ..timings
                            },
                        )
                    }
                    None => {
                        let (rows, timings) = match &self.engine {
                            StudyEngine::Builtin => run_one(p, &run_dir, analysis)?,
                            StudyEngine::Lammps { .. } => {
                                run_one_lammps(p, &run_dir, analysis, &self.engine)?
                            }
                        };
                        (rows, false, timings)
                    }
                };
                on_done(p, out.1);
                Ok(out)
            })
            .collect();
        let mut rows = Vec::new();
        let mut skipped = 0;
        let mut errors = Vec::new();
        let mut timings = Vec::new();
        for (p, o) in points.iter().zip(outcomes) {
            match o {
                Ok((r, s, t)) => {
                    rows.extend(r);
                    skipped += usize::from(s);
                    timings.push(t);
                }
                Err(e) => errors.push(format!("{}: {e:#}", p.name())),
            }
        }
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record(table_header(&layout))?;
        for r in &rows {
            w.write_record(r)?;
        }
        write_text(
            &dir.join("metrics.csv"),
            &String::from_utf8(w.into_inner()?)?,
        )?;
        let (models, restitutions, grow_every) = self.dimensions();
        let record = StudyRecord {
            granpack_version: env!("CARGO_PKG_VERSION").to_string(),
            engine: self.engine.name().to_string(),
            engine_command: match &self.engine {
                StudyEngine::Builtin => Vec::new(),
                StudyEngine::Lammps { lmp, launcher } => {
                    launcher.iter().chain(lmp).cloned().collect()
                }
            },
            threads: rayon::current_num_threads(),
            models: models.iter().map(|m| m.name().to_string()).collect(),
            restitutions,
            frictions: self.frictions.clone(),
            grow_every,
            seeds: (0..self.seeds).map(|k| self.base.seed + k).collect(),
            base_scene: self.base.clone(),
            analysis: serde_json::to_value(analysis)?,
            runs: timings,
            errors: errors.clone(),
            wall_s: started.elapsed().as_secs_f64(),
        };
        write_text(
            &dir.join(STUDY_JSON),
            &(serde_json::to_string_pretty(&record)? + "\n"),
        )?;
        Ok(SweepResult {
            runs: points.len(),
            skipped,
            header: table_header(&layout),
            rows,
            errors,
            points,
        })
    }
}

/// Whether `program` names an executable file: a path, or a name found on `PATH`.
pub fn program_found(program: &str) -> bool {
    let is_exe = |p: &Path| {
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            p.metadata()
                .is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
        }
        #[cfg(not(unix))]
        {
            p.is_file()
        }
    };
    if program.contains(std::path::MAIN_SEPARATOR) {
        return is_exe(Path::new(program));
    }
    std::env::var_os("PATH")
        .is_some_and(|path| std::env::split_paths(&path).any(|d| is_exe(&d.join(program))))
}

/// Refuses a sweep list that names a value twice: each value is one run per seed, so a repeat
/// would run the same folder twice at once and count its rows twice.
fn repeated<T: PartialEq + std::fmt::Display>(what: &str, values: &[T]) -> Result<()> {
    for (k, v) in values.iter().enumerate() {
        if values[..k].contains(v) {
            let all: Vec<String> = values.iter().map(T::to_string).collect();
            bail!(
                "the sweep's {what} list {v} twice ({}): give each value once",
                all.join(",")
            );
        }
    }
    Ok(())
}

/// Where one run's time went, in wall-clock seconds of the thread that ran it. Written to the
/// run's folder (`timings.json`) so that a resumed study still reports the runs it reused.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct RunTimings {
    pub run: String,
    /// Reused from an earlier invocation (complete on disk), not rerun: its seconds are that
    /// invocation's.
    #[serde(default)]
    pub reused: bool,
    pub wall_s: f64,
    /// Growing the packing: granpack's simulator, or the LAMMPS process.
    pub simulate_s: f64,
    /// Analysing the milestone snapshots (g(r), contacts, Steinhardt, and any optional analysis).
    pub analyse_s: f64,
    /// Writing snapshots, tables and reports.
    pub write_s: f64,
}

/// The study's own record, `study.json`: what was swept, with what, on what, and where the
/// time went. `granpack report` reads it.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct StudyRecord {
    pub granpack_version: String,
    pub engine: String,
    /// The LAMMPS command with its launcher (empty for the built-in engine).
    pub engine_command: Vec<String>,
    /// Threads of the pool the runs shared (runs execute side by side).
    pub threads: usize,
    pub models: Vec<String>,
    pub restitutions: Vec<f64>,
    pub frictions: Vec<f64>,
    pub grow_every: Vec<u64>,
    pub seeds: Vec<u64>,
    pub base_scene: Scene,
    /// The analysis settings as [`AnalysisSettings`] serialises them.
    pub analysis: serde_json::Value,
    pub runs: Vec<RunTimings>,
    pub errors: Vec<String>,
    /// Wall-clock seconds of the whole sweep (runs in parallel, so less than the runs' sum).
    pub wall_s: f64,
}

/// The name of [`StudyRecord`]'s file in a study folder.
pub const STUDY_JSON: &str = "study.json";

impl StudyRecord {
    pub fn read(dir: &Path) -> Result<StudyRecord> {
        let path = dir.join(STUDY_JSON);
        let text = std::fs::read_to_string(&path)
            .map_err(|e| anyhow::anyhow!("reading {}: {e}", path.display()))?;
        serde_json::from_str(&text).map_err(|e| {
            anyhow::anyhow!(
                "{}: {e} (expected the study.json of granpack run)",
                path.display()
            )
        })
    }
}

#[derive(Debug)]
pub struct SweepResult {
    pub runs: usize,
    pub skipped: usize,
    /// The study table (metrics.csv) as written: [`table_header`] and one row per run × milestone.
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
    /// Runs that failed (blow-up, disk), each with its reason; their rows are missing.
    pub errors: Vec<String>,
    pub points: Vec<RunPoint>,
}

/// What a run folder was made with: its scene and analysis settings, compared on resume so
/// that a rerun with other settings redoes the run instead of reusing stale rows.
fn provenance(scene: &Scene, engine: &StudyEngine, analysis: &AnalysisSettings) -> String {
    format!(
        "{}\n# analysis: {}\n{}",
        scene.to_toml(),
        serde_json::to_string(analysis).expect("settings serialise"),
        engine.provenance()
    )
}

/// The rows of a complete run folder made with these settings, or None when anything is
/// missing, unreadable or made otherwise.
fn complete_rows(
    run_dir: &Path,
    point: &RunPoint,
    engine: &StudyEngine,
    analysis: &AnalysisSettings,
    layout: &Layout,
) -> Option<Vec<Vec<String>>> {
    let scene = &point.scene;
    if std::fs::read_to_string(run_dir.join("provenance.txt")).ok()?
        != provenance(scene, engine, analysis)
    {
        return None;
    }
    let text = std::fs::read_to_string(run_dir.join("metrics.csv")).ok()?;
    let mut r = csv::Reader::from_reader(text.as_bytes());
    let header: Vec<String> = r.headers().ok()?.iter().map(String::from).collect();
    if header != table_header(layout) {
        return None;
    }
    let rows: Vec<Vec<String>> = r
        .records()
        .map(|rec| rec.map(|x| x.iter().map(String::from).collect()))
        .collect::<Result<_, _>>()
        .ok()?;
    let stems = snapshot_stems(scene);
    let expected = if scene.is_pour() {
        1
    } else {
        sim::GrowthSchedule::new(scene).milestones.len()
    };
    if rows.len() != expected || rows.iter().any(|row| row.len() != header.len()) {
        return None;
    }
    for stem in stems {
        for ext in ["dump", "json"] {
            if !run_dir.join(format!("{stem}.{ext}")).is_file() {
                return None;
            }
        }
    }
    Some(rows)
}

const TIMINGS_JSON: &str = "timings.json";

fn read_timings(run_dir: &Path) -> Option<RunTimings> {
    serde_json::from_str(&std::fs::read_to_string(run_dir.join(TIMINGS_JSON)).ok()?).ok()
}

fn write_timings(run_dir: &Path, t: &RunTimings) -> Result<()> {
    write_text(
        &run_dir.join(TIMINGS_JSON),
        &(serde_json::to_string_pretty(t)? + "\n"),
    )
}

/// Number of relaxation frames a scene writes.
/// The snapshot stems a complete run of `scene` has: its milestones and relaxation frames, or a
/// pour's settled bed. (A pour's time frames depend on when it settles; they are not required.)
fn snapshot_stems(scene: &Scene) -> Vec<String> {
    if scene.is_pour() {
        return vec![sim::SETTLED_STEM.to_string()];
    }
    let mut stems: Vec<String> = sim::GrowthSchedule::new(scene)
        .milestones
        .iter()
        .map(|m| snapshot_stem(m.target))
        .collect();
    stems.extend((1..=relaxation_frames(scene)).map(|i| format!("relaxed_{i}")));
    stems
}

pub fn relaxation_frames(scene: &Scene) -> u64 {
    match scene.output.relax_snapshot_every {
        0 => 0,
        every => scene.growth.relax_steps / every,
    }
}

struct StudyObserver<'a> {
    point: &'a RunPoint,
    dir: PathBuf,
    analysis: &'a AnalysisSettings,
    rows: Vec<Vec<String>>,
    rdf: Vec<u8>,
    /// rdf_xi.csv rows (with g(ξ) asked for).
    rdf_xi: Vec<u8>,
    local_phi: Vec<u8>,
    analyse_s: f64,
    write_s: f64,
}

impl StudyObserver<'_> {
    /// Writes the snapshot `stem`, analyses it and adds its row, labelled `label` (the
    /// milestone's φ, or `settled`).
    fn record(
        &mut self,
        stem: &str,
        m: Option<&Milestone>,
        sim: &dyn Stepper,
        d: &Diagnostics,
    ) -> Result<()> {
        let t = std::time::Instant::now();
        let snapshot = write_snapshot(&self.dir, stem, &self.point.scene, sim, m, d)?;
        self.write_s += t.elapsed().as_secs_f64();
        let t = std::time::Instant::now();
        let (frame, contacts) = (snapshot.frame, snapshot.contacts);
        let a = FrameAnalysis::compute_with_contacts(
            &frame,
            contacts.as_ref(),
            self.analysis,
            &NoCancel,
        )
        .map_err(|e| anyhow::anyhow!("analysing {stem}: {e}"))?;
        self.analyse_s += t.elapsed().as_secs_f64();
        let simulator = [
            d.contacts_per_particle.to_string(),
            d.mean_overlap_over_diameter.to_string(),
            d.max_overlap_over_diameter.to_string(),
            d.kinetic_energy_j.to_string(),
            d.elastic_energy_j.to_string(),
            d.warnings
                .iter()
                .map(|w| w.text.as_str())
                .collect::<Vec<_>>()
                .join("; "),
        ];
        let label = m.map_or(stem.to_string(), |m| m.target.to_string());
        let row = table_row(
            self.point,
            &StudyEngine::Builtin,
            (&label, d.step),
            d.volume_fraction,
            simulator,
            &frame_json(self.rows.len(), &a),
            self.analysis,
        );
        self.rows.push(row);
        write_rdf_rows(&mut self.rdf, &label, &a.rdf)?;
        if let Some(x) = &a.xi {
            write_xi_rows(&mut self.rdf_xi, &label, x)?;
        }
        push_local_phi_rows(&mut self.local_phi, &label, &a, &frame.radii);
        Ok(())
    }
}

impl Observer for StudyObserver<'_> {
    fn milestone(&mut self, m: &Milestone, sim: &dyn Stepper, d: &Diagnostics) -> Result<()> {
        self.record(&snapshot_stem(m.target), Some(m), sim, d)
    }

    /// A pour's settled bed is its one analysed snapshot.
    fn relaxed(&mut self, sim: &dyn Stepper, d: &Diagnostics) -> Result<()> {
        if self.point.scene.is_pour() {
            return self.record(sim.snapshot_stems().0, None, sim, d);
        }
        Ok(())
    }

    fn relaxation_frame(&mut self, index: u64, sim: &dyn Stepper, d: &Diagnostics) -> Result<()> {
        let t = std::time::Instant::now();
        let stem = format!("{}{index}", sim.snapshot_stems().1);
        write_snapshot(&self.dir, &stem, &self.point.scene, sim, None, d)?;
        self.write_s += t.elapsed().as_secs_f64();
        Ok(())
    }
}

/// Generates and analyses one run; its metrics.csv is written last, so that it marks the run
/// complete only when everything else is on disk.
fn run_one(
    p: &RunPoint,
    dir: &Path,
    analysis: &AnalysisSettings,
) -> Result<(Vec<Vec<String>>, RunTimings)> {
    let started = std::time::Instant::now();
    let _lock = prepare_output_dir(dir)?;
    crate::sim::output::remove_snapshots(dir)?;
    write_text(&dir.join("scene.toml"), &p.scene.to_toml())?;
    write_text(
        &dir.join("provenance.txt"),
        &provenance(&p.scene, &StudyEngine::Builtin, analysis),
    )?;
    let mut s = sim::build(&p.scene, p.scene.engine.options())?;
    let mut obs = StudyObserver {
        point: p,
        dir: dir.to_path_buf(),
        analysis,
        rows: Vec::new(),
        rdf: format!("milestone{}\n", &RDF_CSV_HEADER[5..]).into_bytes(),
        rdf_xi: Vec::new(),
        local_phi: Vec::new(),
        analyse_s: 0.0,
        write_s: 0.0,
    };
    let t = std::time::Instant::now();
    let report = sim::run_with_frames(s.as_mut(), &mut obs, p.scene.output.relax_snapshot_every)?;
    let run_s = t.elapsed().as_secs_f64();
    let t = std::time::Instant::now();
    crate::sim::output::write_run_report(dir, &p.scene, &report, 1)?;
    if let Some(why) = report.blow_up {
        bail!("{why}");
    }
    write_text(&dir.join("rdf.csv"), &String::from_utf8(obs.rdf)?)?;
    write_local_phi(dir, obs.local_phi)?;
    write_rdf_xi(dir, obs.rdf_xi)?;
    let timings = RunTimings {
        run: p.name(),
        reused: false,
        wall_s: started.elapsed().as_secs_f64(),
        simulate_s: run_s - obs.analyse_s - obs.write_s,
        analyse_s: obs.analyse_s,
        write_s: obs.write_s + t.elapsed().as_secs_f64(),
    };
    write_timings(dir, &timings)?;
    write_run_table(dir, analysis, &obs.rows)?;
    Ok((obs.rows, timings))
}

/// Bin width of the local-φ distributions in a run's `local_phi.csv`.
pub const LOCAL_PHI_BIN: f64 = 0.01;

/// Header of a run's `local_phi.csv` (written with `--voronoi`): each milestone's local-φ
/// histogram, the k-Gamma fit of its cell volumes at the bin centres (empty where no fit is
/// drawn), its k and the fraction of cells below the fit's v_min.
pub const LOCAL_PHI_CSV_HEADER: &str =
    "milestone,local_phi,density,k_gamma_density,k_gamma,below_v_min_fraction";

fn push_local_phi_rows(out: &mut Vec<u8>, milestone: &str, a: &FrameAnalysis, radii: &[f64]) {
    use std::io::Write as _;
    let Some(d) = a.local_phi_distribution(radii, LOCAL_PHI_BIN) else {
        return;
    };
    let k = d.k.map(|k| k.to_string()).unwrap_or_default();
    for (b, (centre, density)) in d.centres.iter().zip(&d.density).enumerate() {
        let fit = d.fit.as_ref().map(|f| f[b].to_string()).unwrap_or_default();
        let _ = writeln!(
            out,
            "{milestone},{centre},{density},{fit},{k},{}",
            d.below_v_min
        );
    }
}

/// The run's g(ξ) at each milestone (`rdf_xi.csv`: the analyser's columns with the milestone
/// in place of the frame), when the analysis computed it.
fn write_rdf_xi(dir: &Path, rows: Vec<u8>) -> Result<()> {
    if rows.is_empty() {
        return Ok(());
    }
    let mut text = format!("milestone{}\n", &XI_CSV_HEADER[5..]);
    text.push_str(&String::from_utf8(rows)?);
    write_text(&dir.join(RDF_XI_CSV), &text)
}

/// A run's g(ξ) file.
pub const RDF_XI_CSV: &str = "rdf_xi.csv";

fn write_local_phi(dir: &Path, rows: Vec<u8>) -> Result<()> {
    if rows.is_empty() {
        return Ok(());
    }
    let mut text = format!("{LOCAL_PHI_CSV_HEADER}\n");
    text.push_str(&String::from_utf8(rows)?);
    write_text(&dir.join("local_phi.csv"), &text)
}

/// The last `n` lines of a text, for error messages.
fn tail(text: &str, n: usize) -> String {
    let lines: Vec<&str> = text.lines().collect();
    lines[lines.len().saturating_sub(n)..].join("\n")
}

/// Exports one run, runs it on LAMMPS in its folder and analyses its milestone dumps; its
/// metrics.csv is written last, as [`run_one`]'s. The columns the built-in simulator fills
/// from its own diagnostics (`sim_*`, energies, regime warnings) are left empty: LAMMPS does
/// not report them.
fn run_one_lammps(
    p: &RunPoint,
    dir: &Path,
    analysis: &AnalysisSettings,
    engine: &StudyEngine,
) -> Result<(Vec<Vec<String>>, RunTimings)> {
    let started = std::time::Instant::now();
    let StudyEngine::Lammps { lmp, launcher } = engine else {
        bail!("run_one_lammps needs the LAMMPS engine");
    };
    use crate::io::{DumpReader, ReadOptions};
    let _lock = prepare_output_dir(dir)?;
    crate::sim::output::remove_snapshots(dir)?;
    let e = crate::sim::export::export(&p.scene, crate::sim::export::Engine::Lammps)?;
    write_text(&dir.join("scene.toml"), &p.scene.to_toml())?;
    if let Some((name, text)) = &e.data {
        write_text(&dir.join(name), text)?;
    }
    write_text(&dir.join(e.deck_name), &e.deck)?;
    write_text(
        &dir.join("provenance.txt"),
        &provenance(&p.scene, engine, analysis),
    )?;
    let program = launcher
        .first()
        .or(lmp.first())
        .ok_or_else(|| anyhow::anyhow!("empty LAMMPS command"))?;
    let args: Vec<&String> = launcher.iter().chain(lmp).skip(1).collect();
    let lammps_started = std::time::Instant::now();
    let output = std::process::Command::new(program)
        .args(args)
        .args(["-in", e.deck_name, "-log", "log.lammps", "-screen", "none"])
        .current_dir(dir)
        .output()
        .map_err(|err| {
            anyhow::anyhow!(
                "cannot start `{}`: {err} (give the LAMMPS binary with {}, and {} for MPI)",
                launcher
                    .iter()
                    .chain(lmp)
                    .cloned()
                    .collect::<Vec<_>>()
                    .join(" "),
                Setting::Lammps,
                Setting::Launcher
            )
        })?;
    let simulate_s = lammps_started.elapsed().as_secs_f64();
    let mut analyse_s = 0.0;
    let log = std::fs::read_to_string(dir.join("log.lammps")).unwrap_or_default();
    if !output.status.success() {
        bail!(
            "LAMMPS failed ({}); last lines of {}:\n{}{}",
            output.status,
            dir.join("log.lammps").display(),
            tail(&log, 12),
            tail(&String::from_utf8_lossy(&output.stderr), 6)
        );
    }
    let version = log
        .lines()
        .next()
        .unwrap_or("LAMMPS (version unknown)")
        .trim()
        .to_string();
    let schedule = sim::GrowthSchedule::new(&p.scene);
    let mut rows = Vec::new();
    let mut rdf = format!("milestone{}\n", &RDF_CSV_HEADER[5..]).into_bytes();
    let mut local_phi = Vec::new();
    let mut rdf_xi = Vec::new();
    // A growth run's milestone dumps, or a pour's settled bed (the deck prints a line when
    // the bed did not come to rest; the row's warnings column says so).
    let snapshots: Vec<(String, Option<&Milestone>)> = if p.scene.is_pour() {
        vec![(sim::SETTLED_STEM.to_string(), None)]
    } else {
        let stems = schedule.milestones.iter();
        stems.map(|m| (snapshot_stem(m.target), Some(m))).collect()
    };
    let unsettled = log.contains("did not come to rest");
    for (stem, m) in &snapshots {
        let path = dir.join(format!("{stem}.dump"));
        let t = std::time::Instant::now();
        let mut reader = DumpReader::open(&path, ReadOptions::default())?;
        let mut frame = reader
            .next_frame()?
            .ok_or_else(|| anyhow::anyhow!("{}: no frame", path.display()))?;
        // Named as the built-in engine's rows name their snapshots.
        frame.source = format!("{stem}.dump");
        let a = FrameAnalysis::compute(&frame, analysis)
            .map_err(|e| anyhow::anyhow!("analysing {stem}: {e}"))?;
        analyse_s += t.elapsed().as_secs_f64();
        let (label, step, phi) = match m {
            Some(m) => (m.target.to_string(), m.step, m.phi),
            None => (stem.clone(), frame.timestep, frame.phi_nominal()),
        };
        let meta = serde_json::json!({
            "dump": format!("{stem}.dump"),
            "engine": version,
            "milestone": m.map(|m| m.target),
            "step": step,
            "growth_event": m.map(|m| m.event),
            "volume_fraction": phi,
            "volume_fraction_note": "nominal Σ (4/3)π r_i³ / V over every sphere, of the schedule (a pour: of its box); overlapping lens volumes are counted twice",
            "scene": p.scene,
        });
        crate::sim::output::write_json(&dir.join(format!("{stem}.json")), &meta)?;
        // sim_* diagnostics and energies come from granpack's simulator; of the warnings,
        // LAMMPS' own settling test is known.
        let mut simulator: [String; 6] = Default::default();
        if unsettled {
            simulator[5] =
                "the bed did not come to rest in settle.max_steps (LAMMPS' settling test)".into();
        }
        let record = frame_json(rows.len(), &a);
        rows.push(table_row(
            p,
            engine,
            (&label, step),
            phi,
            simulator,
            &record,
            analysis,
        ));
        write_rdf_rows(&mut rdf, &label, &a.rdf)?;
        if let Some(x) = &a.xi {
            write_xi_rows(&mut rdf_xi, &label, x)?;
        }
        push_local_phi_rows(&mut local_phi, &label, &a, &frame.radii);
    }
    write_text(
        &dir.join("run.json"),
        &serde_json::to_string_pretty(&serde_json::json!({
            "engine": "lammps",
            "lammps": version,
            "command": launcher.iter().chain(lmp).cloned().collect::<Vec<_>>(),
            "scene": p.scene,
        }))?,
    )?;
    write_text(&dir.join("rdf.csv"), &String::from_utf8(rdf)?)?;
    write_local_phi(dir, local_phi)?;
    write_rdf_xi(dir, rdf_xi)?;
    let wall_s = started.elapsed().as_secs_f64();
    let timings = RunTimings {
        run: p.name(),
        reused: false,
        wall_s,
        simulate_s,
        analyse_s,
        write_s: wall_s - simulate_s - analyse_s,
    };
    write_timings(dir, &timings)?;
    write_run_table(dir, analysis, &rows)?;
    Ok((rows, timings))
}

/// One row of the study table: the run's identity, the milestone, φ, the simulator's own
/// columns (empty for an engine that does not report them), then the analysis' metrics.
fn table_row(
    p: &RunPoint,
    engine: &StudyEngine,
    (milestone, step): (&str, u64),
    phi: f64,
    simulator: [String; 6],
    record: &serde_json::Value,
    analysis: &AnalysisSettings,
) -> Vec<String> {
    let mut row = vec![
        p.name(),
        engine.name().to_string(),
        p.model.name().to_string(),
        p.restitution.to_string(),
        p.friction.to_string(),
        // A pour does not grow: no growth interval.
        if p.scene.is_pour() {
            String::new()
        } else {
            p.grow_every.to_string()
        },
        p.seed.to_string(),
        milestone.to_string(),
        step.to_string(),
        phi.to_string(),
    ];
    row.extend(simulator);
    row.extend(metrics_row(record, &Layout::of(analysis)));
    row
}

/// A run's metrics.csv, written last: it marks the run complete.
fn write_run_table(dir: &Path, analysis: &AnalysisSettings, rows: &[Vec<String>]) -> Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(table_header(&Layout::of(analysis)))?;
    for r in rows {
        w.write_record(r)?;
    }
    write_text(
        &dir.join("metrics.csv"),
        &String::from_utf8(w.into_inner()?)?,
    )
}

/// The restitution a run's record gives: the scene's `material.restitution`, or for a Hooke
/// law (which has none of its own) that of a head-on collision of two spheres of the nominal
/// radius, exp(−γ_n t_c/2) ([`crate::sim::normal::Hooke::restitution`]).
fn recorded_restitution(scene: &Scene) -> f64 {
    match scene.contact.hooke() {
        Some(hooke) => {
            let p = &scene.particles;
            let mass = p.density_kg_m3 * crate::sim::schedule::sphere_volume(p.radius_m);
            hooke.restitution(mass / 2.0)
        }
        None => scene.material.restitution,
    }
}
