//! Snapshots on disk: a LIGGGHTS-style dump (`id type x y z vx vy vz radius`, `pp pp pp`,
//! positions wrapped, shortest round-trip numbers) beside a JSON with the scene, the step, the
//! exact volume fraction and the diagnostics. Both are written to temporary names and renamed,
//! so an interrupted run leaves whole snapshots or none.

use super::diagnostics::Diagnostics;
use super::scene::Scene;
use super::schedule::Milestone;
use super::sizes::SizeSummary;
use super::{Observer, RunReport, Stepper};
use crate::frame::Frame;
use crate::io::atomic::AtomicFile;
use crate::io::contacts::{write_contact_frame, ContactFrame, FIRST_ENTRY_LINE};
use crate::io::write::{write_dump_frame, NumberStyle};
use anyhow::Context;
use serde_json::json;
use std::io::Write;
use std::path::{Path, PathBuf};

/// File stem of a milestone's snapshot: `phi_0.1`, `phi_0.65`.
pub fn snapshot_stem(target: f64) -> String {
    format!("phi_{target}")
}

/// Whether `name` is a snapshot file of a growth run: `phi_<target>` or `relaxed_<k>`, `.dump`
/// or `.json`.
fn is_snapshot_file(name: &str) -> bool {
    let Some(stem) = name
        .strip_suffix(CONTACTS_SUFFIX)
        .or_else(|| name.strip_suffix(".dump"))
        .or_else(|| name.strip_suffix(".json"))
    else {
        return false;
    };
    let numeric = |s: &str, float: bool| {
        !s.is_empty()
            && s.bytes().all(|c| {
                c.is_ascii_digit() || (float && matches!(c, b'.' | b'e' | b'E' | b'-' | b'+'))
            })
    };
    stem.strip_prefix("phi_").is_some_and(|t| numeric(t, true))
        || stem == "relaxed"
        || stem == super::SETTLED_STEM
        || ["relaxed_", "pour_"]
            .iter()
            .any(|p| stem.strip_prefix(p).is_some_and(|k| numeric(k, false)))
}

/// Removes the snapshots an earlier run left in `dir` (only the files of [`snapshot_stem`]'s
/// and the relaxation frames' naming), so that the folder holds one scene's snapshots and a
/// glob over it cannot mix two scenes. Returns how many files it removed.
pub fn remove_snapshots(dir: &Path) -> anyhow::Result<usize> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(0);
    };
    let mut removed = 0;
    for e in entries.flatten() {
        let is_file = e.file_type().is_ok_and(|t| t.is_file());
        if is_file && e.file_name().to_str().is_some_and(is_snapshot_file) {
            std::fs::remove_file(e.path())
                .with_context(|| format!("removing the earlier snapshot {}", e.path().display()))?;
            removed += 1;
        }
    }
    Ok(removed)
}

/// The frame of the simulation now, particles in id order.
pub fn snapshot_frame(sim: &dyn Stepper) -> (Frame, Vec<[f64; 3]>) {
    let (ids, x, v) = sim.state_by_id();
    let simbox = sim.simbox();
    let frame = Frame {
        source: "granpack generate".into(),
        index_in_file: 0,
        timestep: sim.step_index(),
        simbox,
        ids: ids.into_iter().map(u64::from).collect(),
        types: None,
        positions: x.into(),
        radii: sim.radii_by_id().into(),
        first_row_line: None,
    };
    (frame, v)
}

/// The contacts of the simulation now as a contact file's frame (`<stem>.contacts.dump`),
/// `None` unless the scene records them.
pub fn contact_frame(sim: &dyn Stepper, stem: &str) -> Option<ContactFrame> {
    let contacts = sim.contacts_by_id()?;
    let ids = |k: usize| contacts.iter().map(|c| u64::from(c.ids[k])).collect();
    Some(ContactFrame {
        source: format!("{stem}{CONTACTS_SUFFIX}"),
        index_in_file: 0,
        timestep: sim.step_index(),
        id1: ids(0),
        id2: ids(1),
        force: contacts.iter().map(|c| c.force_n).collect(),
        normal: Some(contacts.iter().map(|c| c.normal_force_n).collect()),
        lines: (FIRST_ENTRY_LINE..FIRST_ENTRY_LINE + contacts.len()).collect(),
        neighbour_pairs: 0,
    })
}

/// What a snapshot's contact file adds to its stem.
pub const CONTACTS_SUFFIX: &str = ".contacts.dump";

/// What [`write_snapshot`] wrote: the dump's path, its frame (`source` the dump's file name)
/// and its contacts, for a caller that analyses them next.
pub struct Snapshot {
    pub dump: PathBuf,
    pub frame: Frame,
    pub contacts: Option<ContactFrame>,
}

/// Writes `<dir>/<stem>.dump` and `<dir>/<stem>.json`, and `<dir>/<stem>.contacts.dump` when
/// the scene records its contacts.
pub fn write_snapshot(
    dir: &Path,
    stem: &str,
    scene: &Scene,
    sim: &dyn Stepper,
    milestone: Option<&Milestone>,
    diagnostics: &Diagnostics,
) -> anyhow::Result<Snapshot> {
    let (mut frame, v) = snapshot_frame(sim);
    let polydisperse = sim.schedule().polydisperse_volume_m3.is_some();
    let dump = dir.join(format!("{stem}.dump"));
    let mut f =
        AtomicFile::create(&dump).with_context(|| format!("creating {}", dump.display()))?;
    let omega = sim.angular_velocities_by_id();
    write_dump_frame(
        &mut f,
        &frame,
        Some(&v),
        omega.as_deref(),
        NumberStyle::Full,
    )
    .and_then(|_| f.commit())
    .with_context(|| format!("writing {}", dump.display()))?;
    let contacts = contact_frame(sim, stem);
    if let Some(contacts) = &contacts {
        let path = dir.join(&contacts.source);
        let mut f =
            AtomicFile::create(&path).with_context(|| format!("creating {}", path.display()))?;
        write_contact_frame(&mut f, contacts, &frame.simbox)
            .and_then(|_| f.commit())
            .with_context(|| format!("writing {}", path.display()))?;
    }
    let mut meta = json!({
        "dump": format!("{stem}.dump"),
        "kernel": sim.kernel(),
        "milestone": milestone.map(|m| m.target),
        "step": sim.step_index(),
        "growth_event": sim.event(),
        "volume_fraction": diagnostics.volume_fraction,
        "volume_fraction_note": "nominal Σ (4/3)π r_i³ / V over every sphere; overlapping lens volumes are counted twice",
        "box_edge_m": sim.schedule().box_edge_m,
        "radius_m": sim.radius_m(),
        "diagnostics": diagnostics,
        "scene": scene,
    });
    if milestone.is_none() {
        if let Some(bed) = super::pour_scene::bed_region(scene).filter(|_| scene.is_pour()) {
            meta["bed_region"] = json!(bed);
            meta["bed_region_note"] = json!("the region that holds the settled bed, in the analyser's region syntax: the filled part from the floor to the free surface less 2 d");
        }
    }
    if polydisperse {
        meta["radius_m_note"] =
            json!("the largest radius; `radii` has the distribution's moments now");
        meta["radii"] = json!(SizeSummary::of(&frame.radii));
    }
    write_json(&dir.join(format!("{stem}.json")), &meta)?;
    frame.source = format!("{stem}.dump");
    Ok(Snapshot {
        dump,
        frame,
        contacts,
    })
}

pub fn write_json(path: &Path, value: &serde_json::Value) -> anyhow::Result<()> {
    let mut f = AtomicFile::create(path).with_context(|| format!("creating {}", path.display()))?;
    serde_json::to_writer_pretty(&mut f, value)
        .map_err(std::io::Error::from)
        .and_then(|_| writeln!(f))
        .and_then(|_| f.commit())
        .with_context(|| format!("writing {}", path.display()))
}

/// The observer that writes a run's snapshots (`phi_*.dump`, `relaxed*.dump`) into `dir`, as
/// `granpack generate` does. It draws nothing: a front end that shows progress or warnings
/// wraps it in an observer of its own.
pub struct SnapshotWriter<'a> {
    pub dir: PathBuf,
    pub scene: &'a Scene,
    pub written: Vec<PathBuf>,
}

impl<'a> SnapshotWriter<'a> {
    pub fn new(dir: PathBuf, scene: &'a Scene) -> Self {
        SnapshotWriter {
            dir,
            scene,
            written: Vec::new(),
        }
    }
}

impl Observer for SnapshotWriter<'_> {
    fn milestone(
        &mut self,
        milestone: &Milestone,
        sim: &dyn Stepper,
        diagnostics: &Diagnostics,
    ) -> anyhow::Result<()> {
        let stem = snapshot_stem(milestone.target);
        let path = write_snapshot(
            &self.dir,
            &stem,
            self.scene,
            sim,
            Some(milestone),
            diagnostics,
        )?;
        self.written.push(path.dump);
        Ok(())
    }

    fn relaxed(&mut self, sim: &dyn Stepper, diagnostics: &Diagnostics) -> anyhow::Result<()> {
        let stem = sim.snapshot_stems().0;
        let path = write_snapshot(&self.dir, stem, self.scene, sim, None, diagnostics)?;
        self.written.push(path.dump);
        Ok(())
    }

    fn relaxation_frame(
        &mut self,
        index: u64,
        sim: &dyn Stepper,
        diagnostics: &Diagnostics,
    ) -> anyhow::Result<()> {
        let stem = format!("{}{index}", sim.snapshot_stems().1);
        let path = write_snapshot(&self.dir, &stem, self.scene, sim, None, diagnostics)?;
        self.written.push(path.dump);
        Ok(())
    }
}

/// `run.json`: the scene, the schedule, every milestone's diagnostics, where time went.
pub fn write_run_report(
    dir: &Path,
    scene: &Scene,
    report: &RunReport,
    threads: usize,
) -> anyhow::Result<()> {
    let mut value = json!({
        "scene": scene,
        "threads": threads,
        "report": report,
        "ns_per_particle_step": 1e9 * report.wall_s
            / (report.counters.steps.max(1) as f64 * scene.particles.count as f64),
    });
    if !scene.particles.radius_distribution.is_monodisperse() {
        if let Ok(radii) = scene.particles.initial_radii(scene.seed) {
            let start = SizeSummary::of(&radii);
            let schedule = super::schedule::GrowthSchedule::with_radii(scene, &radii);
            value["radii_start"] = json!(start);
            value["radii_target"] = json!(start.scaled(schedule.scale_at(schedule.events)));
        }
    }
    write_json(&dir.join("run.json"), &value)
}

/// The end-of-run table, one row per milestone.
pub fn summary_table(report: &RunReport) -> String {
    let mut s = String::new();
    s.push_str(" milestone      step        φ  contacts/particle  mean δ/d   max δ/d   max speed m/s   KE J        elastic J   dt/T_R  dt/T_H  wall s\n");
    let rows = report
        .milestones
        .iter()
        .zip(&report.milestone_wall_s)
        .map(|((t, d), w)| (format!("{t}"), d, format!("{w:.3}")))
        .chain(report.relaxed.iter().map(|d| {
            (
                report.final_stem.to_string(),
                d,
                format!("{:.3}", report.wall_s),
            )
        }));
    for (name, d, wall) in rows {
        s.push_str(&format!(
            " {:<9} {:>9} {:>8.5} {:>18.3} {:>9.5} {:>9.5} {:>15.4e} {:>11.4e} {:>11.4e} {:>7.3} {:>7.3} {:>7}\n",
            name,
            d.step,
            d.volume_fraction,
            d.contacts_per_particle,
            d.mean_overlap_over_diameter,
            d.max_overlap_over_diameter,
            d.max_speed_m_s,
            d.kinetic_energy_j,
            d.elastic_energy_j,
            d.dt_over_rayleigh_time,
            d.dt_over_hertz_time,
            wall,
        ));
    }
    let c = &report.counters;
    let total = c.integrate_s + c.grow_s + c.broad_phase_s + c.contacts_s + c.diagnostics_s;
    s.push_str(&format!(
        " {} steps in {:.3} s ({}): integrate {:.3} s, grow {:.3} s, broad phase {:.3} s ({} list builds), contacts {:.3} s ({:.3e} contact evaluations of {:.3e} pair checks), diagnostics {:.3} s; {:.3} s outside the stages\n",
        c.steps,
        report.wall_s,
        report.kernel,
        c.integrate_s,
        c.grow_s,
        c.broad_phase_s,
        c.list_builds,
        c.contacts_s,
        c.contact_evaluations as f64,
        c.pair_checks as f64,
        c.diagnostics_s,
        (report.wall_s - total).max(0.0),
    ));
    s
}
