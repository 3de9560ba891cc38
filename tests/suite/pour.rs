//! Pour scenes against closed forms and an independent integrator: a sphere dropped on a floor
//! (rebound height), the same sphere at rest (it carries m·g), and a sphere on an incline
//! (rolling at (5/7)g sin θ, sliding at g(sin θ − μ cos θ)); then the built-in pours: the
//! same bytes on one thread and two, and every sphere in its container.

use granpack::sim::contact::{damping_beta, effective_modulus_pa};
use granpack::sim::{self, EngineOptions, Scene, Stepper};

const RADIUS_M: f64 = 1e-3;
const DENSITY: f64 = 2500.0;
const YOUNGS_PA: f64 = 5e6;
const POISSON: f64 = 0.45;
const G: f64 = 9.81;

/// A Hertz law on the module's material with restitution e and, with `friction`, LIGGGHTS'
/// tangential history (the scene's `[material]` and `[contact]`).
fn hertz(restitution: f64, friction: Option<f64>) -> String {
    format!(
        "[material]\nyoungs_modulus_pa = {YOUNGS_PA}\npoisson_ratio = {POISSON}\nrestitution = {restitution}\n[contact]\n{}",
        tangential(friction)
    )
}

/// LAMMPS' linear spring–dashpot with stiffness k_n (N/m) and damping rate γ_n (1/s), the
/// tangential values LAMMPS' defaults.
fn hooke(kn_n_m: f64, gamma_n_per_s: f64, friction: Option<f64>) -> String {
    format!(
        "[contact]\nmodel = \"hooke\"\nnormal_stiffness_n_m = {kn_n_m}\nnormal_damping_per_s = {gamma_n_per_s}\n{}",
        tangential(friction)
    )
}

fn tangential(friction: Option<f64>) -> String {
    match friction {
        Some(mu) => format!("tangential = \"history\"\nfriction_coefficient = {mu}"),
        None => String::new(),
    }
}

/// One sphere released at rest with its centre at `z0_m` above a floor at z = 0, with the
/// contact `law` ([`hertz`], [`hooke`]), gravity `g` (m/s²) at `tilt_deg` from the floor's
/// normal toward +x.
fn one_sphere(z0_m: f64, law: &str, tilt_deg: f64, dt_s: f64) -> Scene {
    let (s, c) = tilt_deg.to_radians().sin_cos();
    let text = format!(
        r#"
[particles]
count = 1
radius_m = {RADIUS_M}
density_kg_m3 = {DENSITY}
{law}
[growth]
timestep_s = {dt_s}
[box]
lo_m = [-0.01, -0.01, 0.0]
hi_m = [0.01, 0.01, 0.012]
boundary = ["p", "p", "f"]
[gravity]
g_m_s2 = {G}
direction = [{s}, 0.0, {mc}]
[[walls]]
kind = "plane"
point_m = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
[insertion]
region_lo_m = [0.0, 0.0, {z0_m}]
region_hi_m = [1e-12, 1e-12, {z1}]
[settle]
max_steps = 100000000
"#,
        mc = -c,
        z1 = z0_m + 1e-15,
    );
    Scene::from_toml("one sphere", &text, &[]).unwrap()
}

fn start(scene: &Scene) -> Box<dyn Stepper> {
    sim::build(scene, EngineOptions::default()).unwrap()
}

fn state(sim: &dyn Stepper) -> ([f64; 3], [f64; 3]) {
    let (_, x, v) = sim.state_by_id();
    (x[0], v[0])
}

fn mass_kg() -> f64 {
    DENSITY * 4.0 / 3.0 * std::f64::consts::PI * RADIUS_M.powi(3)
}

/// The wall's normal force on the sphere at overlap δ and normal velocity v (m/s, + away from
/// the wall): the Hertz force and LIGGGHTS' damping with R* = r, m* = m.
fn wall_force_n(delta: f64, v: f64, restitution: f64) -> f64 {
    let y = effective_modulus_pa(YOUNGS_PA, POISSON);
    let sqrtval = (RADIUS_M * delta).sqrt();
    let dfac = if restitution < 1.0 {
        -2.0 * (5.0f64 / 6.0).sqrt() * damping_beta(restitution)
    } else {
        0.0
    };
    4.0 / 3.0 * y * sqrtval * delta - dfac * (2.0 * y * sqrtval * mass_kg()).sqrt() * v
}

/// The rebound of a sphere reaching the floor at `v_in` (m/s, > 0), by fourth-order
/// Runge–Kutta on the contact's ODE m z̈ = F_n(δ, ż) − m g at a step 1000 times finer than the
/// engine's: the speed at which it leaves the floor.
fn rebound_speed_by_rk4(v_in: f64, restitution: f64, h: f64) -> f64 {
    let m = mass_kg();
    let accel = |z: f64, v: f64| {
        let delta = RADIUS_M - z;
        if delta > 0.0 {
            wall_force_n(delta, v, restitution) / m - G
        } else {
            -G
        }
    };
    let (mut z, mut v) = (RADIUS_M, -v_in);
    loop {
        let (z1, v1) = crate::rk4_step(z, v, h, &accel);
        if z1 >= RADIUS_M && v1 > 0.0 {
            // Back at the contact height: the exit speed, interpolated within the step.
            let f = (RADIUS_M - z) / (z1 - z);
            return v + f * (v1 - v);
        }
        (z, v) = (z1, v1);
    }
}

/// Steps until the sphere, having bounced, turns at its apex; returns the apex height, m.
fn apex_after_the_bounce(sim: &mut dyn Stepper) -> f64 {
    let mut bounced = false;
    let mut top = f64::NEG_INFINITY;
    loop {
        sim.step().unwrap();
        let (x, v) = state(sim);
        if !bounced {
            bounced = v[2] > 0.0;
            continue;
        }
        if v[2] <= 0.0 {
            return top.max(x[2]);
        }
        top = top.max(x[2]);
    }
}

/// The rebound height over the drop height at timestep `dt_s`, and the contact ODE's.
fn rebound(restitution: f64, dt_s: f64) -> (f64, f64) {
    let h = 0.004;
    let scene = one_sphere(RADIUS_M + h, &hertz(restitution, None), 0.0, dt_s);
    let mut sim = start(&scene);
    let apex = apex_after_the_bounce(sim.as_mut()) - RADIUS_M;
    let v_out = rebound_speed_by_rk4((2.0 * G * h).sqrt(), restitution, dt_s / 1000.0);
    (apex / h, v_out * v_out / (2.0 * G) / h)
}

/// The Hooke floor's stiffness (N/m): a contact of about a third of a millisecond.
const HOOKE_KN: f64 = 1000.0;

/// The exit speed of a sphere reaching a Hooke floor at `v_in` (m/s, > 0), in closed form.
/// With the overlap x, m ẍ = −k x − m γ ẋ + m g is linear: x = x_g + e^(−γt/2)(A cos ωt +
/// B sin ωt) with x_g = m g/k, ω = √(k/m − γ²/4), A = −x_g, B = (v_in − γx_g/2)/ω. The
/// contact ends at the first t > 0 where x = 0 again, found by bisection to the last bit.
fn rebound_speed_hooke(v_in: f64, gamma: f64) -> f64 {
    let m = mass_kg();
    let xg = m * G / HOOKE_KN;
    let omega = (HOOKE_KN / m - 0.25 * gamma * gamma).sqrt();
    let (a, b) = (-xg, (v_in - 0.5 * gamma * xg) / omega);
    let x =
        |t: f64| xg + (-0.5 * gamma * t).exp() * (a * (omega * t).cos() + b * (omega * t).sin());
    let (mut lo, mut hi) = (
        0.5 * std::f64::consts::PI / omega,
        1.5 * std::f64::consts::PI / omega,
    );
    assert!(x(lo) > 0.0 && x(hi) < 0.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if x(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let t = 0.5 * (lo + hi);
    let (c, s) = ((omega * t).cos(), (omega * t).sin());
    let xdot =
        (-0.5 * gamma * t).exp() * (-0.5 * gamma * (a * c + b * s) + omega * (b * c - a * s));
    -xdot
}

/// As [`rebound`], on a Hooke floor of damping rate γ_n (1/s): the rebound height over the
/// drop height, and the closed form's.
fn rebound_hooke(gamma: f64, dt_s: f64) -> (f64, f64) {
    let h = 0.004;
    let scene = one_sphere(RADIUS_M + h, &hooke(HOOKE_KN, gamma, None), 0.0, dt_s);
    let mut sim = start(&scene);
    let apex = apex_after_the_bounce(sim.as_mut()) - RADIUS_M;
    let v_out = rebound_speed_hooke((2.0 * G * h).sqrt(), gamma);
    (apex / h, v_out * v_out / (2.0 * G) / h)
}

/// Damped rebounds converge to the exact one at first order: the damping force sees the
/// half-step velocity (as in LIGGGHTS and LAMMPS, whose forces run between the two half
/// kicks). Checks the gap at `dt`, and that it halves at dt/2.
fn assert_first_order(law: &str, coarse: f64, fine: f64, exact: f64, worst: f64) {
    let (gap_coarse, gap_fine) = ((coarse / exact - 1.0).abs(), (fine / exact - 1.0).abs());
    assert!(
        gap_coarse < worst,
        "{law}: rebound {coarse} h, the exact contact says {exact} h"
    );
    assert!(
        (0.4..0.6).contains(&(gap_fine / gap_coarse)),
        "{law}: gaps {gap_coarse:e} at dt, {gap_fine:e} at dt/2: not first order"
    );
}

#[test]
fn a_sphere_dropped_on_the_floor_rebounds_as_its_contact_law_says() {
    // Elastic: energy is conserved (velocity Verlet is symplectic), back to the drop height.
    let (ratio, ode) = rebound(1.0, 2e-7);
    assert!(
        (ratio - 1.0).abs() < 1e-6 && (ode - 1.0).abs() < 1e-9,
        "{ratio} {ode}"
    );
    let (ratio, exact) = rebound_hooke(0.0, 2e-7);
    assert!(
        (ratio - 1.0).abs() < 1e-6 && (exact - 1.0).abs() < 1e-9,
        "hooke: {ratio} {exact}"
    );
    // Damped, against fourth-order Runge–Kutta (Hertz) and the closed form (Hooke, whose γ_n
    // gives e ≈ 0.5 in the head-on formula, e² ≈ 0.25 h without gravity in the contact).
    let (coarse, ode) = rebound(0.5, 2e-7);
    let (fine, _) = rebound(0.5, 1e-7);
    assert_first_order("hertz", coarse, fine, ode, 5e-4);
    let gamma = 2.0 * (HOOKE_KN / mass_kg()).sqrt() * 0.5f64.ln().abs() / std::f64::consts::PI;
    // Hooke's damping force m γ_n v_n does not vanish at δ = 0: it switches on and off within
    // a step, an impulse error up to about m γ_n v dt at each end that depends on where in
    // its step the contact begins. The rebound converges at first order in that sense.
    for dt in [2e-7, 2e-8] {
        let (ratio, exact) = rebound_hooke(gamma, dt);
        assert!((0.2..0.3).contains(&exact), "{exact}");
        let gap = (ratio / exact - 1.0).abs();
        eprintln!("hooke dt {dt:e}: rebound {ratio} h, exact {exact} h, gap {gap:e}");
        assert!(
            gap < 2.0 * gamma * dt,
            "hooke at dt {dt:e}: rebound {ratio} h, exact {exact} h"
        );
    }
}

#[test]
fn a_sphere_at_rest_on_the_floor_carries_its_weight() {
    let at_rest = |law: &str| {
        let scene = one_sphere(RADIUS_M + 2e-4, law, 0.0, 1e-6);
        let mut sim = start(&scene);
        for _ in 0..200_000 {
            sim.step().unwrap();
        }
        let (x, v) = state(sim.as_ref());
        assert!(v[2].abs() < 1e-9, "{law}: still moving at {} m/s", v[2]);
        RADIUS_M - x[2]
    };
    let delta = at_rest(&hertz(0.5, None));
    // Hertz at rest: (4/3)Y*√r δ^(3/2) = m g.
    let y = effective_modulus_pa(YOUNGS_PA, POISSON);
    let exact = (3.0 * mass_kg() * G / (4.0 * y * RADIUS_M.sqrt())).powf(2.0 / 3.0);
    assert!(
        (delta / exact - 1.0).abs() < 1e-6,
        "overlap at rest {delta:e} m, Hertz under m g {exact:e} m"
    );
    assert!((wall_force_n(delta, 0.0, 0.5) / (mass_kg() * G) - 1.0).abs() < 2e-6);
    // Hooke at rest: k_n δ = m g.
    let delta = at_rest(&hooke(HOOKE_KN, 3000.0, None));
    let exact = mass_kg() * G / HOOKE_KN;
    assert!(
        (delta / exact - 1.0).abs() < 1e-6,
        "overlap at rest {delta:e} m, Hooke under m g {exact:e} m"
    );
}

/// The acceleration along the incline between 20 and 40 ms after release, m/s², and the
/// rolling residual |v_x − ω_y r|/v_x at the end.
fn incline(tilt_deg: f64, law: &str) -> (f64, f64) {
    let dt = 1e-6;
    let scene = one_sphere(RADIUS_M, law, tilt_deg, dt);
    let mut sim = start(&scene);
    let run_to = |sim: &mut dyn Stepper, step: u64| {
        while sim.step_index() < step {
            sim.step().unwrap();
        }
        state(sim).1[0]
    };
    let v1 = run_to(sim.as_mut(), 20_000);
    let v2 = run_to(sim.as_mut(), 40_000);
    let omega = sim.angular_velocities_by_id().unwrap()[0];
    ((v2 - v1) / 0.02, (v2 - omega[1] * RADIUS_M).abs() / v2)
}

#[test]
fn a_sphere_on_an_incline_rolls_or_slides_as_rigid_body_mechanics_says() {
    let laws = |mu| {
        [
            hertz(0.5, Some(mu)),
            hertz(0.5, Some(mu)).replace("\"history\"", "\"mindlin\""),
            hooke(HOOKE_KN, 3000.0, Some(mu)),
        ]
    };
    // tan θ < (7/2)μ: it rolls without slipping.
    let theta = 10f64.to_radians();
    let rolling = 5.0 / 7.0 * G * theta.sin();
    for law in laws(0.5) {
        let (a, slip) = incline(10.0, &law);
        assert!(
            (a / rolling - 1.0).abs() < 2e-3,
            "{law}: rolling at {a} m/s², expected {rolling}"
        );
        assert!(slip < 2e-3, "{law}: a rolling sphere slips by {slip}");
    }
    // tan θ > (7/2)μ: it slides, Coulomb friction μ m g cos θ against it.
    let theta = 40f64.to_radians();
    let sliding = G * (theta.sin() - 0.1 * theta.cos());
    for law in laws(0.1) {
        let (a, slip) = incline(40.0, &law);
        assert!(
            (a / sliding - 1.0).abs() < 2e-3,
            "{law}: sliding at {a} m/s², expected {sliding}"
        );
        assert!(
            slip > 0.1,
            "{law}: a sliding sphere should slip, residual {slip}"
        );
    }
}

/// The state after `steps` steps of built-in scene `name`, its text edited by `(from, to)`
/// replacements and `overrides`, on `threads`.
fn run_builtin(
    name: &str,
    edits: &[(&str, &str)],
    overrides: &[&str],
    steps: u64,
    threads: usize,
) -> Vec<u8> {
    let mut text = granpack::sim::builtin::builtin(name)
        .unwrap()
        .toml
        .to_string();
    for (from, to) in edits {
        assert!(text.contains(from), "{from}");
        text = text.replace(from, to);
    }
    let sets: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let scene = Scene::from_toml(name, &text, &sets).unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut sim = start(&scene);
        while sim.step_index() < steps {
            sim.step().unwrap();
        }
        let (ids, x, v) = sim.state_by_id();
        let w = sim.angular_velocities_by_id().unwrap();
        let mut bytes = Vec::new();
        for i in 0..ids.len() {
            bytes.extend(ids[i].to_le_bytes());
            for c in x[i].iter().chain(&v[i]).chain(&w[i]) {
                bytes.extend(c.to_le_bytes());
            }
        }
        bytes
    })
}

#[test]
fn pours_give_the_same_bits_on_one_thread_and_two() {
    // All at once and enough spheres (2400) for the parallel list build, pair and wall stages.
    let box_pour = [
        "particles.count=2400",
        "insertion.batch=0",
        "insertion.region_lo_m=[-0.02, -0.02, 0.004]",
    ];
    let one = run_builtin("pour-box", &[], &box_pour, 1500, 1);
    assert_eq!(one.len(), 2400 * (4 + 9 * 8));
    assert!(
        one == run_builtin("pour-box", &[], &box_pour, 1500, 2),
        "pour-box differs"
    );
    // A cylinder twice as tall, to hold 2100 spheres at once.
    let taller = [("0.06]", "0.12]"), ("0.058]", "0.118]")];
    let cylinder = [
        "particles.count=2100",
        "insertion.batch=0",
        "insertion.region_lo_m=[-0.012, -0.012, 0.002]",
        "insertion.region_hi_m=[0.012, 0.012, 0.118]",
    ];
    let one = run_builtin("pour-cylinder", &taller, &cylinder, 1500, 1);
    let two = run_builtin("pour-cylinder", &taller, &cylinder, 1500, 2);
    assert!(one == two, "pour-cylinder differs");
    // The Hooke law with fall speeds: all 3000 at once from a deeper region.
    let hooke = [
        "insertion.batch=0",
        "insertion.region_lo_m=[-9.0, -9.0, 0.5]",
    ];
    let one = run_builtin("pour-lammps", &[], &hooke, 1500, 1);
    let two = run_builtin("pour-lammps", &[], &hooke, 1500, 2);
    assert!(one == two, "pour-lammps differs");
}

#[test]
fn a_poured_cylinder_holds_every_sphere_and_its_bed_is_analysed() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bed");
    crate::granpack_cli()
        .args([
            "generate",
            "pour-cylinder",
            "-q",
            "--set",
            "particles.count=300",
        ])
        .args(["--set", "insertion.batch=150", "-o"])
        .arg(&out)
        .assert()
        .success();
    let opts = granpack::io::ReadOptions::default();
    let mut reader = granpack::io::DumpReader::open(&out.join("settled.dump"), opts).unwrap();
    let frame = reader.next_frame().unwrap().unwrap();
    assert_eq!(frame.simbox.periodic, [false; 3]);
    assert_eq!(frame.len(), 300);
    for (p, &r) in frame.positions.iter().zip(frame.radii.iter()) {
        let rho = (p[0] * p[0] + p[1] * p[1]).sqrt();
        // Inside the tube and above the floor, by no more than a small overlap.
        assert!(rho + r < 0.012 + 0.01 * r && p[2] - r > -0.01 * r, "{p:?}");
        assert!(p[2] < 0.02, "a sphere still in the air at {p:?}");
    }
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("settled.json")).unwrap()).unwrap();
    assert!(
        run["diagnostics"]["wall_contacts"].as_u64().unwrap() > 50,
        "{run}"
    );
    crate::granpack_cli()
        .arg("analyse")
        .arg(out.join("settled.dump"))
        .assert()
        .success();
    // The built-in timestep passes the pour's in-run check of its landings.
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(
        report["report"]["warnings"],
        serde_json::json!([]),
        "{report}"
    );
}

/// A pour checks dt against the Hertz time of its landings as it runs: twice pour-box's
/// timestep gives fewer than 10 steps per collision for a sphere landing at its fall speed.
#[test]
fn a_pour_whose_landings_are_under_resolved_is_warned_as_it_runs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bed");
    let run = crate::granpack_cli()
        .args(["generate", "pour-box", "-q", "--set", "particles.count=200"])
        .args([
            "--set",
            "growth.timestep_s=5e-5",
            "--set",
            "settle.max_steps=2000",
            "-o",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(run.status.success());
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    let warnings = report["report"]["warnings"].to_string();
    assert!(warnings.contains("dt/T_Hertz = "), "{warnings}");
    assert!(String::from_utf8_lossy(&run.stderr).contains("dt/T_Hertz"));
}

#[test]
fn a_study_over_friction_measures_each_settled_bed_in_its_region() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("study");
    let run = crate::granpack_cli()
        .args(["run", "pour-cylinder", "--set", "particles.count=600"])
        .args([
            "--set",
            "insertion.batch=300",
            "--friction",
            "0.2,0.8",
            "--seeds",
            "1",
            "-o",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{err}");
    assert!(
        err.contains("analysed in the region cylinder:z,0,0,0.012,0,0.06&bed:z,2d"),
        "{err}"
    );
    let mut table = csv::Reader::from_path(out.join("metrics.csv")).unwrap();
    let header = table.headers().unwrap().clone();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let rows: Vec<csv::StringRecord> = table.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), 2);
    let mut phi = Vec::new();
    for r in &rows {
        assert_eq!(&r[col("milestone")], "settled");
        assert_eq!(&r[col("grow_every")], "");
        assert!(r[col("region_resolved")].contains("&box:"), "{:?}", r);
        phi.push((
            r[col("friction")].parse::<f64>().unwrap(),
            r[col("region_phi")].parse::<f64>().unwrap(),
        ));
    }
    phi.sort_by(|a, b| a.0.total_cmp(&b.0));
    // A random bed's φ lies between random loose and close packing, and friction loosens it.
    assert!(
        phi.iter().all(|&(_, p)| (0.5..0.66).contains(&p)),
        "{phi:?}"
    );
    assert!(
        phi[1].1 < phi[0].1,
        "φ at μ 0.8 should be below φ at μ 0.2: {phi:?}"
    );
    assert!(out.join("charts/region_phi_hertz.svg").is_file());
    assert!(out
        .join("runs/hertz_e0.5_mu0.2_seed1/settled.dump")
        .is_file());
}

/// fix pour's batches go in short once the bed reaches into the region; a run that ends
/// before the rest are in says how many are missing.
#[test]
fn a_pour_that_ends_with_spheres_still_to_insert_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let run = crate::granpack_cli()
        .args(["generate", "pour-box", "-q", "-o"])
        .arg(dir.path())
        .args([
            "--set",
            "particles.count=1000",
            "--set",
            "box.lo_m=[-0.012, -0.012, 0.0]",
            "--set",
            "box.hi_m=[0.012, 0.012, 0.019]",
            "--set",
            "walls=[{kind=\"plane\", point_m=[0.0, 0.0, 0.0], normal=[0.0, 0.0, 1.0]}]",
            "--set",
            "insertion.region_lo_m=[-0.012, -0.012, 0.008]",
            "--set",
            "insertion.region_hi_m=[0.012, 0.012, 0.0175]",
            "--set",
            "insertion.batch=250",
            "--set",
            "insertion.every_steps=920",
            "--set",
            "insertion.fallen_from_top=true",
            "--set",
            "settle.max_steps=3000",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{err}");
    assert!(
        err.contains("spheres were still to be inserted") && err.contains("goes in short"),
        "{err}"
    );
    let dump = std::fs::read_to_string(dir.path().join("settled.dump")).unwrap();
    let atoms: usize = dump.lines().nth(3).unwrap().trim().parse().unwrap();
    assert!(atoms > 500 && atoms < 1000, "{atoms}");
}

#[test]
fn a_pour_too_shallow_for_its_bed_region_is_refused_before_it_runs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("study");
    let run = crate::granpack_cli()
        .args([
            "run",
            "pour-box",
            "--set",
            "particles.count=1000",
            "--set",
            "insertion.batch=500",
            "-o",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{err}");
    assert!(
        err.contains("at most 2.05 d deep") && err.contains("needs 4.00 d"),
        "{err}"
    );
    assert!(!out.join("runs").exists());
}

#[test]
fn pour_sections_and_growth_keys_do_not_mix() {
    let pour = granpack::sim::builtin::builtin("pour-box").unwrap();
    for (set, needle) in [
        (
            "growth.grow_every=100",
            "growth.grow_every does not apply to a pour scene",
        ),
        (
            "output.milestones=[0.5]",
            "output.milestones does not apply",
        ),
        ("box.hi_m=[0.02, 0.03, 0.03]", "equally long"),
        (
            "box.hi_m=[0.02, 0.02, 0.038]",
            "shorter than the periodic axes",
        ),
        ("insertion.region_hi_m=[0.02, 0.02, 0.05]", "inside the box"),
        ("gravity.g_m_s2=0", "gravity"),
        ("settle.max_steps=5000", "before the last batch"),
        ("box.boundary=[\"p\", \"q\", \"f\"]", "box boundary"),
    ] {
        let e = pour.load(&[set.to_string()]).unwrap_err().to_string();
        assert!(e.contains(needle), "{set}: {e}");
    }
    // fix pour's batch falls along an axis.
    let e = granpack::sim::builtin::builtin("pour-lammps")
        .unwrap()
        .load(&["gravity.direction=[0.1, 0.0, -1.0]".to_string()])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("insertion.fallen_from_top") && e.contains("not along one"),
        "{e}"
    );
    // ... and its heights reach the region's top face, here within a radius of the lid.
    let e = pour
        .load(&[
            "insertion.fallen_from_top=true".to_string(),
            "insertion.region_hi_m=[0.02, 0.02, 0.0295]".to_string(),
        ])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("closer to a wall than the largest radius"),
        "{e}"
    );
    assert!(pour
        .load(&["insertion.fallen_from_top=true".to_string()])
        .is_ok());
    let e = Scene::from_toml("t", "[gravity]\ng_m_s2 = 9.81\n", &[])
        .unwrap_err()
        .to_string();
    assert!(e.contains("[gravity] apply to pour scenes only"), "{e}");
    let e = Scene::from_toml("t", "[[walls]]\nkind = \"sphere\"\n", &[])
        .unwrap_err()
        .to_string();
    assert!(e.contains("sphere"), "{e}");
}

#[test]
fn the_schedule_of_a_pour_is_its_plan() {
    let out = crate::granpack_cli()
        .args(["schedule", "pour-box"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success());
    for needle in [
        "pour: 3000 spheres",
        "(p p f), 2 wall(s)",
        "4 batch(es) of up to 750, every 2500 steps (the last at step 7500)",
        "placed uniformly",
        "or at step 200000",
        "the region bed:z",
        "the run checks dt/T_Hertz every 100 steps with contacts, the fastest sphere falling onto spheres at rest",
    ] {
        assert!(text.contains(needle), "{needle}: {text}");
    }
    assert!(!text.contains("Rgrowrate"), "{text}");
    // A Hooke pour's timestep against its contact time π/√(k_n/m* − γ_n²/4), no material.
    let out = crate::granpack_cli()
        .args(["schedule", "pour-lammps"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let m = std::f64::consts::PI / 6.0;
    let t_c = std::f64::consts::PI / (2000.0 / (m / 2.0) - 625.0f64).sqrt();
    let ratio = granpack::numbers::sig(0.001 / t_c, 3);
    assert!(
        text.contains(&format!("dt/t_c {ratio} ")),
        "{ratio}: {text}"
    );
    assert!(!text.contains("Rayleigh"), "{text}");
    assert!(
        text.contains("8 batch(es) of up to 402, every 3162 steps")
            && text.contains("going in short"),
        "{text}"
    );
}

#[test]
fn hooke_keys_and_material_keys_do_not_mix() {
    let hooke = "[contact]\nmodel = \"hooke\"\nnormal_stiffness_n_m = 100.0\n";
    let e = Scene::from_toml("t", hooke, &[]).unwrap_err().to_string();
    assert!(e.contains("contact.normal_damping_per_s is missing"), "{e}");
    let with_damping = format!("{hooke}normal_damping_per_s = 1.0\n");
    let e = Scene::from_toml("t", &with_damping, &["material.restitution=0.3".into()])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("material.restitution = 0.3 has no effect"),
        "{e}"
    );
    let e = Scene::from_toml("t", "", &["contact.normal_stiffness_n_m=100".into()])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("is a parameter of contact.model = \"hooke\""),
        "{e}"
    );
    // A timestep above a tenth of the contact time is refused, naming it.
    let e = Scene::from_toml("t", &with_damping, &["growth.timestep_s=1e-3".into()])
        .unwrap_err()
        .to_string();
    assert!(e.contains("Hooke contact time"), "{e}");
}
