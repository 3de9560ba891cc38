//! The contact fabric through the whole analysis: exact lattices, a region's half-counted
//! boundary contacts, thread counts, and the command line's record and columns. (The
//! agreement with LAMMPS `compute fabric` is python/tests/test_fabric.py.)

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
