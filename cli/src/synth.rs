use crate::spelling::say;
use anyhow::{bail, Result};
use clap::{Args, ValueEnum};
use granpack::io::{write_dump_frame, AtomicFile, NumberStyle};
use granpack::synth::{dense_random_packing, ideal_gas, lattice, Lattice};
use granpack::SimBox;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Clone, Copy, Debug, ValueEnum)]
enum Kind {
    Fcc,
    Hcp,
    Bcc,
    Sc,
    /// Uniform random points (no correlation) in a periodic cube.
    Gas,
    /// Dense random packing by overlap relaxation (diameter 1).
    Dense,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum Style {
    /// Lossless shortest round-trip numbers.
    Full,
    /// LIGGGHTS default: `%g` (6 significant digits) and a trailing space on each line.
    Liggghts,
}

#[derive(Args, Debug)]
pub struct SynthArgs {
    #[arg(value_enum)]
    kind: Kind,
    /// Output dump file.
    #[arg(long, short, value_name = "FILE")]
    out: PathBuf,
    /// Unit cells per axis (lattices).
    #[arg(long, default_value_t = 4)]
    cells: usize,
    /// Number of particles (gas, dense).
    #[arg(long, short, default_value_t = 1000)]
    n: usize,
    /// Nominal volume fraction (gas, dense).
    #[arg(long, default_value_t = 0.58)]
    phi: f64,
    /// Length scale: every length is multiplied by it (e.g. 4e-5 for LIGGGHTS-like SI metres).
    #[arg(long, default_value_t = 1.0)]
    scale: f64,
    /// Random seed (gas, dense).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Maximum relaxation sweeps (dense).
    #[arg(long, default_value_t = 400)]
    sweeps: usize,
    #[arg(long, value_enum, default_value = "full")]
    style: Style,
    /// Boundary flags written to the dump, e.g. "pp pp ff" for a box walled along z
    /// (the positions are not changed).
    #[arg(long, default_value = "pp pp pp")]
    boundary: String,
    /// No message on stderr.
    #[arg(long, short)]
    quiet: bool,
}

pub fn run(a: SynthArgs) -> Result<ExitCode> {
    if !(a.scale > 0.0) || !(a.phi > 0.0 && a.phi < 1.0) || a.n == 0 || a.cells == 0 {
        bail!("--scale must be > 0, --phi in (0, 1), --n and --cells >= 1");
    }
    let mut frame = match a.kind {
        Kind::Fcc => lattice(Lattice::Fcc, [a.cells; 3], [0.1, 0.2, 0.3]),
        Kind::Hcp => lattice(Lattice::Hcp, [a.cells; 3], [0.1, 0.2, 0.3]),
        Kind::Bcc => lattice(Lattice::Bcc, [a.cells; 3], [0.1, 0.2, 0.3]),
        Kind::Sc => lattice(Lattice::Sc, [a.cells; 3], [0.1, 0.2, 0.3]),
        Kind::Gas => {
            let edge = (a.n as f64 * std::f64::consts::PI / 6.0 / a.phi).cbrt();
            ideal_gas(a.n, SimBox::periodic_cube(edge), 0.5, a.seed)
        }
        Kind::Dense => dense_random_packing(a.n, a.phi, a.seed, a.sweeps),
    };
    let flags: Vec<&str> = a.boundary.split_whitespace().collect();
    if flags.len() != 3 || flags.iter().any(|f| !["pp", "ff"].contains(f)) {
        bail!("--boundary takes three flags, each pp or ff, e.g. \"pp pp ff\"");
    }
    frame.simbox.periodic = [0, 1, 2].map(|k| flags[k] == "pp");
    let s = a.scale;
    frame.simbox.lo = frame.simbox.lo.map(|x| x * s);
    frame.simbox.hi = frame.simbox.hi.map(|x| x * s);
    frame
        .positions
        .iter_mut()
        .for_each(|p| *p = p.map(|x| x * s));
    frame.radii.iter_mut().for_each(|r| *r *= s);
    let style = match a.style {
        Style::Full => NumberStyle::Full,
        Style::Liggghts => NumberStyle::LiggghtsG,
    };
    let mut f = AtomicFile::create(&a.out)?;
    write_dump_frame(&mut f, &frame, None, None, style)?;
    f.commit()?;
    if !a.quiet {
        say!(
            "wrote {} particles ({}) to {}",
            frame.len(),
            frame.source,
            a.out.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}
