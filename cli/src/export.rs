//! `granpack export lammps|liggghts`: a scene as another engine's input.

use super::generate::SceneArgs;
use crate::spelling::say;
use anyhow::Result;
use clap::Args;
use granpack::sim::export::{export, Engine};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct ExportArgs {
    /// The engine: `lammps` (pair_style granular; the non-cohesive scenes) or `liggghts`
    /// (pair_style gran, the engine of the original study; every scene).
    #[arg(value_name = "ENGINE")]
    engine: Engine,
    #[command(flatten)]
    scene: SceneArgs,
    /// Folder for the input deck, the data file (the initial state of `granpack generate` for
    /// this seed) and scene.toml; the milestone dumps appear there when the deck runs.
    #[arg(long, short, value_name = "DIR")]
    out: PathBuf,
    /// No message.
    #[arg(long, short)]
    quiet: bool,
}

pub fn run(a: ExportArgs) -> Result<ExitCode> {
    let scene = a.scene.load()?;
    let e = match export(&scene, a.engine) {
        Ok(e) => e,
        Err(err) => {
            say!("error: {err}");
            return Ok(ExitCode::from(1));
        }
    };
    let _lock = granpack::io::atomic::prepare_output_dir(&a.out)?;
    let write = granpack::io::atomic::write_text;
    if let Some((name, text)) = &e.data {
        write(&a.out.join(name), text)?;
    }
    write(&a.out.join("scene.toml"), &scene.to_toml())?;
    write(&a.out.join(e.deck_name), &e.deck)?;
    if !a.quiet {
        let files = match &e.data {
            Some((name, _)) => format!("{} and {name}", e.deck_name),
            None => e.deck_name.to_string(),
        };
        let dumps: Vec<&str> = e.dumps.iter().map(|d| d.0.as_str()).collect();
        say!(
            "wrote {files} ({} spheres; it writes {}) to {}; run: cd {} && lmp -in {}",
            scene.particles.count,
            match dumps.len() {
                1 => dumps[0].to_string(),
                n => format!("{n} milestone dumps"),
            },
            a.out.display(),
            a.out.display(),
            e.deck_name
        );
    }
    Ok(ExitCode::SUCCESS)
}
