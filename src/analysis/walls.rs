//! Walls a packing rests on or is held by: a plane across an axis (a floor, a lid) or a
//! cylinder about one. A particle touches a wall when its centre lies within r(1 + tol) of it,
//! the rule a particle pair's contact follows with the wall as a sphere of infinite radius.
//! The wall contacts carry load as the pair contacts do, so the rattler removal counts them
//! (a floor particle with three sphere contacts and the floor is not a rattler), and Z reports
//! them apart from the contacts between particles.

use crate::frame::{Frame, Length, SimBox};
use std::fmt;

/// Where a plane wall lies along its axis.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub enum PlaneAt {
    /// The box's lower or upper face.
    Lo,
    Hi,
    /// A coordinate (file units, or mean diameters with `d`).
    At(Length),
}

/// A wall, as `z=0`, `z=lo`, `z=hi` or `cylinder:AXIS,C1,C2,R` (C1, C2 the axis position in
/// the other two axes in order, as LAMMPS' `region cylinder`).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub enum Wall {
    Plane {
        axis: usize,
        at: PlaneAt,
    },
    Cylinder {
        axis: usize,
        centre: [Length; 2],
        radius: Length,
    },
}

const AXES: [&str; 3] = ["x", "y", "z"];

fn axis_of(s: &str) -> Option<usize> {
    AXES.iter().position(|a| *a == s.trim())
}

impl std::str::FromStr for Wall {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let t = s.trim();
        let expected =
            "expected AXIS=lo, AXIS=hi, AXIS=POSITION (e.g. z=0) or cylinder:AXIS,C1,C2,R";
        if let Some(rest) = t.strip_prefix("cylinder:") {
            let parts: Vec<&str> = rest.split(',').collect();
            let [axis, c1, c2, r] = parts[..] else {
                return Err(format!("wall '{s}': {expected}"));
            };
            let axis = axis_of(axis).ok_or_else(|| format!("wall '{s}': the axis is x, y or z"))?;
            let coordinate = |v: &str| {
                Length::parse_any(v).ok_or_else(|| format!("wall '{s}': '{v}' is not a length"))
            };
            let radius: Length = r.parse().map_err(|e| format!("wall '{s}': {e}"))?;
            return Ok(Wall::Cylinder {
                axis,
                centre: [coordinate(c1)?, coordinate(c2)?],
                radius,
            });
        }
        let (axis, at) = t
            .split_once('=')
            .ok_or_else(|| format!("wall '{s}': {expected}"))?;
        let axis = axis_of(axis).ok_or_else(|| format!("wall '{s}': {expected}"))?;
        let at = match at.trim() {
            "lo" => PlaneAt::Lo,
            "hi" => PlaneAt::Hi,
            v => PlaneAt::At(
                Length::parse_any(v)
                    .ok_or_else(|| format!("wall '{s}': '{v}' is not a position"))?,
            ),
        };
        Ok(Wall::Plane { axis, at })
    }
}

impl fmt::Display for Wall {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Wall::Plane { axis, at } => match at {
                PlaneAt::Lo => write!(f, "{}=lo", AXES[*axis]),
                PlaneAt::Hi => write!(f, "{}=hi", AXES[*axis]),
                PlaneAt::At(l) => write!(f, "{}={l}", AXES[*axis]),
            },
            Wall::Cylinder {
                axis,
                centre,
                radius,
            } => {
                write!(
                    f,
                    "cylinder:{},{},{},{radius}",
                    AXES[*axis], centre[0], centre[1]
                )
            }
        }
    }
}

impl Wall {
    /// The distance from `p` to the wall (file units) in box `b` for mean diameter `d`: to the
    /// plane, or from the cylinder's surface (inside or out).
    pub fn distance(&self, p: &[f64; 3], b: &SimBox, d: f64) -> f64 {
        match *self {
            Wall::Plane { axis, at } => {
                let w = match at {
                    PlaneAt::Lo => b.lo[axis],
                    PlaneAt::Hi => b.hi[axis],
                    PlaneAt::At(l) => l.resolve(d),
                };
                (p[axis] - w).abs()
            }
            Wall::Cylinder {
                axis,
                centre,
                radius,
            } => {
                let others = match axis {
                    0 => [1, 2],
                    1 => [0, 2],
                    _ => [0, 1],
                };
                let du = p[others[0]] - centre[0].resolve(d);
                let dv = p[others[1]] - centre[1].resolve(d);
                (radius.resolve(d) - du.hypot(dv)).abs()
            }
        }
    }
}

/// How many of `walls` each particle of `frame` (file order) touches: its centre within
/// r_i (1 + `tolerance`) of the wall.
pub fn wall_contacts(frame: &Frame, walls: &[Wall], tolerance: f64) -> Vec<u32> {
    use rayon::prelude::*;
    let d = frame.mean_diameter();
    frame
        .positions
        .par_iter()
        .zip(frame.radii.par_iter())
        .map(|(p, &r)| {
            walls
                .iter()
                .filter(|w| w.distance(p, &frame.simbox, d) <= r * (1.0 + tolerance))
                .count() as u32
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn walls_parse_print_and_measure() {
        for s in ["z=0", "z=lo", "x=hi", "y=1.5d", "cylinder:z,5,5,4.5"] {
            let w: Wall = s.parse().unwrap();
            assert_eq!(w.to_string(), s);
        }
        for bad in [
            "q=0",
            "z",
            "z=x",
            "cylinder:z,5,5",
            "cylinder:w,1,1,1",
            "cylinder:z,1,1,-1",
        ] {
            assert!(bad.parse::<Wall>().is_err(), "{bad}");
        }
        let b = SimBox::new([0.0; 3], [10.0; 3], [true, true, false]);
        let floor: Wall = "z=lo".parse().unwrap();
        assert_eq!(floor.distance(&[3.0, 3.0, 0.5], &b, 1.0), 0.5);
        let drum: Wall = "cylinder:z,5,5,4".parse().unwrap();
        assert!((drum.distance(&[5.0, 8.5, 2.0], &b, 1.0) - 0.5).abs() < 1e-12);
        // A sphere resting on the floor touches it; one a hair above does not.
        let f = Frame::new(b, vec![[3.0, 3.0, 0.5], [6.0, 6.0, 0.5001]], vec![0.5, 0.5]);
        assert_eq!(wall_contacts(&f, &[floor], 1e-6), vec![1, 0]);
    }
}
