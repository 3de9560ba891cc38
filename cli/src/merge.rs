//! `granpack merge`: the parts of a sharded analysis into one folder.

use crate::spelling::say;
use anyhow::Result;
use clap::Args;
use granpack::results::merge::merge;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct MergeArgs {
    /// The --out folders of `granpack analyse --shard K/N`: every part, in any order.
    #[arg(required = true, value_name = "PART")]
    parts: Vec<PathBuf>,
    /// Folder for the merged results: what one unsharded `granpack analyse --out` writes.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// No summary line.
    #[arg(long, short)]
    quiet: bool,
}

pub fn run(a: MergeArgs) -> Result<ExitCode> {
    match merge(&a.parts, &a.out) {
        Ok(r) => {
            if !a.quiet {
                say!(
                    "merged {} parts ({} frames) into {}",
                    r.parts,
                    r.frames,
                    a.out.display()
                );
            }
            if r.complete {
                Ok(ExitCode::SUCCESS)
            } else {
                say!(
                    "error: a part stopped on an error (summary.json \"error\"); the frames analysed are merged"
                );
                Ok(ExitCode::from(1))
            }
        }
        Err(e) => {
            say!("error: {e}");
            Ok(ExitCode::from(1))
        }
    }
}
