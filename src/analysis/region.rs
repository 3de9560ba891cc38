//! Regions of interest: the part of a frame whose particles the metrics describe.
//!
//! A poured bed fills a cylinder inside a box that is mostly empty; any density taken from the
//! box is then meaningless. A region restricts every metric to the particles whose centres lie
//! in it, while their neighbours are taken from all particles. g(r) takes as centres the
//! particles at least r_max inside the region and normalises with the region's own number
//! density (particles in it over its volume).
//!
//! Forms (lengths in file units, or in mean diameters with a `d` suffix):
//! - `box:XLO,XHI,YLO,YHI,ZLO,ZHI` (clipped to the box);
//! - `cylinder:AXIS,C1,C2,R,LO,HI`: axis x, y or z through (C1, C2) in the other two axes in
//!   order (y: x then z, as LAMMPS' `region cylinder`), radius R, from LO to HI along the axis
//!   (clipped to the box along it; the disc must lie inside the box);
//! - `inset:LEN`: farther than LEN from every non-periodic face of the box;
//! - `A&B&…`: the intersection of regions, when it is again a box or a cylinder (boxes and
//!   insets with each other; a cylinder with boxes or insets that contain its disc, which clip
//!   it along its axis; two cylinders on one axis through one centre). Other intersections are
//!   refused: their volume would need a numerical integration that granpack does not do.

use super::Length;
use crate::frame::SimBox;
use serde::Serialize;
use std::fmt;

/// A region as given: lengths may still be in mean diameters.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum Region {
    Box {
        lo: [Length; 3],
        hi: [Length; 3],
    },
    Cylinder {
        axis: usize,
        centre: [Length; 2],
        radius: Length,
        lo: Length,
        hi: Length,
    },
    Inset(Length),
    /// `A&B&…`: the points in every part.
    Intersection(Vec<Region>),
}

const AXES: [&str; 3] = ["x", "y", "z"];

/// A number that may be negative or zero (coordinates), in file units or in `d`.
fn coordinate(s: &str) -> Result<Length, String> {
    match Length::parse_any(s) {
        Some(l) if l.resolve(1.0).is_finite() => Ok(l),
        Some(_) => Err(format!("'{s}' is not finite")),
        None => Err(format!(
            "'{s}' is not a number (file units, or mean diameters as 2.5d)"
        )),
    }
}

impl std::str::FromStr for Region {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if s.contains('&') {
            let parts = s
                .split('&')
                .map(|p| p.trim().parse::<Region>())
                .collect::<Result<Vec<_>, _>>()?;
            return Ok(Region::Intersection(parts));
        }
        let usage = "expected box:XLO,XHI,YLO,YHI,ZLO,ZHI, cylinder:AXIS,C1,C2,R,LO,HI (AXIS x|y|z), inset:LEN, or an intersection of them joined by &";
        let (kind, args) = s
            .split_once(':')
            .ok_or_else(|| format!("region '{s}': {usage}"))?;
        let parts: Vec<&str> = args.split(',').map(str::trim).collect();
        let want = |n: usize| {
            if parts.len() == n {
                Ok(())
            } else {
                Err(format!(
                    "region '{s}': {kind} takes {n} comma-separated values, got {}; {usage}",
                    parts.len()
                ))
            }
        };
        let c = |i: usize| coordinate(parts[i]).map_err(|e| format!("region '{s}': {e}"));
        match kind.trim() {
            "box" => {
                want(6)?;
                let v = (0..6).map(c).collect::<Result<Vec<_>, _>>()?;
                for a in 0..3 {
                    if let (Length::Absolute(l), Length::Absolute(h)) = (v[2 * a], v[2 * a + 1]) {
                        if h <= l {
                            return Err(format!(
                                "region '{s}': {} range {l} to {h} is empty",
                                AXES[a]
                            ));
                        }
                    }
                }
                Ok(Region::Box {
                    lo: [v[0], v[2], v[4]],
                    hi: [v[1], v[3], v[5]],
                })
            }
            "cylinder" => {
                want(6)?;
                let axis = AXES.iter().position(|&a| a == parts[0]).ok_or_else(|| {
                    format!(
                        "region '{s}': the cylinder axis '{}' is not x, y or z",
                        parts[0]
                    )
                })?;
                let radius: Length = parts[3]
                    .parse()
                    .map_err(|e| format!("region '{s}': radius: {e}"))?;
                Ok(Region::Cylinder {
                    axis,
                    centre: [c(1)?, c(2)?],
                    radius,
                    lo: c(4)?,
                    hi: c(5)?,
                })
            }
            "inset" => {
                want(1)?;
                let l: Length = parts[0].parse().map_err(|e| format!("region '{s}': {e}"))?;
                Ok(Region::Inset(l))
            }
            other => Err(format!("region '{s}': unknown kind '{other}'; {usage}")),
        }
    }
}

impl fmt::Display for Region {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Region::Box { lo, hi } => write!(
                f,
                "box:{},{},{},{},{},{}",
                lo[0], hi[0], lo[1], hi[1], lo[2], hi[2]
            ),
            Region::Cylinder {
                axis,
                centre,
                radius,
                lo,
                hi,
            } => write!(
                f,
                "cylinder:{},{},{},{radius},{lo},{hi}",
                AXES[*axis], centre[0], centre[1]
            ),
            Region::Inset(l) => write!(f, "inset:{l}"),
            Region::Intersection(parts) => {
                for (k, p) in parts.iter().enumerate() {
                    if k > 0 {
                        f.write_str("&")?;
                    }
                    write!(f, "{p}")?;
                }
                Ok(())
            }
        }
    }
}

/// A region in file units, clipped to the box, with its volume.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum Resolved {
    /// `lo ≤ x ≤ hi` on each axis; `whole[a]` when it spans a periodic axis entirely (then it
    /// is not shrunk along it).
    Box {
        lo: [f64; 3],
        hi: [f64; 3],
        whole: [bool; 3],
    },
    Cylinder {
        axis: usize,
        centre: [f64; 2],
        radius: f64,
        lo: f64,
        hi: f64,
        whole: bool,
    },
}

impl Region {
    /// In file units for a frame of mean diameter `d` in box `b`. Errors when the region is
    /// empty, outside the box, or given for a tilted box with walls.
    pub fn resolve(&self, b: &SimBox, d: f64) -> Result<Resolved, String> {
        if let Region::Intersection(parts) = self {
            let mut acc: Option<Resolved> = None;
            for p in parts {
                let r = p.resolve(b, d)?;
                acc = Some(match acc {
                    None => r,
                    Some(a) => a.intersect(&r).map_err(|why| {
                        format!("--region {self}: the intersection is not a box or a cylinder ({why}); give one region, or parts whose intersection is one")
                    })?,
                });
            }
            let r = acc.ok_or_else(|| "--region: an empty intersection".to_string())?;
            if r.is_empty() {
                return Err(format!(
                    "--region {self} is empty in the box {:?} to {:?}",
                    b.lo, b.hi
                ));
            }
            return Ok(r);
        }
        if b.is_tilted() && !matches!(self, Region::Inset(_)) {
            return Err(format!(
                "--region {self}: box and cylinder regions are not supported in a tilted box; use inset:LEN"
            ));
        }
        if b.is_tilted() && b.periodic.iter().any(|&p| !p) {
            return Err(format!(
                "--region {self}: regions in a tilted box with walls are not supported"
            ));
        }
        let r = match self {
            Region::Box { lo, hi } => {
                let mut l = [0.0; 3];
                let mut h = [0.0; 3];
                let mut whole = [false; 3];
                for a in 0..3 {
                    l[a] = lo[a].resolve(d).max(b.lo[a]);
                    h[a] = hi[a].resolve(d).min(b.hi[a]);
                    whole[a] = b.periodic[a] && l[a] <= b.lo[a] && h[a] >= b.hi[a];
                }
                Resolved::Box {
                    lo: l,
                    hi: h,
                    whole,
                }
            }
            Region::Cylinder {
                axis,
                centre,
                radius,
                lo,
                hi,
            } => {
                let a = *axis;
                let l = lo.resolve(d).max(b.lo[a]);
                let h = hi.resolve(d).min(b.hi[a]);
                let c = [centre[0].resolve(d), centre[1].resolve(d)];
                let rad = radius.resolve(d);
                let others = other_axes(a);
                for (k, &o) in others.iter().enumerate() {
                    if !b.periodic[o] && (c[k] - rad < b.lo[o] || c[k] + rad > b.hi[o]) {
                        return Err(format!(
                            "--region {self}: the cylinder (radius {rad:e}) reaches outside the box along {}; its volume would count space no particle can fill",
                            AXES[o]
                        ));
                    }
                }
                Resolved::Cylinder {
                    axis: a,
                    centre: c,
                    radius: rad,
                    lo: l,
                    hi: h,
                    whole: b.periodic[a] && l <= b.lo[a] && h >= b.hi[a],
                }
            }
            Region::Intersection(_) => {
                unreachable!("intersections are resolved part by part above")
            }
            Region::Inset(len) => {
                let len = len.resolve(d);
                let mut l = b.lo;
                let mut h = b.hi;
                let mut whole = [false; 3];
                for a in 0..3 {
                    if b.periodic[a] {
                        whole[a] = true;
                    } else {
                        l[a] += len;
                        h[a] -= len;
                    }
                }
                Resolved::Box {
                    lo: l,
                    hi: h,
                    whole,
                }
            }
        };
        if !(r.volume() > 0.0) {
            return Err(format!(
                "--region {self} is empty in the box {:?} to {:?}",
                b.lo, b.hi
            ));
        }
        Ok(r)
    }
}

fn other_axes(a: usize) -> [usize; 2] {
    match a {
        0 => [1, 2],
        1 => [0, 2],
        _ => [0, 1],
    }
}

impl Resolved {
    /// The region of an unrestricted frame: the whole box (for a tilted box its volume is the
    /// cell's; only periodic tilted boxes have no walls to stay away from).
    pub fn whole_box(b: &SimBox) -> Resolved {
        Resolved::Box {
            lo: b.lo,
            hi: b.hi,
            whole: b.periodic,
        }
    }

    pub fn contains(&self, p: &[f64; 3]) -> bool {
        match self {
            Resolved::Box { lo, hi, whole } => {
                (0..3).all(|a| whole[a] || (p[a] >= lo[a] && p[a] <= hi[a]))
            }
            Resolved::Cylinder {
                axis,
                centre,
                radius,
                lo,
                hi,
                whole,
            } => {
                let [u, v] = other_axes(*axis);
                let (du, dv) = (p[u] - centre[0], p[v] - centre[1]);
                du * du + dv * dv <= radius * radius
                    && (*whole || (p[*axis] >= *lo && p[*axis] <= *hi))
            }
        }
    }

    /// Volume (file length units³); a box spanning a periodic axis counts the box length.
    pub fn volume(&self) -> f64 {
        match self {
            Resolved::Box { lo, hi, .. } => (0..3).map(|a| (hi[a] - lo[a]).max(0.0)).product(),
            Resolved::Cylinder { radius, lo, hi, .. } => {
                std::f64::consts::PI * radius * radius * (hi - lo).max(0.0)
            }
        }
    }

    /// The points at least `r` inside it (faces spanning a periodic axis entirely stay).
    pub fn shrunk(&self, r: f64) -> Resolved {
        match self {
            Resolved::Box { lo, hi, whole } => Resolved::Box {
                lo: [0, 1, 2].map(|a| if whole[a] { lo[a] } else { lo[a] + r }),
                hi: [0, 1, 2].map(|a| if whole[a] { hi[a] } else { hi[a] - r }),
                whole: *whole,
            },
            Resolved::Cylinder {
                axis,
                centre,
                radius,
                lo,
                hi,
                whole,
            } => Resolved::Cylinder {
                axis: *axis,
                centre: *centre,
                radius: radius - r,
                lo: if *whole { *lo } else { lo + r },
                hi: if *whole { *hi } else { hi - r },
                whole: *whole,
            },
        }
    }

    /// The points in both, when that is again a box or a cylinder (see the module's forms);
    /// otherwise why not.
    pub fn intersect(&self, other: &Resolved) -> Result<Resolved, String> {
        match (self, other) {
            (
                Resolved::Box { lo, hi, whole },
                Resolved::Box {
                    lo: l2,
                    hi: h2,
                    whole: w2,
                },
            ) => Ok(Resolved::Box {
                lo: [0, 1, 2].map(|a| lo[a].max(l2[a])),
                hi: [0, 1, 2].map(|a| hi[a].min(h2[a])),
                whole: [0, 1, 2].map(|a| whole[a] && w2[a]),
            }),
            (Resolved::Box { .. }, Resolved::Cylinder { .. }) => other.intersect(self),
            (
                Resolved::Cylinder {
                    axis,
                    centre,
                    radius,
                    lo,
                    hi,
                    ..
                },
                Resolved::Box {
                    lo: bl,
                    hi: bh,
                    whole: bw,
                },
            ) => {
                for (k, o) in other_axes(*axis).into_iter().enumerate() {
                    let inside = bl[o] <= centre[k] - radius && centre[k] + radius <= bh[o];
                    if !bw[o] && !inside {
                        return Err(format!(
                            "the box's {} range {} to {} cuts the cylinder's disc",
                            AXES[o], bl[o], bh[o]
                        ));
                    }
                }
                let a = *axis;
                Ok(if bw[a] {
                    self.clone()
                } else {
                    Resolved::Cylinder {
                        axis: a,
                        centre: *centre,
                        radius: *radius,
                        lo: lo.max(bl[a]),
                        hi: hi.min(bh[a]),
                        whole: false,
                    }
                })
            }
            (
                Resolved::Cylinder {
                    axis,
                    centre,
                    radius,
                    lo,
                    hi,
                    whole,
                },
                Resolved::Cylinder {
                    axis: a2,
                    centre: c2,
                    radius: r2,
                    lo: l2,
                    hi: h2,
                    whole: w2,
                },
            ) => {
                if axis != a2 || centre != c2 {
                    return Err("two cylinders that are not on one axis through one centre".into());
                }
                Ok(Resolved::Cylinder {
                    axis: *axis,
                    centre: *centre,
                    radius: radius.min(*r2),
                    lo: lo.max(*l2),
                    hi: hi.min(*h2),
                    whole: *whole && *w2,
                })
            }
        }
    }

    /// The bounding box (lower, upper corners).
    pub fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        match self {
            Resolved::Box { lo, hi, .. } => (*lo, *hi),
            Resolved::Cylinder {
                axis,
                centre,
                radius,
                lo,
                hi,
                ..
            } => {
                let [u, v] = other_axes(*axis);
                let mut l = [0.0; 3];
                let mut h = [0.0; 3];
                l[*axis] = *lo;
                h[*axis] = *hi;
                l[u] = centre[0] - radius;
                h[u] = centre[0] + radius;
                l[v] = centre[1] - radius;
                h[v] = centre[1] + radius;
                (l, h)
            }
        }
    }

    /// Whether every dimension still has room (volume > 0).
    pub fn is_empty(&self) -> bool {
        !(self.volume() > 0.0)
            || matches!(self, Resolved::Cylinder { radius, .. } if *radius <= 0.0)
    }

    /// The octant (0..8) of `p` about the region's middle: the split used to see whether a
    /// region is filled evenly.
    pub fn octant(&self, p: &[f64; 3]) -> usize {
        let (lo, hi) = self.bounds();
        (0..3)
            .map(|a| ((p[a] >= (lo[a] + hi[a]) / 2.0) as usize) << a)
            .sum()
    }
}

/// Factor by which the number densities of a region's octants may differ before the region is
/// called visibly not filled (each octant holding at least [`FILL_MIN_PER_OCTANT`] particles
/// expected, so that counting noise, ~1/√n, stays far below it).
pub const FILL_FACTOR: f64 = 1.5;
pub const FILL_MIN_PER_OCTANT: f64 = 100.0;

/// The warning for a region whose octants differ in number density by more than
/// [`FILL_FACTOR`], or `None`. A cylinder's octants are the cylinder cut by three planes
/// through its middle: equal volumes, so the counts compare directly.
pub fn fill_warning(
    region: &Resolved,
    positions: &[[f64; 3]],
    inside: &[bool],
    named: Option<&Region>,
) -> Option<String> {
    let mut count = [0usize; 8];
    let mut total = 0usize;
    for (p, &k) in positions.iter().zip(inside) {
        if k {
            count[region.octant(p)] += 1;
            total += 1;
        }
    }
    if (total as f64) < 8.0 * FILL_MIN_PER_OCTANT {
        return None;
    }
    let (lo, hi) = (
        *count.iter().min().expect("8"),
        *count.iter().max().expect("8"),
    );
    if (hi as f64) <= FILL_FACTOR * lo as f64 {
        return None;
    }
    let what = match named {
        Some(r) => format!("the region {r}"),
        None => "the box".to_string(),
    };
    Some(format!(
        "{what} is not evenly filled: its octants hold {lo} to {hi} particles (more than {FILL_FACTOR}x apart), so densities taken from its volume (g(r), φ) describe empty space too; give the filled part with --region (box:…, cylinder:…, inset:LEN)"
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regions_parse_print_and_measure() {
        let b = SimBox::new([0.0; 3], [10.0, 10.0, 20.0], [false; 3]);
        let c: Region = "cylinder:z,5,5,2,1,30".parse().unwrap();
        assert_eq!(c.to_string(), "cylinder:z,5,5,2,1,30");
        let r = c.resolve(&b, 1.0).unwrap();
        // Clipped to the box along z: 1..20.
        assert!((r.volume() - std::f64::consts::PI * 4.0 * 19.0).abs() < 1e-12);
        assert!(r.contains(&[6.0, 6.0, 2.0]) && !r.contains(&[7.5, 5.0, 2.0]));
        let s = r.shrunk(0.5);
        assert!((s.volume() - std::f64::consts::PI * 2.25 * 18.0).abs() < 1e-12);
        let i: Region = "inset:2d".parse().unwrap();
        let r = i.resolve(&b, 0.5).unwrap();
        assert!((r.volume() - 8.0 * 8.0 * 18.0).abs() < 1e-12);
        let p = SimBox::new([0.0; 3], [10.0; 3], [true, true, false]);
        let r = i.resolve(&p, 1.0).unwrap();
        assert!((r.volume() - 10.0 * 10.0 * 6.0).abs() < 1e-12);
        assert!((r.shrunk(1.0).volume() - 10.0 * 10.0 * 4.0).abs() < 1e-12);
        let bx: Region = "box:-1,4,0,10,2,3".parse().unwrap();
        assert!((bx.resolve(&p, 1.0).unwrap().volume() - 4.0 * 10.0).abs() < 1e-12);
        for bad in [
            "box:1,2,3",
            "cylinder:w,1,1,1,0,1",
            "inset:-1",
            "sphere:1",
            "box:0,1,0,1,2,1",
        ] {
            assert!(bad.parse::<Region>().is_err(), "{bad}");
        }
        assert!("cylinder:z,1,5,2,0,1"
            .parse::<Region>()
            .unwrap()
            .resolve(&b, 1.0)
            .is_err());
    }

    #[test]
    fn intersections_are_boxes_or_cylinders_or_refused() {
        use rand::{Rng, SeedableRng};
        let b = SimBox::new([0.0; 3], [10.0, 10.0, 20.0], [false, false, false]);
        let p = SimBox::new([0.0; 3], [10.0, 10.0, 20.0], [true, true, false]);
        let spec = "cylinder:z,5,5,2,0,20 & inset:2d";
        let r: Region = spec.parse().unwrap();
        assert_eq!(r.to_string(), "cylinder:z,5,5,2,0,20&inset:2d");
        assert_eq!(r.to_string().parse::<Region>().unwrap(), r);
        // The inset (d = 1) clips the cylinder's ends: z from 2 to 18.
        let v = r.resolve(&b, 1.0).unwrap().volume();
        assert!((v - std::f64::consts::PI * 4.0 * 16.0).abs() < 1e-12, "{v}");
        // Box ∩ inset is a box; in a box periodic along x and y the inset cuts only z.
        let bi: Region = "box:1,9,-5,4,0,30&inset:3".parse().unwrap();
        let v = bi.resolve(&p, 1.0).unwrap().volume();
        assert!((v - 8.0 * 4.0 * 14.0).abs() < 1e-12, "{v}");
        // Coaxial cylinders: the thinner, over the common length.
        let cc: Region = "cylinder:z,5,5,3,1,15&cylinder:z,5,5,2,4,19"
            .parse()
            .unwrap();
        let v = cc.resolve(&b, 1.0).unwrap().volume();
        assert!((v - std::f64::consts::PI * 4.0 * 11.0).abs() < 1e-12, "{v}");
        // Membership is membership of every part.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for (combined, parts) in [
            (r.clone(), ["cylinder:z,5,5,2,0,20", "inset:2d"]),
            (bi.clone(), ["box:1,9,-5,4,0,30", "inset:3"]),
            (
                cc.clone(),
                ["cylinder:z,5,5,3,1,15", "cylinder:z,5,5,2,4,19"],
            ),
        ] {
            for bx in [&b, &p] {
                let Ok(whole) = combined.resolve(bx, 1.0) else {
                    continue;
                };
                let each: Vec<Resolved> = parts
                    .iter()
                    .map(|s| s.parse::<Region>().unwrap().resolve(bx, 1.0).unwrap())
                    .collect();
                for _ in 0..2000 {
                    let x = [
                        rng.random::<f64>() * 10.0,
                        rng.random::<f64>() * 10.0,
                        rng.random::<f64>() * 20.0,
                    ];
                    assert_eq!(
                        whole.contains(&x),
                        each.iter().all(|e| e.contains(&x)),
                        "{combined} at {x:?}"
                    );
                }
            }
        }
        // Intersections that are neither: refused with the reason.
        for (bad, why) in [
            (
                "cylinder:z,5,5,2,0,20&box:0,6,0,10,0,20",
                "cuts the cylinder's disc",
            ),
            (
                "cylinder:z,5,5,2,0,20&cylinder:z,4,5,2,0,20",
                "one axis through one centre",
            ),
            (
                "cylinder:z,5,5,2,0,20&cylinder:x,5,5,2,0,10",
                "one axis through one centre",
            ),
        ] {
            let e = bad.parse::<Region>().unwrap().resolve(&b, 1.0).unwrap_err();
            assert!(e.contains(why) && e.contains("--region"), "{bad}: {e}");
        }
        // An empty intersection is named.
        let e = "box:0,2,0,10,0,20&box:3,5,0,10,0,20"
            .parse::<Region>()
            .unwrap()
            .resolve(&b, 1.0)
            .unwrap_err();
        assert!(e.contains("is empty"), "{e}");
        assert!("box:0,1,0,1,0,1&sphere:2".parse::<Region>().is_err());
    }

    #[test]
    fn an_unevenly_filled_region_is_named() {
        let b = SimBox::new([0.0; 3], [10.0; 3], [false; 3]);
        let r = Resolved::whole_box(&b);
        // Particles only in the lower half along z.
        let pts: Vec<[f64; 3]> = (0..2000)
            .map(|i| {
                let f = i as f64;
                [(f * 0.618) % 10.0, (f * 0.377) % 10.0, (f * 0.1237) % 5.0]
            })
            .collect();
        let all = vec![true; pts.len()];
        let w = fill_warning(&r, &pts, &all, None).expect("warned");
        assert!(w.contains("--region"), "{w}");
        let full: Vec<[f64; 3]> = (0..2000)
            .map(|i| {
                let f = i as f64;
                [(f * 0.618) % 10.0, (f * 0.377) % 10.0, (f * 0.1237) % 10.0]
            })
            .collect();
        assert!(fill_warning(&r, &full, &all, None).is_none());
    }
}
