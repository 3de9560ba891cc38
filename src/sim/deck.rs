//! What every exported deck shares: the export's files, why a scene has none, and how numbers
//! and the LAMMPS tangential damping are written. Apart from the growth and pour decks, which
//! both use it, so that neither imports the other.

use super::scene::ContactModel;
use std::fmt;

/// Why a scene has no deck for an engine.
#[derive(Clone, Debug, PartialEq)]
pub enum ExportError {
    /// LAMMPS cannot run this contact model.
    Cohesive(ContactModel),
    /// Polydisperse or frictional scenes are not exported yet.
    Unsupported(&'static str),
    /// The initial state cannot be made (the placement's own message).
    Placement(String),
}

impl fmt::Display for ExportError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ExportError::Cohesive(m) => write!(
                f,
                "contact model {m} cannot be run on LAMMPS: LAMMPS has no simplified JKR (its jkr and dmt models are full theories with a surface energy in J/m² and hysteresis) and refuses coeff_restitution damping together with cohesion; export it with `granpack export liggghts`, the engine of the original study"
            ),
            ExportError::Unsupported(what) => write!(
                f,
                "{what} cannot be exported yet; run them with granpack's own engine"
            ),
            ExportError::Placement(p) => f.write_str(p),
        }
    }
}

impl std::error::Error for ExportError {}

/// An exported scene: the files to write (name, text) and the steps of its milestone dumps.
#[derive(Clone, Debug)]
pub struct Export {
    pub deck_name: &'static str,
    pub deck: String,
    /// The data file (name, text): the initial state; `None` when the deck makes its own (a
    /// pour's `create_box` and `fix pour`).
    pub data: Option<(&'static str, String)>,
    /// (dump file name, step, exact nominal volume fraction) per milestone.
    pub dumps: Vec<(String, u64, f64)>,
}

/// Shortest text that reads back as the same f64 (Rust's `{:?}` of f64 is that, but writes
/// `1e-7` as `1e-7` and `5000000.0` as `5000000.0`, both of which LAMMPS reads).
pub(super) fn num(v: f64) -> String {
    format!("{v:?}")
}

/// The tangential damping of LAMMPS' `mindlin` is `xt` times the normal damping prefactor;
/// LIGGGHTS' γ_t/γ_n = √(k_t/S_n) = √(8G*/(2Y*)) = √(2(1 − ν)/(2 − ν)) for identical materials.
pub(super) fn mindlin_xt(poisson: f64) -> f64 {
    (2.0 * (1.0 - poisson) / (2.0 - poisson)).sqrt()
}
