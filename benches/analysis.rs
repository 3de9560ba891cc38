//! Speed of each stage against a naive baseline measured in the same run.
//!
//! Input: dense random packings (φ ≈ 0.58, overlap-relaxed, particles in random order) of
//! 10³, 10⁵ and 10⁶ spheres. Ratios baseline/granpack are what to report (machines differ).
//!
//! - read: granpack's reader vs `str::split_whitespace` + `str::parse::<f64>` of the whole file.
//! - rdf (g(r) to 3 d, 300 bins): granpack's cell sweep vs one kiddo radius query per particle
//!   in file order with kiddo's built-in periodic mode (the approach of docs/reference.md §7);
//!   and the same sweep with f32 distances (`granpack-f32`, `granpack-f32-exact`).
//! - neighbours: building granpack's layer (sort, ghosts; the k-d tree is built on first use).
//! - bond list (cutoff 1.2 d): collected by the g(r) sweep ("rdf+bond_list" minus "rdf") vs one
//!   kiddo radius query per particle on the sorted layer.
//! - steinhardt (q4, q6, cutoff 1.2 d): granpack's recurrence vs evaluating each Y_lm by
//!   `spherical_harmonic(l, m, polar, azimuth)` per bond with trigonometry (scipy-style).
//!
//! The baselines run at 10³ and 10⁵ only: at 10⁶ they take minutes.
//! Run: `cargo bench --bench analysis` (add `-- rdf` etc. to pick one).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use granpack::analysis::rdf::{Rdf, RdfSettings};
use granpack::analysis::steinhardt::{Steinhardt, SteinhardtSettings};
use granpack::analysis::ylm::spherical_harmonic;
use granpack::io::{write_dump_frame, DumpReader, NumberStyle, ReadOptions};
use granpack::neighbours::{NeighbourList, Neighbours, Precision};
use granpack::synth::dense_random_packing;
use granpack::Frame;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use std::hint::black_box;
use std::path::PathBuf;

const SIZES: [usize; 3] = [1_000, 100_000, 1_000_000];
const BASELINE_MAX: usize = 100_000;

fn packing(n: usize) -> (Frame, PathBuf) {
    let dir = std::env::temp_dir().join("granpack-bench");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("dense_{n}.dump"));
    if let Ok(mut r) = DumpReader::open(&path, ReadOptions::default()) {
        if let Ok(Some(f)) = r.next_frame() {
            if f.len() == n {
                return (f, path);
            }
        }
    }
    let f = dense_random_packing(n, 0.58, 1, 60);
    let mut out = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
    write_dump_frame(&mut out, &f, None, None, NumberStyle::LiggghtsG).unwrap();
    drop(out);
    let mut r = DumpReader::open(&path, ReadOptions::default()).unwrap();
    (r.next_frame().unwrap().unwrap(), path)
}

fn naive_read(path: &PathBuf) -> usize {
    let text = std::fs::read_to_string(path).unwrap();
    let mut n = 0;
    for line in text.lines().skip(9) {
        let v: Vec<f64> = line
            .split_whitespace()
            .map(|t| t.parse::<f64>().unwrap())
            .collect();
        n += v.len();
    }
    n
}

fn naive_rdf(f: &Frame, r_max: f64, bins: usize) -> Vec<u64> {
    let tree = ImmutableKdTree::<f64, 3>::new_from_slice(&f.positions).unwrap();
    let l = f.simbox.lengths();
    let mut hist = vec![0u64; bins];
    let dr = r_max / bins as f64;
    for (i, p) in f.positions.iter().enumerate() {
        let found = tree
            .query(p)
            .periodic_boundary_condition(&l)
            .within::<SquaredEuclidean<f64>>(r_max * r_max)
            .unsorted()
            .execute();
        for r in found {
            if r.item as usize != i {
                hist[((r.distance.sqrt() / dr) as usize).min(bins - 1)] += 1;
            }
        }
    }
    hist
}

fn naive_q6(nb: &Neighbours, list: &NeighbourList) -> f64 {
    let mut sum = 0.0;
    for rank in 0..nb.len() {
        let p = nb.points()[nb.point_of_rank(rank)];
        for l in [4usize, 6] {
            let mut q = vec![num_complex::Complex64::new(0.0, 0.0); 2 * l + 1];
            for &j in list.of(rank) {
                let b = nb.points()[j as usize];
                let d = [b[0] - p[0], b[1] - p[1], b[2] - p[2]];
                let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                let (polar, azimuth) = ((d[2] / r).acos(), d[1].atan2(d[0]));
                for m in -(l as i64)..=l as i64 {
                    q[(m + l as i64) as usize] += spherical_harmonic(l, m, polar, azimuth);
                }
            }
            sum += q.iter().map(|v| v.norm_sqr()).sum::<f64>();
        }
    }
    sum
}

/// `frame` as a one-frame LAMMPS binary dump: `id type x y z radius`, one chunk.
fn binary_dump(frame: &Frame) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend((-10i64).to_le_bytes());
    out.extend(b"DUMPCUSTOM");
    out.extend(1i32.to_le_bytes());
    out.extend(2i32.to_le_bytes());
    out.extend(0i64.to_le_bytes());
    out.extend((frame.len() as i64).to_le_bytes());
    out.extend(0i32.to_le_bytes());
    for _ in 0..6 {
        out.extend(0i32.to_le_bytes());
    }
    for a in 0..3 {
        out.extend(frame.simbox.lo[a].to_le_bytes());
        out.extend(frame.simbox.hi[a].to_le_bytes());
    }
    out.extend(6i32.to_le_bytes());
    out.extend(0i32.to_le_bytes());
    out.push(0);
    let cols = b"id type x y z radius";
    out.extend((cols.len() as i32).to_le_bytes());
    out.extend(cols);
    out.extend(1i32.to_le_bytes());
    out.extend(((frame.len() * 6) as i32).to_le_bytes());
    for i in 0..frame.len() {
        let p = frame.positions[i];
        for v in [frame.ids[i] as f64, 1.0, p[0], p[1], p[2], frame.radii[i]] {
            out.extend(v.to_le_bytes());
        }
    }
    out
}

fn benches(c: &mut Criterion) {
    for n in SIZES {
        let (frame, path) = packing(n);
        let d = frame.mean_diameter();
        let mut g = c.benchmark_group(format!("n={n}"));
        g.sample_size(10);
        g.bench_function(BenchmarkId::new("read", "granpack"), |b| {
            b.iter(|| {
                DumpReader::open(&path, ReadOptions::default())
                    .unwrap()
                    .next_frame()
                    .unwrap()
                    .unwrap()
                    .len()
            })
        });
        // The same particles as a LAMMPS binary dump (the layout of src/io/binary.rs).
        let bin_path = path.with_extension("bin");
        std::fs::write(&bin_path, binary_dump(&frame)).unwrap();
        g.bench_function(BenchmarkId::new("read", "granpack-binary"), |b| {
            b.iter(|| {
                DumpReader::open(&bin_path, ReadOptions::default())
                    .unwrap()
                    .next_frame()
                    .unwrap()
                    .unwrap()
                    .len()
            })
        });
        g.bench_function(BenchmarkId::new("crowding_check", "granpack"), |b| {
            b.iter(|| granpack::neighbours::check_crowding(black_box(&frame), 3.0 * d, d).is_ok())
        });
        g.bench_function(BenchmarkId::new("neighbours", "granpack"), |b| {
            b.iter(|| {
                Neighbours::build(black_box(&frame), 3.0 * d)
                    .unwrap()
                    .point_count()
            })
        });
        let nb = Neighbours::build(&frame, 3.0 * d).unwrap();
        let settings = RdfSettings::default();
        g.bench_function(BenchmarkId::new("rdf", "granpack"), |b| {
            b.iter(|| Rdf::compute(&frame, &nb, &settings).unwrap().counts[100])
        });
        // The same sweep with f32 distances (--sweep-precision), against the f64 one above.
        for precision in [Precision::F32, Precision::F32Exact] {
            let settings = RdfSettings {
                precision,
                ..settings
            };
            g.bench_function(
                BenchmarkId::new("rdf", format!("granpack-{}", precision.name())),
                |b| b.iter(|| Rdf::compute(&frame, &nb, &settings).unwrap().counts[100]),
            );
        }
        // The bond-order list two ways: collected by the g(r) sweep (its cost is this minus
        // "rdf/granpack"), and one kiddo tree query per particle.
        g.bench_function(BenchmarkId::new("rdf+bond_list", "granpack-swept"), |b| {
            b.iter(|| {
                let (_, pairs) =
                    Rdf::compute_with_pairs(&frame, &nb, &settings, Some(1.2 * d), None, None)
                        .unwrap();
                NeighbourList::from_pairs(&nb, &pairs).bond_count()
            })
        });
        let list = NeighbourList::within(&nb, 1.2 * d).unwrap();
        let st = SteinhardtSettings::default();
        g.bench_function(BenchmarkId::new("bond_list", "kiddo-per-particle"), |b| {
            b.iter(|| NeighbourList::within(&nb, 1.2 * d).unwrap().bond_count())
        });
        g.bench_function(BenchmarkId::new("steinhardt", "granpack"), |b| {
            b.iter(|| Steinhardt::compute(&nb, &list, &st, None).bonds)
        });
        if n <= BASELINE_MAX {
            g.bench_function(BenchmarkId::new("read", "naive-parse"), |b| {
                b.iter(|| naive_read(&path))
            });
            g.bench_function(
                BenchmarkId::new("rdf", "kiddo-per-particle-periodic"),
                |b| b.iter(|| naive_rdf(&frame, 3.0 * d, 300)[100]),
            );
            g.bench_function(BenchmarkId::new("steinhardt", "trig-ylm-per-bond"), |b| {
                b.iter(|| naive_q6(&nb, &list))
            });
        }
        g.finish();
    }
}

criterion_group!(group, benches);
criterion_main!(group);
