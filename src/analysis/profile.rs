//! Profiles across a bed: the packing in slices along an axis (φ(z) above a floor) or in
//! shells about a line (φ(ρ) in a cylinder: the wall effect's radial oscillation).
//!
//! Each slice's solid fraction counts the part of every sphere that lies in it, exactly: a
//! sphere of radius R whose centre is t from a plane has the volume V(t) = π (R + t)² (2R − t)/3
//! below it (a spherical cap of height R + t, for −R ≤ t ≤ R), so the part between two planes
//! is a difference of two caps. Along a periodic axis a sphere that crosses a face counts on
//! both sides. The slice's number density counts centres, and its mean Z and q6 are over the
//! particles whose centres lie in it (the wall effect of de Klerk 2003 and Mueller 1992 shows
//! in φ: zero at a flat wall, a first peak half a diameter from it, then layers one diameter
//! apart).

use crate::frame::{Length, SimBox};
use serde::Serialize;

/// Which way a profile runs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum ProfileKind {
    /// Slices across an axis (`z:WIDTH`).
    Slices { axis: usize },
    /// Shells about a line along `axis` through `centre` in the other two axes in order
    /// (`radial:AXIS,C1,C2,WIDTH`, as LAMMPS' `region cylinder`).
    Radial { axis: usize, centre: [Length; 2] },
}

/// `z:0.25d` or `radial:z,5,5,0.25d`, over the box or over `range`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ProfileSettings {
    pub kind: ProfileKind,
    pub width: Length,
    /// The part profiled (file units or d): along the axis for slices, the distance from the
    /// line for shells. None: the box along the axis, or out to the nearest face across.
    pub range: Option<[Length; 2]>,
}

const AXES: [&str; 3] = ["x", "y", "z"];

fn axis_of(spec: &str, a: &str) -> Result<usize, String> {
    AXES.iter()
        .position(|x| *x == a.trim())
        .ok_or_else(|| format!("profile '{spec}': the axis is x, y or z"))
}

impl std::str::FromStr for ProfileSettings {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let width = |w: &str| -> Result<Length, String> {
            w.parse().map_err(|e| format!("profile '{s}': {e}"))
        };
        if let Some(rest) = s.trim().strip_prefix("radial:") {
            let parts: Vec<&str> = rest.split(',').collect();
            let [axis, c1, c2, w] = parts[..] else {
                return Err(format!(
                    "profile '{s}': expected radial:AXIS,C1,C2,WIDTH, e.g. radial:z,5,5,0.25d"
                ));
            };
            let c = |v: &str| {
                Length::parse_any(v).ok_or_else(|| format!("profile '{s}': '{v}' is not a length"))
            };
            return Ok(ProfileSettings {
                kind: ProfileKind::Radial {
                    axis: axis_of(s, axis)?,
                    centre: [c(c1)?, c(c2)?],
                },
                width: width(w)?,
                range: None,
            });
        }
        let (axis, w) = s.split_once(':').ok_or_else(|| {
            format!("profile '{s}': expected AXIS:WIDTH (e.g. z:0.25d) or radial:AXIS,C1,C2,WIDTH")
        })?;
        Ok(ProfileSettings {
            kind: ProfileKind::Slices {
                axis: axis_of(s, axis)?,
            },
            width: width(w)?,
            range: None,
        })
    }
}

impl ProfileSettings {
    /// `spec` (`AXIS:WIDTH`) over `range` (`LO,HI`, lengths in file units or d), as the
    /// command line and Python give them.
    pub fn parse(spec: &str, range: Option<&str>) -> Result<ProfileSettings, String> {
        let mut s: ProfileSettings = spec.parse()?;
        if let Some(r) = range {
            let parts: Vec<Option<Length>> = r.split(',').map(Length::parse_any).collect();
            let [Some(lo), Some(hi)] = parts[..] else {
                return Err(format!("profile range '{r}': expected LO,HI, e.g. 0,7d"));
            };
            s.range = Some([lo, hi]);
        }
        Ok(s)
    }
}

impl std::fmt::Display for ProfileSettings {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.kind {
            ProfileKind::Slices { axis } => write!(f, "{}:{}", AXES[axis], self.width),
            ProfileKind::Radial { axis, centre } => {
                write!(
                    f,
                    "radial:{},{},{},{}",
                    AXES[axis], centre[0], centre[1], self.width
                )
            }
        }
    }
}

/// One slice `lo ≤ x < hi` along the axis.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Slice {
    pub lo: f64,
    pub hi: f64,
    /// Sphere volume inside the slice over the slice's volume.
    pub phi: f64,
    /// Particles whose centres lie in the slice, and their number per volume.
    pub particles: usize,
    pub number_density: f64,
    /// Mean contacts and mean q6 of those particles (None when the slice has none, or q6 is
    /// not computed).
    pub z_mean: Option<f64>,
    pub q6_mean: Option<f64>,
    /// Mean local φ of their Voronoi cells (with the tessellation).
    pub local_phi_mean: Option<f64>,
}

/// A frame's profile.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Profile {
    /// `z` for slices across z, `radial z` for shells about a line along z.
    pub axis: String,
    pub width: f64,
    /// Each bin: `lo`, `hi` along the axis, or as distances from the line.
    pub slices: Vec<Slice>,
}

/// The particles a profile is taken of (file order): centres and radii, and the per-particle
/// numbers it averages per slice.
pub struct Particles<'a> {
    pub positions: &'a [[f64; 3]],
    pub radii: &'a [f64],
    pub contacts: &'a [u32],
    pub q6: Option<&'a [f64]>,
    pub local_phi: Option<&'a [f64]>,
}

/// The volume of a sphere of radius `r` below a plane `t` above its centre.
pub fn cap_below(r: f64, t: f64) -> f64 {
    let h = (r + t).clamp(0.0, 2.0 * r);
    std::f64::consts::PI * h * h * (3.0 * r - h) / 3.0
}

/// The area two discs of radii `a` and `b` share when their centres are `d` apart.
pub fn disc_overlap(a: f64, b: f64, d: f64) -> f64 {
    use std::f64::consts::PI;
    if a <= 0.0 || b <= 0.0 || d >= a + b {
        return 0.0;
    }
    if d <= (a - b).abs() {
        return PI * a.min(b).powi(2);
    }
    let ca = ((d * d + a * a - b * b) / (2.0 * d * a)).clamp(-1.0, 1.0);
    let cb = ((d * d + b * b - a * a) / (2.0 * d * b)).clamp(-1.0, 1.0);
    let k = ((-d + a + b) * (d + a - b) * (d - a + b) * (d + a + b)).max(0.0);
    a * a * ca.acos() + b * b * cb.acos() - 0.5 * k.sqrt()
}

/// The volume of a sphere of radius `r` whose centre is `s` from a line that lies within
/// `rho` of the line: the discs it is cut into across the line, each overlapped with the
/// disc of radius `rho` ([`disc_overlap`]), integrated along the line in u = r sin θ by the
/// midpoint rule over 64 points (Lamarche & Leroy 1990 give a closed form; this quadrature
/// agrees with Monte Carlo to 2e-3 of the sphere's volume, tested, and the shells of one
/// sphere add up to it exactly).
pub fn sphere_within(r: f64, s: f64, rho: f64) -> f64 {
    use std::f64::consts::PI;
    if rho <= 0.0 || s >= r + rho {
        return 0.0;
    }
    if s + r <= rho {
        return 4.0 / 3.0 * PI * r.powi(3);
    }
    const N: usize = 64;
    (0..N)
        .map(|k| {
            // Midpoint rule in θ, exact for the smooth ends of the integrand in u.
            let th = -PI / 2.0 + PI * (k as f64 + 0.5) / N as f64;
            let c = th.cos();
            disc_overlap(r * c, rho, s) * r * c * PI / N as f64
        })
        .sum()
}

/// Where each particle falls, and how much of it lies in a bin, for one kind of profile.
enum Geometry {
    /// Slices across `axis` of a box with this cross-section; `period` along a periodic axis.
    Slab {
        axis: usize,
        area: f64,
        period: Option<f64>,
    },
    /// Shells about a line along `axis` through `centre`, over the box's `length` along it.
    Shell {
        axis: usize,
        centre: [f64; 2],
        length: f64,
    },
}

fn other_axes(a: usize) -> [usize; 2] {
    match a {
        0 => [1, 2],
        1 => [0, 2],
        _ => [0, 1],
    }
}

impl Geometry {
    fn of(s: &ProfileSettings, b: &SimBox, d: f64) -> (Geometry, f64, f64) {
        match s.kind {
            ProfileKind::Slices { axis } => {
                let area = other_axes(axis)
                    .iter()
                    .map(|&k| b.hi[k] - b.lo[k])
                    .product();
                let period = b.periodic[axis].then(|| b.hi[axis] - b.lo[axis]);
                (
                    Geometry::Slab { axis, area, period },
                    b.lo[axis],
                    b.hi[axis],
                )
            }
            ProfileKind::Radial { axis, centre } => {
                let c = centre.map(|l| l.resolve(d));
                let o = other_axes(axis);
                let reach = (0..2)
                    .map(|k| (c[k] - b.lo[o[k]]).min(b.hi[o[k]] - c[k]))
                    .fold(f64::INFINITY, f64::min);
                let length = b.hi[axis] - b.lo[axis];
                (
                    Geometry::Shell {
                        axis,
                        centre: c,
                        length,
                    },
                    0.0,
                    reach.max(0.0),
                )
            }
        }
    }

    /// The particle's coordinate along the profile, for each image that counts.
    fn coordinates(&self, p: &[f64; 3]) -> Vec<(f64, bool)> {
        match *self {
            Geometry::Slab {
                axis,
                period: Some(l),
                ..
            } => {
                vec![(p[axis] - l, false), (p[axis], true), (p[axis] + l, false)]
            }
            Geometry::Slab { axis, .. } => vec![(p[axis], true)],
            Geometry::Shell { axis, centre, .. } => {
                let o = other_axes(axis);
                vec![((p[o[0]] - centre[0]).hypot(p[o[1]] - centre[1]), true)]
            }
        }
    }

    /// The part of a sphere of radius `r` at coordinate `c` in the bin [z0, z1].
    fn part(&self, r: f64, c: f64, z0: f64, z1: f64) -> f64 {
        match self {
            Geometry::Slab { .. } => cap_below(r, z1 - c) - cap_below(r, z0 - c),
            Geometry::Shell { .. } => sphere_within(r, c, z1) - sphere_within(r, c, z0),
        }
    }

    fn volume(&self, z0: f64, z1: f64) -> f64 {
        match *self {
            Geometry::Slab { area, .. } => area * (z1 - z0),
            Geometry::Shell { length, .. } => std::f64::consts::PI * (z1 * z1 - z0 * z0) * length,
        }
    }

    fn name(&self) -> String {
        match *self {
            Geometry::Slab { axis, .. } => AXES[axis].to_string(),
            Geometry::Shell { axis, .. } => format!("radial {}", AXES[axis]),
        }
    }
}

/// The profile of the analysed particles `table` in box `b` (mean diameter `d`).
pub fn profile(
    table: &Particles,
    b: &SimBox,
    d: f64,
    s: &ProfileSettings,
) -> Result<Profile, String> {
    let (geometry, box_lo, box_hi) = Geometry::of(s, b, d);
    let (lo, hi) = match s.range {
        Some([l, h]) => (l.resolve(d), h.resolve(d)),
        None => (box_lo, box_hi),
    };
    let width = s.width.resolve(d);
    if !(hi > lo) || lo < 0.0 && matches!(geometry, Geometry::Shell { .. }) {
        return Err(format!(
            "profile range {lo:e} to {hi:e} is empty or negative"
        ));
    }
    let n = ((hi - lo) / width).ceil() as usize;
    if n > 1_000_000 {
        return Err(format!("profile of {n} slices is too many"));
    }
    let edges = |k: usize| (lo + k as f64 * width, (lo + (k + 1) as f64 * width).min(hi));
    let mut solid = vec![0.0f64; n];
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (i, (p, &r)) in table.positions.iter().zip(table.radii).enumerate() {
        for (c, own) in geometry.coordinates(p) {
            let (first, last) = (
                ((c - r - lo) / width).floor(),
                ((c + r - lo) / width).floor(),
            );
            if last >= 0.0 && first < n as f64 {
                for k in first.max(0.0) as usize..=(last as usize).min(n - 1) {
                    let (z0, z1) = edges(k);
                    solid[k] += geometry.part(r, c, z0, z1);
                }
            }
            if own && c >= lo && c < hi {
                members[((c - lo) / width) as usize].push(i);
            }
        }
    }
    let mean = |idx: &[usize], f: &dyn Fn(usize) -> f64| -> Option<f64> {
        let v: Vec<f64> = idx
            .iter()
            .map(|&i| f(i))
            .filter(|x| x.is_finite())
            .collect();
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    };
    let slices = (0..n)
        .map(|k| {
            let (z0, z1) = edges(k);
            let volume = geometry.volume(z0, z1);
            let m = &members[k];
            Slice {
                lo: z0,
                hi: z1,
                phi: solid[k] / volume,
                particles: m.len(),
                number_density: m.len() as f64 / volume,
                z_mean: mean(m, &|i| table.contacts[i] as f64),
                q6_mean: table.q6.and_then(|q| mean(m, &|i| q[i])),
                local_phi_mean: table.local_phi.and_then(|l| mean(m, &|i| l[i])),
            }
        })
        .collect();
    Ok(Profile {
        axis: geometry.name(),
        width,
        slices,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The cap volume against Monte Carlo, and the whole sphere from −R to R.
    #[test]
    fn a_sphere_between_two_planes_has_the_volume_of_two_caps() {
        let r = 0.7f64;
        let whole = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        assert!((cap_below(r, r) - whole).abs() < 1e-15 && cap_below(r, -r) == 0.0);
        assert!((cap_below(r, 0.0) - whole / 2.0).abs() < 1e-15);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let (t0, t1) = (-0.3, 0.45);
        let n = 1_000_000;
        let mut inside = 0usize;
        for _ in 0..n {
            let p: [f64; 3] = [0, 1, 2].map(|_| (rng.random::<f64>() * 2.0 - 1.0) * r);
            if p.iter().map(|x| x * x).sum::<f64>() <= r * r && p[2] >= t0 && p[2] < t1 {
                inside += 1;
            }
        }
        let mc = inside as f64 / n as f64 * (2.0 * r).powi(3);
        let exact = cap_below(r, t1) - cap_below(r, t0);
        let se = (2.0 * r).powi(3) * ((inside as f64).sqrt() / n as f64);
        assert!((mc - exact).abs() < 4.0 * se, "{mc} {exact} ± {se}");
    }

    /// A sphere's part within a distance of a line, against Monte Carlo, for a sphere across
    /// the line, one tangent to the cylinder, and one cut by it; and a shell profile of a
    /// single sphere adds up to the sphere.
    #[test]
    fn a_sphere_within_a_cylinder_has_the_quadrature_volume() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let r = 0.5f64;
        let whole = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        for (s, rho) in [(0.2, 0.6), (1.0, 0.5), (0.9, 1.1), (0.0, 0.3)] {
            let n = 1_000_000;
            let mut inside = 0usize;
            for _ in 0..n {
                let p: [f64; 3] = [0, 1, 2].map(|_| (rng.random::<f64>() * 2.0 - 1.0) * r);
                let within = (p[0] + s).hypot(p[1]) <= rho;
                inside += (p.iter().map(|x| x * x).sum::<f64>() <= r * r && within) as usize;
            }
            let mc = inside as f64 / n as f64 * (2.0 * r).powi(3);
            let q = sphere_within(r, s, rho);
            assert!(
                (mc - q).abs() < 2e-3 * whole,
                "s {s} rho {rho}: {q} against {mc}"
            );
        }
        let total: f64 = (0..20)
            .map(|k| {
                sphere_within(r, 0.8, 0.1 * (k + 1) as f64) - sphere_within(r, 0.8, 0.1 * k as f64)
            })
            .sum();
        assert!((total - whole).abs() < 1e-12);
    }

    /// An FCC crystal's φ(z), in slices of any width across its periodic box, averages to its
    /// φ = π/(3√2), and each slice's spheres add up to the box's.
    #[test]
    fn a_crystal_profile_averages_to_its_packing_fraction() {
        let f = crate::synth::lattice(crate::synth::Lattice::Fcc, [3, 3, 3], [0.1, 0.2, 0.3]);
        let contacts = vec![12; f.len()];
        let table = Particles {
            positions: &f.positions,
            radii: &f.radii,
            contacts: &contacts,
            q6: None,
            local_phi: None,
        };
        let s: ProfileSettings = "z:0.37".parse().unwrap();
        let p = profile(&table, &f.simbox, f.mean_diameter(), &s).unwrap();
        let l = f.simbox.hi[2] - f.simbox.lo[2];
        let mean: f64 = p.slices.iter().map(|x| x.phi * (x.hi - x.lo)).sum::<f64>() / l;
        assert!(
            (mean - f.phi_nominal()).abs() < 1e-12,
            "{mean} {}",
            f.phi_nominal()
        );
        assert_eq!(p.slices.iter().map(|x| x.particles).sum::<usize>(), f.len());
        assert!(p
            .slices
            .iter()
            .filter(|x| x.particles > 0)
            .all(|x| x.z_mean == Some(12.0)));
    }
}
