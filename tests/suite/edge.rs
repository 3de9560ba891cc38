//! The edge-corrected g(r) and g(ξ) (every particle of the window a centre, each bin
//! normalised by the window's set covariance) against what they must give: 1 for an ideal gas
//! in any window, and for a packing cut to a thin window the g of the whole periodic packing.

use granpack::analysis::frame::FrameAnalysis;
use granpack::analysis::lone::rdf_of;
use granpack::analysis::rdf::{Bins, EdgeCorrection, Rdf, RdfSettings};
use granpack::analysis::region::Region;
use granpack::analysis::settings::{AnalysisSettings, XiFrames};
use granpack::analysis::xi::XiSettings;
use granpack::analysis::Length;
use granpack::synth::{dense_random_packing, dense_random_packing_of, ideal_gas};
use granpack::SimBox;

fn settings(edge: EdgeCorrection) -> RdfSettings {
    RdfSettings {
        r_max: Length::Diameters(3.0),
        bins: Bins::Width(Length::Diameters(0.1)),
        edge,
        ..RdfSettings::default()
    }
}

fn in_region(frame: &granpack::Frame, region: &str) -> Rdf {
    let r: Region = region.parse().unwrap();
    rdf_of(frame, &settings(EdgeCorrection::Isotropic), Some(&r)).unwrap()
}

/// Poisson points (d = 1: radii 0.5) in windows thinner than 2 r_max: a slab 2 d thick, a cube
/// 4 d wide, a cylinder along a periodic axis, and that cylinder cut to 3 d. Summed over eight
/// gases, every bin's g is 1 within 5 standard errors of its count (ordered pairs: variance
/// 2 × count). One gas is not enough: a small window's pairs fluctuate together, as their
/// total is fixed by the window's particle count.
#[test]
fn an_ideal_gas_has_g_1_in_every_window_and_at_every_r() {
    let gases: Vec<_> = (0..8)
        .map(|seed| ideal_gas(20_000, SimBox::periodic_cube(12.0), 0.5, seed))
        .collect();
    for region in [
        "box:0,12,0,12,4,6",
        "box:2,6,2,6,2,6",
        "cylinder:z,6,6,2.5,0,12",
        "cylinder:z,6,6,2.5,4,7",
    ] {
        let mut rdf = in_region(&gases[0], region);
        assert!(rdf.region.description.contains("isotropic edge correction"));
        for gas in &gases[1..] {
            rdf.add(&in_region(gas, region)).unwrap();
        }
        let g = rdf.g();
        for k in 1..rdf.bins() {
            let se = (2.0 / rdf.counts[k] as f64).sqrt();
            assert!(
                (g[k] - 1.0).abs() < 5.0 * se,
                "{region}: g = {} at r = {:.2} d ({} pairs)",
                g[k],
                rdf.r_mid(k),
                rdf.counts[k]
            );
        }
    }
}

/// A slab 4 d thick across z through the middle of a cubic periodic frame of diameter 1.
fn middle_slab(frame: &granpack::Frame) -> String {
    let side = frame.simbox.lengths()[2];
    format!(
        "box:0,{side},0,{side},{},{}",
        side / 2.0 - 2.0,
        side / 2.0 + 2.0
    )
}

/// The g of a cut window equals the whole packing's bin by bin within 5 counting errors, and
/// its CN within 1 %.
fn assert_same_g(whole: &Rdf, cut: &Rdf) {
    let (gw, gc) = (whole.g(), cut.g());
    for k in 0..whole.bins() {
        let se = (2.0 / cut.counts[k].max(1) as f64).sqrt() * gc[k].max(1.0);
        assert!(
            (gw[k] - gc[k]).abs() < 5.0 * se + 1e-12,
            "bin {k}: whole {} cut {}",
            gw[k],
            gc[k]
        );
    }
    let (mw, mc) = (whole.metrics(), cut.metrics());
    assert!(
        (mc.cn_first_min / mw.cn_first_min - 1.0).abs() < 0.01,
        "CN {} against {}",
        mc.cn_first_min,
        mw.cn_first_min
    );
}

/// A dense packing (φ 0.58) cut to a slab 4 d thick: its corrected g(r) is the periodic
/// packing's bin by bin within counting error, and so is the coordination number read off it,
/// where the guard estimator has no centre at all.
#[test]
fn a_packing_cut_to_a_thin_slab_keeps_the_g_of_the_whole() {
    let frame = dense_random_packing(6000, 0.58, 3, 200);
    let whole = rdf_of(&frame, &settings(EdgeCorrection::Isotropic), None).unwrap();
    let slab = middle_slab(&frame);
    assert_same_g(&whole, &in_region(&frame, &slab));
    let r: Region = slab.parse().unwrap();
    let guard = rdf_of(&frame, &settings(EdgeCorrection::Guard), Some(&r));
    assert!(
        guard.is_err(),
        "a slab 4 d thick has no centre 3 d inside both faces"
    );
}

fn xi_of(frame: &granpack::Frame, region: Option<&str>) -> granpack::analysis::xi::XiRdf {
    let settings = AnalysisSettings {
        xi: XiFrames::Every(XiSettings {
            xi_max: 2.5,
            dxi: 0.1,
            classes: None,
        }),
        region: region.map(|r| r.parse().unwrap()),
        ..AnalysisSettings::default()
    };
    FrameAnalysis::compute(frame, &settings)
        .unwrap()
        .xi
        .expect("g(ξ) asked for")
}

/// Half of each gas's points of radius 0.3, half 0.6: the edge-corrected g(ξ) is 1 in every
/// window at every ξ from 0.2 (the first bins hold few pairs), within 5 standard errors.
#[test]
fn an_ideal_gas_of_two_sizes_has_g_of_xi_1_in_every_window() {
    let gases: Vec<_> = (0..4)
        .map(|seed| {
            let g = ideal_gas(20_000, SimBox::periodic_cube(12.0), 0.5, seed);
            let radii = (0..g.len()).map(|i| [0.3, 0.6][i % 2]).collect();
            granpack::Frame::new(g.simbox.clone(), g.positions.to_vec(), radii)
        })
        .collect();
    for region in [
        "box:0,12,0,12,4,6",
        "box:2,7,2,7,2,7",
        "cylinder:z,6,6,2.5,4,8",
    ] {
        let mut rdf = xi_of(&gases[0], Some(region)).all;
        assert!(rdf.region.description.contains("isotropic edge correction"));
        for gas in &gases[1..] {
            rdf.add(&xi_of(gas, Some(region)).all).unwrap();
        }
        let g = rdf.g();
        for k in 2..rdf.bins() {
            let se = (2.0 / rdf.counts[k] as f64).sqrt();
            assert!(
                (g[k] - 1.0).abs() < 5.0 * se,
                "{region}: g = {} at xi = {:.2} ({} pairs)",
                g[k],
                rdf.r_mid(k),
                rdf.counts[k]
            );
        }
    }
}

/// A dense packing of two sizes (radii 0.4 and 0.6, φ 0.58) cut to a slab 4 d thick keeps the
/// g(ξ) of the whole periodic packing bin by bin, and its CN(ξ) within 1 %.
#[test]
fn a_binary_packing_cut_to_a_thin_slab_keeps_its_g_of_xi() {
    let radii = (0..6000).map(|i| [0.4, 0.6][i % 2]).collect();
    let frame = dense_random_packing_of(radii, 0.58, 5, 200);
    let whole = xi_of(&frame, None).all;
    assert_same_g(&whole, &xi_of(&frame, Some(&middle_slab(&frame))).all);
}

/// `--edge none` keeps every particle of the window a centre but normalises by its volume
/// alone: an ideal gas then falls to γ̄_W(r)/|W| (the share of a shell that stays in W), here
/// a slab 2 d thick, within counting error.
#[test]
fn without_the_correction_a_gas_falls_by_the_shell_share_outside_the_window() {
    use granpack::analysis::window::{Side, Window};
    let region: Region = "box:0,12,0,12,4,6".parse().unwrap();
    let mut rdf: Option<Rdf> = None;
    for seed in 0..4 {
        let gas = ideal_gas(20_000, SimBox::periodic_cube(12.0), 0.5, seed);
        let one = rdf_of(&gas, &settings(EdgeCorrection::None), Some(&region)).unwrap();
        assert!(one.region.description.contains("no edge correction"));
        match rdf.as_mut() {
            Some(r) => r.add(&one).unwrap(),
            None => rdf = Some(one),
        }
    }
    let rdf = rdf.unwrap();
    let periodic = Side {
        length: 12.0,
        periodic: true,
    };
    let slab = Window::Box([
        periodic,
        periodic,
        Side {
            length: 2.0,
            periodic: false,
        },
    ]);
    let g = rdf.g();
    for k in [10, 20, 29] {
        let (r0, r1) = (rdf.r_lo(k), rdf.r_hi(k));
        let shell = 4.0 / 3.0 * std::f64::consts::PI * (r1.powi(3) - r0.powi(3));
        let share = slab.shell_covariance(r0, r1) / (slab.volume() * shell);
        let se = (2.0 / rdf.counts[k] as f64).sqrt() * share;
        assert!(
            (g[k] - share).abs() < 5.0 * se,
            "bin {k}: g {} against {share}",
            g[k]
        );
    }
    assert!(g[29] < 0.8);
}
