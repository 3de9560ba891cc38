//! The contact fabric and the load through the whole analysis: exact lattices, a region's
//! half-counted boundary contacts, thread counts, contact files paired with atom dumps and the
//! command line's record, columns and errors. (The agreement with LAMMPS `compute fabric` and
//! its virial is python/tests/test_fabric.py.)

use granpack::analysis::frame::FrameAnalysis;
use granpack::analysis::region::Region;
use granpack::analysis::settings::AnalysisSettings;
use granpack::{Frame, SimBox};

/// A simple cubic lattice of `k`³ spheres of diameter 1 at spacing 1 (every sphere touching
/// six), periodic, with the z spacing `lz` (≥ 1: the z neighbours then only touch at 1).
fn cubic(k: usize, lz: f64) -> Frame {
    let mut pos = Vec::new();
    for z in 0..k {
        for y in 0..k {
            for x in 0..k {
                pos.push([x as f64 + 0.5, y as f64 + 0.5, (z as f64 + 0.5) * lz]);
            }
        }
    }
    let (l, n) = (k as f64, pos.len());
    let simbox = SimBox::new([0.0; 3], [l, l, l * lz], [true; 3]);
    Frame::new(simbox, pos, vec![0.5; n])
}

fn fabric_of(frame: &Frame, region: Option<&str>) -> granpack::analysis::fabric::Fabric {
    let settings = AnalysisSettings {
        fabric: true,
        region: region.map(|r| r.parse::<Region>().unwrap()),
        ..Default::default()
    };
    FrameAnalysis::compute(frame, &settings)
        .unwrap()
        .fabric
        .expect("asked for")
}

#[test]
fn a_cubic_lattice_is_isotropic_and_a_region_counts_its_boundary_contacts_half() {
    let f = fabric_of(&cubic(6, 1.0), None);
    assert_eq!(f.contacts, 3.0 * 216.0);
    for k in 0..6 {
        let iso = if k < 3 { 1.0 / 3.0 } else { 0.0 };
        assert!((f.fabric[k] - iso).abs() < 1e-15, "{f:?}");
        assert!(f.contact_tensor[k].abs() < 1e-14 && f.branch_tensor[k].abs() < 1e-13);
    }
    // One layer of 36: each has four contacts inside it (whole) and two with the layers above
    // and below (half each), so 36 · 6 / 2 contact ends' worth, where whole contacts would
    // give 36 · 4 / 2 + 36 · 2.
    let layer = fabric_of(&cubic(6, 1.0), Some("box:0,6,0,6,2,3"));
    assert_eq!(layer.contacts, 36.0 * 6.0 / 2.0);
    assert!((layer.fabric[2] - 1.0 / 3.0).abs() < 1e-15);
}

#[test]
fn a_lattice_stretched_along_z_keeps_only_its_horizontal_contacts() {
    // At spacing 1.01 along z the z neighbours are apart: four contacts per sphere, in the
    // x-y plane, so φ = diag(½, ½, 0) and a_c = (15/2) diag(1/6, 1/6, −1/3), a = 5/2.
    let f = fabric_of(&cubic(5, 1.01), None);
    assert_eq!(f.contacts, 2.0 * 125.0);
    let expect = [1.25, 1.25, -2.5, 0.0, 0.0, 0.0];
    for k in 0..6 {
        assert!((f.contact_tensor[k] - expect[k]).abs() < 1e-13, "{f:?}");
    }
    assert!((f.anisotropy - 2.5).abs() < 1e-13);
    assert_eq!(f.principal.values[2], 0.0);
    assert_eq!(f.principal.axes[2], [0.0, 0.0, 1.0]);
}

#[test]
fn fabric_record_and_columns_are_the_same_on_one_thread_and_two() {
    let run = |threads: &str| {
        let dir = tempfile::tempdir().unwrap();
        let o = crate::granpack_cli()
            .args(["--threads", threads, "analyse", "fixtures/dense_2000.dump"])
            .args(["--fabric", "-q", "--out"])
            .arg(dir.path())
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let read = |f: &str| std::fs::read_to_string(dir.path().join(f)).unwrap();
        (read("summary.json"), read("metrics.csv"))
    };
    let (one, two) = (run("1"), run("2"));
    assert_eq!(one, two);
    let v: serde_json::Value = serde_json::from_str(&one.0).unwrap();
    let f = &v["frames"][0]["fabric"];
    let trace: f64 = (0..3).map(|k| f["fabric"][k].as_f64().unwrap()).sum();
    assert!((trace - 1.0).abs() < 1e-12, "{f}");
    let header = one.1.lines().next().unwrap();
    for column in ["fabric_contacts", "fabric_anisotropy", "branch_anisotropy"] {
        assert!(header.split(',').any(|c| c == column), "{header}");
    }
    // A random packing of 2000: anisotropic only by its finite number of contacts.
    let a = f["anisotropy"].as_f64().unwrap();
    assert!(a > 0.0 && a < 0.2, "{a}");
}

/// A simple cubic lattice of 4³ spheres at spacing 1 as an atom dump at `timestep`, and its
/// contact file in LAMMPS' layout (entry index, the two ids, distance, normal and tangential
/// force columns of computes `pi` and `pf`): the contacts along x and y pressed with force 1,
/// along z with 2, and one neighbour pair of zero force.
pub(crate) fn loaded_lattice(dir: &std::path::Path, timestep: u64) -> (std::path::PathBuf, String) {
    let frame = Frame {
        timestep,
        ..cubic(4, 1.0)
    };
    let atoms = dir.join(format!("atoms.{timestep}.dump"));
    let mut w = std::fs::File::create(&atoms).unwrap();
    granpack::io::write_dump_frame(&mut w, &frame, None, None, granpack::io::NumberStyle::Full)
        .unwrap();
    let id = |x: usize, y: usize, z: usize| 1 + (x % 4) + 4 * (y % 4) + 16 * (z % 4);
    let mut entries = Vec::new();
    for z in 0..4 {
        for y in 0..4 {
            for x in 0..4 {
                // The force on the first sphere by its +axis neighbour pushes it along -axis.
                let push = [
                    (id(x + 1, y, z), [-1.0, 0.0, 0.0]),
                    (id(x, y + 1, z), [0.0, -1.0, 0.0]),
                    (id(x, y, z + 1), [0.0, 0.0, -2.0]),
                ];
                for (other, f) in push {
                    entries.push(format!(
                        "{} {other} 1 {} {} {} 0 0 0",
                        id(x, y, z),
                        f[0],
                        f[1],
                        f[2]
                    ));
                }
            }
        }
    }
    entries.push(format!("{} {} 1.41 0 0 0 0 0 0", id(0, 0, 0), id(1, 1, 0)));
    let mut text = format!(
        "ITEM: TIMESTEP\n{timestep}\nITEM: NUMBER OF ENTRIES\n{}\nITEM: BOX BOUNDS pp pp pp\n0 4\n0 4\n0 4\nITEM: ENTRIES index c_pi[1] c_pi[2] c_pf[1] c_pf[2] c_pf[3] c_pf[4] c_pf[5] c_pf[6] c_pf[7]\n",
        entries.len()
    );
    for (k, e) in entries.iter().enumerate() {
        text += &format!("{} {e}\n", k + 1);
    }
    (atoms, text)
}

pub(crate) const COLUMNS: &str = "id1=c_pi[1],id2=c_pi[2],fnx=c_pf[2],fny=c_pf[3],fnz=c_pf[4],ftx=c_pf[5],fty=c_pf[6],ftz=c_pf[7]";

fn analyse_with(atoms: &[&std::path::Path], contacts: &[&std::path::Path]) -> std::process::Output {
    crate::granpack_cli()
        .arg("analyse")
        .args(atoms)
        .arg("--contacts")
        .args(contacts)
        .args(["--contact-columns", COLUMNS, "--json", "-q"])
        .output()
        .unwrap()
}

#[test]
fn a_lattice_under_uniaxial_load_has_the_exact_stress_tensors_and_distribution() {
    let dir = tempfile::tempdir().unwrap();
    let (atoms, text) = loaded_lattice(dir.path(), 100);
    // Compressed, as a user's files often are.
    let pairs = dir.path().join("pairs.dump.gz");
    let mut gz =
        flate2::write::GzEncoder::new(std::fs::File::create(&pairs).unwrap(), Default::default());
    std::io::Write::write_all(&mut gz, text.as_bytes()).unwrap();
    gz.finish().unwrap();
    let o = analyse_with(&[&atoms], &[&pairs]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let (load, fabric) = (&v["frames"][0]["load"], &v["frames"][0]["fabric"]);
    let get = |x: &serde_json::Value| x.as_f64().unwrap();
    assert_eq!(
        (get(&load["contacts"]), load["neighbour_pairs"].as_u64()),
        (192.0, Some(1))
    );
    // σ = (1/V) Σ l ⊗ f over 64 contacts per axis, V = 64: diag(1, 1, 2); p = 4/3, q = 1.
    let stress: Vec<f64> = load["stress"].as_array().unwrap().iter().map(get).collect();
    assert_eq!(stress, vec![1.0, 1.0, 2.0, 0.0, 0.0, 0.0]);
    assert!((get(&load["pressure"]) - 4.0 / 3.0).abs() < 1e-15);
    assert!((get(&load["q_over_p"]) - 0.75).abs() < 1e-15);
    // Isotropic normals: X_n = diag(1, 1, 2)/3, so the normal-force tensor is
    // 15/(2 · 4/3) (X_n − (4/9) I) = diag(−5/8, −5/8, 5/4); no tangential force.
    let normal: Vec<f64> = fabric["normal_force_tensor"]
        .as_array()
        .unwrap()
        .iter()
        .map(get)
        .collect();
    for (k, e) in [-0.625, -0.625, 1.25, 0.0, 0.0, 0.0].iter().enumerate() {
        assert!((normal[k] - e).abs() < 1e-14, "{normal:?}");
    }
    // ⟨f⟩ = 4/3: the z contacts are the strong third, carrying half the force, all along z
    // (anisotropy 5); f/⟨f⟩ is 3/4 or 3/2, so the tail's β = 1/(3/2 − 1) = 2.
    assert!((get(&load["strong_contact_share"]) - 1.0 / 3.0).abs() < 1e-15);
    assert!((get(&load["strong_force_share"]) - 0.5).abs() < 1e-15);
    assert!((get(&load["strong_anisotropy"]) - 5.0).abs() < 1e-12);
    let p = &load["force_distribution"];
    assert!((get(&p["tail_beta"]) - 2.0).abs() < 1e-12, "{p}");
    let density: Vec<f64> = p["density"].as_array().unwrap().iter().map(get).collect();
    assert!(
        (density[7] - 2.0 / 3.0 / 0.1).abs() < 1e-9 && (density[15] - 1.0 / 3.0 / 0.1).abs() < 1e-9,
        "{density:?}"
    );
    assert!((get(&p["tail_share"]) - 1.0 / 3.0).abs() < 1e-15, "{p}");
    // With --out: the same bins in force_distribution.csv, the tail's fit over each bin above
    // the mean (1/3)(e^(−2(lo − 1)) − e^(−2(hi − 1)))/0.1, and its log-linear chart.
    let out = dir.path().join("out");
    let o = crate::granpack_cli()
        .arg("analyse")
        .arg(&atoms)
        .arg("--contacts")
        .arg(&pairs)
        .args(["--contact-columns", COLUMNS, "-q", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("force_distribution.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 16, "{csv}");
    assert_eq!(&rows[7][..3], ["0", "0.7", "0.8"]);
    assert!((rows[7][3].parse::<f64>().unwrap() - 2.0 / 3.0 / 0.1).abs() < 1e-9);
    assert_eq!(rows[7][4], "", "no fit below the mean");
    let fit = |lo: f64| (1.0 / 3.0) * ((-2.0 * (lo - 1.0)).exp() - (-2.0 * (lo - 0.9)).exp()) / 0.1;
    for (k, row) in rows.iter().enumerate().skip(10) {
        let got: f64 = row[4].parse().unwrap();
        assert!((got - fit(k as f64 / 10.0)).abs() < 1e-12, "{row:?}");
    }
    let svg = std::fs::read_to_string(out.join("force_distribution.svg")).unwrap();
    assert!(svg.contains("log₁₀ P(f/⟨f⟩)"), "no log-linear axis");
    // The lattice's normals: 2/3 horizontal (the first of 18 equal solid angles, 12 times the
    // isotropic density), 1/3 vertical (the last, 6 times); the rose draws them.
    let csv = std::fs::read_to_string(out.join("contact_orientation.csv")).unwrap();
    let density: Vec<f64> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(5).unwrap().parse().unwrap())
        .collect();
    let mut want = vec![0.0; 18];
    (want[0], want[17]) = (12.0, 6.0);
    assert_eq!(density, want);
    assert!(out.join("contact_rose.svg").is_file() && out.join("contact_rose.png").is_file());
}

#[test]
fn contact_files_pair_with_atom_frames_by_timestep_and_name_what_is_missing() {
    let dir = tempfile::tempdir().unwrap();
    let (a100, t100) = loaded_lattice(dir.path(), 100);
    let (a200, t200) = loaded_lattice(dir.path(), 200);
    // Two contact files given out of order: sorted by timestep like the atom files.
    let (p100, p200) = (dir.path().join("pairs.100"), dir.path().join("pairs.200"));
    std::fs::write(&p100, &t100).unwrap();
    std::fs::write(&p200, &t200).unwrap();
    let o = analyse_with(&[&a100, &a200], &[&p200, &p100]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["frames"][1]["load"]["contacts"], 192.0);
    // A contact frame no atom frame takes is said.
    let o = analyse_with(&[&a100], &[&p100, &p200]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        o.status.success()
            && err.contains("1 contact frames matched no atom frame (timesteps 200)"),
        "{err}"
    );
    // An atom frame whose timestep no contact file has is named.
    let o = analyse_with(&[&a100, &a200], &[&p100]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("timestep 200") && err.contains("atoms.200.dump frame 0"),
        "{err}"
    );
    // An id the atom dump lacks is named with its line.
    let bad = dir.path().join("pairs.bad");
    std::fs::write(&bad, t100.replacen("\n1 1 2 ", "\n1 1 999 ", 1)).unwrap();
    let o = analyse_with(&[&a100], &[&bad]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("pairs.bad:10: particle id 999 is not in"),
        "{err}"
    );
    // A bad number is refused with its file and line.
    std::fs::write(&bad, t100.replacen("\n2 1 ", "\n2 x ", 1)).unwrap();
    let o = analyse_with(&[&a100], &[&bad]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("pairs.bad:11: column 2: expected a finite number"),
        "{err}"
    );
}

#[test]
fn with_voronoi_cells_a_particles_stress_is_over_its_cell_and_adds_up_to_the_packings() {
    // The loaded lattice's every sphere carries r Σ n⊗f = diag(1, 1, 2) (two contacts per axis,
    // r = ½, forces 1, 1, 2): over its unit cube cell σ_p = diag(1, 1, 2), the packing's own
    // stress, so σ₁ = 2; over its sphere (π/6) σ₁ = 12/π.
    let dir = tempfile::tempdir().unwrap();
    let (atoms, text) = loaded_lattice(dir.path(), 100);
    let pairs = dir.path().join("pairs.dump");
    std::fs::write(&pairs, text).unwrap();
    let sigma1 = |voronoi: bool| {
        let out = dir.path().join(format!("out_{voronoi}"));
        let mut cmd = crate::granpack_cli();
        cmd.arg("analyse").arg(&atoms).arg("--contacts").arg(&pairs);
        cmd.args(["--contact-columns", COLUMNS, "-q", "--out"])
            .arg(&out);
        if voronoi {
            cmd.arg("--voronoi");
        }
        let o = cmd.output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let mut r = csv::Reader::from_path(out.join("particles.csv")).unwrap();
        let k = r
            .headers()
            .unwrap()
            .iter()
            .position(|h| h == "sigma1")
            .unwrap();
        let values: Vec<f64> = r
            .records()
            .map(|row| row.unwrap()[k].parse().unwrap())
            .collect();
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        let over = summary["frames"][0]["load"]["particle_volume"].clone();
        (values, over)
    };
    let (cells, over) = sigma1(true);
    assert_eq!(over, "radical Voronoi cell");
    assert!(
        cells.len() == 64 && cells.iter().all(|s| (s - 2.0).abs() < 1e-12),
        "{cells:?}"
    );
    let (spheres, over) = sigma1(false);
    assert_eq!(over, "sphere");
    let want = 12.0 / std::f64::consts::PI;
    assert!(
        spheres.iter().all(|s| (s - want).abs() < 1e-12),
        "{spheres:?}"
    );
}
