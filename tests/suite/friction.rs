//! Friction and rotation against analytical and independent values: the sphere–sphere
//! benchmarks of Chung & Ooi (Granular Matter 13, 2011, 643–656) — elastic normal impact
//! (Hertz), damped normal impact (restitution), oblique impact (Coulomb sliding and sticking),
//! impact of spinning spheres — plus the conservation laws and the invariances of the history.

use granpack::sim::contact::{
    damping_beta, effective_modulus_pa, effective_shear_modulus_pa, Cohesion, Damping, Elastic,
    Frictionless, HistoryFriction, NoCohesion, Tangential, Viscoelastic,
};
use granpack::sim::normal::{Hertz, NormalLaw};
use granpack::sim::schedule::sphere_volume;
use granpack::sim::Scene;
use granpack::sim::{EngineOptions, IndividualSimulation, Simulation};
use rand::{Rng, SeedableRng};

/// A material of the benchmarks: Young's modulus (Pa), Poisson ratio, density (kg/m³).
#[derive(Clone, Copy, Debug)]
struct Material {
    name: &'static str,
    youngs_pa: f64,
    poisson: f64,
    density: f64,
}

/// Chung & Ooi, Table 1 (Test 1): glass and limestone spheres, R = 0.010 m.
const GLASS: Material = Material {
    name: "glass",
    youngs_pa: 4.8e10,
    poisson: 0.20,
    density: 2800.0,
};
const LIMESTONE: Material = Material {
    name: "limestone",
    youngs_pa: 2.0e10,
    poisson: 0.25,
    density: 2500.0,
};
/// Chung & Ooi, Test 7: aluminium alloy and copper spheres, R = 0.10 m, v_n = 0.2 m/s,
/// μ = 0.4, e = 0.5.
const AL_ALLOY: Material = Material {
    name: "aluminium alloy",
    youngs_pa: 7.0e10,
    poisson: 0.33,
    density: 2700.0,
};
const COPPER: Material = Material {
    name: "copper",
    youngs_pa: 1.2e11,
    poisson: 0.35,
    density: 8900.0,
};

/// Two spheres of radius `r` in a box far larger than they are, no growth.
fn pair_scene(m: Material, r: f64, dt: f64, e: f64, mu: f64) -> Scene {
    let mut s = Scene::default();
    s.particles.count = 2;
    s.particles.radius_m = r;
    s.particles.density_kg_m3 = m.density;
    s.material.youngs_modulus_pa = m.youngs_pa;
    s.material.poisson_ratio = m.poisson;
    s.material.restitution = e;
    s.contact.tangential = granpack::sim::scene::TangentialModel::History;
    s.contact.friction_coefficient = mu;
    s.growth.alpha_start = 1e-4;
    s.growth.alpha_target = 1e-4;
    s.growth.grow_steps = 1_000_000_000;
    s.growth.grow_every = 1_000_000_000;
    s.growth.timestep_s = dt;
    s.output.milestones.clear();
    s
}

/// What one impact gives: velocities and spins after, the force–time record of sphere 1
/// (normal component), the largest overlap, the time in contact and the friction work.
struct Impact {
    v: [[f64; 3]; 2],
    w: [[f64; 3]; 2],
    peak_force_n: f64,
    max_overlap_m: f64,
    contact_time_s: f64,
    friction_work_j: f64,
    kinetic_before_j: f64,
    kinetic_after_j: f64,
    /// Unit vector from sphere 1 to sphere 2 at separation.
    normal_after: [f64; 3],
}

/// Sphere 1 at −(r + gap) x̂ with velocity (v_n, v_t, 0) and spin w1 ẑ, sphere 2 mirrored at
/// +(r + gap) x̂ with (−v_n, −v_t, 0) and spin w2 ẑ; stepped until they separate.
#[allow(clippy::too_many_arguments)]
fn impact<D: Damping, T: Tangential>(
    scene: &Scene,
    damping: D,
    tangential: T,
    v_n: f64,
    v_t: f64,
    spins: [f64; 2],
) -> Impact {
    let r = scene.particles.radius_m;
    let gap = 2.0 * v_n * scene.growth.timestep_s;
    let edge = granpack::sim::GrowthSchedule::new(scene).box_edge_m;
    let c = 0.5 * edge;
    let x = vec![[c - r - gap, c, c], [c + r + gap, c, c]];
    let v = vec![[v_n, v_t, 0.0], [-v_n, -v_t, 0.0]];
    let mut sim = Simulation::individual(
        scene,
        (crate::hertz_of(scene, damping), NoCohesion, tangential),
        vec![r; 2],
        x,
        v,
        EngineOptions::default(),
    );
    sim.set_angular_velocities(vec![[0.0, 0.0, spins[0]], [0.0, 0.0, spins[1]]]);
    let m = scene.particles.density_kg_m3 * sphere_volume(r);
    let inertia = 0.4 * m * r * r;
    let energy = |v: &[[f64; 3]], w: &[[f64; 3]]| -> f64 {
        (0..2)
            .map(|i| {
                0.5 * m * (v[i][0].powi(2) + v[i][1].powi(2) + v[i][2].powi(2))
                    + 0.5 * inertia * (w[i][0].powi(2) + w[i][1].powi(2) + w[i][2].powi(2))
            })
            .sum()
    };
    let (_, _, v0, w0, _) = sim.state_by_id();
    let kinetic_before_j = energy(&v0, &w0);
    let (mut touched, mut steps_in_contact, mut peak, mut max_overlap) =
        (false, 0u64, 0.0f64, 0.0f64);
    for _ in 0..10_000_000 {
        sim.step().unwrap();
        let (ids, x, _, _, _) = sim.state_by_id();
        assert_eq!(ids, vec![1, 2]);
        let d = ((x[1][0] - x[0][0]).powi(2) + (x[1][1] - x[0][1]).powi(2)).sqrt();
        let overlap = 2.0 * r - d;
        if overlap > 0.0 {
            touched = true;
            steps_in_contact += 1;
            max_overlap = max_overlap.max(overlap);
            // Storage order is id order for two spheres (listed by all pairs, never sorted).
            let f = sim.state.forces[0];
            let n = [(x[0][0] - x[1][0]) / d, (x[0][1] - x[1][1]) / d];
            peak = peak.max(f[0] * n[0] + f[1] * n[1]);
        } else if touched {
            break;
        }
    }
    assert!(touched, "the spheres never met");
    let (_, x1, v1, w1, _) = sim.state_by_id();
    let gap_vector = [0, 1, 2].map(|c| x1[1][c] - x1[0][c]);
    let length = gap_vector.iter().map(|g| g * g).sum::<f64>().sqrt();
    Impact {
        normal_after: gap_vector.map(|g| g / length),
        v: [v1[0], v1[1]],
        w: [w1[0], w1[1]],
        peak_force_n: peak,
        max_overlap_m: max_overlap,
        contact_time_s: steps_in_contact as f64 * scene.growth.timestep_s,
        friction_work_j: sim.friction_work_j(),
        kinetic_before_j,
        kinetic_after_j: energy(&v1, &w1),
    }
}

/// Hertz closed forms for two identical spheres at relative speed v (Johnson, Contact
/// Mechanics, §11.4): δ_max = (15 m* v²/(16 E* √R*))^(2/5), F_max = (4/3)E*√R* δ_max^(3/2),
/// t_c = 2.868 (m*²/(R* E*² v))^(1/5).
fn hertz(m: Material, r: f64, v_rel: f64) -> (f64, f64, f64) {
    let y = effective_modulus_pa(m.youngs_pa, m.poisson);
    let mstar = 0.5 * m.density * sphere_volume(r);
    let rstar = 0.5 * r;
    let delta = (15.0 * mstar * v_rel * v_rel / (16.0 * y * rstar.sqrt())).powf(0.4);
    let force = 4.0 / 3.0 * y * rstar.sqrt() * delta.powf(1.5);
    let t = 2.868 * (mstar * mstar / (rstar * y * y * v_rel)).powf(0.2);
    (delta, force, t)
}

#[test]
fn elastic_normal_impact_of_two_spheres_follows_hertz() {
    // Chung & Ooi Test 1: R = 0.010 m, each sphere at 10 m/s (relative 20 m/s).
    for m in [GLASS, LIMESTONE] {
        let (r, v) = (0.010, 10.0);
        let (delta, force, t_c) = hertz(m, r, 2.0 * v);
        let dt = t_c / 2000.0;
        let scene = pair_scene(m, r, dt, 1.0, 0.3);
        let hit = impact(
            &scene,
            Elastic,
            HistoryFriction { mu: 0.3 },
            v,
            0.0,
            [0.0; 2],
        );
        let rel = |a: f64, b: f64| (a / b - 1.0).abs();
        assert!(
            rel(hit.max_overlap_m, delta) < 1e-3,
            "{}: overlap {} vs {delta}",
            m.name,
            hit.max_overlap_m
        );
        assert!(
            rel(hit.peak_force_n, force) < 2e-3,
            "{}: force {} vs {force}",
            m.name,
            hit.peak_force_n
        );
        assert!(
            rel(hit.contact_time_s, t_c) < 2e-3,
            "{}: t_c {} vs {t_c}",
            m.name,
            hit.contact_time_s
        );
        // Elastic and head-on: the speed comes back, nothing spins, friction does no work.
        assert!(
            rel(-hit.v[0][0], v) < 1e-6,
            "{}: rebound {}",
            m.name,
            hit.v[0][0]
        );
        assert_eq!(hit.w[0], [0.0; 3]);
        assert_eq!(hit.friction_work_j, 0.0);
    }
}

/// The normal impact of the model by an independent integration of the reduced equation
/// m* δ̈ = −(4/3)Y*√(R*δ)δ − γ_n δ̇ with γ_n = −2√(5/6)β√(2Y*√(R*δ) m*) (RK4, 20 000 steps
/// per contact): the rebound speed over the impact speed.
fn restitution_by_ode(m: Material, r: f64, e: f64, v_rel: f64) -> f64 {
    let y = effective_modulus_pa(m.youngs_pa, m.poisson);
    let mstar = 0.5 * m.density * sphere_volume(r);
    let rstar = 0.5 * r;
    let factor = -2.0 * (5.0f64 / 6.0).sqrt() * damping_beta(e);
    let accel = |d: f64, dd: f64| -> f64 {
        if d <= 0.0 {
            return 0.0;
        }
        let s = (rstar * d).sqrt();
        let f = 4.0 / 3.0 * y * s * d + factor * (2.0 * y * s * mstar).sqrt() * dd;
        -f / mstar
    };
    let (_, _, t_c) = hertz(m, r, v_rel);
    let h = t_c / 20_000.0;
    let (mut d, mut dd) = (0.0, v_rel);
    loop {
        (d, dd) = crate::rk4_step(d, dd, h, &accel);
        if d < 0.0 {
            return -dd / v_rel;
        }
    }
}

#[test]
fn damped_normal_impact_gives_the_restitution_it_was_given_at_any_speed() {
    // Chung & Ooi Test 3 asks for the restitution a damping model really gives. LIGGGHTS'
    // Hertz damping, γ_n = −2√(5/6)β√(S_n m*) with γ_n ∝ δ^(1/4), makes the equation scale-free,
    // so the restitution does not depend on the impact speed, and the factor √(5/6) makes it the
    // e it was given (Antypov & Elliott, EPL 94, 2011, 50004). Measured: 0.0999, 0.5000, 0.9000;
    // the independent integration of the same equation: 0.1000, 0.5000, 0.9000.
    let r = 0.010;
    for e in [0.1, 0.5, 0.9] {
        let mut measured = Vec::new();
        for v in [0.5, 5.0] {
            let (_, _, t_c) = hertz(GLASS, r, 2.0 * v);
            let scene = pair_scene(GLASS, r, t_c / 2000.0, e, 0.0);
            let hit = impact(&scene, Viscoelastic::new(e), Frictionless, v, 0.0, [0.0; 2]);
            measured.push(-hit.v[0][0] / v);
        }
        let reference = restitution_by_ode(GLASS, r, e, 10.0);
        assert!(
            (measured[0] - measured[1]).abs() < 2e-3,
            "e {e}: {measured:?}"
        );
        assert!(
            (measured[0] - reference).abs() < 3e-3,
            "e {e}: {} vs {reference}",
            measured[0]
        );
        assert!(
            (measured[0] - e).abs() < 2e-3,
            "e {e}: measured {}",
            measured[0]
        );
    }
}

/// Rigid-body Coulomb impact of two identical spheres (mirror-symmetric, see [`impact`]):
/// slip of the contact points u = 2v_t + (w1 + w2)R; a tangential impulse J on sphere 1
/// changes v_t by J/m and each spin by RJ/I = 5J/(2mR), so u by 7J/m. The contact slides
/// throughout when 7μ(1 + e)v_n ≥ |u| fails to stop it, i.e. |u| > 7μ(1 + e)v_n; then
/// J = −sign(u) μ m (1 + e) v_n.
fn sliding_result(v_n: f64, v_t: f64, w: [f64; 2], r: f64, mu: f64, e: f64) -> Option<(f64, f64)> {
    let u = 2.0 * v_t + (w[0] + w[1]) * r;
    if u.abs() <= 7.0 * mu * (1.0 + e) * v_n {
        return None;
    }
    let j_over_m = -u.signum() * mu * (1.0 + e) * v_n;
    Some((v_t + j_over_m, w[0] + 2.5 * j_over_m / r))
}

#[test]
fn oblique_impact_in_the_sliding_regime_is_coulomb_and_dissipates_only_by_sliding() {
    // Chung & Ooi Test 4/5 for two spheres: elastic in the normal direction (e = 1, so no
    // damping of any kind), μ = 0.092 (their Test 4), incidence angles from 30° to 80°.
    let (m, r, mu) = (AL_ALLOY, 0.10, 0.092);
    // v_n small enough that the spheres barely pass each other during the contact (the
    // rigid-body result assumes a fixed contact: at v_n = 0.05 m/s and 80° the sideways motion
    // already takes 2 % off the overlap and 0.8 % off the spin).
    let v_n = 0.01;
    let (_, _, t_c) = hertz(m, r, 2.0 * v_n);
    let scene = pair_scene(m, r, t_c / 2000.0, 1.0, mu);
    let mut checked = 0;
    for angle_deg in [30.0f64, 45.0, 60.0, 70.0, 80.0] {
        let v_t = v_n * angle_deg.to_radians().tan();
        let Some((v_t_after, w_after)) = sliding_result(v_n, v_t, [0.0; 2], r, mu, 1.0) else {
            continue;
        };
        checked += 1;
        let hit = impact(&scene, Elastic, HistoryFriction { mu }, v_n, v_t, [0.0; 2]);
        assert!(
            (hit.v[0][1] - v_t_after).abs() < 2e-3 * v_t,
            "{angle_deg}°: v_t {} vs {v_t_after}",
            hit.v[0][1]
        );
        // 0.2 % at 80° is still the passing geometry (0.8 % at five times the speed).
        assert!(
            (hit.w[0][2] - w_after).abs() < 4e-3 * w_after.abs(),
            "{angle_deg}°: w {} vs {w_after}",
            hit.w[0][2]
        );
        // The normal turns as the spheres pass each other: the rebound is along the last one.
        let n = hit.normal_after;
        let rebound = -(hit.v[0][0] * n[0] + hit.v[0][1] * n[1]);
        assert!(
            (rebound - v_n).abs() < 1e-3 * v_n,
            "{angle_deg}°: normal rebound {rebound}"
        );
        // Energy: what the spheres lost is what sliding dissipated.
        let lost = hit.kinetic_before_j - hit.kinetic_after_j;
        assert!(lost > 0.0);
        assert!(
            (hit.friction_work_j / lost - 1.0).abs() < 1e-2,
            "{angle_deg}°: work {} vs lost {lost}",
            hit.friction_work_j
        );
    }
    assert!(checked >= 3, "the angles must reach the sliding regime");
}

/// The oblique impact of the model by an independent reduced integration: the symmetric
/// pair in the normal–tangential plane (normal fixed, as the contact turns by < 1e-3 rad),
/// the LIGGGHTS history rule step by step at 1/20 of the engine's timestep. Returns the
/// tangential velocity and spin of sphere 1 after.
fn oblique_by_reduced_model(
    m: Material,
    r: f64,
    e: f64,
    mu: f64,
    v_n: f64,
    v_t: f64,
    w: f64,
    dt: f64,
) -> (f64, f64) {
    let y = effective_modulus_pa(m.youngs_pa, m.poisson);
    let g = effective_shear_modulus_pa(m.youngs_pa, m.poisson);
    let mass = m.density * sphere_volume(r);
    let (mstar, rstar) = (0.5 * mass, 0.5 * r);
    let inertia = 0.4 * mass * r * r;
    let factor = -2.0 * (5.0f64 / 6.0).sqrt() * damping_beta(e);
    let h = dt / 20.0;
    // Sphere 1's normal velocity vn1 (towards 2), tangential velocity vt1, spin w1; sphere 2 is
    // the mirror image (−vn1, −vt1, w2 = w1 by symmetry). δ overlap, ξ the shear of sphere 1's
    // contact (LIGGGHTS' sign: ξ accumulates v_tr of i − j with i = 1).
    let (mut vn1, mut vt1, mut w1, mut delta, mut xi) = (v_n, v_t, w, -2.0 * v_n * dt, 0.0f64);
    let mut touched = false;
    for _ in 0..100_000_000 {
        if delta > 0.0 {
            touched = true;
            let s = (rstar * delta).sqrt();
            // en points from 2 to 1 (−x̂); relative normal velocity (v1 − v2)·en = −2 vn1.
            let vn_rel = -2.0 * vn1;
            let fn_ = 4.0 / 3.0 * y * s * delta - factor * (2.0 * y * s * mstar).sqrt() * vn_rel;
            let c = r - 0.5 * delta;
            // Contact-point slip of 1 relative to 2 along ŷ: 2v_t + 2wc.
            let vtr = 2.0 * vt1 + 2.0 * w1 * c;
            let kt = 8.0 * g * s;
            let gt = factor * (kt * mstar).sqrt();
            xi += vtr * h;
            let mut ft = -kt * xi;
            if (kt * xi).abs() > mu * fn_.abs() {
                ft = -xi.signum() * mu * fn_.abs();
                xi = -ft / kt;
            } else {
                ft -= gt * vtr;
            }
            // Normal force on 1 along en = −x̂ pushes it back; torque on 1: −c (en × F_t),
            // en × ŷ = −x̂ × ŷ = −ẑ, so τ_z = c F_t.
            vn1 -= fn_ / mass * h;
            vt1 += ft / mass * h;
            w1 += c * ft / inertia * h;
        } else {
            xi = 0.0;
            if touched {
                return (vt1, w1);
            }
        }
        delta += 2.0 * vn1 * h;
    }
    panic!("the reduced impact did not end");
}

#[test]
fn oblique_impact_in_the_sticking_regime_matches_an_independent_reduced_model() {
    let (m, r, mu, e) = (AL_ALLOY, 0.10, 0.4, 0.5);
    let v_n = 0.2;
    let (_, _, t_c) = hertz(m, r, 2.0 * v_n);
    let dt = t_c / 2000.0;
    let scene = pair_scene(m, r, dt, e, mu);
    for angle_deg in [2.0f64, 5.0, 10.0, 20.0, 40.0] {
        let v_t = v_n * angle_deg.to_radians().tan();
        let hit = impact(
            &scene,
            Viscoelastic::new(e),
            HistoryFriction { mu },
            v_n,
            v_t,
            [0.0; 2],
        );
        let (vt_ref, w_ref) = oblique_by_reduced_model(m, r, e, mu, v_n, v_t, 0.0, dt);
        let scale = v_t.abs();
        assert!(
            (hit.v[0][1] - vt_ref).abs() < 1e-2 * scale,
            "{angle_deg}°: v_t {} vs {vt_ref}",
            hit.v[0][1]
        );
        assert!(
            (hit.w[0][2] * r - w_ref * r).abs() < 1e-2 * scale,
            "{angle_deg}°: w {} vs {w_ref}",
            hit.w[0][2]
        );
        // Coulomb bounds the tangential impulse by μ times the normal one.
        let jt = (hit.v[0][1] - v_t).abs();
        let jn = (hit.v[0][0] - v_n).abs();
        assert!(
            jt <= mu * jn * (1.0 + 1e-6) + 1e-12,
            "{angle_deg}°: {jt} > μ {jn}"
        );
    }
}

#[test]
fn spinning_spheres_of_chung_ooi_test_7() {
    // Test 7: two identical spheres, v_n = 0.2 m/s each, no tangential velocity, spins ±ω
    // about ẑ (here both +ω: their contact points then slip at 2ωR).
    for m in [AL_ALLOY, COPPER] {
        let (r, mu, e, v_n) = (0.10, 0.4, 0.5, 0.2);
        let (_, _, t_c) = hertz(m, r, 2.0 * v_n);
        let dt = t_c / 2000.0;
        let scene = pair_scene(m, r, dt, e, mu);
        for omega in [0.2, 1.0, 3.0, 7.0, 12.0, 22.0] {
            let hit = impact(
                &scene,
                Viscoelastic::new(e),
                HistoryFriction { mu },
                v_n,
                0.0,
                [omega, omega],
            );
            let (vt_ref, w_ref) = oblique_by_reduced_model(m, r, e, mu, v_n, 0.0, omega, dt);
            let scale = omega * r;
            assert!(
                (hit.v[0][1] - vt_ref).abs() < 1e-2 * scale,
                "{} ω {omega}: v_t {} vs {vt_ref}",
                m.name,
                hit.v[0][1]
            );
            assert!(
                (hit.w[0][2] - w_ref).abs() * r < 1e-2 * scale,
                "{} ω {omega}: w {} vs {w_ref}",
                m.name,
                hit.w[0][2]
            );
            // Mirror symmetry: sphere 2 does the opposite translation and the same spin.
            assert!((hit.v[1][1] + hit.v[0][1]).abs() < 1e-9 * scale);
            assert!((hit.w[1][2] - hit.w[0][2]).abs() < 1e-9 * omega);
        }
    }
}

/// `n` spheres (radii 0.8–1.2 mm) on a jittered cubic grid with gaps, moving towards the
/// grid's centre so that they collide for the whole run, in the middle of a large box.
fn cluster_scene(n: usize, mu: f64, e: f64) -> (Scene, Vec<f64>, Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let r = 1e-3;
    let mut scene = pair_scene(GLASS, r, 5e-8, e, mu);
    scene.particles.count = n;
    let edge = granpack::sim::GrowthSchedule::new(&scene).box_edge_m;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let side = (n as f64).cbrt().ceil() as usize;
    let centre = 0.5 * edge + 1.25 * r * (side - 1) as f64;
    let (mut x, mut v, mut radii) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..n {
        let cell = [k % side, (k / side) % side, k / (side * side)];
        let p =
            cell.map(|a| 0.5 * edge + 2.5 * r * a as f64 + (rng.random::<f64>() - 0.5) * 0.05 * r);
        v.push([0, 1, 2].map(|c| -1e3 * (p[c] - centre) + (rng.random::<f64>() - 0.5) * 0.2));
        x.push(p);
        radii.push(r * (0.8 + 0.4 * rng.random::<f64>()));
    }
    (scene, radii, x, v)
}

#[test]
fn angular_momentum_about_the_centre_of_mass_is_conserved() {
    let (scene, radii, x, v) = cluster_scene(27, 0.5, 0.7);
    let mut sim = Simulation::individual(
        &scene,
        (
            crate::hertz_of(&scene, Viscoelastic::new(0.7)),
            NoCohesion,
            HistoryFriction { mu: 0.5 },
        ),
        radii,
        x,
        v,
        EngineOptions::default(),
    );
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
    sim.set_angular_velocities(
        (0..27)
            .map(|_| [0, 1, 2].map(|_| (rng.random::<f64>() - 0.5) * 500.0))
            .collect(),
    );
    let angular_momentum =
        |sim: &IndividualSimulation<Hertz<Viscoelastic>, NoCohesion, HistoryFriction>| {
            let (_, x, v, w, r) = sim.state_by_id();
            let m: Vec<f64> = r
                .iter()
                .map(|&r| GLASS.density * sphere_volume(r))
                .collect();
            let total: f64 = m.iter().sum();
            let com = [0, 1, 2].map(|c| (0..x.len()).map(|i| m[i] * x[i][c]).sum::<f64>() / total);
            let mut l = [0.0; 3];
            let mut scale = 0.0;
            for i in 0..x.len() {
                let d = [x[i][0] - com[0], x[i][1] - com[1], x[i][2] - com[2]];
                let p = [m[i] * v[i][0], m[i] * v[i][1], m[i] * v[i][2]];
                let spin = 0.4 * m[i] * r[i] * r[i];
                let orbital = [
                    d[1] * p[2] - d[2] * p[1],
                    d[2] * p[0] - d[0] * p[2],
                    d[0] * p[1] - d[1] * p[0],
                ];
                for c in 0..3 {
                    l[c] += orbital[c] + spin * w[i][c];
                    scale += orbital[c].abs() + (spin * w[i][c]).abs();
                }
            }
            (l, scale)
        };
    let (l0, scale) = angular_momentum(&sim);
    let mut slid = 0;
    for _ in 0..20_000 {
        sim.step().unwrap();
        slid += sim.diagnostics().sliding_contacts.unwrap();
    }
    let (l1, _) = angular_momentum(&sim);
    assert!(slid > 0, "the test must exercise sliding");
    assert!(sim.friction_work_j() > 0.0);
    // Round-off alone moves L by ~1e-11 of Σ|terms| over these 20 000 steps (the frictionless
    // kernel, central forces only, drifts 1.2e-11 on the same cluster); a wrong torque sign or
    // lever arm changes it by order 1.
    for c in 0..3 {
        assert!(
            (l1[c] - l0[c]).abs() < 1e-10 * scale,
            "L_{c}: {} → {} (scale {scale})",
            l0[c],
            l1[c]
        );
    }
}

/// A growing scene of `n` identical spheres with friction μ (0 allowed).
fn growth_scene(n: usize, mu: f64, skin: f64) -> Scene {
    let mut s = Scene::default();
    s.particles.count = n;
    s.particles.initial_speed_m_s = 0.05;
    s.contact.tangential = granpack::sim::scene::TangentialModel::History;
    s.contact.friction_coefficient = mu;
    s.growth.grow_steps = 6000;
    s.growth.grow_every = 20;
    s.growth.alpha_start = 0.05;
    s.growth.alpha_target = 0.62;
    s.neighbours.skin_diameters = skin;
    s.output.milestones.clear();
    s
}

fn run_to_end<N: NormalLaw, C: Cohesion, T: Tangential>(sim: &mut IndividualSimulation<N, C, T>) {
    while !sim.finished() {
        sim.step().unwrap();
    }
}

fn initial(scene: &Scene) -> (Vec<f64>, Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let radii = scene.particles.initial_radii(scene.seed).unwrap();
    let s = granpack::sim::GrowthSchedule::with_radii(scene, &radii);
    let (x, v) = granpack::sim::placement::random_state(scene, &s, &radii).unwrap();
    (radii, x, v)
}

#[test]
fn zero_friction_gives_the_frictionless_trajectory_bit_for_bit() {
    let scene = growth_scene(300, 0.0, 0.1);
    let (r, x, v) = initial(&scene);
    let e = Viscoelastic::new(scene.material.restitution);
    let mut with = Simulation::individual(
        &scene,
        (
            crate::hertz_of(&scene, e),
            NoCohesion,
            HistoryFriction { mu: 0.0 },
        ),
        r.clone(),
        x.clone(),
        v.clone(),
        EngineOptions::default(),
    );
    let mut without = Simulation::individual(
        &scene,
        (crate::hertz_of(&scene, e), NoCohesion, Frictionless),
        r,
        x,
        v,
        EngineOptions::default(),
    );
    run_to_end(&mut with);
    run_to_end(&mut without);
    let (a, b) = (with.state_by_id(), without.state_by_id());
    assert!(
        with.diagnostics().contacts > 300,
        "the run must reach dense contact"
    );
    assert_eq!(a.1, b.1, "positions");
    assert_eq!(a.2, b.2, "velocities");
    assert!(
        a.3.iter().all(|w| w.iter().all(|c| *c == 0.0)),
        "no spin without friction"
    );
    // The *scene* spelled with μ = 0 runs as the frictionless one: the reference kernel for
    // equal spheres, the same trajectory to the bit.
    let mut spelled = growth_scene(300, 0.0, 0.1);
    let mut plain = spelled.clone();
    plain.contact.tangential = granpack::sim::scene::TangentialModel::None;
    spelled.contact.tangential = granpack::sim::scene::TangentialModel::History;
    let run = |s: &Scene| {
        let mut sim = granpack::sim::build(s, granpack::sim::EngineOptions::default()).unwrap();
        while sim.step_index() < sim.total_steps() {
            sim.step().unwrap();
        }
        (sim.kernel(), sim.state_by_id())
    };
    let (a, b) = (run(&spelled), run(&plain));
    assert_eq!(a.0, b.0, "the kernel");
    assert_eq!(a.1, b.1, "ids, positions and velocities");
}

#[test]
fn tangential_history_survives_list_rebuilds_whatever_the_skin() {
    // From one dense packing (grown without friction to φ 0.62), 600 steps with μ = 0.5 and a
    // tiny skin — the list is rebuilt, and the particles re-sorted, every few steps — or a
    // large one (rebuilt rarely). Growth runs are chaotic (two skins sum the forces in
    // different orders, and the round-off grows to 4 % of the box over a growth run even
    // without friction), so the comparison is over a short window, where round-off stays
    // small but the history must carry the friction: the same window without friction ends
    // visibly elsewhere.
    let grown = {
        let scene = growth_scene(300, 0.0, 0.1);
        let (r, x, v) = initial(&scene);
        let e = Viscoelastic::new(scene.material.restitution);
        let mut sim = Simulation::individual(
            &scene,
            (crate::hertz_of(&scene, e), NoCohesion, Frictionless),
            r,
            x,
            v,
            EngineOptions::default(),
        );
        run_to_end(&mut sim);
        (
            sim.state_by_id(),
            sim.schedule.radius_target_m,
            sim.schedule.box_edge_m,
        )
    };
    let ((_, x, v, _, _), radius, edge) = grown;
    let run = |skin: f64, mu: f64| {
        let mut scene = growth_scene(300, mu, skin);
        scene.particles.radius_m = radius;
        scene.growth.alpha_start = scene.growth.alpha_target;
        scene.growth.grow_steps = 1_000_000_000;
        scene.growth.grow_every = 1_000_000_000;
        scene.growth.relax_steps = 0;
        let e = Viscoelastic::new(scene.material.restitution);
        let mut sim = Simulation::individual(
            &scene,
            (
                crate::hertz_of(&scene, e),
                NoCohesion,
                HistoryFriction { mu },
            ),
            vec![radius; 300],
            x.clone(),
            v.clone(),
            EngineOptions::default(),
        );
        assert!((sim.schedule.box_edge_m / edge - 1.0).abs() < 1e-12);
        let mut sliding = 0;
        for _ in 0..600 {
            sim.step().unwrap();
            sliding += sim.diagnostics().sliding_contacts.unwrap();
        }
        (sim.state_by_id(), sim.counters.list_builds, sliding)
    };
    let largest_difference = |a: &[[f64; 3]], b: &[[f64; 3]]| {
        a.iter()
            .zip(b)
            .flat_map(|(p, q)| {
                (0..3).map(move |c| (p[c] - q[c]).abs().min(edge - (p[c] - q[c]).abs()))
            })
            .fold(0.0f64, f64::max)
    };
    let (a, builds_a, sliding) = run(0.002, 0.5);
    let (b, builds_b, _) = run(0.5, 0.5);
    let (c, _, _) = run(0.5, 0.0);
    assert!(builds_a > 10 * builds_b, "{builds_a} vs {builds_b} builds");
    assert!(sliding > 0, "friction must act in the window");
    let skins = largest_difference(&a.1, &b.1);
    let friction = largest_difference(&a.1, &c.1);
    assert!(
        skins < 1e-6 * friction,
        "two skins differ by {skins:e}, friction moves {friction:e} (box {edge:e})"
    );
    let spin =
        a.3.iter()
            .zip(&b.3)
            .map(|(p, q)| (p[2] - q[2]).abs())
            .fold(0.0f64, f64::max);
    let spin_scale = a.3.iter().map(|p| p[2].abs()).fold(0.0f64, f64::max);
    assert!(
        spin_scale > 0.0 && spin < 1e-6 * spin_scale,
        "spins differ by {spin:e} of {spin_scale:e}"
    );
}

/// The `Individual` kernel's two half-box segments run on two threads when there are two
/// (through rayon, or the run's helper thread, which splits the kick too): a frictional,
/// polydisperse growth gives the same trajectory, histories and spins to the bit on one thread
/// and on two (enough pairs to split: 3000 spheres grown to φ 0.55).
#[test]
fn frictional_growth_gives_the_same_bits_on_one_thread_and_two() {
    let mut scene = growth_scene(3000, 0.5, 0.1);
    scene.particles.radius_distribution = granpack::sim::sizes::RadiusDistribution::Lognormal {
        median_m: 2e-6,
        sigma: 0.3,
        min_m: Some(1.2e-6),
        max_m: None,
    };
    scene.growth.grow_steps = 3000;
    scene.growth.alpha_target = 0.55;
    let run = |threads: usize, helper: bool| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut sim =
                granpack::sim::build(&scene, granpack::sim::EngineOptions::default()).unwrap();
            // With the helper awake the kick splits too (3000 spheres ≥ its 2048).
            granpack::team::with_helper(helper, || {
                while sim.step_index() < sim.total_steps() {
                    sim.step().unwrap();
                }
            });
            let d = sim.diagnostics();
            (
                sim.state_by_id(),
                sim.angular_velocities_by_id(),
                d.contacts,
                d.friction_work_j.unwrap(),
            )
        })
    };
    let (one, two, helped) = (run(1, false), run(2, false), run(2, true));
    // More contacts than the split's threshold of listed pairs (4096): the halves ran apart.
    assert!(one.2 > 4096, "dense enough to split: {} contacts", one.2);
    for (other, how) in [(&two, "rayon"), (&helped, "the run's helper")] {
        assert_eq!(one.0, other.0, "ids, positions, velocities ({how})");
        assert_eq!(one.1, other.1, "spins ({how})");
        assert_eq!(one.3.to_bits(), other.3.to_bits(), "friction work ({how})");
    }
}
