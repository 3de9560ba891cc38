//! Every integration test in one crate (one binary to link), a module per area; the crate is
//! the command line's (cli/Cargo.toml), and every path in it starts from the top folder.

mod beds;
mod brute_force;
mod centres;
mod cli;
mod cli_generate;
mod cli_run;
mod edge;
mod export;
mod fabric;
mod first_use;
mod flag_names;
mod friction;
mod fuzz_inputs;
mod golden;
mod input_defects;
mod jamming;
mod lattices;
mod layers;
mod own_contacts;
mod polydisperse;
mod pour;
mod reader;
mod schema_names;
mod shard_merge;
mod sim;
mod single_files;
mod sizes;
mod tilted;
mod unix;
mod voronoi_regions;
mod walls;

/// The repository's top folder, which the relative paths of the tests (fixtures/…, docs/…)
/// start from: the tests belong to the command line's package, in cli/.
pub const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/..");

/// The `granpack` binary (assert_cmd), run from the repository's top folder.
pub fn granpack_cli() -> assert_cmd::Command {
    let mut c = assert_cmd::Command::cargo_bin("granpack").unwrap();
    c.current_dir(ROOT);
    c
}

/// The `granpack` binary (std), run from the repository's top folder.
pub fn granpack_process() -> std::process::Command {
    let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_granpack"));
    c.current_dir(ROOT);
    c
}

/// Every `.rs` file below `dir`, recursively.
pub fn rust_files(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(rust_files(&p));
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
    out
}

/// One fourth-order Runge–Kutta step of x'' = accel(x, x') from (x, x'), step h: the
/// independent integrator the contact tests compare the engine with.
pub fn rk4_step(x: f64, v: f64, h: f64, accel: impl Fn(f64, f64) -> f64) -> (f64, f64) {
    let k1 = (v, accel(x, v));
    let k2 = (
        v + 0.5 * h * k1.1,
        accel(x + 0.5 * h * k1.0, v + 0.5 * h * k1.1),
    );
    let k3 = (
        v + 0.5 * h * k2.1,
        accel(x + 0.5 * h * k2.0, v + 0.5 * h * k2.1),
    );
    let k4 = (v + h * k3.1, accel(x + h * k3.0, v + h * k3.1));
    (
        x + h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0),
        v + h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1),
    )
}

/// The Hertz law of `scene`'s material with damping `d`.
pub fn hertz_of<D: granpack::sim::contact::Damping>(
    scene: &granpack::sim::Scene,
    d: D,
) -> granpack::sim::normal::Hertz<D> {
    let m = &scene.material;
    granpack::sim::normal::Hertz::on_material(m.youngs_modulus_pa, m.poisson_ratio, d)
}
