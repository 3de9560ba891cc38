//! The command line: a thin layer of clap over the library. Flags become the library's typed
//! settings here, once; the library never sees clap, a terminal or a progress bar.

mod analyse;
mod export;
mod generate;
mod merge;
mod run;
mod spelling;
mod synth;

use clap::{Parser, Subcommand};
use spelling::say;
use std::process::ExitCode;

#[derive(Parser, Debug)]
#[command(name = "granpack", version, about = "Structure of sphere packings: grow Hertz/sJKR packings, and analyse LAMMPS/LIGGGHTS dumps (g(r), coordination, Steinhardt order)", long_about = None)]
pub struct Cli {
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long, global = true, value_name = "N")]
    threads: Option<usize>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Analyse LAMMPS/LIGGGHTS dumps: g(r), coordination number, contacts, Steinhardt q_l.
    Analyse(analyse::AnalyseArgs),
    /// Generate a packing: grow spheres in a periodic box (snapshots at volume-fraction
    /// milestones), or pour them into a container until at rest (`granpack scenes`).
    Generate(generate::GenerateArgs),
    /// Print a scene's growth schedule (events, Rgrowrate, the step and φ of each milestone) or a
    /// pour's plan (batches, timestep, end condition, the bed's region).
    Schedule(generate::ScheduleArgs),
    /// Write a scene as a LAMMPS or LIGGGHTS input deck and data file (the same initial state,
    /// growth schedule and milestone dumps as `generate`).
    Export(export::ExportArgs),
    /// Join the parts of a sharded analysis (`analyse --shard K/N`) into the folder one run writes.
    Merge(merge::MergeArgs),
    /// Generate and analyse a sweep (models × restitutions × growth rates × seeds) and chart it.
    Run(run::RunArgs),
    /// Chart metric-versus-volume-fraction from metrics.csv files (re-plot without rerunning).
    Plot(run::PlotArgs),
    /// Write a study folder's report.html: charts, sortable metrics table, scene, definitions,
    /// provenance and timings in one self-contained page (`granpack run` writes it too).
    Report(run::ReportArgs),
    /// Measure the speed–accuracy trade of every knob (timestep, growth interval, skin, bin width, r_max, neighbour rule).
    Tradeoff(run::TradeoffArgs),
    /// Write synthetic structures (lattices, ideal gas, dense random packing) as dumps.
    Synth(synth::SynthArgs),
    /// List every result (JSON key, metrics.csv column, unit, definition) as a Markdown table.
    Metrics,
    /// List the built-in scenes (`granpack generate NAME` runs one; `--set` overrides its keys).
    Scenes,
}

/// Writes what a command prints on standard output. A reader that has gone away (`| head`,
/// `| true`) is no error: whatever the command writes to files is written already or is
/// written after this, so the command goes on and ends with its own status, quietly, as Unix
/// tools do (Rust ignores SIGPIPE, so `print!` would panic here instead).
fn print_stdout(text: &str) -> std::io::Result<()> {
    use std::io::Write;
    let text = spelling::spelled(text);
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => other,
    }
}

/// Whether the running command stops on Ctrl-C by finishing what it has (analyse: the
/// frames done are written); any other ends at once.
static STOPPABLE: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// The binary's Ctrl-C: a stoppable command is asked to stop ([`granpack::cancel`]); a second
/// Ctrl-C, or one during any other command, ends the process with status 130. Installed by
/// the binary only: the Python package keeps Python's own KeyboardInterrupt.
fn stop_on_ctrl_c() {
    let _ = ctrlc::set_handler(|| {
        let stoppable = STOPPABLE.load(std::sync::atomic::Ordering::Relaxed);
        if !stoppable || granpack::cancel::stop_requested() {
            std::process::exit(analyse::INTERRUPTED as i32);
        }
        granpack::cancel::request_stop();
        say!("\ninterrupt: finishing the output of the frames done (Ctrl-C again to quit now)");
    });
}

/// Exit codes: 0 success, 1 bad input or failed analysis (results so far are written), 2 usage,
/// 130 interrupted (analyse: the frames done are written).
pub fn run() -> ExitCode {
    stop_on_ctrl_c();
    ExitCode::from(run_from(std::env::args_os()))
}

/// The command line with these arguments (the first is the program name), in this process:
/// usage errors are printed and returned as exit code 2, never by exiting, so that the Python
/// package can call it.
pub fn run_from<I, T>(args: I) -> u8
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return e.exit_code().clamp(0, 255) as u8;
        }
    };
    let threads = match cli.threads {
        Some(0) => {
            say!("error: --threads must be at least 1");
            return 2;
        }
        Some(n) => n,
        None => rayon::current_num_threads(),
    };
    // A pool of its own rather than the global one, which can be set only once per process.
    let pool = match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
        Ok(p) => p,
        Err(e) => {
            say!("error: cannot start {threads} threads: {e}");
            return 2;
        }
    };
    let result = pool.install(|| match cli.command {
        Command::Analyse(a) => analyse::run(a),
        Command::Synth(s) => synth::run(s),
        Command::Generate(g) => generate::run(g),
        Command::Schedule(s) => generate::schedule(s),
        Command::Merge(m) => merge::run(m),
        Command::Export(e) => export::run(e),
        Command::Run(r) => run::run(r),
        Command::Plot(p) => run::plot(p),
        Command::Report(r) => run::report(r),
        Command::Tradeoff(t) => run::tradeoff(t),
        Command::Scenes => {
            print_stdout(&generate::list_scenes())?;
            Ok(ExitCode::SUCCESS)
        }
        Command::Metrics => {
            print_stdout(&granpack::results::schema::markdown())?;
            Ok(ExitCode::SUCCESS)
        }
    });
    match result {
        // The subcommands return 0, 1 or 2 (ExitCode has no accessor to read them back).
        Ok(code) => [0, 1, 2, analyse::INTERRUPTED]
            .into_iter()
            .find(|&c| ExitCode::from(c) == code)
            .unwrap_or(1),
        Err(e) => {
            say!("error: {e:#}");
            1
        }
    }
}
