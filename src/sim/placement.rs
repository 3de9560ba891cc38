//! The initial state: random, non-overlapping centres (random sequential addition, minimum
//! image across the periodic faces) and speeds in random directions, all from the seed.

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
    let d = 2.0 * schedule.radius_start_m;
    // Grid of cells at least one diameter wide, at most ~2 per sphere.
    let nc = ((edge / d).floor() as usize)
        .min((2.0 * n as f64).cbrt().ceil() as usize)
        .max(1);
    let mut cells: Vec<Vec<u32>> = vec![Vec::new(); nc * nc * nc];
    let cell_of =
        |p: &[f64; 3]| -> [usize; 3] { p.map(|x| ((x / edge * nc as f64) as usize).min(nc - 1)) };
    let mut positions: Vec<[f64; 3]> = Vec::with_capacity(n);
    // r_i + r_j = 2r exactly for equal radii: identical spheres get the test they always had.
    let overlaps = |p: &[f64; 3], q: &[f64; 3], contact: f64| {
        let mut s = 0.0;
        for a in 0..3 {
            let mut dx = (p[a] - q[a]).abs();
            if dx > 0.5 * edge {
                dx = edge - dx;
            }
            s += dx * dx;
        }
        s <= contact * contact
    };
    let mut attempts = 0usize;
    while positions.len() < n {
        attempts += 1;
        if attempts > ATTEMPTS_PER_SPHERE * n {
            return Err(format!(
                "could not place {n} non-overlapping spheres at alpha_start = {} ({} placed): lower growth.alpha_start",
                scene.growth.alpha_start,
                positions.len()
            ));
        }
        let p = [
            rng.random::<f64>() * edge,
            rng.random::<f64>() * edge,
            rng.random::<f64>() * edge,
        ];
        let c = cell_of(&p);
        let ri = radii[positions.len()];
        let clash = if nc < 3 {
            positions
                .iter()
                .zip(radii)
                .any(|(q, &rj)| overlaps(&p, q, ri + rj))
        } else {
            let mut clash = false;
            'outer: for ox in [nc - 1, 0, 1] {
                for oy in [nc - 1, 0, 1] {
                    for oz in [nc - 1, 0, 1] {
                        let cell =
                            (((c[0] + ox) % nc) * nc + (c[1] + oy) % nc) * nc + (c[2] + oz) % nc;
                        if cells[cell]
                            .iter()
                            .any(|&j| overlaps(&p, &positions[j as usize], ri + radii[j as usize]))
                        {
                            clash = true;
                            break 'outer;
                        }
                    }
                }
            }
            clash
        };
        if !clash {
            cells[(c[0] * nc + c[1]) * nc + c[2]].push(positions.len() as u32);
            positions.push(p);
        }
    }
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
