//! The settings a library message points its reader to, named once for every front end.
//!
//! A message such as "lower r_max" is only useful with the name the reader can type, and that
//! name depends on where the message is read: `--rmax` on the command line, `rmax=` in Python.
//! The library knows neither spelling. It writes a setting into a message as a mark
//! (`‹rmax›`, or `‹fast=0.05›` with a value), and each front end renders the marks once,
//! where it shows the message, with [`spell`]. A message read without a front end shows the
//! marks themselves, which still name the setting.

use std::fmt;

/// Declares the settings once: the enum, [`Setting::ALL`] and [`Setting::key`].
macro_rules! settings {
    ($($(#[$doc:meta])* $variant:ident => $key:literal,)+) => {
        /// A setting of an analysis, a scene or a study, by the name its keyword has in every
        /// front end (the command line's flag is this name with `-` for `_`).
        #[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
        pub enum Setting {
            $($(#[$doc])* $variant,)+
        }

        impl Setting {
            /// Every setting, in the order of its declaration.
            pub const ALL: &'static [Setting] = &[$(Setting::$variant),+];

            /// The keyword: Python's spelling, and the command line's with `-` for `_`.
            pub const fn key(self) -> &'static str {
                match self {
                    $(Setting::$variant => $key,)+
                }
            }
        }
    };
}

settings! {
    Rmax => "rmax",
    Dr => "dr",
    Bins => "bins",
    L => "l",
    ContactTolerance => "contact_tolerance",
    Rattlers => "rattlers",
    Fabric => "fabric",
    /// Contact files (LAMMPS `dump local`) beside the atom files.
    Contacts => "contacts",
    ContactColumns => "contact_columns",
    Walls => "walls",
    Profile => "profile",
    ProfileRange => "profile_range",
    Centres => "centres",
    Fast => "fast",
    XiMax => "xi_max",
    Dxi => "dxi",
    RdfVariable => "rdf_variable",
    SizeClasses => "size_classes",
    SweepPrecision => "sweep_precision",
    Edge => "edge",
    Neighbours => "neighbours",
    Region => "region",
    Voronoi => "voronoi",
    DiameterScale => "diameter_scale",
    SurfaceReach => "surface_reach",
    Positions => "positions",
    /// Wigner's ŵ_l beside q_l.
    W => "w",
    Box => "box",
    Radius => "radius",
    Outside => "outside",
    Frames => "frames",
    Shard => "shard",
    /// A scene value given on top of the scene file (`key=value`).
    Set => "set",
    Seeds => "seeds",
    GrowEvery => "grow_every",
    Engine => "engine",
    Lammps => "lammps",
    Launcher => "launcher",
    RdfRun => "rdf_run",
    CentresSizes => "centres_sizes",
}

/// The marks around a setting's key; chosen because no number, unit or path prints them.
const OPEN: char = '‹';
const CLOSE: char = '›';

impl Setting {
    fn of_key(key: &str) -> Option<Setting> {
        Setting::ALL.iter().copied().find(|s| s.key() == key)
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
        for &s in Setting::ALL {
            assert_eq!(Setting::of_key(s.key()), Some(s));
        }
    }
}
