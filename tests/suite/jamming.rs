//! Physics a user can check: growing spheres to just past jamming and relaxing them (the
//! protocol of scripts/jamming.sh, smaller). Frictionless spheres jam isostatically, Z → 6 over
//! the non-rattlers as the overlap → 0 (O'Hern et al. 2003); friction μ = 0.5 jams them looser
//! and with fewer contacts (Silbert et al. 2002: Z ≈ 4.5–4.7 at μ = 0.5 at zero pressure).

use serde_json::Value;

/// Grows `count` spheres to `phi`, relaxes 40 000 damped steps (e = 0.1), and returns the
/// relaxed packing's (Z, Z over non-rattlers, mean δ/d).
fn jammed(count: usize, phi: f64, friction: Option<f64>) -> (f64, Option<f64>, f64) {
    let dir = tempfile::tempdir().unwrap();
    let mut args: Vec<String> = [
        "generate",
        "-q",
        "--set",
        &format!("particles.count={count}"),
        "--set",
        "material.restitution=0.1",
        "--set",
        &format!("growth.alpha_target={phi}"),
        "--set",
        "growth.grow_steps=100000",
        "--set",
        "growth.relax_steps=40000",
        "--set",
        &format!("output.milestones=[{phi}]"),
    ]
    .map(String::from)
    .to_vec();
    if let Some(mu) = friction {
        args.extend(
            [
                "--set",
                "contact.tangential=history",
                "--set",
                &format!("contact.friction_coefficient={mu}"),
            ]
            .map(String::from),
        );
    }
    let out = crate::granpack_cli()
        .args(&args)
        .arg("--out")
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = crate::granpack_cli()
        .arg("analyse")
        .arg(dir.path().join("relaxed.dump"))
        .args(["--rattlers", "--json", "-q"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let c = &v["frames"][0]["contacts"];
    (
        c["z_mean"].as_f64().unwrap(),
        c["z_non_rattler"].as_f64(),
        c["mean_overlap_over_d"].as_f64().unwrap(),
    )
}

#[test]
fn frictionless_spheres_jam_isostatically_and_friction_lowers_the_contact_number() {
    // Just above frictionless jamming (φ_J ≈ 0.64 for this protocol): small overlap, Z over the
    // non-rattlers a little above the isostatic 6 (6.30 at δ/d = 0.002 with 2000 spheres).
    let (_, z_nr, overlap) = jammed(600, 0.645, None);
    let z_nr = z_nr.expect("a jammed packing has non-rattlers");
    assert!(overlap < 0.005, "mean δ/d {overlap}");
    assert!(
        (5.9..6.9).contains(&z_nr),
        "Z over non-rattlers {z_nr} at δ/d {overlap}"
    );
    // Below it the relaxed packing is not rigid: almost no overlap.
    let (_, _, loose) = jammed(600, 0.60, None);
    assert!(loose < 3e-4, "mean δ/d {loose} below jamming");
    // μ = 0.5 jams below φ 0.6: already compressed there, yet with fewer contacts than the
    // frictionless packing at a comparable overlap (7.6 at δ/d ≈ 0.014, φ 0.68).
    let (z_mu, _, overlap_mu) = jammed(600, 0.60, Some(0.5));
    assert!(
        overlap_mu > 0.01,
        "μ = 0.5 must be jammed at φ 0.6 (δ/d {overlap_mu})"
    );
    assert!(z_mu < 6.0, "Z {z_mu} with friction at δ/d {overlap_mu}");
}
