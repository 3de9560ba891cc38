//! What the analysis says of sizes it cannot treat alike: a polydisperse frame read in r, and
//! frames of different mean diameters summed.

use granpack::analysis::frame::FrameAnalysis;
use granpack::analysis::settings::{AnalysisSettings, RdfVariable};
use granpack::analysis::xi::XiSettings;
use granpack::synth::dense_random_packing_of;

/// A frame of two sizes (radii 0.5 and 0.4) leads with g(ξ) by default, with its CN in the
/// first shell (about 12 at φ 0.55, where g(r)'s "first minimum" can sit between the size
/// pairs' peaks), and is warned only when g(ξ) is turned off (`r`). Equal spheres get no g(ξ).
#[test]
fn a_polydisperse_frame_leads_with_g_of_xi() {
    let radii: Vec<f64> = (0..1500)
        .map(|i| if i % 2 == 0 { 0.5 } else { 0.4 })
        .collect();
    let frame = dense_random_packing_of(radii, 0.55, 4, 100);
    let a = FrameAnalysis::compute(&frame, &AnalysisSettings::default()).unwrap();
    let xi = a.xi.as_ref().expect("g(ξ) by default for several sizes");
    assert!(xi.leads);
    let cn = xi.all.metrics().cn_first_min;
    assert!((10.0..14.0).contains(&cn), "CN(ξ) {cn}");
    assert!(
        !a.warnings.iter().any(|w| w.contains("radii span")),
        "{:?}",
        a.warnings
    );
    let text = granpack::results::frame_text(0, &a);
    let (xi_line, r_line) = (
        text.find("g(xi) [").unwrap(),
        text.find("g(r) by distance alone").unwrap(),
    );
    assert!(xi_line < r_line, "{text}");
    let in_r = AnalysisSettings {
        xi: RdfVariable::R.xi_frames(XiSettings::default()),
        ..AnalysisSettings::default()
    };
    let a = FrameAnalysis::compute(&frame, &in_r).unwrap();
    assert!(a.xi.is_none());
    assert!(
        a.warnings
            .iter()
            .any(|w| w.contains("the radii span 1.25:1") && w.contains("g(ξ)")),
        "{:?}",
        a.warnings
    );
    // Equal spheres are not told anything, and get no g(ξ).
    let mono = dense_random_packing_of(vec![0.5; 1500], 0.55, 4, 100);
    let a = FrameAnalysis::compute(&mono, &AnalysisSettings::default()).unwrap();
    assert!(!a.warnings.iter().any(|w| w.contains("radii span")));
    assert!(a.xi.is_none());
}

/// Radii 0.3 and 0.9 (3:1): the default bond rule becomes `cutoff:1.2xi`, which gives the
/// large spheres their first shell, where `cutoff:1.2d` (1.2 times the mean diameter, 1.44)
/// reaches barely past their contact with each other (1.8 apart) and leaves many undefined.
#[test]
fn the_default_bond_rule_scales_with_the_pair_for_several_sizes() {
    let radii: Vec<f64> = (0..1200)
        .map(|i| if i % 4 == 0 { 0.9 } else { 0.3 })
        .collect();
    let frame = dense_random_packing_of(radii, 0.55, 6, 100);
    let mean_bonds_of_large = |rule: &str| {
        let settings = AnalysisSettings {
            steinhardt: granpack::analysis::steinhardt::SteinhardtSettings {
                rule: rule.parse().unwrap(),
                ..Default::default()
            },
            ..AnalysisSettings::default()
        };
        let a = FrameAnalysis::compute(&frame, &settings).unwrap();
        let q6 = &a.particles.orders.iter().find(|o| o.0 == 6).unwrap().1;
        let large: Vec<usize> = (0..frame.len()).filter(|&i| frame.radii[i] > 0.5).collect();
        let undefined = large.iter().filter(|&&i| q6[i].is_nan()).count();
        (
            a.steinhardt.neighbours.clone(),
            undefined as f64 / large.len() as f64,
        )
    };
    let (auto_rule, auto_undefined) = mean_bonds_of_large("auto");
    assert_eq!(auto_rule, "cutoff:1.2xi");
    assert_eq!(auto_undefined, 0.0);
    let (_, fixed_undefined) = mean_bonds_of_large("cutoff:1.2d");
    assert!(
        fixed_undefined > 0.0,
        "cutoff:1.2d left {fixed_undefined} of the large undefined"
    );
}

#[test]
fn summing_frames_of_different_mean_diameters_is_warned_once() {
    let frame = |t: u32, r: f64| {
        let mut s = format!("ITEM: TIMESTEP\n{t}\nITEM: NUMBER OF ATOMS\n64\nITEM: BOX BOUNDS pp pp pp\n0 4\n0 4\n0 4\nITEM: ATOMS id x y z radius\n");
        for i in 0..64 {
            s += &format!("{} {} {} {} {r}\n", i + 1, i % 4, i / 4 % 4, i / 16);
        }
        s
    };
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("two.dump");
    std::fs::write(
        &p,
        frame(0, 0.5) + &frame(1, 0.5) + &frame(2, 0.45) + &frame(3, 0.4),
    )
    .unwrap();
    let o = crate::granpack_cli()
        .arg("analyse")
        .arg(&p)
        .args(["-q", "--rmax", "1.5d"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert_eq!(err.matches("the mean diameter changes").count(), 1, "{err}");
    assert!(
        err.contains("two.dump frame 2") && err.contains("more than 1 %"),
        "{err}"
    );
}
