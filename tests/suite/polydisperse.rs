//! Polydisperse growth against brute force and the exact schedule: pair forces with each
//! pair's own R* and m*, the volume fraction of every milestone, sizes that follow their
//! particles through the spatial re-sorting, and the reference kernel kept for identical
//! frictionless spheres.

use granpack::sim::contact::{
    damping_beta, effective_modulus_pa, sjkr_area_m2, Cohesion, Frictionless, NoCohesion, Sjkr,
    Viscoelastic,
};
use granpack::sim::schedule::sphere_volume;
use granpack::sim::sizes::RadiusDistribution;
use granpack::sim::{self, GrowthSchedule, Milestone, Observer, Scene, Stepper};
use granpack::sim::{EngineOptions, Simulation};
use rand::{Rng, SeedableRng};

fn lognormal() -> RadiusDistribution {
    RadiusDistribution::Lognormal {
        median_m: 2e-6,
        sigma: 0.3,
        min_m: Some(1.2e-6),
        max_m: None,
    }
}

fn bidisperse() -> RadiusDistribution {
    RadiusDistribution::Discrete {
        radii_m: vec![1e-6, 3e-6],
        fractions: vec![0.5, 0.5],
    }
}

/// A 20-fold radius growth (φ 0.7/8000 → 0.7) of `n` spheres of the given sizes.
fn scene(n: usize, sizes: RadiusDistribution) -> Scene {
    let mut s = Scene::default();
    s.particles.count = n;
    s.particles.radius_distribution = sizes;
    s.particles.initial_speed_m_s = 0.05;
    s.growth.alpha_target = 0.7;
    s.growth.alpha_start = 0.7 / 8000.0;
    s.growth.grow_steps = 20_000;
    s.growth.grow_every = 20;
    s.output.milestones = vec![0.1, 0.3, 0.5, 0.6, 0.65, 0.7];
    assert!(s.problems().is_empty(), "{:?}", s.problems());
    s
}

fn initial(scene: &Scene) -> (Vec<f64>, Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let radii = scene.particles.initial_radii(scene.seed).unwrap();
    let s = GrowthSchedule::with_radii(scene, &radii);
    let (x, v) = sim::placement::random_state(scene, &s, &radii).unwrap();
    (radii, x, v)
}

/// Σ over all pairs (minimum image) of the Hertz force with damping and cohesion, written
/// out from the formulas of docs/physics.md: R* = r_i r_j/(r_i + r_j), m* = m_i m_j/(m_i + m_j),
/// F = (4/3)Y*√(R*δ)δ + 2√(5/6)β√(2Y*√(R*δ)m*)·v_n − k·A(r_i, r_j, d).
fn brute_force<C: Cohesion>(
    scene: &Scene,
    edge: f64,
    x: &[[f64; 3]],
    v: &[[f64; 3]],
    r: &[f64],
    m: &[f64],
    cohesion_k: Option<f64>,
) -> Vec<[f64; 3]> {
    let y = effective_modulus_pa(
        scene.material.youngs_modulus_pa,
        scene.material.poisson_ratio,
    );
    let beta = damping_beta(scene.material.restitution);
    let mut f = vec![[0.0; 3]; x.len()];
    for i in 0..x.len() {
        for j in i + 1..x.len() {
            let mut dx = [0.0; 3];
            for c in 0..3 {
                dx[c] = x[i][c] - x[j][c];
                dx[c] -= edge * (dx[c] / edge).round();
            }
            let d = (dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2]).sqrt();
            let delta = r[i] + r[j] - d;
            if delta <= 0.0 {
                continue;
            }
            let n = dx.map(|a| a / d);
            let rs = r[i] * r[j] / (r[i] + r[j]);
            let ms = m[i] * m[j] / (m[i] + m[j]);
            let vn: f64 = (0..3).map(|c| (v[i][c] - v[j][c]) * n[c]).sum();
            let sn = 2.0 * y * (rs * delta).sqrt();
            let mut mag = 4.0 / 3.0 * y * (rs * delta).sqrt() * delta
                + 2.0 * (5.0f64 / 6.0).sqrt() * beta * (sn * ms).sqrt() * vn;
            if let Some(k) = cohesion_k {
                mag -= k * sjkr_area_m2(r[i], r[j], d);
            }
            for c in 0..3 {
                f[i][c] += mag * n[c];
                f[j][c] -= mag * n[c];
            }
        }
    }
    f
}

fn check_forces_against_brute_force<C: Cohesion>(
    sizes: RadiusDistribution,
    cohesion: C,
    k: Option<f64>,
) {
    let mut scene = scene(300, sizes);
    if k.is_some() {
        scene.contact.model = granpack::sim::ContactModel::HertzSjkr;
    }
    let (r, x, v) = initial(&scene);
    let e = Viscoelastic::new(scene.material.restitution);
    let mut sim = Simulation::individual(
        &scene,
        (crate::hertz_of(&scene, e), cohesion, Frictionless),
        r,
        x,
        v,
        EngineOptions::default(),
    );
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
    let mut checks: Vec<u64> = (0..6).map(|_| rng.random_range(1..20_000)).collect();
    checks.extend([19_000, 20_000]);
    checks.sort();
    let mut touching_checks = 0;
    for target in checks {
        while sim.step < target {
            sim.step().unwrap();
        }
        let edge = sim.schedule.box_edge_m;
        let (vel, _) = sim.velocities_seen_by_forces();
        let expect = brute_force::<C>(
            &scene,
            edge,
            &sim.state.positions,
            vel,
            sim.radii(),
            sim.masses(),
            k,
        );
        let scale = expect.iter().flatten().fold(0.0f64, |a, &b| a.max(b.abs()));
        if scale > 0.0 {
            touching_checks += 1;
        }
        for (i, (got, want)) in sim.state.forces.iter().zip(&expect).enumerate() {
            for c in 0..3 {
                assert!(
                    (got[c] - want[c]).abs() <= 1e-9 * scale,
                    "step {target} particle {i}: {got:?} vs {want:?} (scale {scale:e})"
                );
            }
        }
    }
    assert!(touching_checks >= 3, "the checks must see contacts");
}

#[test]
fn forces_equal_brute_force_during_a_lognormal_growth() {
    check_forces_against_brute_force(lognormal(), NoCohesion, None);
}

#[test]
fn forces_equal_brute_force_during_a_bidisperse_growth() {
    check_forces_against_brute_force(bidisperse(), NoCohesion, None);
}

#[test]
fn cohesive_forces_between_unequal_spheres_equal_brute_force() {
    check_forces_against_brute_force(bidisperse(), Sjkr { k_j_m3: 3e5 }, Some(3e5));
}

/// Records Σ(4/3)πr³/L³ and the sizes (by id) at each milestone.
#[derive(Default)]
struct Volumes {
    seen: Vec<(f64, f64, Vec<f64>)>,
}

impl Observer for Volumes {
    fn milestone(
        &mut self,
        m: &Milestone,
        sim: &dyn Stepper,
        _: &sim::Diagnostics,
    ) -> anyhow::Result<()> {
        let radii = sim.radii_by_id();
        let volume: f64 = radii.iter().map(|&r| sphere_volume(r)).sum();
        self.seen
            .push((m.phi, volume / sim.schedule().box_edge_m.powi(3), radii));
        Ok(())
    }
}

#[test]
fn every_milestone_has_the_scheduled_volume_fraction_and_sizes_keep_their_particles() {
    for sizes in [lognormal(), bidisperse()] {
        let scene = scene(1000, sizes);
        let initial_radii = scene.particles.initial_radii(scene.seed).unwrap();
        let mut sim = sim::build(&scene, scene.engine.options()).unwrap();
        assert!(sim.kernel().ends_with("/polydisperse"), "{}", sim.kernel());
        let mut obs = Volumes::default();
        let report = sim::run(sim.as_mut(), &mut obs).unwrap();
        assert!(report.blow_up.is_none(), "{:?}", report.blow_up);
        assert_eq!(obs.seen.len(), 6);
        for (scheduled, measured, radii) in &obs.seen {
            assert!(
                (measured / scheduled - 1.0).abs() < 1e-12,
                "{measured} vs {scheduled}"
            );
            // Every particle grew by the same factor from its own initial radius, through all
            // the spatial re-sorts.
            let scale = radii[0] / initial_radii[0];
            for (r, b) in radii.iter().zip(&initial_radii) {
                assert!((r / b / scale - 1.0).abs() < 1e-13);
            }
        }
        let last = &obs.seen[5];
        assert!(
            (last.2[0] / initial_radii[0] - 20.0).abs() < 1e-9,
            "20-fold growth"
        );
    }
}

#[test]
fn placement_keeps_unequal_spheres_apart() {
    let mut scene = scene(600, bidisperse());
    scene.growth.alpha_start = 0.2;
    let (r, x, _) = initial(&scene);
    let edge = GrowthSchedule::with_radii(&scene, &r).box_edge_m;
    for i in 0..x.len() {
        for j in 0..i {
            let mut s2 = 0.0;
            for c in 0..3 {
                let d = (x[i][c] - x[j][c]).abs();
                s2 += d.min(edge - d).powi(2);
            }
            assert!(s2.sqrt() > r[i] + r[j], "{i} {j}");
        }
    }
}

#[test]
fn identical_frictionless_spheres_keep_the_reference_kernel() {
    let reference = Scene::default();
    assert!(sim::uses_reference_kernel(&reference));
    let built = sim::build(&reference, reference.engine.options()).unwrap();
    assert_eq!(built.kernel(), "hertz/damped/none");
    let mut frictional = Scene::default();
    frictional.contact.tangential = granpack::sim::scene::TangentialModel::History;
    assert!(!sim::uses_reference_kernel(&frictional));
    let built = sim::build(&frictional, frictional.engine.options()).unwrap();
    assert_eq!(built.kernel(), "hertz/damped/none/history/monodisperse");
}
