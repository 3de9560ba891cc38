//! What a run measures and reports: the time and work of each stage, the state's diagnostics
//! (energies, contacts, overlaps, timestep ratios, regime warnings) and why a run stopped.

use serde::Serialize;

/// Seconds spent and work done per stage.
#[derive(Clone, Debug, Default, Serialize)]
pub struct StageCounters {
    pub integrate_s: f64,
    pub grow_s: f64,
    pub broad_phase_s: f64,
    pub contacts_s: f64,
    pub diagnostics_s: f64,
    pub steps: u64,
    pub growth_events: u64,
    pub list_builds: u64,
    /// Σ over steps of the pairs in the Verlet list (pairs examined by the contact stage).
    pub pair_checks: u64,
    /// Σ over steps of the touching pairs.
    pub contact_evaluations: u64,
}

/// The state at one moment and the quantities that say whether the run is healthy.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct Diagnostics {
    pub step: u64,
    pub time_s: f64,
    pub growth_event: u64,
    /// Nominal Σ(4/3)πr³/V (overlaps counted twice; docs/reference.md §2).
    pub volume_fraction: f64,
    pub radius_m: f64,
    pub kinetic_energy_j: f64,
    /// Σ over contacts of (8/15)Y*√R*δ^(5/2).
    pub elastic_energy_j: f64,
    pub contacts: u64,
    /// 2·contacts/N.
    pub contacts_per_particle: f64,
    /// Mean and maximum δ/d over contacts (0 when there are none).
    pub mean_overlap_over_diameter: f64,
    pub max_overlap_over_diameter: f64,
    pub max_speed_m_s: f64,
    /// Σ m v, kg·m/s (conserved by the pair forces).
    pub momentum_kg_m_s: [f64; 3],
    pub dt_over_rayleigh_time: f64,
    /// dt / t_c with t_c the Hertz duration of an impact at twice the fastest speed (the largest
    /// possible relative speed); 0 when nothing moves.
    pub dt_over_hertz_time: f64,
    /// Where the state leaves the quasi-static regime ([`super::regime`]); empty when it does not.
    pub warnings: Vec<SimWarning>,
    /// Σ(1/2)Iω², J (frictional scenes only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rotational_kinetic_energy_j: Option<f64>,
    /// Contacts at the Coulomb limit in the last force evaluation (frictional scenes only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sliding_contacts: Option<u64>,
    /// Energy dissipated by sliding since the start, Σ −F_t·v_tr dt, J (frictional scenes only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub friction_work_j: Option<f64>,
    /// Sphere–wall contacts now (pour scenes only; `contacts` counts sphere pairs).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wall_contacts: Option<u64>,
}

/// Why a run stopped early.
#[derive(Clone, Debug, PartialEq)]
pub struct BlowUp {
    pub step: u64,
    pub volume_fraction: f64,
    pub reason: String,
}

impl std::fmt::Display for BlowUp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the run stopped at step {} (volume fraction {:.4}): {}",
            self.step, self.volume_fraction, self.reason
        )
    }
}

impl std::error::Error for BlowUp {}

/// Timestep warning thresholds, checked at growth events once contacts exist. The reference
/// run starts at dt/T_R = 0.4 and is stable (docs/reference.md §2); large packings have contacts from
/// the first steps, so the Rayleigh warning starts above the reference value.
pub const WARN_DT_OVER_RAYLEIGH: f64 = 0.5;
/// Fewer than 10 steps per Hertz collision resolves it poorly.
pub const WARN_DT_OVER_HERTZ: f64 = 0.1;

/// What a simulator warning is about. A run reports each kind once: a run that leaves its
/// regime usually stays out of it, and one line says so.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum WarningKind {
    /// Mean δ/d beyond Hertz's small-strain range.
    SmallStrain,
    /// Mean δ/d beyond what collisions and the volume fraction need.
    Overlap,
    /// The radii grow faster than one collision relaxes.
    Growth,
    /// The mechanical energy rose after growth with nothing to supply it.
    Energy,
    /// The timestep over the Rayleigh time of the smallest sphere.
    RayleighTime,
    /// The timestep over the Hertz collision time.
    HertzTime,
    /// A pour reached `settle.max_steps` before its bed came to rest.
    NotSettled,
}

/// A simulator warning: its kind, and its text as printed (with the numbers it is about).
/// It is written out as its text (snapshot JSON, run.json, the study table).
#[derive(Clone, Debug, PartialEq)]
pub struct SimWarning {
    pub kind: WarningKind,
    pub text: String,
}

impl SimWarning {
    pub fn new(kind: WarningKind, text: String) -> SimWarning {
        SimWarning { kind, text }
    }
}

impl std::fmt::Display for SimWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.text)
    }
}

impl serde::Serialize for SimWarning {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.text)
    }
}
