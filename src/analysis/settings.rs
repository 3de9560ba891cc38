//! What a frame's analysis is asked to do, checked once where it is configured, and why an
//! analysis stops. The command line and the Python package turn their own spelling of each
//! option into these; errors name no flag, so each front end words them its own way.

use super::contacts::ContactSettings;
use super::rdf::RdfSettings;
use super::region::Region;
use super::steinhardt::SteinhardtSettings;
use super::xi::XiSettings;
use crate::setting::Setting;
use serde::Serialize;

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AnalysisSettings {
    pub rdf: RdfSettings,
    pub contacts: ContactSettings,
    pub steinhardt: SteinhardtSettings,
    /// Restrict every metric to the particles whose centres lie in it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub region: Option<Region>,
    /// Compute the radical Voronoi tessellation and the local packing fractions.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub voronoi: bool,
    /// An unclipped Voronoi cell reaching farther than this from its particle is open at a
    /// free surface, and left out of φ_Voronoi and the local-φ statistics (default 1.2 d).
    pub surface_reach: crate::frame::Length,
    /// Remove rattlers recursively: particles with fewer than this many contacts (4 = d + 1
    /// for frictionless spheres).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rattlers: Option<u32>,
    /// The contact fabric and branch tensors ([`super::fabric`]).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub fabric: bool,
    /// Every frame comes with the forces of its contacts (a contact file): the load they carry
    /// ([`super::load`]), and the fabric of those contacts.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub contact_forces: bool,
    /// Which frames get g(ξ), ξ = |r_ij|/(r_i + r_j), beside g(r), and its settings (per
    /// size-class pair when classes are given).
    pub xi: XiFrames,
    /// Walls whose contacts count for the contact numbers and the rattler removal.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub walls: Vec<super::walls::Wall>,
    /// The packing in slices along an axis.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub profile: Option<super::profile::ProfileSettings>,
}

/// Which pair distributions the frames get: g(r) always; g(ξ) for frames of several sizes
/// (`auto`), never (`r`) or for every frame (`xi`). Size classes ask for g(ξ) in every frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum RdfVariable {
    #[default]
    Auto,
    R,
    Xi,
}

crate::named::named_choices!(RdfVariable, "distance variable", [
    Auto => "auto",
    R => "r",
    Xi => "xi",
]);

impl RdfVariable {
    /// The frames this choice gives g(ξ), with the g(ξ) parameters `xi`.
    pub fn xi_frames(self, xi: XiSettings) -> XiFrames {
        match (self, xi.classes.is_some()) {
            (_, true) | (RdfVariable::Xi, _) => XiFrames::Every(xi),
            (RdfVariable::Auto, false) => XiFrames::OfSeveralSizes(xi),
            (RdfVariable::R, false) => XiFrames::Never,
        }
    }
}

/// Which frames get g(ξ), and with which settings.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum XiFrames {
    Never,
    /// Frames whose radii span more than 1.05:1 (the default), whose summary then leads with
    /// g(ξ)'s peak, minimum and CN.
    OfSeveralSizes(XiSettings),
    Every(XiSettings),
}

impl XiFrames {
    /// The g(ξ) settings, unless g(ξ) is never computed.
    pub fn settings(&self) -> Option<&XiSettings> {
        match self {
            XiFrames::Never => None,
            XiFrames::OfSeveralSizes(x) | XiFrames::Every(x) => Some(x),
        }
    }

    /// The g(ξ) settings when every frame gets g(ξ).
    pub fn every(&self) -> Option<&XiSettings> {
        match self {
            XiFrames::Every(x) => Some(x),
            _ => None,
        }
    }
}

/// The default analysis: g(r) to 3 d, contacts, q4 and q6 over 1.2 d, and g(ξ) for frames of
/// several sizes.
impl Default for AnalysisSettings {
    fn default() -> Self {
        AnalysisSettings {
            rdf: RdfSettings::default(),
            contacts: ContactSettings::default(),
            steinhardt: SteinhardtSettings::default(),
            region: None,
            voronoi: false,
            surface_reach: crate::frame::Length::Diameters(SURFACE_REACH_D),
            rattlers: None,
            fabric: false,
            contact_forces: false,
            xi: XiFrames::OfSeveralSizes(XiSettings::default()),
            walls: Vec::new(),
            profile: None,
        }
    }
}

/// The default reach of a surface cell, in mean diameters. The cells of dense random packings
/// (φ 0.58 and the core of a poured bed, φ 0.62) reach at most about 1.1 d, and those under a
/// free surface farther: at 2 d the half-open cells below a poured bed's surface pass (its
/// φ_Voronoi over the whole height 0.606 against the core's 0.623), at 1.2 d they are left
/// out (0.618; the test in tests/suite/beds.rs).
pub const SURFACE_REACH_D: f64 = 1.2;

/// A setting out of its range. Each front end names the setting ([`SettingsError::setting`]) in
/// its own spelling.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SettingsError {
    #[error("Steinhardt orders must be between 0 and 32 (at least one)")]
    Orders,
    #[error("the contact tolerance must be in [0, 1)")]
    ContactTolerance,
    #[error("the number of g(r) bins must be at least 1")]
    Bins,
    #[error("the rattler threshold must be between 1 and 64 contacts")]
    Rattlers,
    #[error("the ξ range must end between 1.5 and 20")]
    XiMax,
    #[error("the ξ bin width must be positive and give at most 10^6 bins")]
    XiBins,
    #[error("the relative error must be in (0, 1), e.g. 0.01 for 1 %")]
    Fast,
    #[error("the g(r) bin width is wider than r_max: expected a width of at most r_max (a fraction of a diameter, e.g. 0.01d)")]
    BinWiderThanRange,
    #[error("rattler removal follows chains of contacts through every particle, so it cannot run on the sampled centres of {}: drop one of the two", Setting::Centres)]
    RattlersWithCentres,
}

impl SettingsError {
    /// The setting that is out of range.
    pub fn setting(&self) -> Setting {
        match self {
            SettingsError::Orders => Setting::L,
            SettingsError::ContactTolerance => Setting::ContactTolerance,
            SettingsError::Bins => Setting::Bins,
            SettingsError::BinWiderThanRange => Setting::Dr,
            SettingsError::Rattlers => Setting::Rattlers,
            SettingsError::RattlersWithCentres => Setting::Centres,
            SettingsError::Fast => Setting::Fast,
            SettingsError::XiMax => Setting::XiMax,
            SettingsError::XiBins => Setting::Dxi,
        }
    }
}

impl AnalysisSettings {
    /// Checks every setting once, where it is configured (lengths are checked by their parser).
    pub fn validate(&self) -> Result<(), SettingsError> {
        let ls = &self.steinhardt.ls;
        if ls.is_empty() || ls.iter().any(|&l| l > 32) {
            return Err(SettingsError::Orders);
        }
        let t = self.contacts.tolerance;
        if !(0.0..1.0).contains(&t) {
            return Err(SettingsError::ContactTolerance);
        }
        if self.rdf.bins == crate::analysis::rdf::Bins::Count(0) {
            return Err(SettingsError::Bins);
        }
        if let crate::analysis::rdf::Bins::Width(w) = self.rdf.bins {
            // In one unit the two compare now; mixed, once a frame fixes d.
            let wider = match (w, self.rdf.r_max) {
                (super::Length::Diameters(a), super::Length::Diameters(b))
                | (super::Length::Absolute(a), super::Length::Absolute(b)) => a > b,
                _ => false,
            };
            if wider {
                return Err(SettingsError::BinWiderThanRange);
            }
        }
        if self.rattlers.is_some_and(|z| !(1..=64).contains(&z)) {
            return Err(SettingsError::Rattlers);
        }
        if let Some(super::rdf::CentreSample {
            size: super::rdf::SampleSize::ErrorBelow(t),
            ..
        }) = self.rdf.centres
        {
            if !(t > 0.0 && t < 1.0) {
                return Err(SettingsError::Fast);
            }
        }
        if self.rattlers.is_some() && self.rdf.centres.is_some() {
            return Err(SettingsError::RattlersWithCentres);
        }
        if let Some(x) = self.xi.settings() {
            if !(x.xi_max >= 1.5 && x.xi_max <= 20.0) {
                return Err(SettingsError::XiMax);
            }
            if !(x.dxi > 0.0 && x.xi_max / x.dxi <= 1e6) {
                return Err(SettingsError::XiBins);
            }
        }
        Ok(())
    }
}

pub use crate::cancel::{Cancel, NoCancel};

/// Why an analysis of a frame stopped.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum AnalysisError {
    /// Its [`Cancel`] asked it to stop (between two stages).
    #[error("cancelled")]
    Cancelled,
    /// The frame cannot be analysed with these settings; the message says why.
    #[error("{0}")]
    Refused(String),
}

impl From<String> for AnalysisError {
    fn from(message: String) -> Self {
        AnalysisError::Refused(message)
    }
}
