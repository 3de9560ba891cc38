//! Sharded analyses: what each part keeps beside its outputs ([`ShardState`], `shard.json`), and
//! the merge of the parts into the folder one unsharded `granpack analyse --out` would have
//! written, byte for byte.
//!
//! Per-frame outputs (rows of rdf.csv, particles.csv, rdf_xi.csv, metrics.csv and the frame
//! records of summary.json) depend on their frame only, so the parts' rows are concatenated in
//! part order, which is frame order. What spans frames — g(r) summed over all of them — is
//! recomputed from each frame's own g(r), kept exactly in `shard.json` and added in frame order,
//! as the single run adds them ([`Rdf::add`]), so even its rounding is the same.

use super::files::metrics_csv;
use super::files::write_rdf_rows;
use super::schema::{rdf_json, Layout};
use super::summary::Summary;
use crate::analysis::rdf::Rdf;
use crate::io::AtomicFile;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::fmt;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The name of a part's state file.
pub const SHARD_FILE: &str = "shard.json";

/// The files a part writes whose rows are per frame, merged by concatenation (rdf.csv also
/// gains the rows of the combined g(r)). A file absent from every part is absent from the merge.
const ROW_FILES: [&str; 4] = ["rdf.csv", "particles.csv", "rdf_xi.csv", "profile.csv"];

/// Row files written only once a frame has rows for them (g(ξ) by default for frames of
/// several sizes only): a part without such frames has none.
const FILES_OF_SOME_FRAMES: [&str; 2] = ["rdf_xi.csv", "profile.csv"];

/// What a part of a sharded analysis keeps for the merge.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ShardState {
    /// granpack version that wrote the part.
    pub granpack: String,
    /// This part, K of N (K from 0).
    pub index: usize,
    pub count: usize,
    /// Frames the selection picked over all parts.
    pub selected: usize,
    /// This part's block of the selection (global frame indices).
    pub frames: Vec<usize>,
    /// The g(r) of each analysed frame of the block, in order, with full-precision counts and
    /// normalisations.
    pub rdf: Vec<Rdf>,
}

/// Why parts cannot be merged.
#[derive(Debug)]
pub enum MergeError {
    Io {
        path: PathBuf,
        message: String,
    },
    /// A part folder's file is not what a sharded analysis writes.
    Format {
        path: PathBuf,
        message: String,
    },
    /// The parts do not make one analysis (missing, repeated, different settings or versions).
    Parts(String),
}

impl fmt::Display for MergeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MergeError::Io { path, message } => write!(f, "{}: {message}", path.display()),
            MergeError::Format { path, message } => write!(f, "{}: {message}", path.display()),
            MergeError::Parts(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for MergeError {}

fn io_error(path: &Path, e: impl fmt::Display) -> MergeError {
    MergeError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

fn read_text(path: &Path) -> Result<String, MergeError> {
    std::fs::read_to_string(path).map_err(|e| io_error(path, e))
}

/// What a merge combined.
#[derive(Clone, Debug, PartialEq)]
pub struct MergeReport {
    pub parts: usize,
    pub frames: usize,
    pub complete: bool,
}

struct Part {
    dir: PathBuf,
    state: ShardState,
    summary: Summary,
}

fn load_part(dir: &Path) -> Result<Part, MergeError> {
    let state_path = dir.join(SHARD_FILE);
    if !state_path.is_file() {
        return Err(MergeError::Format {
            path: dir.to_path_buf(),
            message: format!(
                "no {SHARD_FILE}: not the output folder of a sharded analysis (`granpack analyse --shard K/N`)"
            ),
        });
    }
    let state: ShardState =
        serde_json::from_str(&read_text(&state_path)?).map_err(|e| MergeError::Format {
            path: state_path.clone(),
            message: format!("not a shard state written by granpack: {e}"),
        })?;
    let summary_path = dir.join("summary.json");
    let summary: Summary =
        serde_json::from_str(&read_text(&summary_path)?).map_err(|e| MergeError::Format {
            path: summary_path.clone(),
            message: format!("not a summary written by granpack analyse: {e}"),
        })?;
    Ok(Part {
        dir: dir.to_path_buf(),
        state,
        summary,
    })
}

/// Checks that the parts are the N parts of one analysis, and orders them by index.
fn check_parts(mut parts: Vec<Part>) -> Result<Vec<Part>, MergeError> {
    parts.sort_by_key(|p| p.state.index);
    let first = &parts[0];
    let n = first.state.count;
    for p in &parts {
        let same = |what: &str, differ: bool| {
            if !differ {
                Ok(())
            } else {
                Err(MergeError::Parts(format!(
                    "{} and {} differ in their {what}: parts of one analysis are run with the same files and settings",
                    first.dir.display(),
                    p.dir.display()
                )))
            }
        };
        if p.state.count != n || p.state.selected != first.state.selected {
            return Err(MergeError::Parts(format!(
                "{} is part {}/{} of {} frames, {} part {}/{} of {}: not parts of one analysis",
                p.dir.display(),
                p.state.index,
                p.state.count,
                p.state.selected,
                first.dir.display(),
                first.state.index,
                n,
                first.state.selected
            )));
        }
        if p.state.granpack != first.state.granpack {
            return Err(MergeError::Parts(format!(
                "{} was written by granpack {} and {} by {}: rerun the parts with one version",
                p.dir.display(),
                p.state.granpack,
                first.dir.display(),
                first.state.granpack
            )));
        }
        same("input files", p.summary.files != first.summary.files)?;
        same("settings", p.summary.settings != first.summary.settings)?;
    }
    let have: Vec<usize> = parts.iter().map(|p| p.state.index).collect();
    if let Some(w) = have.windows(2).find(|w| w[0] == w[1]) {
        return Err(MergeError::Parts(format!(
            "part {}/{n} is given twice",
            w[0]
        )));
    }
    let missing: Vec<String> = (0..n)
        .filter(|k| !have.contains(k))
        .map(|k| format!("{k}/{n}"))
        .collect();
    if !missing.is_empty() {
        return Err(MergeError::Parts(format!(
            "missing part(s) {} of {n}: merge needs every part",
            missing.join(", ")
        )));
    }
    Ok(parts)
}

/// The rows of the row file `name` over the parts that have it (`present`), under the first
/// header; rdf.csv ends with the g(r) combined over every part.
fn merged_rows(
    parts: &[Part],
    present: &[bool],
    name: &str,
    combined: Option<&Rdf>,
    out: &Path,
) -> Result<Vec<u8>, MergeError> {
    let mut text = Vec::new();
    for p in parts
        .iter()
        .zip(present)
        .filter(|(_, &there)| there)
        .map(|(p, _)| p)
    {
        let body = read_text(&p.dir.join(name))?;
        let mut lines = body.split_inclusive('\n');
        let header = lines.next().unwrap_or_default();
        if text.is_empty() {
            text.extend_from_slice(header.as_bytes());
        }
        for line in lines {
            // A part's own combined g(r) is replaced by the one over every part.
            if name == "rdf.csv" && line.starts_with("all,") {
                continue;
            }
            text.extend_from_slice(line.as_bytes());
        }
    }
    if name == "rdf.csv" {
        if let Some(c) = combined.filter(|c| c.frames > 1) {
            write_rdf_rows(&mut text, "all", c).map_err(|e| io_error(out, e))?;
        }
    }
    Ok(text)
}

/// Merges the part folders `dirs` (in any order) into `out`, which then holds what one
/// unsharded analysis writes. Every file is written to a temporary name and renamed, so a
/// failed merge leaves no half file.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<MergeReport, MergeError> {
    if dirs.is_empty() {
        return Err(MergeError::Parts("no part folder given".into()));
    }
    let parts = check_parts(
        dirs.iter()
            .map(|d| load_part(d))
            .collect::<Result<_, _>>()?,
    )?;
    // g(r) over every frame, added in frame order as the single run adds them.
    let mut combined: Option<Rdf> = None;
    for p in &parts {
        for r in &p.state.rdf {
            match combined.as_mut() {
                None => combined = Some(r.clone()),
                Some(c) => c.add(r).map_err(|m| {
                    MergeError::Parts(format!("{}: {m}", p.dir.join(SHARD_FILE).display()))
                })?,
            }
        }
    }
    let mut files: Vec<(&str, Vec<u8>)> = Vec::new();
    for name in ROW_FILES {
        let present: Vec<bool> = parts.iter().map(|p| p.dir.join(name).is_file()).collect();
        if !present.iter().any(|&b| b) {
            continue;
        }
        // A part may lack a file of some frames only when none of its frames has rows for it.
        let has_rows = |p: &Part| {
            let key = if name == "rdf_xi.csv" {
                "xi"
            } else {
                "profile"
            };
            !FILES_OF_SOME_FRAMES.contains(&name)
                || p.summary.frames.iter().any(|f| f[key].is_object())
        };
        if let Some((p, _)) = parts
            .iter()
            .zip(&present)
            .find(|(p, &there)| !there && has_rows(p))
        {
            return Err(MergeError::Format {
                path: p.dir.join(name),
                message: "missing, while other parts have it".into(),
            });
        }
        files.push((
            name,
            merged_rows(&parts, &present, name, combined.as_ref(), out)?,
        ));
    }
    let records: Vec<Value> = parts
        .iter()
        .flat_map(|p| p.summary.frames.iter().cloned())
        .collect();
    let layout = Layout::of_records(&parts[0].summary.settings.l, &records);
    files.push(("metrics.csv", metrics_csv(&records, &layout).into_bytes()));
    let frames = records.len();
    let complete = parts.iter().all(|p| p.summary.complete);
    // Over every frame, from the merged table, as the single run computes them.
    let frame_statistics = files
        .iter()
        .find(|(name, _)| *name == "metrics.csv")
        .and_then(|(_, t)| super::frame_stats::frame_statistics(&String::from_utf8_lossy(t)));
    let summary = Summary {
        combined_rdf: combined.as_ref().map(rdf_json),
        complete,
        error: parts.iter().find_map(|p| p.summary.error.clone()),
        frame_statistics,
        frames: records,
        ..parts[0].summary.clone()
    };
    let json = serde_json::to_vec_pretty(&summary).map_err(|e| io_error(out, e))?;
    files.push(("summary.json", json));
    let _lock =
        crate::io::atomic::prepare_output_dir(out).map_err(|e| io_error(out, format!("{e:#}")))?;
    for (name, bytes) in files {
        let path = out.join(name);
        let mut f = AtomicFile::create(&path).map_err(|e| io_error(&path, e))?;
        f.write_all(&bytes).map_err(|e| io_error(&path, e))?;
        f.commit().map_err(|e| io_error(&path, e))?;
    }
    Ok(MergeReport {
        parts: parts.len(),
        frames,
        complete,
    })
}
