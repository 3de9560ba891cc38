//! Times the radical Voronoi stage alone on the first frame of a dump, to compare builds
//! (`cargo run --release --example voronoi_time -- FILE [REPEATS]`): the neighbour layer is
//! built once, then the tessellation is computed REPEATS times (default 3) and the best time
//! printed, with the sum of the cell volumes over the box volume and the face count as a check
//! that two builds computed the same cells.
use granpack::analysis::voronoi::{NeedsMargin, Tessellation};
use granpack::io::dump::{DumpReader, ReadOptions};
use granpack::neighbours::Neighbours;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args.next().ok_or("usage: voronoi_time FILE [REPEATS]")?;
    let repeats: usize = args.next().map_or(Ok(3), |s| s.parse())?;
    let frame = DumpReader::open(&path, ReadOptions::default())?
        .next_frame()?
        .ok_or("no frame")?;
    let d = frame.mean_diameter();
    let eps = Tessellation::default_eps(d);
    let mut margin = 3.0 * d;
    let mut best = f64::INFINITY;
    for _ in 0..repeats {
        let nb = Neighbours::build(&frame, margin)?;
        let start = Instant::now();
        let t = match Tessellation::compute(&nb, &frame.simbox, frame.max_radius(), eps, false) {
            Ok(t) => t,
            Err(NeedsMargin(m)) => {
                margin = m * 1.01;
                continue;
            }
        };
        best = best.min(start.elapsed().as_secs_f64());
        let sum: f64 = t.volume.iter().sum();
        let faces: u64 = t.faces.iter().map(|&f| f as u64).sum();
        println!(
            "{:.3} s  volume sum / box {:.15}  faces {faces}",
            start.elapsed().as_secs_f64(),
            sum / frame.simbox.volume()
        );
    }
    println!("best of {repeats}: {best:.3} s");
    Ok(())
}
