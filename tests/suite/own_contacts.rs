//! granpack's own contact files (`output.contacts`): each sphere's contact forces add up to the
//! net force its engine used less gravity, recording them changes no byte of a run, and the
//! analyser reads the files the generator writes.

use granpack::sim::{self, Scene, Stepper};

/// A pour of 150 frictional spheres of radii 0.8–1 mm onto a floor, stopped while they land.
const SMALL_POUR: &str = r#"
seed = 3
[particles]
count = 150
radius_m = 1e-3
density_kg_m3 = 2500.0
radius_distribution = { kind = "uniform", min_m = 0.8e-3, max_m = 1.0e-3 }
[material]
youngs_modulus_pa = 5e6
poisson_ratio = 0.45
restitution = 0.5
[contact]
model = "hertz"
tangential = "history"
friction_coefficient = 0.5
[growth]
timestep_s = 2e-5
[box]
lo_m = [-0.008, -0.008, 0.0]
hi_m = [0.008, 0.008, 0.011]
boundary = ["p", "p", "f"]
[gravity]
g_m_s2 = 9.81
direction = [0.0, 0.0, -1.0]
[[walls]]
kind = "plane"
point_m = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
[insertion]
region_lo_m = [-0.008, -0.008, 0.001]
region_hi_m = [0.008, 0.008, 0.0105]
batch = 150
velocity_m_s = [0.0, 0.0, 0.0]
[settle]
max_steps = 3000
[output]
contacts = true
"#;

/// Growth scenes that record their contacts: the reference kernel with cohesion (attractive
/// forces), and polydisperse spheres with LIGGGHTS' and LAMMPS' friction.
fn growths() -> Vec<Scene> {
    let base = [
        "particles.count=150",
        "output.contacts=true",
        "output.milestones=[0.7]",
        "growth.alpha_target=0.7",
        "growth.grow_steps=20000",
    ];
    let extra: [&[&str]; 3] = [
        &["contact.model=hertz+sjkr"],
        &[
            "contact.tangential=history",
            "contact.friction_coefficient=0.5",
        ],
        &[
            "contact.tangential=mindlin",
            "particles.radius_distribution={ kind = \"uniform\", min_m = 1.6e-6, max_m = 2e-6 }",
        ],
    ];
    extra
        .iter()
        .map(|e| {
            let sets: Vec<String> = base.iter().chain(e.iter()).map(|s| s.to_string()).collect();
            Scene::from_toml("reference", "", &sets).unwrap()
        })
        .collect()
}

fn run_to_end(sim: &mut dyn Stepper) {
    while sim.step_index() < sim.total_steps() && !sim.settled() {
        sim.step().unwrap();
    }
}

/// Each sphere's net force less gravity against the sum of its recorded contact forces (the
/// force on id1, its opposite on id2), sphere by sphere, to 1e-12 of the sum of the contact
/// forces' lengths; spheres touching the floor (whose wall force no contact file holds) are
/// left out. Returns the spheres compared that have contacts.
fn contact_sums_match(sim: &dyn Stepper, scene: &Scene) -> usize {
    let contacts = sim
        .contacts_by_id()
        .expect("the scene records its contacts");
    let (ids, x, _) = sim.state_by_id();
    let radii = sim.radii_by_id();
    let net = sim.forces_by_id();
    let n = ids.len();
    let row = |id: u32| ids.binary_search(&id).unwrap();
    let (mut sum, mut scale) = (vec![[0.0; 3]; n], vec![0.0; n]);
    for c in &contacts {
        let (a, b) = (row(c.ids[0]), row(c.ids[1]));
        let length = c.force_n.iter().map(|f| f * f).sum::<f64>().sqrt();
        for k in 0..3 {
            sum[a][k] += c.force_n[k];
            sum[b][k] -= c.force_n[k];
        }
        scale[a] += length;
        scale[b] += length;
        // The normal part is the force's projection on the line of centres.
        let t: Vec<f64> = (0..3).map(|k| c.force_n[k] - c.normal_force_n[k]).collect();
        let along: f64 = t.iter().zip(&c.normal_force_n).map(|(t, n)| t * n).sum();
        assert!(along.abs() <= 1e-12 * length * length, "{c:?}");
    }
    let gravity = scene.gravity.as_ref().map_or([0.0; 3], |g| g.vector_m_s2());
    let density = scene.particles.density_kg_m3;
    let mut compared = 0;
    for i in 0..n {
        if scene.is_pour() && x[i][2] - radii[i] <= 0.0 {
            continue;
        }
        let m = density * 4.0 / 3.0 * std::f64::consts::PI * radii[i].powi(3);
        for k in 0..3 {
            let pairs = net[i][k] - m * gravity[k];
            let bound = 1e-12 * scale[i] + 1e-12 * (m * gravity[k]).abs();
            assert!(
                (pairs - sum[i][k]).abs() <= bound,
                "sphere {}: net less gravity {pairs:e}, contacts {:e}",
                ids[i],
                sum[i][k]
            );
        }
        compared += usize::from(scale[i] > 0.0);
    }
    compared
}

#[test]
fn each_spheres_recorded_contact_forces_add_up_to_its_net_force_less_gravity() {
    for scene in growths() {
        let mut sim = sim::build(&scene, scene.engine.options()).unwrap();
        run_to_end(sim.as_mut());
        let compared = contact_sums_match(sim.as_ref(), &scene);
        assert!(
            compared > 100,
            "{} has {compared} spheres in contact",
            sim.kernel()
        );
    }
    let pour = Scene::from_toml("small pour", SMALL_POUR, &[]).unwrap();
    let mut sim = sim::build(&pour, pour.engine.options()).unwrap();
    run_to_end(sim.as_mut());
    let compared = contact_sums_match(sim.as_ref(), &pour);
    assert!(
        compared > 30,
        "the pour has {compared} spheres in contact off the floor"
    );
}

/// The files of `granpack generate` in `dir`, by name, and their bytes.
fn generated(
    scene: &std::path::Path,
    sets: &[&str],
    threads: &str,
    dir: &std::path::Path,
) -> Vec<(String, Vec<u8>)> {
    let mut cmd = crate::granpack_cli();
    cmd.args(["--threads", threads, "generate"])
        .arg(scene)
        .arg("--out")
        .arg(dir)
        .arg("-q");
    for s in sets {
        cmd.args(["--set", s]);
    }
    cmd.assert().success();
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "dump"))
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect();
    files.sort();
    files
}

#[test]
fn recording_contacts_changes_no_byte_and_the_analyser_reads_what_the_generator_writes() {
    let tmp = tempfile::tempdir().unwrap();
    let pour = tmp.path().join("pour.toml");
    std::fs::write(&pour, SMALL_POUR).unwrap();
    let off = generated(
        &pour,
        &["output.contacts=false"],
        "1",
        &tmp.path().join("off"),
    );
    let on = generated(&pour, &[], "1", &tmp.path().join("on"));
    let two = generated(&pour, &[], "2", &tmp.path().join("two"));
    assert_eq!(on, two, "the same bytes on one thread and two");
    let names: Vec<&str> = on.iter().map(|f| f.0.as_str()).collect();
    assert_eq!(names, ["settled.contacts.dump", "settled.dump"]);
    assert_eq!(
        off,
        on[1..],
        "recording the contacts changes no byte of the snapshot"
    );
    let dir = tmp.path().join("on");
    let out = crate::granpack_cli()
        .arg("analyse")
        .arg(dir.join("settled.dump"))
        .arg("--contacts")
        .arg(dir.join("settled.contacts.dump"))
        .args(["--json", "-q"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let load = &v["frames"][0]["load"];
    let header = granpack::io::contacts::FIRST_ENTRY_LINE - 1;
    let entries = std::str::from_utf8(&on[0].1).unwrap().lines().count() - header;
    assert_eq!(load["contacts"].as_f64().unwrap(), entries as f64, "{load}");
    assert_eq!(load["neighbour_pairs"].as_u64().unwrap(), 0);
}
