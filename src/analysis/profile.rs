//! Profiles across a bed: the packing in slices along an axis (φ(z) above a floor).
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

/// `AXIS:WIDTH`, e.g. `z:0.25d`, over the box or over `range` along the axis.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ProfileSettings {
    pub axis: usize,
    pub width: Length,
    /// The part of the axis profiled (file units or d); None: the box along it.
    pub range: Option<[Length; 2]>,
}

impl std::str::FromStr for ProfileSettings {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (axis, width) = s
            .split_once(':')
            .ok_or_else(|| format!("profile '{s}': expected AXIS:WIDTH, e.g. z:0.25d"))?;
        let axis = ["x", "y", "z"]
            .iter()
            .position(|a| *a == axis.trim())
            .ok_or_else(|| format!("profile '{s}': the axis is x, y or z"))?;
        let width: Length = width.parse().map_err(|e| format!("profile '{s}': {e}"))?;
        Ok(ProfileSettings {
            axis,
            width,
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
        write!(f, "{}:{}", ["x", "y", "z"][self.axis], self.width)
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
    pub axis: String,
    pub width: f64,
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

/// The profile of the analysed particles `table` in box `b` (mean diameter `d`).
pub fn profile(
    table: &Particles,
    b: &SimBox,
    d: f64,
    s: &ProfileSettings,
) -> Result<Profile, String> {
    let a = s.axis;
    let (lo, hi) = match s.range {
        Some([l, h]) => (l.resolve(d), h.resolve(d)),
        None => (b.lo[a], b.hi[a]),
    };
    let width = s.width.resolve(d);
    if !(hi > lo) {
        return Err(format!("profile range {lo:e} to {hi:e} is empty"));
    }
    let n = ((hi - lo) / width).ceil() as usize;
    if n > 1_000_000 {
        return Err(format!("profile of {n} slices is too many"));
    }
    let area: f64 = (0..3)
        .filter(|&k| k != a)
        .map(|k| b.hi[k] - b.lo[k])
        .product();
    let period = b.periodic[a].then(|| b.hi[a] - b.lo[a]);
    let mut solid = vec![0.0f64; n];
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (i, (p, &r)) in table.positions.iter().zip(table.radii).enumerate() {
        let shifts: &[f64] = match period {
            Some(l) => &[-l, 0.0, l],
            None => &[0.0],
        };
        for &shift in shifts {
            let c = p[a] + shift;
            let (first, last) = (
                ((c - r - lo) / width).floor(),
                ((c + r - lo) / width).floor(),
            );
            if last >= 0.0 && first < n as f64 {
                for k in first.max(0.0) as usize..=(last as usize).min(n - 1) {
                    let (z0, z1) = (lo + k as f64 * width, (lo + (k + 1) as f64 * width).min(hi));
                    solid[k] += cap_below(r, z1 - c) - cap_below(r, z0 - c);
                }
            }
            if shift == 0.0 && c >= lo && c < hi {
                members[((c - lo) / width) as usize].push(i);
            }
        }
    }
    let (q6, local) = (table.q6, table.local_phi);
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
            let (z0, z1) = (lo + k as f64 * width, (lo + (k + 1) as f64 * width).min(hi));
            let volume = area * (z1 - z0);
            let m = &members[k];
            Slice {
                lo: z0,
                hi: z1,
                phi: solid[k] / volume,
                particles: m.len(),
                number_density: m.len() as f64 / volume,
                z_mean: mean(m, &|i| table.contacts[i] as f64),
                q6_mean: q6.and_then(|q| mean(m, &|i| q[i])),
                local_phi_mean: local.and_then(|l| mean(m, &|i| l[i])),
            }
        })
        .collect();
    Ok(Profile {
        axis: ["x", "y", "z"][a].to_string(),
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
