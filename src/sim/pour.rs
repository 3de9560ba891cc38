//! Pour scenes: spheres inserted into a container, falling under gravity onto walls, and run
//! until the bed is at rest — the scene of LAMMPS `examples/pour` (`fix pour`,
//! `fix wall/gran`, `fix gravity`) and of LIGGGHTS' insertion tutorials.
//!
//! The scene sections live here ([`BoxSettings`], [`Gravity`], [`WallSpec`], [`Insertion`],
//! [`Settle`]); so does the geometry the engine works in ([`Container`], [`Wall`]).
//!
//! **How a box with walls runs on a periodic broad phase.** The Verlet list of
//! [`super::verlet`] works in a periodic cube. A pour's box is embedded in such a cube: its
//! periodic axes span the cube's edge, and each fixed axis is shorter than the edge by at least
//! a margin of two list cutoffs. No listed pair can then reach across a fixed axis' wrap, since
//! the walls keep every centre within the box (a centre found outside is an error, not
//! wrapped). The cost is the margin's empty cells; the gain is one broad phase for every scene.

use crate::named::named_choices;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// A box axis: periodic, or fixed (the walls must hold the spheres inside).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum AxisBoundary {
    Periodic,
    Fixed,
}

named_choices!(AxisBoundary, "box boundary", [Periodic => "p", Fixed => "f"]);

/// `[box]`: the simulation box of a pour scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BoxSettings {
    /// Lower corner, m.
    pub lo_m: [f64; 3],
    /// Upper corner, m.
    pub hi_m: [f64; 3],
    /// `"p"` (periodic) or `"f"` (fixed) per axis, as LAMMPS' `boundary` command.
    pub boundary: [AxisBoundary; 3],
}

impl Default for BoxSettings {
    fn default() -> Self {
        BoxSettings {
            lo_m: [0.0; 3],
            hi_m: [0.0; 3],
            boundary: [
                AxisBoundary::Periodic,
                AxisBoundary::Periodic,
                AxisBoundary::Fixed,
            ],
        }
    }
}

/// `[gravity]`: a uniform body force m·g on every sphere (`fix gravity`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Gravity {
    /// Magnitude g, m/s².
    pub g_m_s2: f64,
    /// Direction (any length; normalised).
    pub direction: [f64; 3],
}

impl Default for Gravity {
    fn default() -> Self {
        Gravity {
            g_m_s2: 9.81,
            direction: [0.0, 0.0, -1.0],
        }
    }
}

impl Gravity {
    /// The acceleration vector, m/s².
    pub fn vector_m_s2(&self) -> [f64; 3] {
        let d = self.direction;
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        d.map(|c| self.g_m_s2 * c / n)
    }
}

/// A coordinate axis, for a cylinder's axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum CoordinateAxis {
    X,
    Y,
    Z,
}

named_choices!(CoordinateAxis, "axis", [X => "x", Y => "y", Z => "z"]);

impl CoordinateAxis {
    pub fn index(self) -> usize {
        self as usize
    }
}

/// `[[walls]]`: a wall of the container, with LAMMPS `fix wall/gran` physics (the spheres'
/// own contact law, the wall taken as a partner of infinite mass, of infinite radius for a
/// plane and of radius −2R_c for a cylinder: [`Wall::effective_radius_m`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum WallSpec {
    /// An infinite plane through `point_m`; the spheres stay on the side `normal` points to.
    Plane { point_m: [f64; 3], normal: [f64; 3] },
    /// The inside of a cylinder of `radius_m` about a line parallel to `axis` through
    /// `centre_m` (the two other coordinates, in x, y, z order), m; a contact with it has
    /// LAMMPS' effective radius for a sphere inside a cylinder ([`Wall::effective_radius_m`]).
    Cylinder {
        axis: CoordinateAxis,
        centre_m: [f64; 2],
        radius_m: f64,
    },
}

/// `[insertion]`: where and when the spheres enter (`fix pour`): batches of random,
/// non-overlapping positions in a box region, each sphere with the same initial velocity.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Insertion {
    /// Lower corner of the insertion region, m.
    pub region_lo_m: [f64; 3],
    /// Upper corner of the insertion region, m.
    pub region_hi_m: [f64; 3],
    /// Spheres per batch; 0 inserts all `particles.count` at once.
    pub batch: usize,
    /// Steps between batches (the first batch is inserted at step 0).
    pub every_steps: u64,
    /// Initial velocity of every inserted sphere, m/s.
    pub velocity_m_s: [f64; 3],
    /// Whether the batch is placed and launched as LAMMPS `fix pour` does it: each sphere at a
    /// height drawn so that the batch reaches the region's bottom as an even stream in time
    /// ([`FallAxis::height`]), with the speed of a fall from the region's top (its face against
    /// gravity) to that height ([`Insertion::velocity_at`]). Needs gravity along a coordinate
    /// axis, as fix pour does.
    pub fallen_from_top: bool,
}

impl Default for Insertion {
    fn default() -> Self {
        Insertion {
            region_lo_m: [0.0; 3],
            region_hi_m: [0.0; 3],
            batch: 0,
            every_steps: 10_000,
            velocity_m_s: [0.0; 3],
            fallen_from_top: false,
        }
    }
}

impl Insertion {
    /// The velocity of a sphere inserted at `x` in `region` (corners, the same frame), m/s:
    /// `velocity_m_s`, and with `fallen_from_top` its component u along gravity ĝ replaced by
    /// √(u² + 2 g s), s = ĝ·x − min over the corners c of ĝ·c, the depth below the region's
    /// top (LAMMPS `fix_pour.cpp`: v_z = −√(v_z² + 2g(z_top − z)) for gravity along −z).
    pub fn velocity_at(
        &self,
        x: [f64; 3],
        region: ([f64; 3], [f64; 3]),
        gravity_m_s2: [f64; 3],
    ) -> [f64; 3] {
        let v = self.velocity_m_s;
        let g = (0..3).map(|a| gravity_m_s2[a].powi(2)).sum::<f64>().sqrt();
        if !self.fallen_from_top || g == 0.0 {
            return v;
        }
        let unit = gravity_m_s2.map(|c| c / g);
        let depth: f64 = (0..3)
            .map(|a| unit[a] * x[a] - (unit[a] * region.0[a]).min(unit[a] * region.1[a]))
            .sum();
        let u = (0..3).map(|a| v[a] * unit[a]).sum::<f64>();
        let faster = (u * u + 2.0 * g * depth.max(0.0)).sqrt();
        [0, 1, 2].map(|a| v[a] + unit[a] * (faster - u))
    }

    /// The axis a `fallen_from_top` batch falls along under `gravity_m_s2`; `None` for a
    /// batch placed uniformly (`fallen_from_top` off). The scene checks refuse gravity off
    /// the axes with `fallen_from_top`, so the axis is the one gravity has.
    pub fn fall_axis(&self, gravity_m_s2: [f64; 3]) -> Option<FallAxis> {
        if !self.fallen_from_top {
            return None;
        }
        let axis = (0..3).find(|&a| gravity_m_s2[a] != 0.0)?;
        Some(FallAxis {
            axis,
            top_is_hi: gravity_m_s2[axis] < 0.0,
        })
    }

    /// Spheres per batch for `count` spheres in all.
    pub fn batch_size(&self, count: usize) -> usize {
        if self.batch == 0 {
            count
        } else {
            self.batch.min(count)
        }
    }

    /// The step of the last batch.
    pub fn last_batch_step(&self, count: usize) -> u64 {
        (count.div_ceil(self.batch_size(count).max(1)) as u64 - 1) * self.every_steps
    }
}

/// `[settle]`: when a pour ends — once every sphere is in and the kinetic energy (translation
/// and rotation) per sphere has stayed below `kinetic_energy_over_mgd`·m̄·g·d̄ (m̄, d̄ the
/// mean mass and diameter) for `quiet_steps`, or at `max_steps` (with a warning).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Settle {
    /// Threshold of kinetic energy per sphere, in units of m̄·g·d̄ (dimensionless).
    pub kinetic_energy_over_mgd: f64,
    /// Steps the energy must stay below the threshold.
    pub quiet_steps: u64,
    /// Steps after which the run stops, settled or not.
    pub max_steps: u64,
}

impl Default for Settle {
    fn default() -> Self {
        Settle {
            kinetic_energy_over_mgd: 1e-5,
            quiet_steps: 2000,
            max_steps: 400_000,
        }
    }
}

/// Steps between two checks of the settling condition: the kinetic energy costs a pass over
/// every sphere, a fraction of a step's cost when taken this rarely.
pub const SETTLE_CHECK_EVERY: u64 = 100;

/// The box of a pour, and the periodic cube it runs in (module doc). Internal coordinates are
/// the scene's minus `lo_m`.
#[derive(Clone, Debug, PartialEq)]
pub struct Container {
    pub lo_m: [f64; 3],
    pub lengths_m: [f64; 3],
    pub periodic: [bool; 3],
    /// Edge of the periodic cube of the broad phase, m.
    pub cube_edge_m: f64,
}

impl Container {
    /// The container of `b` for spheres of largest radius `largest_m` and a list skin of
    /// `skin_m`, or why the box cannot be embedded in one periodic cube.
    pub fn new(b: &BoxSettings, largest_m: f64, skin_m: f64) -> Result<Container, String> {
        let lengths_m = [0, 1, 2].map(|a| b.hi_m[a] - b.lo_m[a]);
        let periodic = b.boundary.map(|x| x == AxisBoundary::Periodic);
        let margin = 2.0 * (2.0 * largest_m + skin_m);
        let periodic_lengths: Vec<f64> = (0..3)
            .filter(|&a| periodic[a])
            .map(|a| lengths_m[a])
            .collect();
        let fixed_longest = (0..3)
            .filter(|&a| !periodic[a])
            .map(|a| lengths_m[a])
            .fold(0.0f64, f64::max);
        let cube_edge_m = match periodic_lengths.first() {
            None => fixed_longest + margin,
            Some(&l) => {
                if periodic_lengths.iter().any(|&m| m != l) {
                    return Err(format!(
                        "box: the periodic axes have lengths {periodic_lengths:?} m; granpack's broad phase is one periodic cube, so periodic axes must be equally long (or make one fixed, with walls)"
                    ));
                }
                if fixed_longest + margin > l {
                    return Err(format!(
                        "box: a fixed axis of {fixed_longest} m must be shorter than the periodic axes ({l} m) by two list cutoffs ({margin:.3e} m), so that no pair reaches across it; shorten it or widen the periodic axes"
                    ));
                }
                l
            }
        };
        Ok(Container {
            lo_m: b.lo_m,
            lengths_m,
            periodic,
            cube_edge_m,
        })
    }

    pub fn to_internal(&self, p: [f64; 3]) -> [f64; 3] {
        [0, 1, 2].map(|a| p[a] - self.lo_m[a])
    }

    /// Scene coordinates of an internal position, wrapped into the box along periodic axes.
    pub fn to_scene(&self, p: [f64; 3]) -> [f64; 3] {
        [0, 1, 2].map(|a| {
            let mut x = p[a];
            if self.periodic[a] {
                let l = self.lengths_m[a];
                x -= l * (x / l).floor();
                if x >= l {
                    x = 0.0;
                }
            }
            x + self.lo_m[a]
        })
    }

    /// The box volume, m³.
    pub fn volume_m3(&self) -> f64 {
        self.lengths_m.iter().product()
    }

    /// The first fixed axis along which internal position `p` (radius `r`) lies beyond the
    /// box by more than its radius, as (axis, "lo"/"hi").
    pub fn escaped(&self, p: &[f64; 3], r: f64) -> Option<(usize, &'static str)> {
        (0..3).filter(|&a| !self.periodic[a]).find_map(|a| {
            if p[a] < -r {
                Some((a, "lo"))
            } else if p[a] > self.lengths_m[a] + r {
                Some((a, "hi"))
            } else {
                None
            }
        })
    }
}

/// A wall in internal coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Wall {
    /// Points x with (x − point)·normal ≥ 0 are inside; `normal` is a unit vector.
    Plane { point: [f64; 3], normal: [f64; 3] },
    /// The inside of a cylinder about axis `axis` through `centre` (the other two coordinates).
    Cylinder {
        axis: usize,
        centre: [f64; 2],
        radius: f64,
    },
}

impl Wall {
    pub fn new(spec: &WallSpec, container: &Container) -> Wall {
        match spec {
            WallSpec::Plane { point_m, normal } => {
                let n =
                    (normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2]).sqrt();
                Wall::Plane {
                    point: container.to_internal(*point_m),
                    normal: normal.map(|c| c / n),
                }
            }
            WallSpec::Cylinder {
                axis,
                centre_m,
                radius_m,
            } => {
                let a = axis.index();
                let (u, v) = other_axes(a);
                Wall::Cylinder {
                    axis: a,
                    centre: [
                        centre_m[0] - container.lo_m[u],
                        centre_m[1] - container.lo_m[v],
                    ],
                    radius: *radius_m,
                }
            }
        }
    }

    /// The distance s of `p` from the wall's surface (negative beyond it) and the unit normal
    /// pointing from the wall towards `p`'s side. A sphere of radius r touches the wall when
    /// s < r, with overlap δ = r − s.
    #[inline]
    pub fn gap(&self, p: &[f64; 3]) -> (f64, [f64; 3]) {
        match *self {
            Wall::Plane { point, normal } => {
                let s = (p[0] - point[0]) * normal[0]
                    + (p[1] - point[1]) * normal[1]
                    + (p[2] - point[2]) * normal[2];
                (s, normal)
            }
            Wall::Cylinder {
                axis,
                centre,
                radius,
            } => {
                let (u, v) = other_axes(axis);
                let (du, dv) = (p[u] - centre[0], p[v] - centre[1]);
                let rho = (du * du + dv * dv).sqrt();
                let mut n = [0.0; 3];
                if rho > 0.0 {
                    n[u] = -du / rho;
                    n[v] = -dv / rho;
                }
                (radius - rho, n)
            }
        }
    }

    /// The contact's effective radius R* for a sphere of radius `r_m` touching this wall, m.
    /// A plane is a partner of infinite radius, R* = r. The inside of a cylinder of radius R_c
    /// is taken, as LAMMPS' `fix wall/gran` does for `zcylinder` (`fix_wall_gran.cpp`: a
    /// partner radius of −2R_c inside), as a concave partner of radius −2R_c, so that
    /// R* = r(−2R_c)/(r − 2R_c) = 2rR_c/(2R_c − r): above r, since a sphere nests in the curve.
    /// LIGGGHTS' primitive walls take R* = r for every shape (`normal_model_hertz.h`).
    pub fn effective_radius_m(&self, r_m: f64) -> f64 {
        match *self {
            Wall::Plane { .. } => r_m,
            Wall::Cylinder { radius, .. } => {
                let partner = -2.0 * radius;
                r_m * partner / (r_m + partner)
            }
        }
    }
}

/// The two axes other than `a`, in increasing order.
fn other_axes(a: usize) -> (usize, usize) {
    match a {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    }
}

/// The coordinate axis a `fix pour` batch falls along, and whether its region's top (the
/// face against gravity) is the high end of that axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FallAxis {
    pub axis: usize,
    pub top_is_hi: bool,
}

impl FallAxis {
    /// LAMMPS `fix_pour.cpp`'s height for a uniform deviate `u` in [0, 1): h = top − u²·(top −
    /// bottom), measured from the top into the region `[lo, hi)`. A sphere at depth s starts
    /// falling, in effect, √(2s/g) after the batch left the top, and that time is uniform in
    /// u, so the batch arrives below as an even stream rather than as one slab.
    pub fn height(&self, u: f64, (lo, hi): ([f64; 3], [f64; 3])) -> f64 {
        let (bottom, top) = if self.top_is_hi {
            (lo[self.axis], hi[self.axis])
        } else {
            (hi[self.axis], lo[self.axis])
        };
        top - u * u * (top - bottom)
    }
}

/// Attempts per sphere of a batch before the batch is refused (a region that cannot hold its
/// batch at random needs a larger region or smaller batches, not patience).
const ATTEMPTS_PER_SPHERE: usize = 1000;

/// fix pour's attempts per sphere of a batch (its `maxattempt` default, a budget the batch
/// shares); a batch that runs out is inserted short, and the rest come in later batches.
const FIX_POUR_ATTEMPTS_PER_SPHERE: usize = 50;

/// Random non-overlapping positions (internal coordinates) for spheres of `radii` in the
/// region `[lo, hi)`, clear of `existing` spheres (positions and radii) and at least one
/// radius inside every wall. Overlaps are tested by minimum image in the cube of edge
/// `cube_edge` (module doc), by brute force over a coarse grid.
///
/// Without a `fall` axis the positions are uniform in the region, and a batch that does not
/// fit in [`ATTEMPTS_PER_SPHERE`] tries a sphere is an error. With one, the batch is placed as
/// LAMMPS `fix pour` places it (`fix_pour.cpp`): each sphere at its [`FallAxis::height`],
/// retried after a clash at that height with new coordinates across, the batch sharing
/// [`FIX_POUR_ATTEMPTS_PER_SPHERE`] tries a sphere; once they are spent the batch ends short
/// (the positions returned are fewer than `radii`), as fix pour's does when the bed has grown
/// into the region.
pub fn place_batch(
    rng: &mut impl Rng,
    radii: &[f64],
    (lo, hi): ([f64; 3], [f64; 3]),
    existing: (&[[f64; 3]], &[f64]),
    (walls, fall): (&[Wall], Option<FallAxis>),
    cube_edge: f64,
) -> Result<Vec<[f64; 3]>, String> {
    let largest = radii
        .iter()
        .chain(existing.1)
        .copied()
        .fold(0.0f64, f64::max);
    let mut grid = super::clearance::ClearanceGrid::new(cube_edge, 2.0 * largest, radii.len());
    for (p, &r) in existing.0.iter().zip(existing.1) {
        grid.add(*p, r);
    }
    let per_sphere = match fall {
        Some(_) => FIX_POUR_ATTEMPTS_PER_SPHERE,
        None => ATTEMPTS_PER_SPHERE,
    };
    let budget = per_sphere * radii.len();
    let mut placed = Vec::with_capacity(radii.len());
    let mut attempts = 0;
    'spheres: for &r in radii {
        let height = fall.map(|f| (f.axis, f.height(rng.random::<f64>(), (lo, hi))));
        loop {
            attempts += 1;
            if attempts > budget {
                if fall.is_some() {
                    break 'spheres;
                }
                return Err(format!(
                    "insertion: could place only {} of a batch of {} spheres without overlaps in the region; make insertion.region larger or insertion.batch smaller",
                    placed.len(),
                    radii.len()
                ));
            }
            let p = [0, 1, 2].map(|a| match height {
                Some((axis, h)) if axis == a => h,
                _ => lo[a] + rng.random::<f64>() * (hi[a] - lo[a]),
            });
            if walls.iter().any(|w| w.gap(&p).0 < r) || grid.clashes(&p, r) {
                continue;
            }
            grid.add(p, r);
            placed.push(p);
            break;
        }
    }
    Ok(placed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fallen_from_top_is_fix_pours_velocity() {
        let region = ([-9.0, -9.0, 10.0], [9.0, 9.0, 15.0]);
        let mut ins = Insertion {
            velocity_m_s: [0.1, 0.0, -0.5],
            ..Insertion::default()
        };
        let x = [1.0, 2.0, 12.0];
        assert_eq!(
            ins.velocity_at(x, region, [0.0, 0.0, -9.81]),
            ins.velocity_m_s
        );
        ins.fallen_from_top = true;
        // fix_pour.cpp: v_z = −√(v_z² + 2g(z_top − z)); the sideways components stay.
        let v = ins.velocity_at(x, region, [0.0, 0.0, -9.81]);
        let expect = -(0.25f64 + 2.0 * 9.81 * 3.0).sqrt();
        assert_eq!(v[..2], [0.1, 0.0]);
        assert!((v[2] - expect).abs() < 1e-14, "{v:?}");
        // Gravity along +x: the top is the face at x = −9, the depth x + 9.
        let v = ins.velocity_at(x, region, [2.0, 0.0, 0.0]);
        assert!(
            (v[0] - (0.01f64 + 2.0 * 2.0 * 10.0).sqrt()).abs() < 1e-14,
            "{v:?}"
        );
        assert_eq!(v[1..], [0.0, -0.5]);
    }

    fn pp_f(lz: f64) -> BoxSettings {
        BoxSettings {
            lo_m: [-1.0, -1.0, 0.0],
            hi_m: [1.0, 1.0, lz],
            ..Default::default()
        }
    }

    #[test]
    fn a_box_embeds_in_a_cube_only_with_equal_periodic_sides_and_a_margin() {
        let c = Container::new(&pp_f(1.5), 0.05, 0.01).unwrap();
        assert_eq!(c.cube_edge_m, 2.0);
        let back = c.to_scene(c.to_internal([0.3, -0.2, 0.7]));
        assert!(
            (0..3).all(|a| (back[a] - [0.3, -0.2, 0.7][a]).abs() < 1e-15),
            "{back:?}"
        );
        // Periodic axes wrap back into the box; the fixed one does not.
        let q = c.to_scene([2.5, -0.5, 1.7]);
        assert!((q[0] + 0.5).abs() < 1e-12 && (q[1] - 0.5).abs() < 1e-12 && q[2] == 1.7);
        assert!(Container::new(&pp_f(1.9), 0.05, 0.01)
            .unwrap_err()
            .contains("shorter"));
        let mut b = pp_f(1.0);
        b.hi_m[1] = 2.0;
        assert!(Container::new(&b, 0.05, 0.01)
            .unwrap_err()
            .contains("equally long"));
        b.boundary = [AxisBoundary::Fixed; 3];
        let c = Container::new(&b, 0.05, 0.01).unwrap();
        assert!((c.cube_edge_m - (3.0 + 0.22)).abs() < 1e-12);
        assert_eq!(c.escaped(&[0.0, 0.0, -0.06], 0.05), Some((2, "lo")));
        assert_eq!(c.escaped(&[0.0, 0.0, -0.04], 0.05), None);
    }

    #[test]
    fn wall_gaps_are_signed_distances_with_the_inward_normal() {
        let c = Container::new(&pp_f(1.5), 0.05, 0.01).unwrap();
        let floor = Wall::new(
            &WallSpec::Plane {
                point_m: [0.0, 0.0, 0.25],
                normal: [0.0, 0.0, 2.0],
            },
            &c,
        );
        let (s, n) = floor.gap(&c.to_internal([0.4, 0.1, 0.3]));
        assert!((s - 0.05).abs() < 1e-12 && n == [0.0, 0.0, 1.0]);
        let tube = Wall::new(
            &WallSpec::Cylinder {
                axis: CoordinateAxis::Z,
                centre_m: [0.0, 0.0],
                radius_m: 0.5,
            },
            &c,
        );
        let (s, n) = tube.gap(&c.to_internal([0.3, 0.4, 1.0]));
        assert!(s.abs() < 1e-12, "{s}");
        assert!((n[0] + 0.6).abs() < 1e-12 && (n[1] + 0.8).abs() < 1e-12 && n[2] == 0.0);
    }

    #[test]
    fn a_sphere_nests_in_a_cylinder_with_lammps_effective_radius() {
        let c = Container::new(&pp_f(1.5), 0.05, 0.01).unwrap();
        let floor = WallSpec::Plane {
            point_m: [0.0; 3],
            normal: [0.0, 0.0, 1.0],
        };
        assert_eq!(Wall::new(&floor, &c).effective_radius_m(0.001), 0.001);
        let tube = WallSpec::Cylinder {
            axis: CoordinateAxis::Z,
            centre_m: [0.0, 0.0],
            radius_m: 0.012,
        };
        // 1/R* = 1/r + 1/(−2R_c): 1/0.001 − 1/0.024 = 23/0.024.
        let rstar = Wall::new(&tube, &c).effective_radius_m(0.001);
        assert!((rstar - 0.024 / 23.0).abs() < 1e-18, "{rstar}");
    }

    #[test]
    fn fix_pours_heights_crowd_to_the_top_and_follow_gravity() {
        let region = ([0.0, 0.0, 1.0], [2.0, 2.0, 5.0]);
        let ins = Insertion {
            fallen_from_top: true,
            ..Insertion::default()
        };
        let down = ins.fall_axis([0.0, 0.0, -9.81]).unwrap();
        assert_eq!((down.axis, down.top_is_hi), (2, true));
        // h = top − u²(top − bottom): the top, a quarter of the way down at u = 1/2, the bottom.
        assert_eq!(
            [0.0, 0.5, 1.0].map(|u| down.height(u, region)),
            [5.0, 4.0, 1.0]
        );
        // Gravity along +x: the top is the face at x = 0.
        let across = ins.fall_axis([3.0, 0.0, 0.0]).unwrap();
        assert_eq!((across.axis, across.top_is_hi), (0, false));
        assert_eq!(across.height(0.5, region), 0.5);
        let uniform = Insertion::default();
        assert_eq!(uniform.fall_axis([0.0, 0.0, -9.81]), None);
    }

    #[test]
    fn a_fix_pour_batch_keeps_its_heights_and_goes_in_short_when_the_region_is_full() {
        use rand::SeedableRng;
        let fall = Some(FallAxis {
            axis: 2,
            top_is_hi: true,
        });
        let region = ([0.0, 0.0, 0.1], [2.0, 2.0, 0.5]);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let radii = vec![0.05; 100];
        let p = place_batch(&mut rng, &radii, region, (&[], &[]), (&[], fall), 2.0).unwrap();
        assert_eq!(p.len(), 100);
        // The same draws give each sphere its height first: h = 0.5 − 0.4u² from the stream.
        let mut again = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let first = FallAxis {
            axis: 2,
            top_is_hi: true,
        }
        .height(again.random::<f64>(), region);
        assert_eq!(p[0][2], first);
        // Heights crowd towards the top: P(h > 0.4) = P(u² < 1/4) = 1/2.
        let high = p.iter().filter(|x| x[2] > 0.4).count();
        assert!((35..=65).contains(&high), "{high}");
        // A region that cannot hold the batch: it goes in short, without an error.
        let crowded = vec![0.05; 2000];
        let p = place_batch(&mut rng, &crowded, region, (&[], &[]), (&[], fall), 2.0).unwrap();
        assert!(p.len() > 100 && p.len() < 2000, "{}", p.len());
    }

    #[test]
    fn a_batch_is_clear_of_itself_the_bed_and_the_walls() {
        use rand::SeedableRng;
        let c = Container::new(&pp_f(1.5), 0.05, 0.01).unwrap();
        let floor = Wall::new(
            &WallSpec::Plane {
                point_m: [0.0, 0.0, 0.0],
                normal: [0.0, 0.0, 1.0],
            },
            &c,
        );
        let bed = (vec![[1.0, 1.0, 0.05]], vec![0.05]);
        let radii = vec![0.05; 300];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let region = ([0.0, 0.0, 0.0], [2.0, 2.0, 0.5]);
        let p = place_batch(
            &mut rng,
            &radii,
            region,
            (&bed.0, &bed.1),
            (&[floor], None),
            2.0,
        )
        .unwrap();
        let all: Vec<[f64; 3]> = p.iter().chain(&bed.0).copied().collect();
        for (i, a) in all.iter().enumerate() {
            assert!(a[2] >= 0.05);
            for b in &all[..i] {
                let d2: f64 = (0..3)
                    .map(|k| {
                        let d = (a[k] - b[k]).abs();
                        d.min(2.0 - d).powi(2)
                    })
                    .sum();
                assert!(d2 > 0.01, "{a:?} {b:?}");
            }
        }
        let too_many = vec![0.05; 5000];
        let e = place_batch(
            &mut rng,
            &too_many,
            region,
            (&[], &[]),
            (&[floor], None),
            2.0,
        )
        .unwrap_err();
        assert!(e.contains("insertion.batch"), "{e}");
    }
}
