//! The scene: everything a growth run depends on, as a TOML file.
//!
//! Every field carries its SI unit in its name (or is dimensionless and says what it is counted
//! in), and every field left out takes the value of the reference study
//! (the original study; docs/reference.md §2), so an empty scene *is* the
//! reference study.

pub use super::normal::Hooke;
pub use super::pour::{BoxSettings, Gravity, Insertion, Settle, WallSpec};
pub use super::sizes::RadiusDistribution;
use crate::named::named_choices;
use serde::{Deserialize, Serialize};
use std::fmt;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scene {
    /// Seed of the random placement and initial velocity directions.
    pub seed: u64,
    pub particles: Particles,
    pub material: Material,
    pub contact: Contact,
    pub growth: Growth,
    pub neighbours: NeighbourSettings,
    pub output: Output,
    pub engine: EngineSettings,
    /// The box of a pour scene (absent in growth scenes, whose box is the periodic cube their
    /// `growth.alpha_start` fixes).
    #[serde(rename = "box", skip_serializing_if = "Option::is_none")]
    pub container: Option<BoxSettings>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gravity: Option<Gravity>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub walls: Vec<WallSpec>,
    /// Present in pour scenes only: it makes a scene a pour ([`Scene::is_pour`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub insertion: Option<Insertion>,
    /// When a pour ends (the defaults of [`Settle`] when absent).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub settle: Option<Settle>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Particles {
    /// Number of spheres (all identical).
    pub count: usize,
    /// Initial radius, m.
    pub radius_m: f64,
    /// Solid density, kg/m³ (mass follows the radius at this density).
    pub density_kg_m3: f64,
    /// Initial speed, m/s: 0 starts at rest as in the study; > 0 gives every sphere this speed
    /// in a random direction.
    pub initial_speed_m_s: f64,
    /// Initial sizes: `{ kind = "monodisperse" }` (every radius `radius_m`, the default),
    /// `"discrete"`, `"lognormal"` or `"uniform"` ([`RadiusDistribution`]). Growth scales every
    /// radius by the same factor.
    pub radius_distribution: RadiusDistribution,
}

impl Particles {
    /// The initial radii in id order, m (the distribution's draw from `seed`).
    pub fn initial_radii(&self, seed: u64) -> Result<Vec<f64>, String> {
        self.radius_distribution
            .sample(self.count, self.radius_m, seed)
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Material {
    /// Young's modulus Y, Pa.
    pub youngs_modulus_pa: f64,
    /// Poisson ratio ν (dimensionless, in (−1, 0.5)).
    pub poisson_ratio: f64,
    /// Coefficient of restitution e in [0, 1]: 1 = no damping, 0 = the limit β = −1.
    pub restitution: f64,
}

/// A contact law; its one parser is [`FromStr`](std::str::FromStr) (scene files, `--model`,
/// the Python package), its one spelling [`ContactModel::name`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum ContactModel {
    /// `pair_style gran model hertz tangential off`
    Hertz,
    /// `… cohesion sjkr`: F_coh = −k·π a² (contact circle area).
    HertzSjkr,
    /// `… cohesion sjkr2`: F_coh = −k·2π(2R*)δ.
    HertzSjkr2,
    /// LAMMPS `pair_style gran/hooke/history`: the linear spring–dashpot with given
    /// stiffnesses and damping rates ([`Contact::hooke`]), no cohesion.
    Hooke,
}

named_choices!(ContactModel, "contact model", [
    Hertz => "hertz",
    HertzSjkr => "hertz+sjkr",
    HertzSjkr2 => "hertz+sjkr2",
    Hooke => "hooke",
]);

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Contact {
    /// "hertz" | "hertz+sjkr" | "hertz+sjkr2" | "hooke"
    pub model: ContactModel,
    /// Cohesion energy density k, J/m³ (used by the sJKR models only).
    pub cohesion_energy_density_j_m3: f64,
    /// `"none"` (frictionless, the study), `"history"` (LIGGGHTS `tangential history`: a
    /// Mindlin spring on the accumulated tangential displacement, Coulomb-limited, with
    /// particle rotation) or `"mindlin"` (LAMMPS `tangential mindlin`, the same spring with
    /// LAMMPS' rotation of the history and Coulomb test).
    pub tangential: TangentialModel,
    /// Coulomb friction coefficient μ (dimensionless, ≥ 0), used by `history` and `mindlin`.
    pub friction_coefficient: f64,
    /// `model = "hooke"` only: normal stiffness k_n, N/m (LAMMPS `Kn`). Required by it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub normal_stiffness_n_m: Option<f64>,
    /// `model = "hooke"` only: normal damping rate γ_n, 1/s; the damping force is m*γ_n v_n
    /// (LAMMPS `gamma_n`). Required by it (0 = elastic).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub normal_damping_per_s: Option<f64>,
    /// `model = "hooke"` only: tangential stiffness k_t, N/m; (2/7)k_n when absent (LAMMPS
    /// `Kt` NULL).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tangential_stiffness_n_m: Option<f64>,
    /// `model = "hooke"` only: tangential damping rate γ_t, 1/s; γ_n/2 when absent (LAMMPS
    /// `gamma_t` NULL). 0 is LAMMPS' `dampflag` 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tangential_damping_per_s: Option<f64>,
}

/// The keys of the linear spring–dashpot, as the scene spells them.
pub const HOOKE_KEYS: [&str; 4] = [
    "contact.normal_stiffness_n_m",
    "contact.normal_damping_per_s",
    "contact.tangential_stiffness_n_m",
    "contact.tangential_damping_per_s",
];

impl Contact {
    /// The four Hooke values as given, in [`HOOKE_KEYS`] order.
    pub fn hooke_values(&self) -> [Option<f64>; 4] {
        [
            self.normal_stiffness_n_m,
            self.normal_damping_per_s,
            self.tangential_stiffness_n_m,
            self.tangential_damping_per_s,
        ]
    }

    /// The linear spring–dashpot of `model = "hooke"`, with LAMMPS' defaults for the
    /// tangential values; `None` without a stiffness and a damping rate (a validated hooke
    /// scene has both).
    pub fn hooke(&self) -> Option<Hooke> {
        let (kn, gamma_n) = (self.normal_stiffness_n_m?, self.normal_damping_per_s?);
        Some(Hooke {
            kn_n_m: kn,
            kt_n_m: self.tangential_stiffness_n_m.unwrap_or(kn * 2.0 / 7.0),
            gamma_n_per_s: gamma_n,
            gamma_t_per_s: self.tangential_damping_per_s.unwrap_or(0.5 * gamma_n),
        })
    }

    /// The friction coefficient the tangential law applies: μ with `history` or `mindlin`, 0
    /// without friction.
    pub fn friction_in_effect(&self) -> f64 {
        if self.tangential.frictional() {
            self.friction_coefficient
        } else {
            0.0
        }
    }

    /// The tangential law the physics needs. Friction with μ = 0 caps every tangential force
    /// at μ|F_n| = 0 and never turns a sphere: it is the frictionless law exactly, and runs as
    /// `none`, so that the scene gives the same bytes whichever way it is spelled.
    pub fn tangential_in_effect(&self) -> TangentialModel {
        match self.tangential {
            t if t.frictional() && self.friction_coefficient == 0.0 => TangentialModel::None,
            t => t,
        }
    }
}

/// The tangential contact model; one parser ([`FromStr`](std::str::FromStr)), one spelling
/// ([`TangentialModel::name`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(try_from = "String", into = "String")]
pub enum TangentialModel {
    /// No tangential force and no rotation (`tangential off`).
    #[default]
    None,
    /// `tangential history` with Coulomb friction.
    History,
    /// LAMMPS' `tangential mindlin`: the history rotated and rescaled, the damped force
    /// against the Coulomb limit ([`super::contact::MindlinFriction`]).
    Mindlin,
}

impl TangentialModel {
    /// Whether the law has Coulomb friction (every model but `none`).
    pub fn frictional(self) -> bool {
        self != TangentialModel::None
    }
}

named_choices!(TangentialModel, "tangential model", [
    None => "none",
    History => "history",
    Mindlin => "mindlin",
]);

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Growth {
    /// Initial nominal volume fraction; fixes the periodic cube's edge from count and radius.
    pub alpha_start: f64,
    /// Final nominal volume fraction, reached exactly at the last growth event.
    pub alpha_target: f64,
    /// Steps over which the radius grows (the report's `growts`).
    pub grow_steps: u64,
    /// Steps between growth events (the report's `growevery`); must divide grow_steps.
    pub grow_every: u64,
    /// Integration timestep, s.
    pub timestep_s: f64,
    /// Steps run after the last growth event at fixed radius (a final snapshot is written).
    pub relax_steps: u64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NeighbourSettings {
    /// Verlet skin, in diameters at the time the list is built. Larger skins rebuild less
    /// often and check more pairs per step. It sets when the spheres are re-sorted and so the
    /// order in which each sphere's forces are summed: runs with two skins differ by round-off,
    /// which a long (chaotic) run amplifies, but not in their statistics.
    pub skin_diameters: f64,
}

/// Threading thresholds. They change speed only: the snapshots are byte-identical for any
/// values (tested).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EngineSettings {
    /// Spheres from which a run uses several threads. Unset: the kernel's own threshold
    /// (`sim::kernel::Kernel::PARALLEL_MIN_PARTICLES`: 50 000 for identical frictionless
    /// spheres, whose step is too cheap to share below that; 2 000 for every other scene).
    /// Sweeps use the cores by running scenes side by side instead.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub parallel_min_particles: Option<usize>,
    /// Listed pairs from which the contact stage of a parallel run splits over two threads.
    pub parallel_min_pairs: usize,
}

impl Default for EngineSettings {
    fn default() -> Self {
        EngineSettings {
            parallel_min_particles: None,
            parallel_min_pairs: 4096,
        }
    }
}

impl EngineSettings {
    pub fn options(&self) -> EngineOptions {
        EngineOptions {
            parallel_min_particles: self.parallel_min_particles,
            parallel_min_pairs: self.parallel_min_pairs,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Output {
    /// Nominal volume fractions at which a snapshot is written (at the first growth event whose
    /// volume fraction reaches each one).
    pub milestones: Vec<f64>,
    /// During the relaxation steps, also write a snapshot every this many steps
    /// (`relaxed_1`, `relaxed_2`, …: frames of one packing, e.g. to average g(r) over); 0 = none.
    pub relax_snapshot_every: u64,
    /// Also write each snapshot's contacts (`<stem>.contacts.dump`, LAMMPS `dump local`: the
    /// two ids and the normal and tangential force on the first, N, of every touching pair of
    /// spheres); a study then analyses their load. Off, the force kernels skip the copy (and
    /// the key is left out of written scenes, which read the same).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub contacts: bool,
}

impl Default for Scene {
    fn default() -> Self {
        Scene {
            seed: 1,
            particles: Particles::default(),
            material: Material::default(),
            contact: Contact::default(),
            growth: Growth::default(),
            neighbours: NeighbourSettings::default(),
            output: Output::default(),
            engine: EngineSettings::default(),
            container: None,
            gravity: None,
            walls: Vec::new(),
            insertion: None,
            settle: None,
        }
    }
}

impl Default for Particles {
    fn default() -> Self {
        Particles {
            count: 1000,
            radius_m: 2e-6,
            density_kg_m3: 2500.0,
            initial_speed_m_s: 0.0,
            radius_distribution: RadiusDistribution::Monodisperse,
        }
    }
}

impl Default for Material {
    fn default() -> Self {
        Material {
            youngs_modulus_pa: 5e6,
            poisson_ratio: 0.45,
            restitution: 0.5,
        }
    }
}

impl Default for Contact {
    fn default() -> Self {
        Contact {
            model: ContactModel::Hertz,
            cohesion_energy_density_j_m3: 3e5,
            tangential: TangentialModel::None,
            friction_coefficient: 0.5,
            normal_stiffness_n_m: None,
            normal_damping_per_s: None,
            tangential_stiffness_n_m: None,
            tangential_damping_per_s: None,
        }
    }
}

impl Default for Growth {
    fn default() -> Self {
        Growth {
            alpha_start: 1e-4,
            alpha_target: 0.8,
            grow_steps: 50_000,
            grow_every: 50,
            timestep_s: 1e-7,
            relax_steps: 0,
        }
    }
}

impl Default for NeighbourSettings {
    fn default() -> Self {
        NeighbourSettings {
            skin_diameters: 0.1,
        }
    }
}

impl Default for Output {
    fn default() -> Self {
        Output {
            milestones: (1..=8).map(|i| i as f64 / 10.0).collect(),
            relax_snapshot_every: 0,
            contacts: false,
        }
    }
}

/// A scene that cannot be run, with every problem found (each naming its key).
#[derive(Debug, Clone, PartialEq)]
pub struct SceneError {
    pub source: String,
    pub problems: Vec<String>,
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // A problem located in the file already starts with `file:line:`.
        let own = format!("{}:", self.source);
        if self.problems.len() == 1 {
            if !self.problems[0].starts_with(&own) {
                write!(f, "{} ", own)?;
            }
            f.write_str(&self.problems[0])
        } else {
            writeln!(f, "{own} {} problems:", self.problems.len())?;
            for p in &self.problems {
                writeln!(f, "  - {p}")?;
            }
            Ok(())
        }
    }
}

impl std::error::Error for SceneError {}

/// The highest target accepted. Affine growth from random close packing (φ ≈ 0.64) to φ gives a
/// mean overlap δ/d ≈ 1 − (0.64/φ)^(1/3); 1.5 is δ/d ≈ 0.25, beyond which "volume fraction"
/// no longer describes a packing of spheres.
pub const MAX_ALPHA_TARGET: f64 = 1.5;

/// Random sequential addition jams at φ ≈ 0.38; placement far below it is quick.
pub const MAX_ALPHA_START: f64 = 0.3;

impl Scene {
    /// The scene as TOML text, every field written out.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scene always serialises")
    }

    /// Whether the scene pours spheres into a container ([`super::pour`]) rather than growing
    /// them in a periodic cube.
    pub fn is_pour(&self) -> bool {
        self.insertion.is_some()
    }

    /// The settling condition of a pour (its defaults when the scene gives none).
    pub fn settle_or_default(&self) -> Settle {
        self.settle.clone().unwrap_or_default()
    }

    /// A scene with every optional section present, each key at its default: the schema that
    /// scene files are checked against.
    pub fn schema() -> Scene {
        Scene {
            container: Some(BoxSettings::default()),
            gravity: Some(Gravity::default()),
            walls: vec![WallSpec::Plane {
                point_m: [0.0; 3],
                normal: [0.0, 0.0, 1.0],
            }],
            insertion: Some(Insertion::default()),
            settle: Some(Settle::default()),
            contact: Contact {
                normal_stiffness_n_m: Some(0.0),
                normal_damping_per_s: Some(0.0),
                tangential_stiffness_n_m: Some(0.0),
                tangential_damping_per_s: Some(0.0),
                ..Contact::default()
            },
            engine: EngineSettings {
                parallel_min_particles: Some(0),
                ..EngineSettings::default()
            },
            output: Output {
                contacts: true,
                ..Output::default()
            },
            ..Scene::default()
        }
    }

    /// Why a run of this scene would take no snapshot at all, or `None`. An in-memory run (a
    /// benchmark, a test) may want none; every front end that writes or returns snapshots
    /// asks this before the first step, so that the run's steps are not spent for nothing.
    pub fn takes_no_snapshot(&self) -> Option<String> {
        if self.is_pour() {
            return None;
        }
        let relaxation_frames = self.output.relax_snapshot_every > 0 && self.growth.relax_steps > 0;
        (self.output.milestones.is_empty() && !relaxation_frames).then(|| {
            "output.milestones = []: the run would take no snapshot; give at least one volume fraction (or output.relax_snapshot_every > 0 with growth.relax_steps > 0)".to_string()
        })
    }
}

/// Tuning that does not change results.
#[derive(Clone, Copy, Debug)]
pub struct EngineOptions {
    /// Below this many particles the step runs on one thread: a rayon fork/join costs a few
    /// microseconds, more than a whole step of 1000 dilute spheres. `None`: the kernel's own
    /// threshold (`sim::kernel::Kernel::PARALLEL_MIN_PARTICLES`).
    pub parallel_min_particles: Option<usize>,
    /// Listed pairs below which the contact stage of a parallel run stays on one thread
    /// (waking a worker costs more than such a stage).
    pub parallel_min_pairs: usize,
}

impl Default for EngineOptions {
    fn default() -> Self {
        EngineOptions {
            parallel_min_particles: None,
            parallel_min_pairs: 4096,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_scene_is_the_reference_study() {
        let s = Scene::from_toml("t", "", &[]).unwrap();
        assert_eq!(s, Scene::default());
        assert_eq!(s.particles.count, 1000);
        assert_eq!(s.growth.grow_every, 50);
        assert_eq!(s.output.milestones.len(), 8);
    }

    #[test]
    fn round_trips_through_toml() {
        let s = Scene::default();
        let back = Scene::from_toml("t", &s.to_toml(), &[]).unwrap();
        assert_eq!(s, back);
    }

    #[test]
    fn overrides_accept_bare_strings_and_integers_for_floats() {
        let s = Scene::from_toml(
            "t",
            "",
            &[
                "contact.model=hertz+sjkr".into(),
                "material.restitution=1".into(),
                "seed = 7".into(),
            ],
        )
        .unwrap();
        assert_eq!(s.contact.model, ContactModel::HertzSjkr);
        assert_eq!(s.material.restitution, 1.0);
        assert_eq!(s.seed, 7);
    }

    #[test]
    fn overrides_take_inline_tables_for_size_distributions_and_friction() {
        let s = Scene::from_toml(
            "t",
            "",
            &[
                r#"particles.radius_distribution={kind="lognormal", median_m=2e-6, sigma=0.3, min_m=1.2e-6}"#.into(),
                "contact.tangential=history".into(),
                "contact.friction_coefficient=0.3".into(),
            ],
        )
        .unwrap();
        assert_eq!(
            s.particles.radius_distribution,
            RadiusDistribution::Lognormal {
                median_m: 2e-6,
                sigma: 0.3,
                min_m: Some(1.2e-6),
                max_m: None
            }
        );
        assert_eq!(s.contact.tangential, TangentialModel::History);
        assert_eq!(s.contact.friction_coefficient, 0.3);
        // The scene written out reads back the same.
        assert_eq!(Scene::from_toml("t", &s.to_toml(), &[]).unwrap(), s);
        let e = Scene::from_toml(
            "t",
            "",
            &[r#"particles.radius_distribution={kind="gamma"}"#.into()],
        )
        .unwrap_err();
        assert!(e.to_string().contains("gamma"), "{e}");
        let e = Scene::from_toml(
            "t",
            "",
            &[r#"particles.radius_distribution={kind="uniform", min_m=1e-6}"#.into()],
        )
        .unwrap_err();
        assert!(e.to_string().contains("max_m"), "{e}");
        let e = Scene::from_toml("t", "", &["contact.tangential=coulomb".into()]).unwrap_err();
        assert!(
            e.to_string().contains("coulomb") && e.to_string().contains("mindlin"),
            "{e}"
        );
        let e = Scene::from_toml("t", "", &["contact.friction_coefficient=-1".into()]).unwrap_err();
        assert!(
            e.to_string().contains("contact.friction_coefficient"),
            "{e}"
        );
        // An untruncated σ 0.3 lognormal has spheres whose Rayleigh time is below the timestep.
        let e = Scene::from_toml(
            "t",
            "",
            &[
                r#"particles.radius_distribution={kind="lognormal", median_m=2e-6, sigma=0.3}"#
                    .into(),
            ],
        )
        .unwrap_err();
        assert!(e.to_string().contains("smallest initial spheres"), "{e}");
    }

    #[test]
    fn unknown_keys_and_bad_values_are_named() {
        let e = Scene::from_toml("t", "[particles]\ncuont = 3\n", &[]).unwrap_err();
        assert!(e.to_string().contains("cuont"), "{e}");
        // Each override refused, and the word its message must hold.
        for (set, needle) in [
            ("material.restitution=1.5", "material.restitution"),
            ("contact.model=jkr", "jkr"),
            ("growth.grow_every=30", "multiple"),
            ("growth.timestep_s=1e-5", "Rayleigh"),
            ("particles.count=2", "too few"),
            ("particles.radius_m=-1", "particles.radius_m"),
            ("output.relax_snapshot_every=100", "relax_steps"),
            ("growth.alpha_target=3", "quarter diameter"),
        ] {
            let e = Scene::from_toml("t", "", &[set.into()]).unwrap_err();
            assert!(e.to_string().contains(needle), "{set}: {e}");
        }
    }
}
