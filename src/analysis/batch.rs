//! Many frames from many files: stream, select, analyse, and sum g(r) over frames.

use super::frame::{AnalysisError, AnalysisSettings, FrameAnalysis};
use super::rdf::Rdf;
use crate::io::dump::count_frames;
use crate::io::{DumpError, DumpReader, FrameSelection, ReadOptions};
use std::path::PathBuf;

#[derive(Clone, Debug, Default)]
pub struct BatchOptions {
    pub settings: AnalysisSettings,
    pub frames: FrameSelection,
    pub read: ReadOptions,
}

/// What went wrong part-way; frames analysed before it are kept.
#[derive(Debug, Clone)]
pub enum BatchError {
    Input(DumpError),
    /// A stop was requested (Ctrl-C): the frames analysed before it are whole.
    Cancelled {
        file: String,
        frame_in_file: usize,
    },
    /// An analysis refused a frame (e.g. r_max beyond a walled box).
    Analysis {
        file: String,
        frame_in_file: usize,
        message: String,
    },
}

impl std::fmt::Display for BatchError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BatchError::Input(e) => write!(f, "{e}"),
            BatchError::Cancelled { file, frame_in_file } => {
                write!(f, "interrupted during {file} frame {frame_in_file}")
            }
            BatchError::Analysis {
                file,
                frame_in_file,
                message,
            } => {
                write!(f, "{file}: frame {frame_in_file}: {message}")
            }
        }
    }
}

/// Per-frame callback's view: the analysis and the frame's global index.
pub struct AnalysedFrame<'a> {
    pub index: usize,
    /// Time spent reading and parsing this frame (seconds).
    pub read_seconds: f64,
    pub analysis: &'a FrameAnalysis,
}

pub struct BatchResult {
    /// g(r) summed over all analysed frames (counts and normalisations bin by bin).
    pub combined_rdf: Option<Rdf>,
    pub frames_analysed: usize,
    /// Selected frames that held no atoms (skipped with a warning).
    pub empty_frames: usize,
    pub warnings: Vec<String>,
    pub error: Option<BatchError>,
}

/// Streams every selected frame of `files` (in order) through the analyses, calling `on_frame`
/// for each as soon as it is done. Stops at the first error, which is returned with the results
/// of every frame before it.
pub fn analyse_files(
    files: &[PathBuf],
    options: &BatchOptions,
    total_hint: &mut dyn FnMut(Option<usize>),
    on_frame: &mut dyn FnMut(AnalysedFrame<'_>) -> std::io::Result<()>,
) -> BatchResult {
    let mut result = BatchResult {
        combined_rdf: None,
        frames_analysed: 0,
        empty_frames: 0,
        warnings: Vec::new(),
        error: None,
    };
    let files = match crate::io::dump::in_timestep_order(files) {
        Ok((sorted, note)) => {
            result.warnings.extend(note);
            sorted
        }
        Err(e) => {
            result.error = Some(BatchError::Input(e));
            return result;
        }
    };
    let files = &files[..];
    // Frames whose timestep runs backwards (two runs in one file, restarts written over):
    // frame statistics assume time order, so it is said once.
    let mut last_timestep: Option<(u64, String)> = None;
    let mut backwards_said = false;
    let total = if options.frames.needs_total() {
        let mut t = 0;
        for f in files {
            match count_frames(f) {
                Ok(n) => t += n,
                Err(e) => {
                    result.error = Some(BatchError::Input(e));
                    return result;
                }
            }
        }
        Some(t)
    } else {
        None
    };
    total_hint(total.map(|t| {
        (0..t)
            .filter(|&i| options.frames.contains(i, total))
            .count()
    }));
    let last = options.frames.last_possible(total);
    let mut index = 0usize;
    'files: for path in files {
        // Single-frame formats are read whole at open: that time is the first frame's.
        let t_open = std::time::Instant::now();
        let mut reader = match DumpReader::open(path, options.read.clone()) {
            Ok(r) => r,
            Err(e) => {
                result.error = Some(BatchError::Input(e));
                break;
            }
        };
        let mut open_seconds = t_open.elapsed().as_secs_f64();
        loop {
            if last.is_some_and(|l| index > l) {
                break 'files;
            }
            if crate::cancel::stop_requested() {
                result.error = Some(BatchError::Cancelled {
                    file: path.display().to_string(),
                    frame_in_file: reader.frames_read(),
                });
                break 'files;
            }
            let wanted = options.frames.contains(index, total);
            let t_read = std::time::Instant::now();
            let step = if wanted {
                reader.next_frame().map(|f| f.map(Some))
            } else {
                reader.skip_frame().map(|more| more.then_some(None))
            };
            let frame = match step {
                Ok(None) => break,
                Ok(Some(None)) => {
                    index += 1;
                    continue;
                }
                Ok(Some(Some(f))) => f,
                Err(e) => {
                    result.warnings.append(&mut reader.warnings);
                    result.error = Some(BatchError::Input(e));
                    break 'files;
                }
            };
            let read_seconds = t_read.elapsed().as_secs_f64() + open_seconds;
            open_seconds = 0.0;
            let here = format!("{} frame {}", frame.source, frame.index_in_file);
            if let Some((before, at)) = &last_timestep {
                if frame.timestep < *before && !backwards_said {
                    backwards_said = true;
                    result.warnings.push(format!(
                        "timesteps go backwards: {here} has timestep {} after {before} at {at}; the frames are analysed in file order, and frame statistics (block averages) take that order for time",
                        frame.timestep
                    ));
                }
            }
            last_timestep = Some((frame.timestep, here));
            if frame.is_empty() {
                // LIGGGHTS writes a frame before the first insertion: nothing to analyse.
                result.empty_frames += 1;
                result.warnings.push(format!(
                    "{}: frame {} (timestep {}) has no atoms; skipped",
                    frame.source, frame.index_in_file, frame.timestep
                ));
                index += 1;
                continue;
            }
            let analysis = match FrameAnalysis::compute_cancellable(
                &frame,
                &options.settings,
                &crate::cancel::NoCancel,
            ) {
                Ok(a) => a,
                Err(AnalysisError::Cancelled) => {
                    result.error = Some(BatchError::Cancelled {
                        file: frame.source.clone(),
                        frame_in_file: frame.index_in_file,
                    });
                    break 'files;
                }
                Err(AnalysisError::Refused(message)) => {
                    result.error = Some(BatchError::Analysis {
                        file: frame.source.clone(),
                        frame_in_file: frame.index_in_file,
                        message,
                    });
                    break 'files;
                }
            };
            match result.combined_rdf.as_mut() {
                None => result.combined_rdf = Some(analysis.rdf.clone()),
                Some(c) => {
                    if let Err(message) = c.add(&analysis.rdf) {
                        result.error = Some(BatchError::Analysis {
                            file: frame.source.clone(),
                            frame_in_file: frame.index_in_file,
                            message: format!("{message}: give --rmax and --dr in d (the default) or use the same box for every frame"),
                        });
                        break 'files;
                    }
                }
            }
            if let Err(e) = on_frame(AnalysedFrame {
                index,
                read_seconds,
                analysis: &analysis,
            }) {
                result.error = Some(BatchError::Analysis {
                    file: frame.source.clone(),
                    frame_in_file: frame.index_in_file,
                    message: format!("writing results failed: {e}"),
                });
                break 'files;
            }
            result.frames_analysed += 1;
            index += 1;
        }
        result.warnings.append(&mut reader.warnings);
    }
    result
}
