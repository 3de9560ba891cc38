//! What the analysis says of sizes it cannot treat alike: a polydisperse frame read in r, and
//! frames of different mean diameters summed.

use granpack::analysis::frame::FrameAnalysis;
use granpack::analysis::settings::AnalysisSettings;
use granpack::analysis::xi::XiSettings;
use granpack::synth::dense_random_packing_of;

#[test]
fn a_polydisperse_frame_read_in_r_is_told_to_read_g_of_xi() {
    let radii: Vec<f64> = (0..1500)
        .map(|i| if i % 2 == 0 { 0.5 } else { 0.4 })
        .collect();
    let frame = dense_random_packing_of(radii, 0.55, 4, 100);
    let a = FrameAnalysis::compute(&frame, &AnalysisSettings::default()).unwrap();
    assert!(
        a.warnings
            .iter()
            .any(|w| w.contains("the radii span 1.25:1") && w.contains("g(ξ)")),
        "{:?}",
        a.warnings
    );
    let with_xi = AnalysisSettings {
        xi: Some(XiSettings::default()),
        ..AnalysisSettings::default()
    };
    let a = FrameAnalysis::compute(&frame, &with_xi).unwrap();
    assert!(
        !a.warnings.iter().any(|w| w.contains("radii span")),
        "{:?}",
        a.warnings
    );
    // Equal spheres are not told anything.
    let mono = dense_random_packing_of(vec![0.5; 1500], 0.55, 4, 100);
    let a = FrameAnalysis::compute(&mono, &AnalysisSettings::default()).unwrap();
    assert!(!a.warnings.iter().any(|w| w.contains("radii span")));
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
