//! Regions of interest: the part of a frame whose particles the metrics describe.
//!
//! A poured bed fills a cylinder inside a box that is mostly empty; any density taken from the
//! box is then meaningless. A region restricts every metric to the particles whose centres lie
//! in it, while their neighbours are taken from all particles. g(r) takes as centres the
//! particles at least r_max inside the region and normalises with the region's own number
//! density (particles in it over its volume).
//!
//! Forms (lengths in file units, or in mean diameters with a `d` suffix):
//! - `box:XLO,XHI,YLO,YHI,ZLO,ZHI`;
//! - `cylinder:AXIS,C1,C2,R,LO,HI`: axis x, y or z through (C1, C2) in the other two axes in
//!   order (y: x then z, as LAMMPS' `region cylinder`), radius R, from LO to HI along the axis
//!   (the disc must lie inside the box along walled axes);
//! - `inset:LEN`: farther than LEN from every non-periodic face of the box;
//! - `A&B&…`: the intersection of regions, when it is again a box or a cylinder (boxes and
//!   insets with each other; a cylinder with boxes or insets that contain its disc, which clip
//!   it along its axis; two cylinders on one axis through one centre). Other intersections are
//!   refused: their volume would need a numerical integration that granpack does not do.
//!
//! A region is the set of points of the box inside the shape. Along a walled axis it is
//! clipped to the box (a cylinder's disc must then lie inside it). Along a periodic axis
//! positions are folded into the cell: a range that crosses a face goes on from the opposite
//! one, a range as long as the cell is the whole axis, and a disc is measured by the minimum
//! image distance to its axis, so a cylinder wider than the cell counts each point once.

use super::window::{Side, Window};
use super::Length;
use crate::frame::SimBox;
use crate::setting::Setting;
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
    /// `bed:AXIS,MARGIN`: a poured bed's filled part, from the box's lower face along AXIS to
    /// the free surface less MARGIN ([`super::bed`]); made a box for each frame by
    /// [`Region::concrete`].
    Bed {
        axis: usize,
        margin: Length,
    },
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
        let usage = "expected box:XLO,XHI,YLO,YHI,ZLO,ZHI, cylinder:AXIS,C1,C2,R,LO,HI (AXIS x|y|z), inset:LEN, bed[:AXIS[,MARGIN]], or an intersection of them joined by &";
        if s.trim() == "bed" {
            return Ok(Region::Bed {
                axis: 2,
                margin: Length::Diameters(BED_MARGIN_D),
            });
        }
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
            "bed" => {
                if parts.len() > 2 {
                    want(2)?;
                }
                let axis = AXES.iter().position(|&a| a == parts[0]).ok_or_else(|| {
                    format!(
                        "region '{s}': the bed's axis '{}' is not x, y or z",
                        parts[0]
                    )
                })?;
                let margin = match parts.get(1) {
                    Some(m) => m
                        .parse()
                        .map_err(|e| format!("region '{s}': margin: {e}"))?,
                    None => Length::Diameters(BED_MARGIN_D),
                };
                Ok(Region::Bed { axis, margin })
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
            Region::Bed { axis, margin } => write!(f, "bed:{},{margin}", AXES[*axis]),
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

/// The default margin below a bed's free surface, in mean diameters.
pub const BED_MARGIN_D: f64 = 2.0;

/// The thinnest bed region accepted, in mean diameters: over a thinner slab the spheres whose
/// centres lie in it, counted whole, overstate its φ by their parts outside (a layer of
/// spheres of diameter d in a slab of 0.2 d reads φ near 1).
pub const BED_MIN_THICKNESS_D: f64 = 2.0;

impl Region {
    /// The region with its `bed` parts made boxes for `frame` (mean diameter `d`): the whole
    /// box across the axis, and along it from the floor (the lowest sphere bottom, not below
    /// the box) to the free surface less the margin. Other regions are returned as they are.
    pub fn concrete(&self, frame: &crate::frame::Frame, d: f64) -> Result<Region, String> {
        match self {
            Region::Bed { axis, margin } => {
                let a = *axis;
                let b = &frame.simbox;
                if b.periodic[a] {
                    return Err(format!(
                        "{}: the bed's axis {} is periodic; a bed lies on a floor (a walled axis)",
                        Setting::Region.with(self),
                        AXES[a]
                    ));
                }
                let top = super::bed::free_surface(frame, a, d)? - margin.resolve(d);
                let floor = super::bed::floor(frame, a).max(b.lo[a]);
                if !(top > floor) {
                    return Err(format!(
                        "{}: the bed's free surface ({}) is within the margin of its floor ({floor}): the bed is too thin for the margin",
                        Setting::Region.with(self),
                        top + margin.resolve(d),
                    ));
                }
                if top - floor < BED_MIN_THICKNESS_D * d {
                    return Err(format!(
                        "{}: the bed from its floor ({floor}) to its free surface less the margin ({top}) is {:.2} d thick; a density over fewer than {BED_MIN_THICKNESS_D} diameters counts the spheres cut by its faces whole: give a smaller margin (bed:{},1d) or a deeper bed",
                        Setting::Region.with(self),
                        (top - floor) / d,
                        AXES[a]
                    ));
                }
                let mut lo = b.lo.map(Length::Absolute);
                let mut hi = b.hi.map(Length::Absolute);
                lo[a] = Length::Absolute(floor);
                hi[a] = Length::Absolute(top);
                Ok(Region::Box { lo, hi })
            }
            Region::Intersection(parts) => Ok(Region::Intersection(
                parts
                    .iter()
                    .map(|p| p.concrete(frame, d))
                    .collect::<Result<_, _>>()?,
            )),
            other => Ok(other.clone()),
        }
    }

    /// In file units for a frame of mean diameter `d` in box `b`. Errors when the region is
    /// empty, outside the box, or given for a tilted box with walls.
    pub fn resolve(&self, b: &SimBox, d: f64) -> Result<Resolved, String> {
        let named = Setting::Region.with(self);
        if let Region::Intersection(parts) = self {
            let mut acc: Option<Resolved> = None;
            for p in parts {
                let r = p.resolve(b, d)?;
                acc = Some(match acc {
                    None => r,
                    Some(a) => a.intersect(&r).map_err(|why| {
                        format!("{named}: the intersection is not a box or a cylinder ({why}); give one region, or parts whose intersection is one")
                    })?,
                });
            }
            let r = acc.ok_or_else(|| format!("{named}: an empty intersection"))?;
            if r.is_empty() {
                return Err(format!(
                    "{named} is empty in the box {:?} to {:?}",
                    b.lo, b.hi
                ));
            }
            return Ok(r);
        }
        if b.is_tilted() && !matches!(self, Region::Inset(_)) {
            return Err(format!(
                "{named}: box and cylinder regions are not supported in a tilted box; use inset:LEN"
            ));
        }
        if b.is_tilted() && b.periodic.iter().any(|&p| !p) {
            return Err(format!(
                "{named}: regions in a tilted box with walls are not supported"
            ));
        }
        let r = match self {
            Region::Box { lo, hi } => Resolved::Box {
                axes: [0, 1, 2].map(|a| Span::on(b, a, lo[a].resolve(d), hi[a].resolve(d))),
            },
            Region::Cylinder {
                axis,
                centre,
                radius,
                lo,
                hi,
            } => {
                let a = *axis;
                let c = [centre[0].resolve(d), centre[1].resolve(d)];
                let rad = radius.resolve(d);
                for (k, &o) in other_axes(a).iter().enumerate() {
                    if !b.periodic[o] && (c[k] - rad < b.lo[o] || c[k] + rad > b.hi[o]) {
                        return Err(format!(
                            "{named}: the cylinder (radius {rad:e}) reaches outside the box along {}; its volume would count space no particle can fill",
                            AXES[o]
                        ));
                    }
                }
                Resolved::cylinder(b, a, c, rad, Span::on(b, a, lo.resolve(d), hi.resolve(d)))
            }
            Region::Intersection(_) => {
                unreachable!("intersections are resolved part by part above")
            }
            Region::Bed { .. } => {
                return Err(format!(
                    "{named}: a bed region depends on the particles; resolve Region::concrete(frame) first"
                ))
            }
            Region::Inset(len) => {
                let len = len.resolve(d);
                Resolved::Box {
                    axes: [0, 1, 2].map(|a| {
                        if b.periodic[a] {
                            Span::whole([b.lo[a], b.hi[a]])
                        } else {
                            Span::on(b, a, b.lo[a] + len, b.hi[a] - len)
                        }
                    }),
                }
            }
        };
        if !(r.volume() > 0.0) {
            return Err(format!(
                "{named} is empty in the box {:?} to {:?}",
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

/// One axis of a resolved region: the range `lo ≤ x ≤ hi`, and on a periodic axis the cell's
/// range, because there positions are folded into the cell and a range that crosses one face
/// goes on from the opposite one (it is then stored with `lo` inside the cell and `hi` past
/// its upper face). A range as long as the cell or longer is the whole axis.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Span {
    pub lo: f64,
    pub hi: f64,
    /// `[lo, hi]` of the periodic cell along this axis; `None` along a non-periodic one.
    pub cell: Option<[f64; 2]>,
}

impl Span {
    /// `lo..hi` on axis `a` of the box: clipped to a non-periodic axis, folded onto a periodic
    /// one (whole when at least the cell's length).
    fn on(b: &SimBox, a: usize, lo: f64, hi: f64) -> Span {
        if !b.periodic[a] {
            return Span {
                lo: lo.max(b.lo[a]),
                hi: hi.min(b.hi[a]),
                cell: None,
            };
        }
        let cell = [b.lo[a], b.hi[a]];
        let period = cell[1] - cell[0];
        if hi - lo >= period {
            return Span::whole(cell);
        }
        let start = cell[0] + (lo - cell[0]).rem_euclid(period);
        Span {
            lo: start,
            hi: start + (hi - lo).max(0.0),
            cell: Some(cell),
        }
    }

    fn whole(cell: [f64; 2]) -> Span {
        Span {
            lo: cell[0],
            hi: cell[1],
            cell: Some(cell),
        }
    }

    fn period(&self) -> Option<f64> {
        self.cell.map(|[l, h]| h - l)
    }

    /// The whole length of a periodic axis: never shrunk, every position inside.
    pub fn is_whole(&self) -> bool {
        self.period().is_some_and(|p| self.hi - self.lo >= p)
    }

    pub fn length(&self) -> f64 {
        (self.hi - self.lo).max(0.0)
    }

    pub fn contains(&self, x: f64) -> bool {
        match self.period() {
            Some(_) if self.is_whole() => true,
            Some(p) => (x - self.lo).rem_euclid(p) <= self.hi - self.lo,
            None => x >= self.lo && x <= self.hi,
        }
    }

    /// Where `x` lies from `lo`, counted along the range (unfolded across a periodic face).
    fn offset(&self, x: f64) -> f64 {
        match self.period() {
            Some(p) if !self.is_whole() => (x - self.lo).rem_euclid(p),
            _ => x - self.lo,
        }
    }

    fn shrunk(&self, r: f64) -> Span {
        if self.is_whole() {
            return *self;
        }
        Span {
            lo: self.lo + r,
            hi: self.hi - r,
            cell: self.cell,
        }
    }

    /// Whether every point of `lo..hi` (unfolded) lies in the range.
    fn covers(&self, lo: f64, hi: f64) -> bool {
        if self.is_whole() {
            return true;
        }
        match self.period() {
            Some(p) if hi - lo >= p => false,
            Some(_) => self.offset(lo) + (hi - lo) <= self.length(),
            None => self.lo <= lo && hi <= self.hi,
        }
    }

    /// The points in both, or why that is not one range (two arcs of a periodic axis can
    /// meet in two pieces).
    fn intersect(&self, other: &Span) -> Result<Span, String> {
        if self.is_whole() {
            return Ok(*other);
        }
        if other.is_whole() {
            return Ok(*self);
        }
        let Some(p) = self.period() else {
            return Ok(Span {
                lo: self.lo.max(other.lo),
                hi: self.hi.min(other.hi),
                cell: None,
            });
        };
        let pieces: Vec<(f64, f64)> = [-p, 0.0, p]
            .iter()
            .map(|shift| (self.lo.max(other.lo + shift), self.hi.min(other.hi + shift)))
            .filter(|(l, h)| h >= l)
            .collect();
        match pieces[..] {
            [] => Ok(Span {
                lo: self.lo,
                hi: self.lo,
                cell: self.cell,
            }),
            [(l, h)] => Ok(Span {
                lo: l,
                hi: h,
                cell: self.cell,
            }),
            _ => Err("two ranges along a periodic axis that meet in two separate pieces".into()),
        }
    }

    /// The part of the cell (or of the axis) the range occupies.
    fn bounds(&self) -> (f64, f64) {
        match self.cell {
            Some([l, h]) if self.hi > h => (l, h),
            _ => (self.lo, self.hi),
        }
    }
}

/// A region in file units, clipped to the box, with its volume. Along a periodic axis a region
/// is the set of points of the cell whose folded position lies in the shape: a cylinder wider
/// than the cell counts the cell once, not its images again.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum Resolved {
    Box {
        axes: [Span; 3],
    },
    Cylinder {
        axis: usize,
        /// In the two other axes in order; folded into the cell along periodic ones.
        centre: [f64; 2],
        radius: f64,
        along: Span,
        /// The cell's range along each of the two other axes when periodic: there the distance
        /// to the axis is the minimum-image one.
        across: [Option<[f64; 2]>; 2],
    },
}

/// Area of the points (u, v) with u² + v² ≤ R², |u| ≤ `half_u` and |v| ≤ `half_v`: a disc of
/// radius `r` folded into a periodic cell of half-widths `half_u`, `half_v` (∞ along an axis
/// that is not periodic), each point counted once. Exact: with F(u) = ∫₀ᵘ √(R² − t²) dt =
/// (u√(R² − u²) + R² asin(u/R))/2, the chord 2√(R² − u²) is capped at 2·half_v for
/// |u| ≤ u* = √(R² − half_v²), so A = 4·half_v·min(u*, a) + 4·max(0, F(a) − F(u*)) with
/// a = min(R, half_u).
pub fn folded_disc_area(r: f64, half_u: f64, half_v: f64) -> f64 {
    if !(r > 0.0) {
        return 0.0;
    }
    let f = |u: f64| {
        (u * (r * r - u * u).max(0.0).sqrt() + r * r * (u / r).clamp(-1.0, 1.0).asin()) / 2.0
    };
    let a = r.min(half_u);
    if half_v >= r {
        return 4.0 * f(a);
    }
    let capped = (r * r - half_v * half_v).sqrt().min(a);
    4.0 * half_v * capped + 4.0 * (f(a) - f(capped))
}

impl Resolved {
    /// The region of an unrestricted frame: the whole box (for a tilted box its volume is the
    /// cell's; only periodic tilted boxes have no walls to stay away from).
    pub fn whole_box(b: &SimBox) -> Resolved {
        Resolved::Box {
            axes: [0, 1, 2].map(|a| Span::on(b, a, b.lo[a], b.hi[a])),
        }
    }

    /// A cylinder resolved on the box; a cylinder whose folded disc covers the whole periodic
    /// cross-section is the box it leaves: all of it, over its length.
    fn cylinder(b: &SimBox, axis: usize, centre: [f64; 2], radius: f64, along: Span) -> Resolved {
        let others = other_axes(axis);
        let across = others.map(|o| b.periodic[o].then_some([b.lo[o], b.hi[o]]));
        let centre = [0, 1].map(|k| match across[k] {
            Some([l, h]) => l + (centre[k] - l).rem_euclid(h - l),
            None => centre[k],
        });
        if let [Some([ul, uh]), Some([vl, vh])] = across {
            let corner = ((uh - ul) / 2.0).hypot((vh - vl) / 2.0);
            if radius >= corner {
                let mut axes = [0, 1, 2].map(|a| Span::whole([b.lo[a], b.hi[a]]));
                axes[axis] = along;
                return Resolved::Box { axes };
            }
        }
        Resolved::Cylinder {
            axis,
            centre,
            radius,
            along,
            across,
        }
    }

    fn half_widths(across: &[Option<[f64; 2]>; 2]) -> [f64; 2] {
        across.map(|c| c.map_or(f64::INFINITY, |[l, h]| (h - l) / 2.0))
    }

    /// The offsets of `p` from the cylinder's axis in its two other axes (minimum image along
    /// periodic ones).
    fn radial_offsets(
        axis: usize,
        centre: &[f64; 2],
        across: &[Option<[f64; 2]>; 2],
        p: &[f64; 3],
    ) -> [f64; 2] {
        let others = other_axes(axis);
        [0, 1].map(|k| {
            let d = p[others[k]] - centre[k];
            match across[k] {
                Some([l, h]) => d - (h - l) * (d / (h - l)).round(),
                None => d,
            }
        })
    }

    pub fn contains(&self, p: &[f64; 3]) -> bool {
        match self {
            Resolved::Box { axes } => (0..3).all(|a| axes[a].contains(p[a])),
            Resolved::Cylinder {
                axis,
                centre,
                radius,
                along,
                across,
            } => {
                let [du, dv] = Self::radial_offsets(*axis, centre, across, p);
                du * du + dv * dv <= radius * radius && along.contains(p[*axis])
            }
        }
    }

    /// Volume (file length units³) of the points of the cell in the region, each counted once.
    pub fn volume(&self) -> f64 {
        match self {
            Resolved::Box { axes } => axes.iter().map(Span::length).product(),
            Resolved::Cylinder {
                radius,
                along,
                across,
                ..
            } => {
                let [hu, hv] = Self::half_widths(across);
                folded_disc_area(*radius, hu, hv) * along.length()
            }
        }
    }

    /// Points at least `r` inside it (faces spanning a periodic axis entirely stay). For a
    /// folded disc that overlaps its own images this is the disc of radius R − r, a part of
    /// the exact inner set: every point of it is still at least r from the region's edge.
    pub fn shrunk(&self, r: f64) -> Resolved {
        match self {
            Resolved::Box { axes } => Resolved::Box {
                axes: axes.map(|s| s.shrunk(r)),
            },
            Resolved::Cylinder {
                axis,
                centre,
                radius,
                along,
                across,
            } => Resolved::Cylinder {
                axis: *axis,
                centre: *centre,
                radius: radius - r,
                along: along.shrunk(r),
                across: *across,
            },
        }
    }

    /// The points in both, when that is again a box or a cylinder (see the module's forms);
    /// otherwise why not.
    pub fn intersect(&self, other: &Resolved) -> Result<Resolved, String> {
        let meet = |a: usize, s: &Span, t: &Span| {
            s.intersect(t)
                .map_err(|why| format!("along {}: {why}", AXES[a]))
        };
        match (self, other) {
            (Resolved::Box { axes }, Resolved::Box { axes: other_axes }) => {
                let mut out = *axes;
                for a in 0..3 {
                    out[a] = meet(a, &axes[a], &other_axes[a])?;
                }
                Ok(Resolved::Box { axes: out })
            }
            (Resolved::Box { .. }, Resolved::Cylinder { .. }) => other.intersect(self),
            (
                Resolved::Cylinder {
                    axis,
                    centre,
                    radius,
                    along,
                    across,
                },
                Resolved::Box { axes },
            ) => {
                for (k, o) in other_axes(*axis).into_iter().enumerate() {
                    if !axes[o].covers(centre[k] - radius, centre[k] + radius) {
                        return Err(format!(
                            "the box's {} range {} to {} cuts the cylinder's disc",
                            AXES[o], axes[o].lo, axes[o].hi
                        ));
                    }
                }
                Ok(Resolved::Cylinder {
                    axis: *axis,
                    centre: *centre,
                    radius: *radius,
                    along: meet(*axis, along, &axes[*axis])?,
                    across: *across,
                })
            }
            (
                Resolved::Cylinder {
                    axis,
                    centre,
                    radius,
                    along,
                    across,
                },
                Resolved::Cylinder {
                    axis: a2,
                    centre: c2,
                    radius: r2,
                    along: along2,
                    ..
                },
            ) => {
                if axis != a2 || centre != c2 {
                    return Err("two cylinders that are not on one axis through one centre".into());
                }
                Ok(Resolved::Cylinder {
                    axis: *axis,
                    centre: *centre,
                    radius: radius.min(*r2),
                    along: meet(*axis, along, along2)?,
                    across: *across,
                })
            }
        }
    }

    /// The part of the box the region occupies (lower, upper corners).
    pub fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        let mut l = [0.0; 3];
        let mut h = [0.0; 3];
        match self {
            Resolved::Box { axes } => {
                for a in 0..3 {
                    (l[a], h[a]) = axes[a].bounds();
                }
            }
            Resolved::Cylinder {
                axis,
                centre,
                radius,
                along,
                across,
            } => {
                (l[*axis], h[*axis]) = along.bounds();
                for (k, o) in other_axes(*axis).into_iter().enumerate() {
                    (l[o], h[o]) = (centre[k] - radius, centre[k] + radius);
                    if let Some([cl, ch]) = across[k] {
                        if l[o] < cl || h[o] > ch {
                            (l[o], h[o]) = (cl, ch);
                        }
                    }
                }
            }
        }
        (l, h)
    }

    /// The region as an observation window of the edge-corrected g(r): its shape, the box of
    /// the window's own frame, and where a member lies in that frame (from 0 along a walled or
    /// partly covered axis, as it is along a wholly covered periodic one; a cylinder about its
    /// axis). None for a cylinder that crosses a periodic face, folded into no simple shape.
    pub fn as_window(&self) -> Option<(Window, SimBox, WindowPlace)> {
        let side = |s: &Span| Side {
            length: if s.is_whole() {
                s.period().expect("whole spans are periodic")
            } else {
                s.length()
            },
            periodic: s.is_whole(),
        };
        let extent = |s: &Span| match s.cell {
            Some(cell) if s.is_whole() => (cell[0], cell[1]),
            _ => (0.0, s.length()),
        };
        let (mut lo, mut hi, mut periodic) = ([0.0; 3], [0.0; 3], [false; 3]);
        match self {
            Resolved::Box { axes } => {
                for a in 0..3 {
                    (lo[a], hi[a]) = extent(&axes[a]);
                    periodic[a] = axes[a].is_whole();
                }
                let window = Window::Box(axes.each_ref().map(side));
                Some((
                    window,
                    SimBox::new(lo, hi, periodic),
                    WindowPlace::Box(*axes),
                ))
            }
            Resolved::Cylinder {
                axis,
                centre,
                radius,
                along,
                across,
            } => {
                // Folded across a periodic face, the disc is no disc: only a cylinder inside
                // the cell is a window of this shape.
                let folded = across
                    .iter()
                    .zip(centre)
                    .any(|(cell, c)| cell.is_some_and(|[l, h]| c - radius < l || c + radius > h));
                if folded {
                    return None;
                }
                (lo[*axis], hi[*axis]) = extent(along);
                periodic[*axis] = along.is_whole();
                for o in other_axes(*axis) {
                    (lo[o], hi[o]) = (-radius, *radius);
                }
                let window = Window::Cylinder {
                    radius: *radius,
                    along: side(along),
                };
                let place = WindowPlace::Cylinder {
                    axis: *axis,
                    centre: *centre,
                    along: *along,
                };
                Some((window, SimBox::new(lo, hi, periodic), place))
            }
        }
    }

    /// Whether it is the whole periodic cell (every axis periodic and spanned entirely).
    pub fn is_whole_cell(&self) -> bool {
        matches!(self, Resolved::Box { axes } if axes.iter().all(Span::is_whole))
    }

    /// Whether every dimension still has room (volume > 0).
    pub fn is_empty(&self) -> bool {
        !(self.volume() > 0.0)
            || matches!(self, Resolved::Cylinder { radius, .. } if *radius <= 0.0)
    }

    /// The octant (0..8) of `p` about the region's middle: the split used to see whether a
    /// region is filled evenly. Each half is measured along the region (across a periodic face
    /// where it crosses one; a cylinder by the signs of the offsets from its axis), so the eight
    /// octants have equal volumes.
    pub fn octant(&self, p: &[f64; 3]) -> usize {
        let upper: [bool; 3] = match self {
            Resolved::Box { axes } => {
                [0, 1, 2].map(|a| axes[a].offset(p[a]) >= axes[a].length() / 2.0)
            }
            Resolved::Cylinder {
                axis,
                centre,
                along,
                across,
                ..
            } => {
                let [du, dv] = Self::radial_offsets(*axis, centre, across, p);
                let [u, v] = other_axes(*axis);
                let mut up = [false; 3];
                up[*axis] = along.offset(p[*axis]) >= along.length() / 2.0;
                up[u] = du >= 0.0;
                up[v] = dv >= 0.0;
                up
            }
        };
        (0..3).map(|a| (upper[a] as usize) << a).sum()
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
    let (what, advice) = match named {
        Some(r) => (
            format!("the region {r}"),
            "give a region that lies inside the filled part".to_string(),
        ),
        None => ("the box".to_string(), filled_part_hint()),
    };
    Some(format!(
        "{what} is not evenly filled: its octants hold {lo} to {hi} particles (more than {FILL_FACTOR}x apart), so densities taken from its volume (g(r), φ) describe empty space too; {advice}"
    ))
}

/// Where a member of a region lies in the window's own frame ([`Resolved::as_window`]).
#[derive(Clone, Copy, Debug)]
pub enum WindowPlace {
    Box([Span; 3]),
    Cylinder {
        axis: usize,
        centre: [f64; 2],
        along: Span,
    },
}

impl WindowPlace {
    pub fn of(&self, p: &[f64; 3]) -> [f64; 3] {
        let along = |s: &Span, x: f64| if s.is_whole() { x } else { s.offset(x) };
        match self {
            WindowPlace::Box(axes) => [0, 1, 2].map(|a| along(&axes[a], p[a])),
            WindowPlace::Cylinder {
                axis,
                centre,
                along: span,
            } => {
                let mut q = [0.0; 3];
                q[*axis] = along(span, p[*axis]);
                for (k, o) in other_axes(*axis).into_iter().enumerate() {
                    q[o] = p[o] - centre[k];
                }
                q
            }
        }
    }
}

/// Where a box that is not the filled volume sends its reader.
pub fn filled_part_hint() -> String {
    format!(
        "give the filled part with {} (box:…, cylinder:…, inset:LEN)",
        Setting::Region
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bed_region_parses_prints_and_becomes_the_box_under_the_surface() {
        let r: Region = "bed".parse().unwrap();
        assert_eq!(r.to_string(), "bed:z,2d");
        assert_eq!(
            "bed:y,1.5d".parse::<Region>().unwrap().to_string(),
            "bed:y,1.5d"
        );
        assert!("bed:w".parse::<Region>().unwrap_err().contains("'w'"));
        // Ten layers of spheres (d 1) on a floor at 0 in a 10 × 10 box 20 high.
        let mut x = Vec::new();
        for k in 0..10 {
            for i in 0..10 {
                for j in 0..10 {
                    x.push([i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5]);
                }
            }
        }
        let n = x.len();
        let b = SimBox::new([0.0, 0.0, -1.0], [10.0, 10.0, 20.0], [true, true, false]);
        let f = crate::frame::Frame::new(b, x, vec![0.5; n]);
        let c = "cylinder:z,5,5,4,-1,20&bed"
            .parse::<Region>()
            .unwrap()
            .concrete(&f, 1.0)
            .unwrap();
        assert_eq!(c.to_string(), "cylinder:z,5,5,4,-1,20&box:0,10,0,10,0,8");
        let thin = "bed:z,8.5d"
            .parse::<Region>()
            .unwrap()
            .concrete(&f, 1.0)
            .unwrap_err();
        assert!(thin.contains("1.50 d thick"), "{thin}");
        let periodic = "bed:x"
            .parse::<Region>()
            .unwrap()
            .concrete(&f, 1.0)
            .unwrap_err();
        assert!(periodic.contains("periodic"), "{periodic}");
    }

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
        // Periodic along x: -1..4 is folded (9..10 and 0..4), not clipped.
        assert!((bx.resolve(&p, 1.0).unwrap().volume() - 5.0 * 10.0).abs() < 1e-12);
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
        // Box ∩ inset is a box; in a box periodic along x and y the inset cuts only z, and
        // y from -5 to 4 folds onto 5..10 and 0..4.
        let bi: Region = "box:1,9,-5,4,0,30&inset:3".parse().unwrap();
        let v = bi.resolve(&p, 1.0).unwrap().volume();
        assert!((v - 8.0 * 9.0 * 14.0).abs() < 1e-12, "{v}");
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
            assert!(
                e.contains(why) && e.contains(&Setting::Region.with(bad)),
                "{bad}: {e}"
            );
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
        assert!(w.contains(&Setting::Region.to_string()), "{w}");
        let full: Vec<[f64; 3]> = (0..2000)
            .map(|i| {
                let f = i as f64;
                [(f * 0.618) % 10.0, (f * 0.377) % 10.0, (f * 0.1237) % 10.0]
            })
            .collect();
        assert!(fill_warning(&r, &full, &all, None).is_none());
    }

    /// Composite midpoint rule of the capped chord, an independent route to the same area.
    fn disc_area_by_quadrature(r: f64, half_u: f64, half_v: f64) -> f64 {
        let a = r.min(half_u);
        let n = 400_000;
        let h = 2.0 * a / n as f64;
        (0..n)
            .map(|k| {
                let u = -a + (k as f64 + 0.5) * h;
                2.0 * (r * r - u * u).max(0.0).sqrt().min(half_v) * h
            })
            .sum()
    }

    #[test]
    fn a_folded_disc_has_the_area_of_its_points_in_the_cell() {
        let inf = f64::INFINITY;
        for (r, hu, hv) in [
            (1.0, inf, inf),
            (3.0, 5.0, 5.0),
            (5.0, 5.0, 5.0),
            (6.0, 5.0, 5.0),
            (7.0, 5.0, 5.0),
            (7.5, 5.0, 5.0),
            (6.0, 5.0, inf),
            (6.0, inf, 4.0),
            (4.5, 2.0, 3.0),
        ] {
            let exact = folded_disc_area(r, hu, hv);
            let quad = disc_area_by_quadrature(r, hu, hv);
            assert!(
                ((exact - quad) / exact).abs() < 1e-7,
                "R {r}, half-widths {hu} {hv}: {exact} vs {quad}"
            );
        }
        assert!((folded_disc_area(2.0, inf, inf) - 4.0 * std::f64::consts::PI).abs() < 1e-12);
        // Past the cell's corner the disc covers the cell exactly once.
        assert!((folded_disc_area(7.1, 5.0, 5.0) - 100.0).abs() < 1e-9);
    }

    #[test]
    fn regions_larger_than_equal_to_and_crossing_a_periodic_box() {
        use rand::{Rng, SeedableRng};
        let b = SimBox::new([0.0; 3], [10.0; 3], [true; 3]);
        let walled_z = SimBox::new([0.0; 3], [10.0; 3], [true, true, false]);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(17);
        let points: Vec<[f64; 3]> = (0..200_000)
            .map(|_| [0, 1, 2].map(|_| rng.random::<f64>() * 10.0))
            .collect();
        for (spec, bx, expected) in [
            // Larger than the box: the box, once.
            ("cylinder:z,5,5,50,0,10", &b, Some(1000.0)),
            ("cylinder:z,5,5,50,-20,40", &b, Some(1000.0)),
            ("box:-3,13,-1,11,-5,25", &b, Some(1000.0)),
            // Equal to it.
            ("box:0,10,0,10,0,10", &b, Some(1000.0)),
            // Crossing a face: the part past it comes back through the opposite face.
            ("box:8,12,0,10,0,10", &b, Some(400.0)),
            ("box:-2,2,-2,2,-2,2", &b, Some(64.0)),
            (
                "cylinder:z,1,1,3,0,10",
                &b,
                Some(std::f64::consts::PI * 90.0),
            ),
            (
                "cylinder:x,9.5,5,2,8,13",
                &b,
                Some(std::f64::consts::PI * 20.0),
            ),
            // Overlapping its own images: area between the inscribed and the whole square.
            ("cylinder:z,5,5,6,0,10", &b, None),
            ("cylinder:z,0,0,6.5,2,8", &walled_z, None),
            (
                "cylinder:z,9,9,3,0,10&box:6,12,0,10,2,8",
                &b,
                Some(std::f64::consts::PI * 54.0),
            ),
        ] {
            let r = spec.parse::<Region>().unwrap().resolve(bx, 1.0).unwrap();
            let v = r.volume();
            if let Some(e) = expected {
                assert!((v - e).abs() < 1e-9 * e, "{spec}: volume {v}, expected {e}");
            }
            let inside = points.iter().filter(|p| r.contains(p)).count() as f64;
            let share = inside / points.len() as f64;
            let sd = (share * (1.0 - share) / points.len() as f64).sqrt();
            assert!(
                (share - v / 1000.0).abs() < 4.0 * sd + 1e-12,
                "{spec}: {share} of the points inside, volume share {}",
                v / 1000.0
            );
            // Equal octants: the fill check's premise.
            let mut count = [0usize; 8];
            for p in points.iter().filter(|p| r.contains(p)) {
                count[r.octant(p)] += 1;
            }
            for c in count {
                let e = inside / 8.0;
                assert!(
                    (c as f64 - e).abs() < 5.0 * e.sqrt(),
                    "{spec}: octants {count:?}"
                );
            }
        }
        // Two ranges of a periodic axis that meet twice are refused, with the reason.
        let e = "box:8,13,0,10,0,10&box:2,9,0,10,0,10"
            .parse::<Region>()
            .unwrap()
            .resolve(&b, 1.0)
            .unwrap_err();
        assert!(e.contains("two separate pieces"), "{e}");
        // A walled axis still refuses a disc that leaves the box.
        assert!("cylinder:y,5,5,6,0,10"
            .parse::<Region>()
            .unwrap()
            .resolve(&walled_z, 1.0)
            .is_err());
    }
}
