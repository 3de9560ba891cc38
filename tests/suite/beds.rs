//! Poured beds, as LAMMPS pours them (fixtures/pour.py: `fix pour` onto a frictional floor at
//! z = 0, μ = 0.5, box `pp pp fm`): the analyses a bed user runs first, on the bed itself.

fn analyse(file: &str, args: &[&str]) -> (serde_json::Value, String) {
    let o = crate::granpack_cli()
        .args(["analyse", file, "--json"])
        .args(args)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{err}");
    (serde_json::from_slice(&o.stdout).unwrap(), err)
}

const BED: &str = "fixtures/poured_3000.dump";
/// The core of the three-size bed (about 7 d deep): 4.5 d thick, above the floor's layers.
const CORE: &str = "box:-10,10,-10,10,1,5.5";

/// The core gives g(r) and g(ξ) to 3 d, and the summary leads with g(ξ)'s CN, the first
/// shell's (about 12), where g(r)'s "first minimum" sits between the size pairs' peaks.
#[test]
fn the_core_of_a_three_size_bed_has_g_to_3_d_and_a_meaningful_cn() {
    let (v, _) = analyse(BED, &["--region", CORE]);
    let f = &v["frames"][0];
    assert_eq!(f["rdf"]["r_max_over_d"], 3.0);
    assert!(f["rdf"]["region"]
        .as_str()
        .unwrap()
        .contains("isotropic edge correction"));
    let xi = &f["xi"];
    assert_eq!(xi["leads"], true);
    let cn = xi["cn_first_min"].as_f64().unwrap();
    assert!((10.5..13.0).contains(&cn), "CN(ξ) {cn}");
    let cn_r = f["rdf"]["cn_first_min"].as_f64().unwrap();
    assert!(
        cn_r < 5.0,
        "g(r)'s first minimum is not the shell's here: CN(r) {cn_r}"
    );
    assert_eq!(f["steinhardt"]["neighbours"], "cutoff:1.2xi");
}

/// The floor holds the bed: with it given and a frictional threshold (ZMIN 3, isostatic 4)
/// under 5 % are rattlers. The frictionless threshold's 4-core is empty even with the floor
/// (a k-core by hand agrees), and the warning says so.
#[test]
fn the_floor_holds_a_poured_bed() {
    let (v, _) = analyse(BED, &["--wall", "z=0", "--rattlers", "3"]);
    let c = &v["frames"][0]["contacts"];
    assert!(c["wall_contacts"].as_u64().unwrap() > 300);
    let fraction = c["rattler_fraction"].as_f64().unwrap();
    assert!(fraction < 0.05, "rattlers {fraction}");
    assert_eq!(c["z_isostatic"], 4.0);
    let (v, err) = analyse(BED, &["--wall", "z=0", "--rattlers"]);
    assert_eq!(v["frames"][0]["contacts"]["rattler_fraction"], 1.0);
    assert!(err.contains("the 4-core is empty"), "{err}");
}

/// φ(z) of the equal-sphere bed against the wall effect (Mueller 1992, Powder Technol. 72,
/// 269; de Klerk 2003, AIChE J. 49, 2022): near 0 at the floor, its first peak about 0.5 d
/// above it (the centres of the first layer), and the next peaks a layer spacing further (a
/// little under d: the layers nest).
#[test]
fn a_bed_on_a_floor_shows_the_wall_effect() {
    let (v, _) = analyse(
        "fixtures/poured_mono_1500.dump",
        &["--profile", "z:0.05d", "--profile-range", "0,4"],
    );
    let slices = v["frames"][0]["profile"]["slices"].as_array().unwrap();
    let phi: Vec<f64> = slices.iter().map(|s| s["phi"].as_f64().unwrap()).collect();
    let mid = |k: usize| (k as f64 + 0.5) * 0.05;
    assert!(phi[0] < 0.1, "φ at the floor {}", phi[0]);
    let peaks: Vec<usize> = (1..phi.len() - 1)
        .filter(|&k| phi[k] > phi[k - 1] && phi[k] >= phi[k + 1] && phi[k] > 0.62)
        .collect();
    assert!(
        peaks.len() >= 3,
        "peaks at {:?}",
        peaks.iter().map(|&k| mid(k)).collect::<Vec<_>>()
    );
    assert!(
        (0.4..0.65).contains(&mid(peaks[0])),
        "first peak at {}",
        mid(peaks[0])
    );
    for w in peaks.windows(2).take(2) {
        let spacing = mid(w[1]) - mid(w[0]);
        assert!((0.7..1.05).contains(&spacing), "layer spacing {spacing}");
    }
}

/// Over the whole height, the cells open at the free surface left out, the bed's φ_Voronoi is
/// the core's within 0.01 (the clipped floor cells are left out as wall cells); k-Gamma,
/// meaningless for a mixture's reduced volumes, is given per size class instead.
#[test]
fn surface_cells_are_left_out_of_a_bed_s_voronoi_numbers() {
    let (whole, _) = analyse(BED, &["--voronoi", "--size-classes", "auto"]);
    let (core, _) = analyse(BED, &["--voronoi", "--region", CORE]);
    let (w, c) = (
        &whole["frames"][0]["voronoi"],
        &core["frames"][0]["voronoi"],
    );
    assert!(w["surface_cells"].as_u64().unwrap() > 100);
    let (pw, pc) = (
        w["phi_voronoi"].as_f64().unwrap(),
        c["phi_voronoi"].as_f64().unwrap(),
    );
    assert!((pw - pc).abs() < 0.01, "whole {pw} core {pc}");
    assert!(w["k_gamma"].is_null());
    let classes = whole["frames"][0]["xi"]["classes"].as_array().unwrap();
    assert_eq!(classes.len(), 3);
    for k in classes {
        let shape = k["k_gamma"].as_f64().unwrap();
        assert!(shape > 1.0, "{k}");
    }
    // A periodic gas has no free surface, however large its cells.
    let (gas, _) = analyse("fixtures/gas_1000.dump", &["--voronoi"]);
    assert_eq!(gas["frames"][0]["voronoi"]["surface_cells"], 0);
}

/// With `--out`, a profile comes with its chart (PNG and SVG) beside profile.csv.
#[test]
fn a_profile_is_charted_beside_its_table() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bed");
    let o = crate::granpack_cli()
        .args([
            "analyse",
            "fixtures/poured_mono_1500.dump",
            "-q",
            "--profile",
            "z:0.1d",
        ])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let svg = std::fs::read_to_string(out.join("profile.svg")).unwrap();
    assert!(svg.contains("solid fraction profile, poured_mono_1500.dump"));
    assert!(out.join("profile.png").is_file() && out.join("profile.csv").is_file());
}
