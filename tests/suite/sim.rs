//! The simulator against exact and independent values: collisions, cohesion equilibria,
//! conservation, the broad phase against brute force, kernels against each other, extremes.

use granpack::sim::contact::{
    damping_beta, effective_modulus_pa, hertz_time_s, sjkr_area_m2, Cohesion, ContactLaw, Damping,
    Elastic, NoCohesion, Sjkr, Sjkr2, Viscoelastic,
};
use granpack::sim::placement::random_state;
use granpack::sim::schedule::sphere_volume;
use granpack::sim::{
    build, build_from_state, EngineOptions, GrowthSchedule, IdenticalSimulation, Scene, Simulation,
};
use rand::{Rng, SeedableRng};
use std::f64::consts::PI;

const Y: f64 = 5e6;
const NU: f64 = 0.45;
const RHO: f64 = 2500.0;

fn serial() -> EngineOptions {
    EngineOptions {
        parallel_min_particles: Some(usize::MAX),
        parallel_min_pairs: 0,
    }
}

/// A growth scene of `count` spheres starting at `speed_m_s` in random directions.
fn growth_scene(count: usize, speed_m_s: f64, steps: u64, every: u64, target: f64) -> Scene {
    let mut s = Scene::default();
    s.particles.count = count;
    s.particles.initial_speed_m_s = speed_m_s;
    s.growth.grow_steps = steps;
    s.growth.grow_every = every;
    s.growth.alpha_target = target;
    s
}

/// The scene's seeded random placement and velocities.
fn initial_state(scene: &Scene) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    random_state(
        scene,
        &GrowthSchedule::new(scene),
        &vec![scene.particles.radius_m; scene.particles.count],
    )
    .unwrap()
}

/// A two-sphere scene without growth in a box large enough that nothing else matters.
fn pair_scene(radius: f64, dt: f64, steps: u64, e: f64) -> Scene {
    let mut s = Scene::default();
    s.particles.count = 2;
    s.particles.radius_m = radius;
    s.material.restitution = e;
    s.growth.alpha_start = 1e-3;
    s.growth.alpha_target = 1e-3;
    s.growth.grow_steps = steps;
    s.growth.grow_every = steps;
    s.growth.timestep_s = dt;
    s.output.milestones.clear();
    s
}

fn mass(radius: f64) -> f64 {
    RHO * sphere_volume(radius)
}

/// Hertz duration of a head-on impact of two spheres each moving at v0.
fn contact_time(radius: f64, v0: f64) -> f64 {
    hertz_time_s(
        mass(radius) / 2.0,
        radius / 2.0,
        effective_modulus_pa(Y, NU),
        2.0 * v0,
    )
}

/// Head-on collision at closing speed 2·v0 (each sphere at v0), starting just apart. Returns
/// the simulation after the spheres separated again, or after 20 Hertz times (for e → 0 the
/// spheres come to rest in contact and the overlap only tends to zero).
fn collide<D: Damping, C: Cohesion>(
    d: D,
    c: C,
    radius: f64,
    v0: f64,
    dt: f64,
) -> IdenticalSimulation<D, C> {
    let scene = pair_scene(radius, dt, 10_000_000, 0.5);
    let law = ContactLaw::new(effective_modulus_pa(Y, NU), d, c, radius, mass(radius));
    let centre = 0.5 * GrowthSchedule::new(&scene).box_edge_m;
    let gap = 1e-4 * radius;
    let x = vec![
        [centre - radius - gap, centre, centre],
        [centre + radius + gap, centre, centre],
    ];
    let v = vec![[v0, 0.0, 0.0], [-v0, 0.0, 0.0]];
    let mut sim = Simulation::identical(&scene, law, x, v, serial());
    let mut touched = false;
    let t_c = contact_time(radius, v0);
    let max_steps = (20.0 * t_c / dt) as usize;
    for _ in 0..max_steps {
        sim.step().unwrap();
        let (contacts, _) = sim.last_contacts();
        if contacts > 0 {
            touched = true;
        } else if touched {
            return sim;
        }
    }
    assert!(touched);
    sim
}

fn kinetic(sim: &IdenticalSimulation<impl Damping, impl Cohesion>) -> f64 {
    let m = sim.kernel.law.mass_kg();
    sim.velocities_full_step()
        .0
        .iter()
        .map(|v| 0.5 * m * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]))
        .sum()
}

/// −(relative normal velocity after)/(before) for a head-on collision.
fn measured_restitution(sim: &IdenticalSimulation<impl Damping, impl Cohesion>, v0: f64) -> f64 {
    let (ids, _, v, _, _) = sim.state_by_id();
    assert_eq!(ids, vec![1, 2]);
    -(v[0][0] - v[1][0]) / (2.0 * v0)
}

/// Independent reference: the same force law for the overlap u = δ of a head-on pair,
/// m* u'' = −(k_n(u) u + γ_n(u) u'), k_n = (4/3)Y*√(R*u), γ_n = −2√(5/6)β√(2Y*√(R*u) m*),
/// integrated by classical RK4 with a step 200× finer than the simulator's, from u = 0,
/// u' = closing speed, until u returns to 0. Returns −u'(end)/u'(0).
fn reference_restitution(e: f64, radius: f64, closing_speed: f64) -> f64 {
    let ys = effective_modulus_pa(Y, NU);
    let (rs, ms) = (radius / 2.0, mass(radius) / 2.0);
    let beta = damping_beta(e);
    let accel = |u: f64, w: f64| -> f64 {
        let u = u.max(0.0);
        let kn = 4.0 / 3.0 * ys * (rs * u).sqrt();
        let sn = 2.0 * ys * (rs * u).sqrt();
        let gamma = -2.0 * (5.0f64 / 6.0).sqrt() * beta * (sn * ms).sqrt();
        -(kn * u + gamma * w) / ms
    };
    let t_c = hertz_time_s(ms, rs, ys, closing_speed);
    let h = t_c / 20_000.0;
    let (mut u, mut w) = (0.0f64, closing_speed);
    for _ in 0..400_000 {
        let (k1u, k1w) = (w, accel(u, w));
        let (k2u, k2w) = (
            w + 0.5 * h * k1w,
            accel(u + 0.5 * h * k1u, w + 0.5 * h * k1w),
        );
        let (k3u, k3w) = (
            w + 0.5 * h * k2w,
            accel(u + 0.5 * h * k2u, w + 0.5 * h * k2w),
        );
        let (k4u, k4w) = (w + h * k3w, accel(u + h * k3u, w + h * k3w));
        let un = u + h / 6.0 * (k1u + 2.0 * k2u + 2.0 * k3u + k4u);
        let wn = w + h / 6.0 * (k1w + 2.0 * k2w + 2.0 * k3w + k4w);
        if un <= 0.0 {
            // Linear interpolation of u' to the crossing.
            let f = u / (u - un);
            return -(w + f * (wn - w)) / closing_speed;
        }
        u = un;
        w = wn;
    }
    // Still in contact after 20 Hertz times (e → 0): the separation speed now.
    -w / closing_speed
}

#[test]
fn elastic_collision_conserves_energy_to_second_order_in_dt() {
    let (r, v0) = (2e-6, 0.5);
    let t_c = contact_time(r, v0);
    let e0 = 2.0 * 0.5 * mass(r) * v0 * v0;
    let mut errors = Vec::new();
    for steps_per_collision in [50.0, 100.0, 200.0] {
        let sim = collide(Elastic, NoCohesion, r, v0, t_c / steps_per_collision);
        let err = (kinetic(&sim) - e0).abs() / e0;
        errors.push(err);
        assert!(err < 1e-3, "{steps_per_collision}: {err}");
        // Momentum: exactly zero before, zero to round-off after.
        let (_, _, v, _, _) = sim.state_by_id();
        assert!((v[0][0] + v[1][0]).abs() < 1e-14 * v0);
    }
    // Halving dt divides the energy error by about 4.
    for w in errors.windows(2) {
        let ratio = w[0] / w[1];
        assert!(
            (2.5..6.5).contains(&ratio),
            "error ratio {ratio} ({errors:?})"
        );
    }
    // The collision lasts the Hertz time: an independent check of the stiffness.
    let dt = t_c / 400.0;
    let scene_steps = {
        let sim = collide(Elastic, NoCohesion, r, v0, dt);
        sim.step as f64
    };
    assert!(
        (scene_steps * dt - t_c).abs() < 0.01 * t_c,
        "{} vs {t_c}",
        scene_steps * dt
    );
}

#[test]
fn damped_collision_matches_an_independent_integration_for_all_restitutions() {
    let (r, v0) = (2e-6, 0.5);
    let t_c = contact_time(r, v0);
    let mut table = String::from("| e (input) | measured | independent RK4 |\n|---|---|---|\n");
    let mut previous = f64::NEG_INFINITY;
    for e in [0.01, 0.1, 0.3, 0.5, 0.7, 0.9, 1.0] {
        let measured = if e < 1.0 {
            measured_restitution(
                &collide(Viscoelastic::new(e), NoCohesion, r, v0, t_c / 1000.0),
                v0,
            )
        } else {
            measured_restitution(&collide(Elastic, NoCohesion, r, v0, t_c / 1000.0), v0)
        };
        let reference = reference_restitution(e, r, 2.0 * v0);
        table.push_str(&format!("| {e} | {measured:.4} | {reference:.4} |\n"));
        assert!(
            (measured - reference).abs() < 2e-3,
            "e = {e}: measured {measured}, reference {reference}"
        );
        // LIGGGHTS' γ_n = −2√(5/6)β√(S_n m*) is built for Hertz: the measured restitution is
        // the input one (to the time discretisation, dt = t_c/1000 here).
        assert!((measured - e).abs() < 2e-3, "e = {e}: {measured}");
        assert!(measured > previous, "restitution grows with e");
        previous = measured;
    }
    println!("{table}");
}

#[test]
fn restitution_zero_is_finite_and_the_limit_of_tiny_restitutions() {
    let (r, v0) = (2e-6, 0.5);
    let t_c = contact_time(r, v0);
    let at = |e: f64| {
        let sim = collide(Viscoelastic::new(e), NoCohesion, r, v0, t_c / 1000.0);
        let m = measured_restitution(&sim, v0);
        assert!(m.is_finite() && (-0.01..0.2).contains(&m), "e = {e}: {m}");
        println!("e = {e}: measured restitution {m}");
        m
    };
    let zero = at(0.0);
    let tiny = at(1e-12);
    assert!((zero - tiny).abs() < 5e-3, "{zero} vs {tiny}");
    assert!((zero - reference_restitution(0.0, r, 2.0 * v0)).abs() < 2e-3);
}

/// Equilibrium δ/d of two equal spheres where Hertz balances cohesion, by bisection on the
/// general-radius formulas: (4/3)Y*√(R*δ)δ = k·A(δ).
fn equilibrium_overlap(area: impl Fn(f64, f64) -> f64, r: f64, k: f64) -> f64 {
    let ys = effective_modulus_pa(Y, NU);
    let net = |delta: f64| {
        4.0 / 3.0 * ys * (r / 2.0 * delta).sqrt() * delta - k * area(delta, 2.0 * r - delta)
    };
    let (mut lo, mut hi) = (1e-12 * r, 1.5 * r);
    assert!(net(lo) < 0.0 && net(hi) > 0.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if net(mid) < 0.0 {
            lo = mid
        } else {
            hi = mid
        }
    }
    0.5 * (lo + hi) / (2.0 * r)
}

fn settle<C: Cohesion>(c: C, r: f64) -> f64 {
    // Start touching at rest; cohesion pulls the spheres in, damping (e = 0.1) settles them.
    let dt = 2e-9;
    let scene = pair_scene(r, dt, 10_000_000, 0.1);
    let law = ContactLaw::new(
        effective_modulus_pa(Y, NU),
        Viscoelastic::new(0.1),
        c,
        r,
        mass(r),
    );
    let centre = 0.5 * GrowthSchedule::new(&scene).box_edge_m;
    let x = vec![
        [centre - r * (1.0 - 1e-4), centre, centre],
        [centre + r * (1.0 - 1e-4), centre, centre],
    ];
    let mut sim = Simulation::identical(&scene, law, x, vec![[0.0; 3]; 2], serial());
    for _ in 0..100_000 {
        sim.step().unwrap();
    }
    // The worst overlap over the radius, of the one contact.
    let (_, overlap_over_r) = sim.last_contacts();
    let v = sim.velocities_full_step().0;
    assert!(v[0][0].abs() < 1e-6, "settled: {v:?}");
    overlap_over_r / 2.0
}

#[test]
fn cohesive_pairs_settle_at_the_static_overlap() {
    let (r, k) = (2e-6, 3e5);
    let sjkr = settle(Sjkr { k_j_m3: k }, r);
    let exact = equilibrium_overlap(|_, d| sjkr_area_m2(r, r, d), r, k);
    assert!((exact - 0.0484).abs() < 5e-5, "{exact}");
    assert!((sjkr - exact).abs() < 1e-6, "sjkr {sjkr} vs {exact}");
    let sjkr2 = settle(Sjkr2 { k_j_m3: k }, r);
    let exact2 = equilibrium_overlap(|delta, _| 2.0 * PI * r * delta, r, k);
    assert!((exact2 - 0.2034).abs() < 1e-3, "{exact2}");
    assert!((sjkr2 - exact2).abs() < 1e-6, "sjkr2 {sjkr2} vs {exact2}");
    // Scale invariance: the same δ/d at 20× the radius.
    assert!((settle(Sjkr { k_j_m3: k }, 4e-5) - exact).abs() < 1e-6);
}

/// Forces by an independent all-pairs loop over minimum images, with the general-radius
/// formulas of docs/reference.md §2.
fn brute_force(
    sim: &IdenticalSimulation<Viscoelastic, Sjkr>,
    e: f64,
    k: f64,
) -> (Vec<[f64; 3]>, u64) {
    let edge = sim.box_edge_m();
    let r = sim.kernel.law.radius_m();
    let (ri, rj) = (r, r);
    let m = sim.kernel.law.mass_kg();
    let ys = effective_modulus_pa(Y, NU);
    let (rs, ms) = (ri * rj / (ri + rj), m * m / (m + m));
    let beta = damping_beta(e);
    let x = &sim.state.positions;
    let v = sim.velocities_seen_by_forces().0;
    let mut f = vec![[0.0; 3]; x.len()];
    let mut contacts = 0;
    for i in 0..x.len() {
        for j in 0..x.len() {
            if i == j {
                continue;
            }
            let mut dx = [0.0; 3];
            for c in 0..3 {
                dx[c] = x[i][c] - x[j][c];
                dx[c] -= edge * (dx[c] / edge).round();
            }
            let d = (dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2]).sqrt();
            let delta = ri + rj - d;
            if delta <= 0.0 {
                continue;
            }
            if i < j {
                contacts += 1;
            }
            let n = dx.map(|c| c / d);
            let vn: f64 = (0..3).map(|c| (v[i][c] - v[j][c]) * n[c]).sum();
            let kn = 4.0 / 3.0 * ys * (rs * delta).sqrt();
            let sn = 2.0 * ys * (rs * delta).sqrt();
            let gamma = -2.0 * (5.0f64 / 6.0).sqrt() * beta * (sn * ms).sqrt();
            let fn_ = kn * delta - gamma * vn - k * sjkr_area_m2(ri, rj, d);
            for c in 0..3 {
                f[i][c] += fn_ * n[c];
            }
        }
    }
    (f, contacts)
}

#[test]
fn no_contact_is_ever_missed_while_radii_grow_20_fold() {
    let (e, k) = (0.5, 3e5);
    let mut scene = growth_scene(300, 0.0, 20_000, 20, 0.75);
    scene.material.restitution = e;
    scene.contact.model = granpack::sim::ContactModel::HertzSjkr;
    let (x, v) = initial_state(&scene);
    let law = ContactLaw::new(
        effective_modulus_pa(Y, NU),
        Viscoelastic::new(e),
        Sjkr { k_j_m3: k },
        1.0,
        1.0,
    );
    let mut sim = Simulation::identical(&scene, law, x, v, serial());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let mut checked = 0;
    let mut max_contacts = 0;
    while !sim.finished() {
        sim.step().unwrap();
        // Dense checks near the end, where contacts are many and the list is stressed most.
        let p = if sim.step > 17_000 { 0.01 } else { 0.002 };
        if rng.random::<f64>() < p {
            let (f_ref, contacts) = brute_force(&sim, e, k);
            assert_eq!(sim.last_contacts().0, contacts, "step {}", sim.step);
            let scale = f_ref
                .iter()
                .flat_map(|f| f.iter())
                .fold(1e-300f64, |m, &c| m.max(c.abs()));
            for (a, b) in sim.state.forces.iter().zip(&f_ref) {
                for c in 0..3 {
                    assert!(
                        (a[c] - b[c]).abs() <= 1e-9 * scale,
                        "step {}: {a:?} vs {b:?}",
                        sim.step
                    );
                }
            }
            checked += 1;
            max_contacts = max_contacts.max(contacts);
        }
    }
    assert!(
        checked > 20 && max_contacts > 600,
        "{checked} checks, {max_contacts} contacts"
    );
    assert!((sim.volume_fraction() - 0.75).abs() < 1e-14);
}

fn run_to_end(sim: &mut IdenticalSimulation<Viscoelastic, NoCohesion>) {
    while !sim.finished() {
        sim.step().unwrap();
    }
}

#[test]
fn serial_and_parallel_kernels_give_identical_bits() {
    let scene = growth_scene(600, 0.05, 6000, 10, 0.7);
    let (x, v) = initial_state(&scene);
    let law = || {
        ContactLaw::new(
            effective_modulus_pa(Y, NU),
            Viscoelastic::new(0.5),
            NoCohesion,
            1.0,
            1.0,
        )
    };
    let mut a = Simulation::identical(&scene, law(), x.clone(), v.clone(), serial());
    let mut b = Simulation::identical(&scene, law(), x, v, serial());
    b.set_parallel(true);
    assert!(b.is_parallel() && !a.is_parallel());
    run_to_end(&mut a);
    run_to_end(&mut b);
    let (sa, sb) = (a.state_by_id(), b.state_by_id());
    assert!(a.last_contacts().0 > 1000);
    let bits = |s: &granpack::sim::engine::StateById| -> Vec<u64> {
        s.1.iter()
            .chain(&s.2)
            .flat_map(|p| p.map(f64::to_bits))
            .collect()
    };
    assert_eq!(sa.0, sb.0);
    assert_eq!(bits(&sa), bits(&sb));
}

#[test]
fn momentum_is_conserved_and_mass_follows_the_radius_over_thousands_of_events() {
    let mut scene = growth_scene(200, 0.2, 8000, 1, 0.6);
    scene.contact.model = granpack::sim::ContactModel::HertzSjkr;
    let schedule = GrowthSchedule::new(&scene);
    let (x, v) = initial_state(&scene);
    let law = ContactLaw::new(
        effective_modulus_pa(Y, NU),
        Viscoelastic::new(0.3),
        Sjkr { k_j_m3: 3e5 },
        1.0,
        1.0,
    );
    let mut sim = Simulation::identical(&scene, law, x, v.clone(), serial());
    let total = |v: &[[f64; 3]]| -> [f64; 3] {
        let mut s = [0.0; 3];
        for p in v {
            for c in 0..3 {
                s[c] += p[c];
            }
        }
        s
    };
    let p0 = total(&v);
    let scale: f64 = v
        .iter()
        .map(|p| (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt())
        .sum();
    while !sim.finished() {
        sim.step().unwrap();
    }
    assert_eq!(sim.event, 8000);
    assert!(sim.last_contacts().0 > 100);
    // Equal masses: Σv is the momentum over m, kept by the forces and by growth (v kept).
    let p1 = total(&sim.velocities_full_step().0);
    for c in 0..3 {
        assert!((p1[c] - p0[c]).abs() < 1e-12 * scale, "{p0:?} -> {p1:?}");
    }
    assert_eq!(sim.kernel.law.radius_m(), schedule.radius_target_m);
    assert_eq!(
        sim.kernel.law.mass_kg(),
        RHO * sphere_volume(schedule.radius_target_m)
    );
    assert!((sim.volume_fraction() - 0.6).abs() < 1e-15);
}

#[test]
fn one_and_two_spheres_coincidence_and_hopeless_growth() {
    // N = 1: no pairs, nothing moves, the run completes.
    let mut s = Scene::default();
    s.particles.count = 1;
    s.growth.alpha_target = 0.3;
    s.growth.grow_steps = 1000;
    s.growth.grow_every = 10;
    s.output.milestones = vec![0.1, 0.3];
    assert!(s.problems().is_empty(), "{:?}", s.problems());
    let mut sim = build(&s, EngineOptions::default()).unwrap();
    let report = granpack::sim::run(sim.as_mut(), &mut NoOutput).unwrap();
    assert_eq!(report.milestones.len(), 2);
    assert!(report.blow_up.is_none());
    assert_eq!(report.milestones[1].1.contacts, 0);
    // N = 1 at φ 0.8 would overlap its own image: refused.
    s.growth.alpha_target = 0.8;
    assert!(!s.problems().is_empty());
    // N = 2 collide through the periodic faces and stay finite.
    let mut s2 = pair_scene(2e-6, 1e-8, 20_000, 0.5);
    s2.growth.alpha_target = 0.05;
    s2.growth.grow_every = 10;
    s2.particles.initial_speed_m_s = 0.5;
    assert!(s2.problems().is_empty(), "{:?}", s2.problems());
    let mut sim = build(&s2, EngineOptions::default()).unwrap();
    let report = granpack::sim::run(sim.as_mut(), &mut NoOutput).unwrap();
    assert!(report.blow_up.is_none());
    let (_, x, v) = sim.state_by_id();
    assert!(x.iter().chain(&v).flatten().all(|c| c.is_finite()));
    // Coincident centres: a clear stop, no NaN.
    let s3 = pair_scene(2e-6, 1e-8, 100, 0.5);
    let c = 0.5 * GrowthSchedule::new(&s3).box_edge_m;
    let mut sim = build_from_state(
        &s3,
        vec![[c; 3], [c; 3]],
        vec![[0.0; 3]; 2],
        EngineOptions::default(),
    );
    let err = sim.step().unwrap_err();
    assert!(err.reason.contains("coincident"), "{err}");
    // Growth far faster than contacts can push apart: stopped with the reason, not NaN.
    let mut s4 = Scene::default();
    s4.particles.count = 100;
    s4.growth.grow_steps = 40;
    s4.growth.grow_every = 1;
    let mut sim = build(&s4, EngineOptions::default()).unwrap();
    let report = granpack::sim::run(sim.as_mut(), &mut NoOutput).unwrap();
    let why = report.blow_up.expect("hopeless growth must stop");
    assert!(why.contains("overlap") || why.contains("radius"), "{why}");
}

#[test]
fn tiny_timesteps_and_near_full_overlaps_stay_finite() {
    // dt 1e-12 s: 10⁵ times finer than the reference; the run is short but sound.
    let mut s = Scene::default();
    s.particles.count = 20;
    s.particles.initial_speed_m_s = 1.0;
    s.growth.timestep_s = 1e-12;
    s.growth.grow_steps = 2000;
    s.growth.grow_every = 10;
    s.growth.alpha_target = 0.001;
    s.output.milestones.clear();
    assert!(s.problems().is_empty());
    let mut sim = build(&s, EngineOptions::default()).unwrap();
    let report = granpack::sim::run(sim.as_mut(), &mut NoOutput).unwrap();
    assert!(report.blow_up.is_none());
    // Overlaps up to almost a full radius: finite forces, finite sJKR area.
    let r = 2e-6;
    let law = ContactLaw::new(
        effective_modulus_pa(Y, NU),
        Viscoelastic::new(0.0),
        Sjkr { k_j_m3: 3e5 },
        r,
        mass(r),
    );
    for frac in [0.5, 0.9, 0.999, 1.0] {
        let d = 2.0 * r - frac * r;
        let f = law.pair_force([d, 0.0, 0.0], [-1.0, 0.0, 0.0]).unwrap();
        assert!(
            f.force.iter().all(|c| c.is_finite()) && f.force[0] > 0.0,
            "{frac}"
        );
    }
}

struct NoOutput;

impl granpack::sim::Observer for NoOutput {
    fn milestone(
        &mut self,
        _: &granpack::sim::Milestone,
        _: &dyn granpack::sim::Stepper,
        _: &granpack::sim::Diagnostics,
    ) -> anyhow::Result<()> {
        Ok(())
    }
}

/// After growth nothing supplies energy: an elastic (e = 1) packing integrated with a
/// timestep 5× its Rayleigh time (which scene files refuse; the Rust API does not) gains 1.3 %
/// of its kinetic + elastic energy within 1500 relaxation steps, and the run says so; at the
/// largest accepted timestep (just under the Rayleigh time) the same run conserves it and
/// does not warn, nor does a damped one at the large step, whose damping outweighs the gain.
#[test]
fn energy_rising_after_growth_is_reported() {
    let run = |dt: f64, e: f64| {
        let mut s = growth_scene(300, 0.05, 6000, 10, 0.7);
        s.growth.timestep_s = dt;
        s.growth.relax_steps = 4000;
        s.output.relax_snapshot_every = 500;
        s.material.restitution = e;
        s.output.milestones = vec![0.7];
        let mut sim = build(&s, EngineOptions::default()).unwrap();
        let report = granpack::sim::run_with_frames(sim.as_mut(), &mut NoOutput, 500).unwrap();
        assert!(report.blow_up.is_none(), "dt {dt}: {:?}", report.blow_up);
        report
            .warnings
            .into_iter()
            .filter(|w| w.kind == granpack::sim::diagnostics::WarningKind::Energy)
            .map(|w| w.text)
            .collect::<Vec<_>>()
    };
    let unstable = run(1.25e-6, 1.0);
    assert_eq!(unstable.len(), 1, "{unstable:?}");
    assert!(
        unstable[0].contains("end of growth (step 6000)"),
        "{}",
        unstable[0]
    );
    assert!(run(2.4e-7, 1.0).is_empty());
    assert!(run(1.25e-6, 0.5).is_empty());
}
