//! The initial state: random, non-overlapping centres (random sequential addition, minimum
//! image across the periodic faces) and speeds in random directions, all from the seed.

use super::clearance::ClearanceGrid;
use super::scene::Scene;
use super::schedule::GrowthSchedule;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Attempts per sphere before giving up (RSA at φ ≤ 0.3 needs a handful).
const ATTEMPTS_PER_SPHERE: usize = 10_000;

/// Centres and velocities for spheres of the given initial radii (id order, m); the largest
/// sets the search grid.
pub fn random_state(
    scene: &Scene,
    schedule: &GrowthSchedule,
    radii: &[f64],
) -> Result<(Vec<[f64; 3]>, Vec<[f64; 3]>), String> {
    let mut rng = ChaCha8Rng::seed_from_u64(scene.seed);
    let n = scene.particles.count;
    assert_eq!(radii.len(), n);
    let edge = schedule.box_edge_m;
    let mut grid = ClearanceGrid::new(edge, 2.0 * schedule.radius_start_m, n);
    let mut attempts = 0usize;
    while grid.placed() < n {
        attempts += 1;
        if attempts > ATTEMPTS_PER_SPHERE * n {
            return Err(format!(
                "could not place {n} non-overlapping spheres at alpha_start = {} ({} placed): lower growth.alpha_start",
                scene.growth.alpha_start,
                grid.placed()
            ));
        }
        let p = [
            rng.random::<f64>() * edge,
            rng.random::<f64>() * edge,
            rng.random::<f64>() * edge,
        ];
        let ri = radii[grid.placed()];
        if !grid.clashes(&p, ri) {
            grid.add(p, ri);
        }
    }
    let positions = grid.into_points();
    let speed = scene.particles.initial_speed_m_s;
    let velocities = (0..n)
        .map(|_| {
            if speed == 0.0 {
                return [0.0; 3];
            }
            // Uniform on the sphere: z uniform in [−1, 1], azimuth uniform.
            let z = 2.0 * rng.random::<f64>() - 1.0;
            let azimuth = std::f64::consts::TAU * rng.random::<f64>();
            let s = (1.0 - z * z).max(0.0).sqrt();
            [
                speed * s * azimuth.cos(),
                speed * s * azimuth.sin(),
                speed * z,
            ]
        })
        .collect();
    Ok((positions, velocities))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn placement_is_non_overlapping_seeded_and_in_the_box() {
        let mut scene = Scene::default();
        scene.particles.count = 400;
        scene.growth.alpha_start = 0.2;
        scene.particles.initial_speed_m_s = 0.3;
        let s = GrowthSchedule::new(&scene);
        let radii = vec![scene.particles.radius_m; 400];
        let (x, v) = random_state(&scene, &s, &radii).unwrap();
        let (x2, _) = random_state(&scene, &s, &radii).unwrap();
        assert_eq!(x, x2);
        let edge = s.box_edge_m;
        let d = 2.0 * s.radius_start_m;
        for i in 0..x.len() {
            assert!(x[i].iter().all(|&c| (0.0..edge).contains(&c)));
            let speed = (v[i][0].powi(2) + v[i][1].powi(2) + v[i][2].powi(2)).sqrt();
            assert!((speed - 0.3).abs() < 1e-12);
            for j in 0..i {
                let mut s2 = 0.0;
                for a in 0..3 {
                    let dx = (x[i][a] - x[j][a]).abs();
                    s2 += dx.min(edge - dx).powi(2);
                }
                assert!(s2 > d * d, "{i} {j}");
            }
        }
        scene.seed = 2;
        assert_ne!(random_state(&scene, &s, &radii).unwrap().0, x);
    }
}
