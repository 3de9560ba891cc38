//! Walls in the contact numbers and the rattler removal: a bed held between a floor and a lid
//! is stable only when its wall contacts count.

use std::fmt::Write;

/// Two triangular layers of unit spheres between a floor and a lid (periodic across): the
/// lower layer on the floor, spaced 1.1 apart (no contact in a layer), the upper one in the
/// hollows above it, each sphere touching three of the other layer and one wall.
fn two_layers() -> String {
    let (a, m, k) = (1.1f64, 6, 6);
    let row = a * 3f64.sqrt() / 2.0;
    let h = (1.0 - a * a / 3.0).sqrt();
    let (lx, ly) = (a * m as f64, row * k as f64);
    let lid = 0.5 + h + 0.5;
    let mut atoms = String::new();
    let mut id = 0;
    for (z, shift) in [(0.5, (0.0, 0.0)), (0.5 + h, (a / 2.0, row / 3.0))] {
        for j in 0..k {
            for i in 0..m {
                id += 1;
                let x = i as f64 * a + (j % 2) as f64 * a / 2.0 + shift.0;
                let y = j as f64 * row + shift.1;
                writeln!(
                    atoms,
                    "{id} {} {} {z} 0.5",
                    x.rem_euclid(lx),
                    y.rem_euclid(ly)
                )
                .unwrap();
            }
        }
    }
    format!("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n{id}\nITEM: BOX BOUNDS pp pp ff\n0 {lx}\n0 {ly}\n0 {lid}\nITEM: ATOMS id x y z radius\n{atoms}")
}

fn analyse(args: &[&str]) -> (serde_json::Value, String) {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("layers.dump");
    std::fs::write(&p, two_layers()).unwrap();
    let o = crate::granpack_cli()
        .arg("analyse")
        .arg(&p)
        .args(["--json", "--rattlers", "--rmax", "1.5d"])
        .args(args)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{err}");
    (serde_json::from_slice(&o.stdout).unwrap(), err)
}

#[test]
fn wall_contacts_hold_a_bed_the_removal_would_otherwise_peel_away() {
    // Without walls every sphere has 3 contacts: all rattlers, and a warning says why.
    let (v, err) = analyse(&[]);
    let c = &v["frames"][0]["contacts"];
    assert_eq!(c["z_mean"], 3.0);
    assert_eq!(c["rattler_fraction"], 1.0);
    assert!(c.get("wall_contacts").is_none());
    assert!(
        err.contains("took 100.0 % of the particles: no walls were given")
            && err.contains("--walls"),
        "{err}"
    );
    // With the floor and the lid each has 3 + 1: none is a rattler.
    let (v, err) = analyse(&["--wall", "z=lo", "--wall", "z=hi"]);
    let c = &v["frames"][0]["contacts"];
    assert_eq!(c["z_mean"], 3.0, "wall contacts are not in z_mean");
    assert_eq!(c["wall_contacts"], 72);
    assert_eq!(c["z_wall_mean"], 1.0);
    assert_eq!(c["rattler_fraction"], 0.0);
    assert!(!err.contains("rattler removal"), "{err}");
    // The floor alone holds the lower layer, and the upper one (3 contacts, no lid) peels off,
    // taking the lower one's support with it.
    let (v, _) = analyse(&["--wall", "z=0"]);
    assert_eq!(v["frames"][0]["contacts"]["wall_contacts"], 36);
    assert_eq!(v["frames"][0]["contacts"]["rattler_fraction"], 1.0);
    assert_eq!(v["settings"]["walls"], serde_json::json!(["z=0"]));
}
