//! What a pour scene implies before it runs, for the front ends, the study and the decks:
//! the region that will hold its bed, the deepest bed its spheres can make, and its settling
//! threshold. Apart from `pour` (the sections' types, which the scene imports), since these
//! read the whole scene.

use super::pour::{AxisBoundary, WallSpec};
use super::scene::Scene;
use super::schedule::spheres_volume_m3;

/// The region (in `granpack analyse --region` syntax) that holds a pour's settled bed: the
/// container's cylinder when it has one about the gravity axis, intersected with `bed:AXIS`,
/// the filled part from the floor to the free surface less 2 d. `None` when gravity does not
/// point toward the lower face of one axis (a bed then has no floor the region knows).
pub fn bed_region(scene: &Scene) -> Option<String> {
    let g = scene.gravity.as_ref()?.direction;
    let b = scene.container.as_ref()?;
    let axis = (0..3).max_by(|&p, &q| g[p].abs().total_cmp(&g[q].abs()))?;
    if !(g[axis] < 0.0) || b.boundary[axis] == AxisBoundary::Periodic {
        return None;
    }
    let name = ["x", "y", "z"][axis];
    let tube = scene.walls.iter().find_map(|w| match w {
        WallSpec::Cylinder {
            axis: a,
            centre_m,
            radius_m,
        } if a.index() == axis => Some(format!(
            "cylinder:{name},{},{},{radius_m},{},{}&",
            centre_m[0], centre_m[1], b.lo_m[axis], b.hi_m[axis]
        )),
        _ => None,
    });
    Some(format!("{}bed:{name}", tube.unwrap_or_default()))
}

/// The deepest bed `scene`'s spheres can make along the gravity axis (of [`bed_region`]), m:
/// their volume at random close packing (φ 0.64, the densest random packing of equal spheres)
/// over the container's cross-section (its cylinder's disc, or the box's face). A bed region
/// needs a bed deeper than its margin plus its thinnest slab; this says before the run whether
/// it can be.
pub fn deepest_bed_m(scene: &Scene, axis: usize) -> Option<f64> {
    let b = scene.container.as_ref()?;
    let radii = scene.particles.initial_radii(scene.seed).ok()?;
    let volume = spheres_volume_m3(&radii);
    let face: f64 = (0..3)
        .filter(|&a| a != axis)
        .map(|a| b.hi_m[a] - b.lo_m[a])
        .product();
    let area = scene
        .walls
        .iter()
        .find_map(|w| match w {
            WallSpec::Cylinder {
                axis: a, radius_m, ..
            } if a.index() == axis => Some(std::f64::consts::PI * radius_m * radius_m),
            _ => None,
        })
        .unwrap_or(face);
    Some(volume / (0.64 * area))
}

/// The settling threshold of `scene` for spheres of `radii` (m): kinetic_energy_over_mgd
/// · m̄ g d̄ (mean mass and diameter, [`super::pour::Settle`]), J per sphere.
pub fn quiet_energy_j(scene: &Scene, radii: &[f64]) -> f64 {
    let n = radii.len() as f64;
    let mean_diameter = 2.0 * radii.iter().sum::<f64>() / n;
    let mean_mass = scene.particles.density_kg_m3 * spheres_volume_m3(radii) / n;
    let g = scene.gravity.clone().unwrap_or_default().g_m_s2;
    scene.settle_or_default().kinetic_energy_over_mgd * mean_mass * g * mean_diameter
}
