//! Tilted (triclinic) boxes, as sheared packings (LAMMPS `fix deform`) have them: images along
//! the tilted edge vectors, checked on lattices written in tilted cells that are still periods
//! of the lattice (exact Q4, Q6, CN and g(r) of the untilted cell) and on random points against
//! an O(N²) sum over every image.

use granpack::analysis::frame::FrameAnalysis;
use granpack::analysis::rdf::{Bins, Rdf, RdfSettings};
use granpack::analysis::settings::AnalysisSettings;
use granpack::analysis::Length;
use granpack::io::{write_dump_frame, DumpReader, NumberStyle, ReadOptions};
use granpack::neighbours::Neighbours;
use granpack::synth::{lattice, Lattice};
use granpack::{Frame, SimBox};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The FCC lattice (nearest-neighbour distance 1, 4×4×4 conventional cells) moved into a tilted
/// cell of the same volume whose edges are lattice vectors: the same crystal, another period.
fn fcc_in_tilted_cell(tilt_in_cells: [f64; 3]) -> (Frame, Frame) {
    let orth = lattice(Lattice::Fcc, [4, 4, 4], [0.1, 0.2, 0.3]);
    let a = orth.simbox.lengths()[0] / 4.0; // conventional cell edge, √2
    let tilted_box = orth.simbox.clone().with_tilt(tilt_in_cells.map(|t| t * a));
    let mut tilted = orth.clone();
    tilted.positions = orth.positions.iter().map(|&p| tilted_box.wrap(p)).collect();
    tilted.simbox = tilted_box;
    (orth, tilted)
}

fn settings(r_max: f64, bins: usize) -> AnalysisSettings {
    let mut s = AnalysisSettings::default();
    s.rdf = RdfSettings {
        r_max: Length::Diameters(r_max),
        bins: Bins::Count(bins),
        centres: None,
        precision: Default::default(),
        edge: Default::default(),
    };
    s
}

/// A bin count for [0, r_max) whose edges stay clear of every FCC shell √n.
fn bins_clear_of_shells(r_max: f64) -> usize {
    (250..400)
        .find(|&n| {
            let dr = r_max / n as f64;
            (1..=9).all(|k| {
                let x = (k as f64).sqrt() / dr;
                (x - x.round()).abs() > 0.1
            })
        })
        .expect("some bin count avoids the shells")
}

#[test]
fn fcc_in_tilted_cells_gives_the_exact_lattice_values() {
    let r_max = 2.9;
    let bins = bins_clear_of_shells(r_max);
    // Half a box length (2 cells of 4) is the largest tilt LAMMPS writes without `tilt large`.
    // Each tilted edge must be an FCC translation: in units of a/2, integers with an even sum.
    for tilt in [
        [1.0, 0.5, 0.5],
        [2.0, 0.0, 0.0],
        [0.0, 2.0, -1.0],
        [-2.0, 1.5, 1.5],
    ] {
        let (orth, tilted) = fcc_in_tilted_cell(tilt);
        assert!(tilted.simbox.is_tilted());
        let s = settings(r_max, bins);
        let a = FrameAnalysis::compute(&orth, &s).unwrap();
        let t = FrameAnalysis::compute(&tilted, &s).unwrap();
        let q = |f: &FrameAnalysis, l: usize| {
            f.steinhardt
                .orders
                .iter()
                .find(|o| o.l == l)
                .unwrap()
                .mean
                .unwrap()
        };
        assert!(
            (q(&t, 4) - 0.19094).abs() < 5e-5,
            "Q4 {} at tilt {tilt:?}",
            q(&t, 4)
        );
        assert!(
            (q(&t, 6) - 0.57452).abs() < 5e-5,
            "Q6 {} at tilt {tilt:?}",
            q(&t, 6)
        );
        assert!(
            (t.contacts.z_mean - 12.0).abs() < 1e-12,
            "Z {}",
            t.contacts.z_mean
        );
        assert!((t.rdf_metrics.cn_first_min - 12.0).abs() < 1e-12);
        assert!(t.particles.neighbours.iter().all(|&k| k == 12));
        // The pair distances are those of the orthogonal cell, shell by shell, out to r_max
        // beyond the tilted cell's inscribed sphere.
        let inscribed = (0..3)
            .map(|k| tilted.simbox.face_spacing(k))
            .fold(f64::INFINITY, f64::min)
            / 2.0;
        assert!(
            r_max > inscribed,
            "r_max {r_max} must exceed the inscribed radius {inscribed}"
        );
        assert_eq!(t.rdf.counts, a.rdf.counts, "g(r) counts at tilt {tilt:?}");
        assert_eq!(t.rdf.ideal, a.rdf.ideal);
    }
}

/// Ordered pair counts per bin over every periodic image, by brute force: all pairs i ≠ j and
/// every shift n_a a + n_b b + n_c c that can bring them within r_max.
fn brute_counts(f: &Frame, r_max: f64, bins: usize) -> Vec<u64> {
    let b = &f.simbox;
    let e = b.edge_vectors();
    let reach = (0..3)
        .map(|k| (r_max / b.face_spacing(k)).ceil() as i64 + 1)
        .collect::<Vec<_>>();
    let dr = r_max / bins as f64;
    let mut counts = vec![0u64; bins];
    for i in 0..f.len() {
        for j in 0..f.len() {
            for na in -reach[0]..=reach[0] {
                for nb in -reach[1]..=reach[1] {
                    for nc in -reach[2]..=reach[2] {
                        if i == j && na == 0 && nb == 0 && nc == 0 {
                            continue;
                        }
                        let (fa, fb, fc) = (na as f64, nb as f64, nc as f64);
                        let q = [0, 1, 2].map(|k| {
                            f.positions[j][k] + fa * e[0][k] + fb * e[1][k] + fc * e[2][k]
                        });
                        let d = ((0..3)
                            .map(|k| (q[k] - f.positions[i][k]).powi(2))
                            .sum::<f64>())
                        .sqrt();
                        if d < r_max {
                            counts[((d / dr) as usize).min(bins - 1)] += 1;
                        }
                    }
                }
            }
        }
    }
    counts
}

#[test]
fn random_points_in_tilted_boxes_match_an_all_images_brute_force() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for case in 0..6 {
        let l = [
            rng.random_range(4.0..7.0),
            rng.random_range(4.0..7.0),
            rng.random_range(4.0..7.0),
        ];
        // Tilts up to half the box length along the edge they shear.
        let tilt = [
            rng.random_range(-0.5..0.5) * l[0],
            rng.random_range(-0.5..0.5) * l[0],
            rng.random_range(-0.5..0.5) * l[1],
        ];
        let b = SimBox::new(
            [-1.0, 0.5, 2.0],
            [-1.0 + l[0], 0.5 + l[1], 2.0 + l[2]],
            [true; 3],
        )
        .with_tilt(tilt);
        let n = 70;
        let pos: Vec<[f64; 3]> = (0..n)
            .map(|_| b.from_fractional([rng.random(), rng.random(), rng.random()]))
            .collect();
        let frame = Frame::new(b.clone(), pos, vec![0.5; n]);
        // Beyond the inscribed sphere (half the smallest face spacing), where a minimum image
        // in fractional coordinates misses pairs, up to the smallest face spacing (27 images;
        // farther ranges exceed the 64-image limit of the layer).
        let spacing = (0..3)
            .map(|k| b.face_spacing(k))
            .fold(f64::INFINITY, f64::min);
        let r_max = if case % 2 == 0 {
            0.95 * spacing
        } else {
            0.7 * spacing
        };
        let bins = 97;
        let nb = Neighbours::build(&frame, r_max).unwrap();
        let rdf = Rdf::compute(
            &frame,
            &nb,
            &RdfSettings {
                r_max: Length::Absolute(r_max),
                bins: Bins::Count(bins),
                centres: None,
                precision: Default::default(),
                edge: Default::default(),
            },
        )
        .unwrap();
        let want = brute_counts(&frame, r_max, bins);
        assert_eq!(
            rdf.counts, want,
            "case {case}: box {l:?} tilt {tilt:?} r_max {r_max}"
        );
        assert!(want.iter().sum::<u64>() > 0);
    }
}

#[test]
fn tilted_boxes_round_trip_through_the_dump_header() {
    let (_, tilted) = fcc_in_tilted_cell([1.0, -0.5, 1.5]);
    let mut text = Vec::new();
    write_dump_frame(&mut text, &tilted, None, None, NumberStyle::Full).unwrap();
    let head = String::from_utf8_lossy(&text[..200]).into_owned();
    assert!(
        head.contains("ITEM: BOX BOUNDS xy xz yz pp pp pp"),
        "{head}"
    );
    let mut r = DumpReader::from_reader(
        "tilted.dump",
        Box::new(std::io::Cursor::new(text)),
        ReadOptions::default(),
    );
    let back = r.next_frame().unwrap().unwrap();
    assert_eq!(back.simbox.tilt, tilted.simbox.tilt);
    for k in 0..3 {
        assert!((back.simbox.lo[k] - tilted.simbox.lo[k]).abs() < 1e-12);
        assert!((back.simbox.hi[k] - tilted.simbox.hi[k]).abs() < 1e-12);
    }
    for (p, q) in back.positions.iter().zip(&tilted.positions) {
        for k in 0..3 {
            assert!((p[k] - q[k]).abs() < 1e-12);
        }
    }
}

#[test]
fn a_cell_sheared_many_box_lengths_is_its_reduced_cell() {
    // fix deform without flips writes xy = 4 L_x after many strain units: the same lattice of
    // images as xy = 0.3 L_x. It was refused ("needs up to 81 periodic images"), even at
    // r_max 1 d.
    let base = granpack::synth::dense_random_packing(600, 0.55, 7, 100);
    let lx = base.simbox.lengths()[0];
    let ly = base.simbox.lengths()[1];
    let small = [0.3 * lx, -0.2 * lx, 0.1 * ly];
    let frame_with = |tilt: [f64; 3]| {
        let b = base.simbox.clone().with_tilt(tilt);
        let mut f = base.clone();
        f.positions = base.positions.iter().map(|&p| b.wrap(p)).collect();
        f.simbox = b;
        f
    };
    let reference = FrameAnalysis::compute(&frame_with(small), &settings(3.0, 300)).unwrap();
    for (k, m, j) in [(4.0, 0.0, 0.0), (-3.0, 2.0, 0.0), (2.0, -1.0, 1.0)] {
        // b + k·a, c + m·b + j·a: the cell's tilt factors after those edge changes.
        let tilt = [
            small[0] + k * lx,
            small[1] + m * small[0] + j * lx,
            small[2] + m * ly,
        ];
        let f = frame_with(tilt);
        let reduced = f.simbox.reduced().expect("reducible");
        assert!(reduced.tilt[0].abs() <= lx / 2.0 && reduced.tilt[2].abs() <= ly / 2.0);
        let a = FrameAnalysis::compute(&f, &settings(3.0, 300)).unwrap();
        let moved: u64 = a
            .rdf
            .counts
            .iter()
            .zip(&reference.rdf.counts)
            .map(|(x, y)| x.abs_diff(*y))
            .sum();
        // Positions wrapped through another cell differ in the last bits: a pair at a bin edge
        // may change bins, no more.
        assert!(moved <= 4, "tilt {tilt:?}: {moved} pair counts moved");
        assert_eq!(
            a.contacts.z_mean, reference.contacts.z_mean,
            "tilt {tilt:?}"
        );
        let q = |x: &FrameAnalysis| x.steinhardt.orders[1].mean.unwrap();
        assert!((q(&a) - q(&reference)).abs() < 1e-9, "tilt {tilt:?}");
    }
}
