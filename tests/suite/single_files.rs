//! Files of one frame without a box of their own (packing-generation `.xyzd` with its
//! `packing.nfo`, VTK): their sizes checked against what the nfo says, scaled on request, and
//! their particles kept between the walls as a dump's are.

use std::path::Path;

/// A simple cubic crystal of spacing 1 in a periodic cube of edge 4, stored with diameter
/// `d`, and a packing.nfo whose porosities say `1 - phi_said` (no scaling: both equal).
fn xyzd(dir: &Path, d: f64, phi_said: f64) -> std::path::PathBuf {
    let mut bytes = Vec::new();
    for i in 0..64 {
        for v in [
            (i % 4) as f64 + 0.5,
            (i / 4 % 4) as f64 + 0.5,
            (i / 16) as f64 + 0.5,
            d,
        ] {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
    }
    let p = dir.join("packing.xyzd");
    std::fs::write(&p, bytes).unwrap();
    let porosity = 1.0 - phi_said;
    std::fs::write(
        dir.join("packing.nfo"),
        format!("N: 64\nDimensions: 4 4 4\nTheoretical Porosity: {porosity}\nFinal Porosity: {porosity}\n"),
    )
    .unwrap();
    p
}

fn analyse(file: &Path, args: &[&str]) -> (serde_json::Value, String, bool) {
    let o = crate::granpack_cli()
        .arg("analyse")
        .arg(file)
        .args(["--json", "--rmax", "1.5d"])
        .args(args)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    let json = serde_json::from_slice(&o.stdout).unwrap_or(serde_json::Value::Null);
    (json, err, o.status.success())
}

/// Stored 1.0008 times too small, as packing-generation can store them: the φ they give
/// differs from the nfo's, the warning gives the factor, and that factor restores the
/// contacts (six per sphere in the crystal, none at the stored size).
#[test]
fn a_packing_nfo_that_disagrees_with_the_diameters_is_reconciled_by_a_scale() {
    let dir = tempfile::tempdir().unwrap();
    let phi = std::f64::consts::PI / 6.0;
    let p = xyzd(dir.path(), 1.0 / 1.0008, phi);
    let (v, err, ok) = analyse(&p, &[]);
    assert!(ok, "{err}");
    assert_eq!(v["frames"][0]["contacts"]["z_mean"], 0.0);
    assert!(err.contains("1 - Final Porosity = 0.523599"), "{err}");
    assert!(
        err.contains("1.000800 times these (--diameter-scale 1.000800"),
        "{err}"
    );
    let (v, err, ok) = analyse(&p, &["--diameter-scale", "1.0008"]);
    assert!(ok, "{err}");
    assert_eq!(v["frames"][0]["contacts"]["z_mean"], 6.0);
    // Diameters that agree with the nfo pass without a word.
    let agree = tempfile::tempdir().unwrap();
    let (_, err, ok) = analyse(&xyzd(agree.path(), 1.0, phi), &[]);
    assert!(ok && !err.contains("Final Porosity ="), "{err}");
    let (_, err, ok) = analyse(&p, &["--diameter-scale", "0"]);
    assert!(!ok && err.contains("not a positive factor"), "{err}");
}

/// A VTK particle file given a walled box refuses a particle beyond a wall, naming it, or
/// leaves it out, counted, as a dump does.
#[test]
fn a_vtk_particle_beyond_a_wall_is_refused_or_dropped() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("particles.vtk");
    let points = "0.5 0.5 0.5\n1.5 0.5 0.5\n0.5 0.5 1e6\n";
    std::fs::write(
        &p,
        format!("# vtk DataFile Version 2.0\nparticles\nASCII\nDATASET POLYDATA\nPOINTS 3 double\n{points}POINT_DATA 3\nSCALARS radius double 1\nLOOKUP_TABLE default\n0.5\n0.5\n0.5\n"),
    )
    .unwrap();
    let walled = ["--box", "0,4,0,4,0,10,pp,pp,ff"];
    let (_, err, ok) = analyse(&p, &walled);
    assert!(!ok, "a centre at z = 1e6 in a box 0-10 must not pass");
    assert!(
        err.contains("particle 2") && err.contains("outside"),
        "{err}"
    );
    let (v, err, ok) = analyse(&p, &[&walled[..], &["--outside", "drop"]].concat());
    assert!(ok, "{err}");
    assert_eq!(v["frames"][0]["n"], 2);
    assert!(err.contains("left out 1 particles"), "{err}");
}
