//! `--box`: the box of formats that store none (VTK particle files, packing-generation `.xyzd`).

use crate::frame::SimBox;
use std::fmt;

/// A box given by the user: `L` (a periodic cube `[0, L)³`), or `XLO,XHI,YLO,YHI,ZLO,ZHI`
/// (periodic), either optionally followed by three LAMMPS boundary flags, e.g.
/// `0,20,0,20,0,50,pp,pp,ff` (file length units).
#[derive(Clone, Debug, PartialEq)]
pub struct BoxSpec(pub SimBox);

impl std::str::FromStr for BoxSpec {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = |what: String| {
            format!("{}: {what}; expected L (a periodic cube from 0), or XLO,XHI,YLO,YHI,ZLO,ZHI, optionally followed by boundary flags such as pp,pp,ff", crate::setting::Setting::Box.with(format_args!("'{s}'")))
        };
        let parts: Vec<&str> = s.split(',').map(str::trim).collect();
        let (nums, flags) = match parts.len() {
            1 | 4 => parts.split_at(1),
            6 | 9 => parts.split_at(6),
            n => return Err(bad(format!("{n} fields"))),
        };
        let vals = nums
            .iter()
            .map(|p| {
                p.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| bad(format!("'{p}' is not a finite number")))
            })
            .collect::<Result<Vec<f64>, String>>()?;
        let (lo, hi) = if vals.len() == 1 {
            ([0.0; 3], [vals[0]; 3])
        } else {
            ([vals[0], vals[2], vals[4]], [vals[1], vals[3], vals[5]])
        };
        let boundary = if flags.is_empty() {
            [*b"pp"; 3]
        } else {
            super::dump::parse_flags(flags).map_err(bad)?
        };
        let periodic = boundary.map(|f| &f == b"pp");
        for a in 0..3 {
            let l = hi[a] - lo[a];
            if !(l > 0.0 && l.is_finite()) {
                return Err(bad(format!(
                    "the box length along {} is {l}",
                    ["x", "y", "z"][a]
                )));
            }
        }
        let b = SimBox::new(lo, hi, periodic).with_boundary(boundary);
        if !(b.volume().is_finite() && b.volume() > 0.0) {
            return Err(bad("the volume is not a finite positive number".into()));
        }
        Ok(BoxSpec(b))
    }
}

impl fmt::Display for BoxSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let b = &self.0;
        write!(
            f,
            "{},{},{},{},{},{},{}",
            b.lo[0],
            b.hi[0],
            b.lo[1],
            b.hi[1],
            b.lo[2],
            b.hi[2],
            b.flags_string().replace(' ', ",")
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_form_parses_and_bad_ones_say_why() {
        let c: BoxSpec = "20".parse().unwrap();
        assert_eq!(c.0, SimBox::periodic_cube(20.0));
        let b: BoxSpec = "0,20,-1,19,0,50,pp,pp,ff".parse().unwrap();
        assert_eq!(b.0.lo, [0.0, -1.0, 0.0]);
        assert_eq!(b.0.hi, [20.0, 19.0, 50.0]);
        assert_eq!(b.0.periodic, [true, true, false]);
        let w: BoxSpec = "5,ff,ff,ff".parse().unwrap();
        assert_eq!(w.0.periodic, [false; 3]);
        assert_eq!(b.to_string().parse::<BoxSpec>().unwrap(), b);
        for bad in [
            "",
            "0,1",
            "0,1,0,1,0,0",
            "x",
            "1e309",
            "0,1,0,1,0,1,pp,pq,pp",
            "-3",
        ] {
            let e = bad.parse::<BoxSpec>().unwrap_err();
            assert!(
                e.contains(&crate::setting::Setting::Box.with(format_args!("'{bad}'"))),
                "{bad}: {e}"
            );
        }
    }
}
