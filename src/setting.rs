//! The settings a library message points its reader to, named once for every front end.
//!
//! A message such as "lower r_max" is only useful with the name the reader can type, and that
//! name depends on where the message is read: `--rmax` on the command line, `rmax=` in Python.
//! The library knows neither spelling. It writes a setting into a message as a mark
//! (`‹rmax›`, or `‹fast=0.05›` with a value), and each front end renders the marks once,
//! where it shows the message, with [`spell`]. A message read without a front end shows the
//! marks themselves, which still name the setting.

use std::fmt;

/// A setting of an analysis, a scene or a study, by the name its keyword has in every front
/// end (the command line's flag is this name with `-` for `_`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Setting {
    Rmax,
    Dr,
    Bins,
    L,
    ContactTolerance,
    Rattlers,
    Walls,
    Profile,
    ProfileRange,
    Centres,
    Fast,
    XiMax,
    Dxi,
    RdfVariable,
    SizeClasses,
    SweepPrecision,
    Edge,
    Neighbours,
    Region,
    Voronoi,
    Positions,
    /// Wigner's ŵ_l beside q_l.
    W,
    Box,
    Radius,
    Outside,
    Frames,
    Shard,
    /// A scene value given on top of the scene file (`key=value`).
    Set,
    Seeds,
    Engine,
    Lammps,
    Launcher,
    RdfRun,
    CentresSizes,
}

/// The marks around a setting's key; chosen because no number, unit or path prints them.
const OPEN: char = '‹';
const CLOSE: char = '›';

impl Setting {
    pub const ALL: [Setting; 34] = [
        Setting::Rmax,
        Setting::Dr,
        Setting::Bins,
        Setting::L,
        Setting::ContactTolerance,
        Setting::Rattlers,
        Setting::Walls,
        Setting::Profile,
        Setting::ProfileRange,
        Setting::Centres,
        Setting::Fast,
        Setting::XiMax,
        Setting::Dxi,
        Setting::RdfVariable,
        Setting::SizeClasses,
        Setting::SweepPrecision,
        Setting::Edge,
        Setting::Neighbours,
        Setting::Region,
        Setting::Voronoi,
        Setting::Positions,
        Setting::W,
        Setting::Box,
        Setting::Radius,
        Setting::Outside,
        Setting::Frames,
        Setting::Shard,
        Setting::Set,
        Setting::Seeds,
        Setting::Engine,
        Setting::Lammps,
        Setting::Launcher,
        Setting::RdfRun,
        Setting::CentresSizes,
    ];

    /// The keyword: Python's spelling, and the command line's with `-` for `_`.
    pub const fn key(self) -> &'static str {
        match self {
            Setting::Rmax => "rmax",
            Setting::Dr => "dr",
            Setting::Bins => "bins",
            Setting::L => "l",
            Setting::ContactTolerance => "contact_tolerance",
            Setting::Rattlers => "rattlers",
            Setting::Walls => "walls",
            Setting::Profile => "profile",
            Setting::ProfileRange => "profile_range",
            Setting::Centres => "centres",
            Setting::Fast => "fast",
            Setting::XiMax => "xi_max",
            Setting::Dxi => "dxi",
            Setting::RdfVariable => "rdf_variable",
            Setting::SizeClasses => "size_classes",
            Setting::SweepPrecision => "sweep_precision",
            Setting::Edge => "edge",
            Setting::Neighbours => "neighbours",
            Setting::Region => "region",
            Setting::Voronoi => "voronoi",
            Setting::Positions => "positions",
            Setting::W => "w",
            Setting::Box => "box",
            Setting::Radius => "radius",
            Setting::Outside => "outside",
            Setting::Frames => "frames",
            Setting::Shard => "shard",
            Setting::Set => "set",
            Setting::Seeds => "seeds",
            Setting::Engine => "engine",
            Setting::Lammps => "lammps",
            Setting::Launcher => "launcher",
            Setting::RdfRun => "rdf_run",
            Setting::CentresSizes => "centres_sizes",
        }
    }

    fn of_key(key: &str) -> Option<Setting> {
        Setting::ALL.into_iter().find(|s| s.key() == key)
    }

    /// The setting given this value, as a message writes it (`‹fast=0.05›`).
    pub fn with(self, value: impl fmt::Display) -> String {
        format!("{OPEN}{}={value}{CLOSE}", self.key())
    }
}

/// The setting's mark in a message (`‹rmax›`).
impl fmt::Display for Setting {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{OPEN}{}{CLOSE}", self.key())
    }
}

/// `text` with every setting's mark rendered by `how` (given the setting and the value the
/// mark carries, if any). Anything between marks that is not a setting is left as it is.
pub fn spell(text: &str, how: impl Fn(Setting, Option<&str>) -> String) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(open) = rest.find(OPEN) {
        let after = &rest[open + OPEN.len_utf8()..];
        let Some(close) = after.find(CLOSE) else {
            break;
        };
        let inner = &after[..close];
        let (key, value) = match inner.split_once('=') {
            Some((k, v)) => (k, Some(v)),
            None => (inner, None),
        };
        out.push_str(&rest[..open]);
        match Setting::of_key(key) {
            Some(s) => out.push_str(&how(s, value)),
            None => out.push_str(&rest[open..open + OPEN.len_utf8() + close + CLOSE.len_utf8()]),
        }
        rest = &after[close + CLOSE.len_utf8()..];
    }
    out.push_str(rest);
    out
}

/// The marks rendered as bare keywords (`rmax`, `fast=0.05`): for a message read outside a
/// front end, e.g. in a test or a Rust program of the user's.
pub fn plain(text: &str) -> String {
    spell(text, |s, value| match value {
        Some(v) => format!("{}={v}", s.key()),
        None => s.key().to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn marks_are_rendered_by_the_front_ends_spelling_and_the_rest_is_kept() {
        let text = format!(
            "lower {} or {}; ‹not a setting› and a lone ‹ stay",
            Setting::Rmax,
            Setting::Fast.with(0.05)
        );
        let cli = spell(&text, |s, v| match v {
            Some(v) => format!("--{} {v}", s.key().replace('_', "-")),
            None => format!("--{}", s.key().replace('_', "-")),
        });
        assert_eq!(
            cli,
            "lower --rmax or --fast 0.05; ‹not a setting› and a lone ‹ stay"
        );
        assert_eq!(
            plain(&text),
            "lower rmax or fast=0.05; ‹not a setting› and a lone ‹ stay"
        );
    }

    #[test]
    fn every_setting_has_its_own_key() {
        let keys: std::collections::BTreeSet<&str> = Setting::ALL.iter().map(|s| s.key()).collect();
        assert_eq!(keys.len(), Setting::ALL.len());
        for s in Setting::ALL {
            assert_eq!(Setting::of_key(s.key()), Some(s));
        }
    }
}
