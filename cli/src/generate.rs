use crate::spelling::say;
use anyhow::Result;
use clap::Args;
use granpack::numbers::human;
use granpack::sim::builtin::{load_scene, BUILTIN_SCENES};
use granpack::sim::output::{summary_table, write_run_report, SnapshotWriter};
use granpack::sim::{self, GrowthSchedule, Scene};
use granpack::sim::{Diagnostics, Milestone, Observer, Stepper};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

/// Scene selection shared by `generate`, `schedule` (and later `run`).
#[derive(Args, Debug, Clone)]
pub struct SceneArgs {
    /// Scene file (TOML, every key optional; see docs/commands/generate.md) or the name of a
    /// built-in scene (`granpack scenes` lists them).
    /// Without one: the reference study (1000 spheres of 2e-6 m grown from φ 1e-4 to 0.8 in
    /// 50000 steps of 1e-7 s, Hertz, e 0.5).
    #[arg(value_name = "SCENE")]
    pub scene: Option<PathBuf>,
    /// Override a scene key, e.g. --set contact.model=hertz+sjkr --set material.restitution=1
    /// (repeatable; applied after the file).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Random seed of placement and initial velocity directions (same as --set seed=N).
    #[arg(long)]
    pub seed: Option<u64>,
}

impl SceneArgs {
    pub fn load(&self) -> Result<Scene> {
        let mut overrides = self.set.clone();
        if let Some(s) = self.seed {
            overrides.push(format!("seed={s}"));
        }
        Ok(load_scene(self.scene.as_deref(), &overrides)?)
    }
}

#[derive(Args, Debug)]
pub struct GenerateArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Output folder: one <phi_X>.dump + .json per milestone, scene.toml and run.json.
    #[arg(long, short, value_name = "DIR", default_value = "granpack-generate")]
    out: PathBuf,
    /// No progress bar and no summary table.
    #[arg(long, short)]
    quiet: bool,
}

pub fn run(a: GenerateArgs) -> Result<ExitCode> {
    let scene = a.scene.load()?;
    if let Some(why) = scene.takes_no_snapshot() {
        anyhow::bail!("{why}");
    }
    let _lock = granpack::io::atomic::prepare_output_dir(&a.out)?;
    let removed = granpack::sim::output::remove_snapshots(&a.out)?;
    if removed > 0 && !a.quiet {
        say!(
            "note: removed {removed} snapshot file(s) of an earlier run from {}",
            a.out.display()
        );
    }
    granpack::io::atomic::write_text(&a.out.join("scene.toml"), &scene.to_toml())?;
    let mut sim = sim::build(&scene, scene.engine.options())?;
    let mut terminal = Terminal::new(
        SnapshotWriter::new(a.out.clone(), &scene),
        sim.total_steps(),
        a.quiet,
    );
    let result = sim::run_with_frames(
        sim.as_mut(),
        &mut terminal,
        scene.output.relax_snapshot_every,
    );
    terminal.bar.finish_and_clear();
    let writer = terminal.writer;
    let report = result?;
    write_run_report(&a.out, &scene, &report, rayon::current_num_threads())?;
    if !a.quiet {
        eprint!("{}", summary_table(&report));
        say!(
            "{} snapshot(s) in {} ({:.1} ns per particle-step)",
            writer.written.len(),
            a.out.display(),
            1e9 * report.wall_s
                / (report.counters.steps.max(1) as f64 * scene.particles.count as f64)
        );
    }
    if let (true, None, Some(bed)) = (
        scene.is_pour() && !a.quiet,
        &report.blow_up,
        sim::pour_scene::bed_region(&scene),
    ) {
        say!(
            "the bed: granpack analyse {} --region '{bed}' (the filled part: from the floor to the free surface less 2 d)",
            a.out.join("settled.dump").display()
        );
    }
    if let Some(reason) = &report.blow_up {
        say!(
            "error: {reason}\n{} snapshot(s) written before it are kept in {}",
            writer.written.len(),
            a.out.display()
        );
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

/// `granpack generate`'s observer: the snapshots written by the library's writer, warnings on
/// stderr, and a progress bar when stderr is a terminal.
struct Terminal<'a> {
    writer: SnapshotWriter<'a>,
    bar: ProgressBar,
}

impl<'a> Terminal<'a> {
    fn new(writer: SnapshotWriter<'a>, total_steps: u64, quiet: bool) -> Self {
        let bar = if quiet || !std::io::stderr().is_terminal() {
            ProgressBar::hidden()
        } else {
            let b = ProgressBar::new(total_steps);
            b.set_style(
                ProgressStyle::with_template("{bar:30} step {pos}/{len}  {msg}  left {eta}")
                    .expect("valid template"),
            );
            b
        };
        Terminal { writer, bar }
    }
}

impl Observer for Terminal<'_> {
    fn milestone(&mut self, m: &Milestone, sim: &dyn Stepper, d: &Diagnostics) -> Result<()> {
        self.writer.milestone(m, sim, d)
    }

    fn relaxed(&mut self, sim: &dyn Stepper, d: &Diagnostics) -> Result<()> {
        self.writer.relaxed(sim, d)
    }

    fn relaxation_frame(&mut self, index: u64, sim: &dyn Stepper, d: &Diagnostics) -> Result<()> {
        self.writer.relaxation_frame(index, sim, d)
    }

    fn warning(&mut self, message: &str) {
        self.bar.suspend(|| say!("warning: {message}"));
    }

    fn progress(&mut self, step: u64, _total: u64, volume_fraction: f64) {
        self.bar.set_position(step);
        let rate = step as f64 / self.bar.elapsed().as_secs_f64().max(1e-9);
        self.bar
            .set_message(format!("φ {volume_fraction:.4}  {rate:.0} steps/s"));
    }
}

#[derive(Args, Debug)]
pub struct ScheduleArgs {
    #[command(flatten)]
    scene: SceneArgs,
}

pub fn schedule(a: ScheduleArgs) -> Result<ExitCode> {
    let scene = a.scene.load()?;
    super::print_stdout(&schedule_text(&scene))?;
    Ok(ExitCode::SUCCESS)
}

/// The timestep against the contact times: what a scene can know of the run's timestep checks
/// before it runs. dt/T_Rayleigh is fixed by the smallest sphere (largest at the start, since
/// growth only lengthens it); dt/T_Hertz depends on the speeds of the collisions, known only
/// while running.
fn timestep_line(scene: &Scene) -> String {
    use granpack::sim::diagnostics::{WARN_DT_OVER_HERTZ, WARN_DT_OVER_RAYLEIGH};
    let Ok(radii) = scene.particles.initial_radii(scene.seed) else {
        return String::new();
    };
    let p = &scene.particles;
    let m = &scene.material;
    let smallest = radii.iter().copied().fold(f64::INFINITY, f64::min);
    if let Some(t_c) = scene.hooke_contact_time_s(smallest) {
        return format!(
            "timestep {} s: dt/t_c {} for the smallest initial spheres, t_c = {} s the Hooke contact time π/√(k_n/m* − γ_n²/4) (refused above 0.1)\n",
            human(scene.growth.timestep_s),
            granpack::numbers::sig(scene.growth.timestep_s / t_c, 3),
            granpack::numbers::sig(t_c, 3)
        );
    }
    let t_r = granpack::sim::contact::rayleigh_time_s(
        smallest,
        p.density_kg_m3,
        m.youngs_modulus_pa,
        m.poisson_ratio,
    );
    format!(
        "timestep {} s: dt/T_Rayleigh {} for the smallest initial sphere (warned above {WARN_DT_OVER_RAYLEIGH} once spheres touch); dt/T_Hertz depends on the collision speeds and is checked during the run (warned above {WARN_DT_OVER_HERTZ})\n",
        human(scene.growth.timestep_s),
        granpack::numbers::sig(scene.growth.timestep_s / t_r, 3)
    )
}

/// The distribution's kind as written in the scene.
fn radius_distribution_name(scene: &Scene) -> String {
    toml::Value::try_from(&scene.particles.radius_distribution)
        .ok()
        .and_then(|v| v.get("kind").and_then(|k| k.as_str()).map(str::to_string))
        .unwrap_or_default()
}

/// A pour's plan as text: the box and the broad phase's cube, the batches, the timestep and
/// when the run ends (a pour has no growth schedule).
fn pour_plan_text(scene: &Scene) -> String {
    let b = scene.container.as_ref().expect("a pour has a box");
    let ins = scene.insertion.as_ref().expect("a pour has an insertion");
    let settle = scene.settle_or_default();
    let n = scene.particles.count;
    let batch = ins.batch_size(n);
    let flags: Vec<&str> = b.boundary.iter().map(|a| a.name()).collect();
    let mut out = format!(
        "pour: {n} spheres of radius {} m into the box {:?} to {:?} m ({}), {} wall(s)\n",
        human(scene.particles.radius_m),
        b.lo_m,
        b.hi_m,
        flags.join(" "),
        scene.walls.len()
    );
    let placement = if ins.fallen_from_top {
        "; placed as fix pour places them (heights crowding to the top, fall speeds), a batch going in short once the bed reaches the region, the rest with the next batches"
    } else {
        "; placed uniformly"
    };
    out.push_str(&format!(
        "insertion: {} batch(es) of up to {batch}, every {} steps (the last at step {}), in {:?} to {:?} m{placement}\n",
        n.div_ceil(batch.max(1)),
        ins.every_steps,
        ins.last_batch_step(n),
        ins.region_lo_m,
        ins.region_hi_m
    ));
    // A growth checks dt against the collision times at its events; a pour every few steps.
    let line = timestep_line(scene);
    out.push_str(
        line.split(" (warned above")
            .next()
            .unwrap_or(&line)
            .trim_end(),
    );
    // A Hooke contact time does not depend on the speed: the check at load is the whole check.
    if scene.contact.hooke().is_none() {
        out.push_str(&format!(
            " (the run checks dt/T_Hertz every {} steps with contacts, the fastest sphere falling onto spheres at rest)",
            granpack::sim::POUR_TIMESTEP_CHECK_EVERY
        ));
    }
    out.push('\n');
    out.push_str(&format!(
        "end: kinetic energy per sphere below {} m g d for {} steps (checked every 100), or at step {}\n",
        human(settle.kinetic_energy_over_mgd),
        settle.quiet_steps,
        settle.max_steps
    ));
    if let Some(bed) = granpack::sim::pour_scene::bed_region(scene) {
        out.push_str(&format!("the bed is analysed in the region {bed}\n"));
    }
    out
}

/// The growth schedule as text: events, Rgrowrate, % per event, each milestone's step and φ;
/// a pour's plan for a pour scene.
pub fn schedule_text(scene: &Scene) -> String {
    if scene.is_pour() {
        return pour_plan_text(scene);
    }
    let s = GrowthSchedule::new(scene);
    let g = &scene.growth;
    let mut out = String::new();
    out.push_str(&format!(
        "{} spheres, box edge {} m, radius {} m → {} m, alpha {} → {}\n",
        s.count,
        human(s.box_edge_m),
        human(s.radius_start_m),
        human(s.radius_target_m),
        human(g.alpha_start),
        human(g.alpha_target)
    ));
    out.push_str(&format!(
        "grow_every {}  growth events {}  Rgrowrate {:.12}  growth per event {:.10} %\n",
        g.grow_every,
        s.events,
        s.rate,
        s.percent_per_event()
    ));
    if s.polydisperse_volume_m3.is_some() {
        if let Ok(radii) = scene.particles.initial_radii(scene.seed) {
            let start = granpack::sim::sizes::SizeSummary::of(&radii);
            let end = start.scaled(s.scale_at(s.events));
            out.push_str(&format!(
                "sizes {}: radius min {:.6e} mean {:.6e} max {:.6e} m (sd {:.6e}, Sauter mean {:.6e}, max/min {:.4}) → ×{:.6} at the target: mean {:.6e} m, max {:.6e} m (the radius above is the largest)\n",
                radius_distribution_name(scene),
                start.min_m,
                start.mean_m,
                start.max_m,
                start.sd_m,
                start.sauter_mean_m,
                start.size_ratio,
                s.scale_at(s.events),
                end.mean_m,
                end.max_m
            ));
        }
    }
    out.push_str(&timestep_line(scene));
    out.push_str(" milestone  event    step  volume fraction\n");
    for m in &s.milestones {
        out.push_str(&format!(
            " {:<9} {:>6} {:>7}  {:.15}\n",
            m.target, m.event, m.step, m.phi
        ));
    }
    out
}

/// `granpack scenes`: the built-in scenes, one per line.
pub fn list_scenes() -> String {
    let width = BUILTIN_SCENES
        .iter()
        .map(|s| s.name.len())
        .max()
        .unwrap_or(0);
    BUILTIN_SCENES
        .iter()
        .map(|s| format!("{:width$}  {}\n", s.name, s.summary))
        .collect()
}
