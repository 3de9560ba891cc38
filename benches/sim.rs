//! Contact kernel cost per contact for each compiled combination, against baselines in the
//! same run.
//!
//! State: 4000 spheres of a dense random packing (φ 0.62 at contact), radius raised by 6 % so
//! that every sphere touches ~7 others (nominal φ ≈ 0.74, δ/d up to a few per cent, as in the
//! dense end of a growth run), random velocities of 0.05 m/s so that damping does work.
//!
//! - `kernel/<law>`: one full contact stage (all listed pairs, serial Newton kernel);
//!   reported per contact by dividing by the contacts found (printed once).
//! - baseline `hertz/damped-with-e=1/none`: the damped kernel run with e = 1 — the same
//!   forces as `hertz/elastic/none`, paying for the damping term it does not need, i.e. what a
//!   kernel with run-time switches would cost.
//! - `kernel/parallel hertz/damped/none`: the two half-box pair segments on two threads (the
//!   pairs across the halves after), on however many threads rayon has.
//!
//! - `individual/<law>`: the same stage through the `Individual` kernel (each sphere its own
//!   radius and mass, tangential histories and torques): the pour's Hooke law and frictional
//!   Hertz, both with LIGGGHTS' `tangential history` at μ 0.5.
//!
//! Whole runs (the reference scene, 10³–10⁵ spheres, 1 and 2 threads) are timed by
//! `scripts/bench_sim.sh`, too long for criterion's repetitions.
//! Run: `cargo bench --bench sim`.

use criterion::{criterion_group, criterion_main, Criterion};
use granpack::sim::contact::{
    effective_modulus_pa, Cohesion, ContactLaw, Damping, Elastic, NoCohesion, Sjkr, Sjkr2,
    Viscoelastic,
};
use granpack::sim::contact::{HistoryFriction, Tangential};
use granpack::sim::kernel::Kernel;
use granpack::sim::normal::{Hertz, Hooke, NormalLaw};
use granpack::sim::{EngineOptions, Scene, Simulation};
use granpack::synth::dense_random_packing;
use rand::{Rng, SeedableRng};

const N: usize = 4000;
const DIAMETER_M: f64 = 8e-5;

fn state() -> (Scene, Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let frame = dense_random_packing(N, 0.62, 5, 400);
    let edge = frame.simbox.lengths()[0] * DIAMETER_M;
    let radius = 0.5 * 1.06 * DIAMETER_M;
    let mut scene = Scene::default();
    scene.particles.count = N;
    scene.particles.radius_m = radius;
    // The box edge follows from count, radius and alpha_start.
    scene.growth.alpha_start =
        N as f64 * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3) / edge.powi(3);
    scene.growth.alpha_target = scene.growth.alpha_start;
    scene.output.milestones.clear();
    let x = frame
        .positions
        .iter()
        .map(|p| p.map(|c| c * DIAMETER_M))
        .collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let v = (0..N)
        .map(|_| [0, 1, 2].map(|_| 0.05 * (2.0 * rng.random::<f64>() - 1.0)))
        .collect();
    (scene, x, v)
}

/// Every stage on one thread unless a benchmark asks for two.
const SERIAL: EngineOptions = EngineOptions {
    parallel_min_particles: Some(usize::MAX),
    parallel_min_pairs: 0,
};

/// One contact stage of `sim` as the benchmark `label` (its contacts and listed pairs printed
/// once, to turn the time into a cost per contact).
fn bench_stage<K: Kernel>(c: &mut Criterion, label: &str, mut sim: Simulation<K>) {
    sim.compute_forces();
    let (contacts, _) = sim.last_contacts();
    let pairs = sim.verlet_list().pairs();
    eprintln!("{label}: {contacts} contacts, {pairs} listed pairs");
    c.bench_function(label, |b| b.iter(|| sim.compute_forces()));
}

fn bench_law<D: Damping, C: Cohesion>(c: &mut Criterion, name: &str, d: D, co: C, parallel: bool) {
    let (scene, x, v) = state();
    let y = effective_modulus_pa(5e6, 0.45);
    let law = ContactLaw::new(y, d, co, scene.particles.radius_m, 1.0);
    let mut sim = Simulation::identical(&scene, law, x, v, SERIAL);
    if parallel {
        sim.set_parallel(true);
    }
    bench_stage(c, &format!("kernel/{name}"), sim);
}

fn bench_individual<N: NormalLaw, T: Tangential>(c: &mut Criterion, name: &str, laws: (N, T)) {
    let (scene, x, v) = state();
    let radii = vec![scene.particles.radius_m; N];
    let laws = (laws.0, NoCohesion, laws.1);
    let sim = Simulation::individual(&scene, laws, radii, x, v, SERIAL);
    bench_stage(c, &format!("individual/{name}"), sim);
}

fn kernels(c: &mut Criterion) {
    let friction = HistoryFriction { mu: 0.5 };
    let hooke = Hooke {
        kn_n_m: 2000.0,
        kt_n_m: 2000.0 * 2.0 / 7.0,
        gamma_n_per_s: 50.0,
        gamma_t_per_s: 25.0,
    };
    bench_individual(c, "hooke/damped/none/history", (hooke, friction));
    let hertz = Hertz::on_material(5e6, 0.45, Viscoelastic::new(0.5));
    bench_individual(c, "hertz/damped/none/history", (hertz, friction));
    let e = 0.5;
    let k = 3e5;
    bench_law(c, "hertz/elastic/none", Elastic, NoCohesion, false);
    bench_law(
        c,
        "hertz/damped/none",
        Viscoelastic::new(e),
        NoCohesion,
        false,
    );
    bench_law(c, "hertz/elastic/sjkr", Elastic, Sjkr { k_j_m3: k }, false);
    bench_law(
        c,
        "hertz/damped/sjkr",
        Viscoelastic::new(e),
        Sjkr { k_j_m3: k },
        false,
    );
    bench_law(
        c,
        "hertz/elastic/sjkr2",
        Elastic,
        Sjkr2 { k_j_m3: k },
        false,
    );
    bench_law(
        c,
        "hertz/damped/sjkr2",
        Viscoelastic::new(e),
        Sjkr2 { k_j_m3: k },
        false,
    );
    bench_law(
        c,
        "baseline hertz/damped-with-e=1/none",
        Viscoelastic::new(1.0),
        NoCohesion,
        false,
    );
    bench_law(
        c,
        "parallel hertz/damped/none",
        Viscoelastic::new(e),
        NoCohesion,
        true,
    );
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(2)).warm_up_time(std::time::Duration::from_millis(500));
    targets = kernels
}
criterion_main!(benches);
