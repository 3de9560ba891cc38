//! summary.json: one run of `granpack analyse` as a record. The frames' records come from the
//! schema ([`super::frame_json`]); the settings are written once, as asked (lengths as given,
//! `3d`; each frame's record has them resolved).
//!
//! serde writes a struct's fields in order and serde_json's maps sort their keys, so the fields
//! here are in alphabetical order: the file reads the same whichever way it was made.

use crate::analysis::rdf::Bins;
use crate::analysis::settings::AnalysisSettings;
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// summary.json.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Summary {
    /// g(r) summed over the frames, or null before any frame.
    pub combined_rdf: Option<Value>,
    /// Whether every selected frame was analysed.
    pub complete: bool,
    /// What stopped the run early, or null.
    pub error: Option<String>,
    pub files: Vec<String>,
    /// Each metric's mean and standard error over the frames (with two frames or more).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frame_statistics: Option<Value>,
    /// Each frame's record, in frame order.
    pub frames: Vec<Value>,
    /// The version that wrote it.
    pub granpack: String,
    pub settings: SummarySettings,
}

/// The settings of the run, as asked: the default analysis's always, the optional ones only
/// when asked for (so that a default summary does not change when an option is added).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SummarySettings {
    pub contact_tolerance: f64,
    /// The g(r) bin width as asked (`0.01d`), or `N bins`.
    pub dr: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dxi: Option<f64>,
    /// The edge correction when not the default (`guard`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub edge: Option<String>,
    /// The frame selection (`::10`).
    pub frames: String,
    pub l: Vec<usize>,
    pub neighbours: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rattlers: Option<u32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub region: Option<String>,
    pub rmax: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size_classes: Option<String>,
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub voronoi: bool,
    pub w: bool,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub walls: Vec<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub xi_max: Option<f64>,
}

impl SummarySettings {
    /// The settings of `s` over the frames `frames` (the selection as written).
    pub fn of(s: &AnalysisSettings, frames: String) -> SummarySettings {
        // The g(ξ) of frames of several sizes only states its range in each frame's record.
        let every_frame_xi = s.xi.every();
        SummarySettings {
            contact_tolerance: s.contacts.tolerance,
            dr: match s.rdf.bins {
                Bins::Count(n) => format!("{n} bins"),
                Bins::Width(w) => w.to_string(),
            },
            dxi: every_frame_xi.map(|x| x.dxi),
            edge: (!s.rdf.edge.is_isotropic()).then(|| s.rdf.edge.to_string()),
            frames,
            l: s.steinhardt.ls.clone(),
            neighbours: s.steinhardt.rule.to_string(),
            rattlers: s.rattlers,
            region: s.region.as_ref().map(|r| r.to_string()),
            rmax: s.rdf.r_max.to_string(),
            size_classes: s
                .xi
                .settings()
                .and_then(|x| x.classes.as_ref())
                .map(|c| c.to_string()),
            voronoi: s.voronoi,
            w: s.steinhardt.wigner,
            walls: s.walls.iter().map(|w| w.to_string()).collect(),
            xi_max: every_frame_xi.map(|x| x.xi_max),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Settings with every optional field of the summary's settings written.
    fn every_option() -> AnalysisSettings {
        let mut s = AnalysisSettings {
            voronoi: true,
            rattlers: Some(4),
            region: Some("box:0,1,0,1,0,1".parse().unwrap()),
            walls: vec!["z=lo".parse().unwrap()],
            ..AnalysisSettings::default()
        };
        s.rdf.edge = crate::analysis::rdf::EdgeCorrection::Guard;
        s
    }

    #[test]
    fn fields_are_written_in_the_order_of_a_json_map() {
        // A struct's fields go out in declaration order, a map's keys sorted: the two agree.
        let s = Summary {
            combined_rdf: None,
            complete: true,
            error: None,
            files: vec!["a.dump".into()],
            frame_statistics: Some(Value::Null),
            frames: Vec::new(),
            granpack: "0".into(),
            settings: SummarySettings::of(&every_option(), "::".into()),
        };
        let text = serde_json::to_string(&s).unwrap();
        let as_map: serde_json::Map<String, Value> = serde_json::from_str(&text).unwrap();
        assert_eq!(serde_json::to_string(&as_map).unwrap(), text);
    }
}
