//! Analyses of one frame, each a small object: configure it, `compute` it on a frame's
//! [`Neighbours`](crate::neighbours::Neighbours), read its results.
//!
//! - [`rdf`]: radial distribution function g(r), its peak, first minimum and coordination number;
//! - [`contacts`]: direct contact counts and overlaps;
//! - [`steinhardt`]: bond-orientational order q_l, Lechner–Dellago q̄_l, global Q_l and ŵ_l;
//! - [`frame`]: a frame's results; [`pipeline`] computes them all in named stages on one
//!   neighbour layer, from the [`settings`].

pub mod batch;
mod checks;
mod compute;
pub mod contacts;
pub mod fast;
pub mod frame;
mod gather;
pub mod lone;
mod made;
mod pipeline;
pub mod rattlers;
pub mod rdf;
pub mod region;
pub mod settings;
pub mod steinhardt;
pub mod voronoi;
pub mod wigner;
pub mod xi;
pub mod ylm;

use serde::Serialize;
use std::fmt;

/// A length given on the command line: in file units, or in mean diameters of the frame (`1.2d`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum Length {
    /// File length units (metres for LIGGGHTS `units si`).
    Absolute(f64),
    /// Multiples of the frame's mean diameter.
    Diameters(f64),
}

impl Length {
    /// The length in file units for a frame of mean diameter `d`.
    pub fn resolve(self, d: f64) -> f64 {
        match self {
            Length::Absolute(v) => v,
            Length::Diameters(v) => v * d,
        }
    }
}

impl fmt::Display for Length {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Length::Absolute(v) => write!(f, "{v}"),
            Length::Diameters(v) => write!(f, "{v}d"),
        }
    }
}

impl Length {
    /// A number in file units, or in mean diameters with a `d` suffix, of any sign (a
    /// coordinate); `None` when it is not a number.
    pub fn parse_any(s: &str) -> Option<Length> {
        let t = s.trim();
        let (num, diam) = match t.strip_suffix('d') {
            Some(n) => (n, true),
            None => (t, false),
        };
        let v: f64 = num.trim().parse().ok()?;
        Some(if diam {
            Length::Diameters(v)
        } else {
            Length::Absolute(v)
        })
    }

    fn value(self) -> f64 {
        match self {
            Length::Absolute(v) | Length::Diameters(v) => v,
        }
    }
}

impl std::str::FromStr for Length {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let l = Length::parse_any(s).ok_or_else(|| {
            format!("'{s}' is not a length: expected a number in file units (e.g. 4.8e-5) or in mean diameters (e.g. 1.2d)")
        })?;
        let v = l.value();
        if !(v > 0.0 && v.is_finite()) {
            return Err(format!("length '{s}' must be positive and finite"));
        }
        Ok(l)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lengths_parse_in_both_units() {
        assert_eq!("1.2d".parse::<Length>().unwrap(), Length::Diameters(1.2));
        assert_eq!("4e-5".parse::<Length>().unwrap(), Length::Absolute(4e-5));
        assert_eq!(Length::Diameters(3.0).resolve(2.0), 6.0);
        assert!("-1d".parse::<Length>().is_err());
        assert!("x".parse::<Length>().is_err());
    }
}
