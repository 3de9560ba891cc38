//! The simulator: spheres grown in a periodic cube from `alpha_start` to `alpha_target` (the
//! study's scene, LIGGGHTS `pair_style gran model hertz` with `fix adapt`, docs/reference.md
//! §2), or poured into a container under gravity until at rest (LAMMPS `fix pour`).
//!
//! [`Scene`] → [`GrowthSchedule`] → [`Simulation`] (one engine: the stages in [`engine`], the
//! state in [`state`], the compiled kernel in [`kernel`], contact laws in [`contact`] and
//! [`normal`], broad phase in [`verlet`]) → snapshots via an [`Observer`] ([`output`]).

pub mod builtin;
mod clearance;
pub mod contact;
mod deck;
pub mod diagnostics;
pub mod engine;
pub mod export;
mod export_pour;
mod export_pour_liggghts;
pub mod kernel;
mod load;
pub mod normal;
pub mod output;
pub mod placement;
pub mod pour;
mod pour_checks;
pub mod pour_scene;
pub mod regime;
pub mod scene;
pub mod schedule;
pub mod sizes;
pub mod state;
pub mod verlet;

pub use diagnostics::{BlowUp, Diagnostics, StageCounters};
pub use engine::{IdenticalSimulation, IndividualSimulation, Simulation};
pub use scene::EngineOptions;
pub use scene::{ContactModel, Scene, SceneError};
pub use schedule::{GrowthSchedule, Milestone};

use crate::frame::SimBox;
use contact::{
    effective_modulus_pa, Cohesion, ContactLaw, Damping, Elastic, Frictionless, HistoryFriction,
    MindlinFriction, NoCohesion, Sjkr, Sjkr2, Tangential, Viscoelastic,
};
use kernel::{Individual, Kernel};
use normal::{Hertz, NormalLaw};
use scene::TangentialModel;
use std::time::Instant;

/// The stem of a pour's final snapshot, its bed at rest (`settled.dump`, `settled.json`).
pub const SETTLED_STEM: &str = "settled";

/// What a driver needs from a simulation, whatever contact law it was compiled with.
pub trait Stepper: Send {
    fn step(&mut self) -> Result<bool, BlowUp>;
    fn diagnostics(&mut self) -> Diagnostics;
    fn state_by_id(&self) -> (Vec<u32>, Vec<[f64; 3]>, Vec<[f64; 3]>);
    /// The touching pairs of the last force evaluation, when the scene records them
    /// (`output.contacts`).
    fn contacts_by_id(&self) -> Option<Vec<engine::PairContact>>;
    /// The net force on each sphere at the last evaluation (pairs, walls and gravity), N, in
    /// id order.
    fn forces_by_id(&self) -> Vec<[f64; 3]>;
    /// Radii in id order, m.
    fn radii_by_id(&self) -> Vec<f64>;
    /// Angular velocities in id order, rad/s (`None` when the scene has no rotation).
    fn angular_velocities_by_id(&self) -> Option<Vec<[f64; 3]>> {
        None
    }
    fn timestep_warnings(&self) -> Vec<diagnostics::SimWarning>;
    fn counters(&self) -> &StageCounters;
    fn schedule(&self) -> &GrowthSchedule;
    fn step_index(&self) -> u64;
    fn event(&self) -> u64;
    fn total_steps(&self) -> u64;
    /// The radius (the largest one when the sizes differ), m.
    fn radius_m(&self) -> f64;
    /// Name of the compiled kernel, e.g. "hertz/damped/sjkr".
    fn kernel(&self) -> String;
    /// Whether a pour's bed has come to rest (never, for a growth run).
    fn settled(&self) -> bool {
        false
    }
    /// The box of the snapshots.
    fn simbox(&self) -> SimBox {
        SimBox::periodic_cube(self.schedule().box_edge_m)
    }
    /// Whether the run pours into a container ([`pour`]) rather than growing.
    fn is_pour(&self) -> bool {
        false
    }
    /// The spheres of a pour not yet inserted (0 for a growth run).
    fn spheres_to_insert(&self) -> usize {
        0
    }
    /// The stems of the final snapshot and of the frames taken every
    /// `output.relax_snapshot_every` steps: `relaxed`, `relaxed_<k>` after growth;
    /// `settled`, `pour_<k>` for a pour.
    fn snapshot_stems(&self) -> (&'static str, &'static str) {
        if self.is_pour() {
            (SETTLED_STEM, "pour_")
        } else {
            ("relaxed", "relaxed_")
        }
    }
    /// Whether the step runs its parallel paths at some point of the run (several threads and
    /// enough spheres, counting a pour's still to come).
    fn runs_parallel(&self) -> bool;
    /// Whether kinetic plus Hertz elastic energy is all the mechanical energy there is (no
    /// cohesive potential, no tangential springs), so that without growth it can only fall
    /// ([`regime::energy_warning`]).
    fn closed_energy_budget(&self) -> bool;
}

impl<K: Kernel> Stepper for Simulation<K> {
    fn step(&mut self) -> Result<bool, BlowUp> {
        Simulation::step(self)
    }
    fn diagnostics(&mut self) -> Diagnostics {
        Simulation::diagnostics(self)
    }
    fn state_by_id(&self) -> (Vec<u32>, Vec<[f64; 3]>, Vec<[f64; 3]>) {
        let (ids, x, v, _, _) = Simulation::state_by_id(self);
        (ids, x, v)
    }
    fn radii_by_id(&self) -> Vec<f64> {
        Simulation::state_by_id(self).4
    }
    fn contacts_by_id(&self) -> Option<Vec<engine::PairContact>> {
        Simulation::contacts_by_id(self)
    }
    fn forces_by_id(&self) -> Vec<[f64; 3]> {
        Simulation::forces_by_id(self)
    }
    fn angular_velocities_by_id(&self) -> Option<Vec<[f64; 3]>> {
        K::ROTATES.then(|| Simulation::state_by_id(self).3)
    }
    fn timestep_warnings(&self) -> Vec<diagnostics::SimWarning> {
        Simulation::timestep_warnings(self)
    }
    fn counters(&self) -> &StageCounters {
        &self.counters
    }
    fn schedule(&self) -> &GrowthSchedule {
        &self.schedule
    }
    fn step_index(&self) -> u64 {
        self.step
    }
    fn event(&self) -> u64 {
        self.event
    }
    fn total_steps(&self) -> u64 {
        self.total_steps
    }
    fn radius_m(&self) -> f64 {
        self.largest_radius_m()
    }
    fn kernel(&self) -> String {
        let several = if self.is_pour() {
            self.smallest_radius_m() < self.largest_radius_m()
        } else {
            self.schedule.polydisperse_volume_m3.is_some()
        };
        self.kernel.name(several, self.is_pour())
    }
    fn closed_energy_budget(&self) -> bool {
        !K::COHESIVE && !K::ROTATES && !self.is_pour()
    }
    fn runs_parallel(&self) -> bool {
        Simulation::runs_parallel(self)
    }
    fn settled(&self) -> bool {
        Simulation::settled(self)
    }
    fn simbox(&self) -> SimBox {
        Simulation::simbox(self)
    }
    fn is_pour(&self) -> bool {
        Simulation::is_pour(self)
    }
    fn spheres_to_insert(&self) -> usize {
        Simulation::spheres_to_insert(self)
    }
}

/// Builds the simulation of `scene` with the kernel its contact model, damping, cohesion,
/// friction and sizes need, from the scene's random initial state.
pub fn build(scene: &Scene, options: EngineOptions) -> Result<Box<dyn Stepper>, SceneError> {
    let err = |p: String| SceneError {
        source: "scene".into(),
        problems: vec![p],
    };
    let radii = scene.particles.initial_radii(scene.seed).map_err(err)?;
    if scene.is_pour() {
        // Only the first batch's placement can fail here: the scene's region cannot hold it.
        return build_pour(scene, radii, options).map_err(|b| err(b.reason));
    }
    let schedule = GrowthSchedule::with_radii(scene, &radii);
    let (x, v) = placement::random_state(scene, &schedule, &radii).map_err(err)?;
    Ok(build_with_radii(scene, radii, x, v, options))
}

/// Whether `scene` runs the reference study's kernel ([`Simulation`]): identical spheres
/// without friction (μ = 0 included, [`scene::Contact::tangential_in_effect`]).
pub fn uses_reference_kernel(scene: &Scene) -> bool {
    scene.contact.model != ContactModel::Hooke
        && scene.particles.radius_distribution.is_monodisperse()
        && scene.contact.tangential_in_effect() == TangentialModel::None
}

/// Builds the simulation of `scene` from given positions and velocities (ids 1…N), with the
/// scene's own initial radii.
pub fn build_from_state(
    scene: &Scene,
    positions: Vec<[f64; 3]>,
    velocities: Vec<[f64; 3]>,
    options: EngineOptions,
) -> Box<dyn Stepper> {
    let radii = scene
        .particles
        .initial_radii(scene.seed)
        .expect("a validated scene's radius distribution can be sampled");
    build_with_radii(scene, radii, positions, velocities, options)
}

/// Builds the simulation of `scene` from given radii, positions and velocities (ids 1…N).
/// Identical frictionless spheres get the reference study's kernel ([`kernel::Identical`], which takes
/// its one radius from the schedule), every other scene [`Individual`].
pub fn build_with_radii(
    scene: &Scene,
    radii: Vec<f64>,
    positions: Vec<[f64; 3]>,
    velocities: Vec<[f64; 3]>,
    options: EngineOptions,
) -> Box<dyn Stepper> {
    if !uses_reference_kernel(scene) {
        let start = Start::State(radii, positions, velocities, options);
        return individual_with_policies(scene, start)
            .expect("a simulation from a given state starts without inserting");
    }
    let y = effective_modulus_pa(
        scene.material.youngs_modulus_pa,
        scene.material.poisson_ratio,
    );
    let k = scene.contact.cohesion_energy_density_j_m3;
    let elastic = scene.material.restitution >= 1.0;
    type State = (Vec<[f64; 3]>, Vec<[f64; 3]>, EngineOptions);
    fn make<D: Damping, C: Cohesion>(
        scene: &Scene,
        y: f64,
        d: D,
        c: C,
        s: State,
    ) -> Box<dyn Stepper> {
        // Sized by Simulation::new from the schedule.
        let law = ContactLaw::new(y, d, c, scene.particles.radius_m, 1.0);
        Box::new(Simulation::identical(scene, law, s.0, s.1, s.2))
    }
    let e = scene.material.restitution;
    let s = (positions, velocities, options);
    match (scene.contact.model, elastic) {
        (ContactModel::Hertz, true) => make(scene, y, Elastic, NoCohesion, s),
        (ContactModel::Hertz, false) => make(scene, y, Viscoelastic::new(e), NoCohesion, s),
        (ContactModel::HertzSjkr, true) => make(scene, y, Elastic, Sjkr { k_j_m3: k }, s),
        (ContactModel::HertzSjkr, false) => {
            make(scene, y, Viscoelastic::new(e), Sjkr { k_j_m3: k }, s)
        }
        (ContactModel::HertzSjkr2, true) => make(scene, y, Elastic, Sjkr2 { k_j_m3: k }, s),
        (ContactModel::HertzSjkr2, false) => {
            make(scene, y, Viscoelastic::new(e), Sjkr2 { k_j_m3: k }, s)
        }
        (ContactModel::Hooke, _) => unreachable!("hooke scenes run the Individual kernel"),
    }
}

/// How a simulation starts: from given radii, positions and velocities (ids 1…N, a growth
/// scene), or empty, with a pour's first batch of `radii` (id order) inserted.
enum Start {
    State(Vec<f64>, Vec<[f64; 3]>, Vec<[f64; 3]>, EngineOptions),
    Pour(Vec<f64>, EngineOptions),
}

/// The pour of a validated pour scene, its first batch inserted.
fn build_pour(
    scene: &Scene,
    radii: Vec<f64>,
    options: EngineOptions,
) -> Result<Box<dyn Stepper>, BlowUp> {
    individual_with_policies(scene, Start::Pour(radii, options))
}

/// The [`Individual`] kernel of `scene`: its normal law, damping, cohesion and tangential law.
fn individual_with_policies(scene: &Scene, start: Start) -> Result<Box<dyn Stepper>, BlowUp> {
    fn launch<N: NormalLaw, C: Cohesion, T: Tangential>(
        scene: &Scene,
        laws: (N, C, T),
        start: Start,
    ) -> Result<Box<dyn Stepper>, BlowUp> {
        let kernel = Individual::new(laws);
        Ok(match start {
            Start::State(r, x, v, o) => Box::new(Simulation::new(scene, kernel, r, x, v, o)),
            Start::Pour(r, o) => Box::new(Simulation::new_pour(scene, kernel, r, o)?),
        })
    }
    fn with_tangential<N: NormalLaw, C: Cohesion>(
        scene: &Scene,
        n: N,
        c: C,
        start: Start,
    ) -> Result<Box<dyn Stepper>, BlowUp> {
        let mu = scene.contact.friction_coefficient;
        match scene.contact.tangential_in_effect() {
            TangentialModel::None => launch(scene, (n, c, Frictionless), start),
            TangentialModel::History => launch(scene, (n, c, HistoryFriction { mu }), start),
            TangentialModel::Mindlin => launch(scene, (n, c, MindlinFriction { mu }), start),
        }
    }
    fn with_cohesion<D: Damping>(
        scene: &Scene,
        d: D,
        start: Start,
    ) -> Result<Box<dyn Stepper>, BlowUp> {
        let m = &scene.material;
        let n = Hertz::on_material(m.youngs_modulus_pa, m.poisson_ratio, d);
        let k = scene.contact.cohesion_energy_density_j_m3;
        match scene.contact.model {
            ContactModel::Hertz => with_tangential(scene, n, NoCohesion, start),
            ContactModel::HertzSjkr => with_tangential(scene, n, Sjkr { k_j_m3: k }, start),
            ContactModel::HertzSjkr2 => with_tangential(scene, n, Sjkr2 { k_j_m3: k }, start),
            ContactModel::Hooke => unreachable!("a hooke scene has its own law"),
        }
    }
    if let Some(hooke) = scene.contact.hooke() {
        return with_tangential(scene, hooke, NoCohesion, start);
    }
    let e = scene.material.restitution;
    if e >= 1.0 {
        with_cohesion(scene, Elastic, start)
    } else {
        with_cohesion(scene, Viscoelastic::new(e), start)
    }
}

/// Receives what a run produces, as it produces it.
pub trait Observer {
    /// A milestone was reached (several milestones may share one growth event).
    fn milestone(
        &mut self,
        milestone: &Milestone,
        sim: &dyn Stepper,
        diagnostics: &Diagnostics,
    ) -> anyhow::Result<()>;
    /// The state after the relaxation steps (only when `relax_steps` > 0).
    fn relaxed(&mut self, _sim: &dyn Stepper, _diagnostics: &Diagnostics) -> anyhow::Result<()> {
        Ok(())
    }
    /// Frame `index` (1, 2, …) of the relaxation, every `output.relax_snapshot_every` steps.
    fn relaxation_frame(
        &mut self,
        _index: u64,
        _sim: &dyn Stepper,
        _diagnostics: &Diagnostics,
    ) -> anyhow::Result<()> {
        Ok(())
    }
    /// A warning, reported once per kind.
    fn warning(&mut self, _message: &str) {}
    /// Called every few hundred steps.
    fn progress(&mut self, _step: u64, _total: u64, _volume_fraction: f64) {}
}

impl RunReport {
    /// Reports `w` unless a warning of its kind was reported already.
    fn warn_once(&mut self, w: diagnostics::SimWarning, observer: &mut dyn Observer) {
        if !self.warnings.iter().any(|r| r.kind == w.kind) {
            observer.warning(&w.text);
            self.warnings.push(w);
        }
    }
}

/// What a finished (or stopped) run measured.
#[derive(Clone, Debug, serde::Serialize)]
pub struct RunReport {
    pub kernel: String,
    /// The stem of the final snapshot: `relaxed` after growth, `settled` for a pour.
    pub final_stem: &'static str,
    pub milestones: Vec<(f64, Diagnostics)>,
    /// Wall time from the start of the run to each milestone, s.
    pub milestone_wall_s: Vec<f64>,
    pub relaxed: Option<Diagnostics>,
    pub counters: StageCounters,
    pub wall_s: f64,
    pub warnings: Vec<diagnostics::SimWarning>,
    /// The reason the run stopped early, if it did.
    pub blow_up: Option<String>,
}

/// Runs a built simulation to the end, reporting milestones to `observer`. A blow-up stops the
/// run with everything reached so far reported (`blow_up` set); observer errors (e.g. a full
/// disk) are returned as errors.
pub fn run(sim: &mut dyn Stepper, observer: &mut dyn Observer) -> anyhow::Result<RunReport> {
    run_with_frames(sim, observer, 0)
}

/// Steps between a pour's timestep checks (dt against the Rayleigh time and the collision time
/// at the fastest speed, with contacts): often enough to catch the first landings of each
/// batch, which take hundreds of steps, at the cost of one pass over nothing.
pub const POUR_TIMESTEP_CHECK_EVERY: u64 = 100;

/// [`run`], with a relaxation frame every `relax_snapshot_every` steps after the growth. A
/// parallel run keeps a helper thread awake beside it ([`crate::team`]), so that its stages
/// split at the cost of a microsecond; the bits are the same.
pub fn run_with_frames(
    sim: &mut dyn Stepper,
    observer: &mut dyn Observer,
    relax_snapshot_every: u64,
) -> anyhow::Result<RunReport> {
    let helped = sim.runs_parallel() && rayon::current_num_threads() > 1;
    crate::team::with_helper(helped, || steps(sim, observer, relax_snapshot_every))
}

fn steps(
    sim: &mut dyn Stepper,
    observer: &mut dyn Observer,
    relax_snapshot_every: u64,
) -> anyhow::Result<RunReport> {
    let start = Instant::now();
    let milestones = sim.schedule().milestones.clone();
    let mut report = RunReport {
        kernel: sim.kernel(),
        final_stem: sim.snapshot_stems().0,
        milestones: Vec::new(),
        milestone_wall_s: Vec::new(),
        relaxed: None,
        counters: StageCounters::default(),
        wall_s: 0.0,
        warnings: Vec::new(),
        blow_up: None,
    };
    let mut next = 0;
    let emit = |sim: &mut dyn Stepper,
                next: &mut usize,
                report: &mut RunReport,
                observer: &mut dyn Observer|
     -> anyhow::Result<()> {
        while *next < milestones.len() && milestones[*next].event <= sim.event() {
            let d = sim.diagnostics();
            for w in &d.warnings {
                report.warn_once(w.clone(), observer);
            }
            observer.milestone(&milestones[*next], sim, &d)?;
            report.milestones.push((milestones[*next].target, d));
            report.milestone_wall_s.push(start.elapsed().as_secs_f64());
            *next += 1;
        }
        Ok(())
    };
    emit(sim, &mut next, &mut report, observer)?;
    let total = sim.total_steps();
    let grow_end = sim.schedule().events * sim.schedule().grow_every;
    // The state when growth ends: from then on nothing supplies energy.
    let mut after_growth: Option<Diagnostics> = None;
    let energy_check = |d: &Diagnostics,
                        after: &Option<Diagnostics>,
                        report: &mut RunReport,
                        observer: &mut dyn Observer| {
        let Some(w) = after.as_ref().and_then(|a| regime::energy_warning(a, d)) else {
            return;
        };
        report.warn_once(w, observer);
    };
    while sim.step_index() < total && !sim.settled() {
        match sim.step() {
            Ok(grew) => {
                // A growth's contacts change at its events; a pour's as its spheres land.
                let pouring = sim.is_pour() && sim.step_index() % POUR_TIMESTEP_CHECK_EVERY == 0;
                if grew || pouring {
                    for w in sim.timestep_warnings() {
                        report.warn_once(w, observer);
                    }
                }
                if grew {
                    emit(sim, &mut next, &mut report, observer)?;
                }
            }
            Err(b) => {
                report.blow_up = Some(b.to_string());
                break;
            }
        }
        if sim.step_index() == grow_end
            && grow_end < total
            && report.blow_up.is_none()
            && sim.closed_energy_budget()
        {
            after_growth = Some(sim.diagnostics());
        }
        if relax_snapshot_every > 0
            && report.blow_up.is_none()
            && sim.step_index() > grow_end
            && (sim.step_index() - grow_end) % relax_snapshot_every == 0
        {
            let d = sim.diagnostics();
            energy_check(&d, &after_growth, &mut report, observer);
            let index = (sim.step_index() - grow_end) / relax_snapshot_every;
            observer.relaxation_frame(index, sim, &d)?;
        }
        if sim.step_index() % 500 == 0 {
            observer.progress(sim.step_index(), total, sim.schedule().phi_at(sim.event()));
        }
    }
    if report.blow_up.is_none() && sim.is_pour() && !sim.settled() {
        let waiting = match sim.spheres_to_insert() {
            0 => String::new(),
            k => format!(" ({k} spheres were still to be inserted: with insertion.fallen_from_top a batch goes in short, as fix pour's does, once the bed reaches into the insertion region; give the region more room above the bed)"),
        };
        let w = diagnostics::SimWarning::new(
            diagnostics::WarningKind::NotSettled,
            format!(
                "the bed did not come to rest in settle.max_steps = {total} steps{waiting}: the last state is written as settled.dump all the same; raise settle.max_steps or settle.kinetic_energy_over_mgd"
            ),
        );
        report.warn_once(w, observer);
    }
    if report.blow_up.is_none()
        && sim.step_index() > sim.schedule().events * sim.schedule().grow_every
    {
        let d = sim.diagnostics();
        energy_check(&d, &after_growth, &mut report, observer);
        observer.relaxed(sim, &d)?;
        report.relaxed = Some(d);
    }
    report.counters = sim.counters().clone();
    report.wall_s = start.elapsed().as_secs_f64();
    Ok(report)
}
