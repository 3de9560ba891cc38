//! Many frames from many files: stream, select, analyse, and sum g(r) over frames.

use super::frame::FrameAnalysis;
use super::rdf::Rdf;
use super::read_ahead::{Ahead, Plan, ReadAhead};
use super::settings::{AnalysisError, AnalysisSettings};
use crate::io::dump::count_frames;
use crate::io::{DumpError, DumpReader, FrameSelection, ReadOptions};
use crate::setting::Setting;
use std::ops::ControlFlow;
use std::path::PathBuf;

#[derive(Clone, Debug, Default)]
pub struct BatchOptions {
    pub settings: AnalysisSettings,
    pub frames: FrameSelection,
    pub read: ReadOptions,
    /// Contact files (LAMMPS `dump local`) whose frames pair with the atom frames by timestep,
    /// and where their columns are.
    pub contacts: Vec<PathBuf>,
    pub contact_columns: crate::io::contacts::ContactColumnMap,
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
            BatchError::Cancelled {
                file,
                frame_in_file,
            } => {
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
    let total = match total_frames(files, options) {
        Ok(t) => t,
        Err(e) => {
            result.error = Some(BatchError::Input(e));
            return result;
        }
    };
    total_hint(total.map(|t| {
        (0..t)
            .filter(|&i| options.frames.contains(i, total))
            .count()
    }));
    let contacts = match options.contacts.is_empty() {
        true => None,
        false => match crate::io::contacts::ContactStream::open(
            &options.contacts,
            options.contact_columns.clone(),
        ) {
            Ok(c) => Some(c),
            Err(e) => {
                result.error = Some(BatchError::Input(e));
                return result;
            }
        },
    };
    let mut run = Run {
        options,
        contacts,
        total,
        last: options.frames.last_possible(total),
        index: 0,
        time_order: TimeOrder::default(),
        sizes: SizeDrift::default(),
        on_frame,
        result,
    };
    for path in files {
        if run.file(path).is_break() {
            break;
        }
    }
    let every_frame = run.options.frames == FrameSelection::default();
    if let (Some(c), true, None) = (run.contacts.as_mut(), every_frame, &run.result.error) {
        if let Err(e) = c.drain() {
            run.result.warnings.push(format!(
                "the contact frames after the last atom frame were not all read: {e}"
            ));
        }
    }
    if let Some(unused) = run.contacts.as_ref().map(|c| &c.unused) {
        if !unused.is_empty() && every_frame {
            let shown: Vec<String> = unused.iter().take(5).map(u64::to_string).collect();
            run.result.warnings.push(format!(
                "{} contact frames matched no atom frame (timesteps {}{}): only the atom frames' timesteps are analysed",
                unused.len(),
                shown.join(", "),
                if unused.len() > 5 { ", …" } else { "" }
            ));
        }
    }
    run.result
}

/// The frames of every file (for a selection that counts from the end), or `None` when the
/// selection does not need it.
fn total_frames(files: &[PathBuf], options: &BatchOptions) -> Result<Option<usize>, DumpError> {
    if !options.frames.needs_total() {
        return Ok(None);
    }
    let mut t = 0;
    for f in files {
        t += count_frames(f)?;
    }
    Ok(Some(t))
}

/// Frames whose timestep runs backwards (two runs in one file, restarts written over): frame
/// statistics assume time order, so it is said once.
#[derive(Default)]
struct TimeOrder {
    last: Option<(u64, String)>,
    said: bool,
}

impl TimeOrder {
    /// The warning for `frame` when it is the first to go back in time.
    fn see(&mut self, frame: &crate::frame::Frame) -> Option<String> {
        let here = format!("{} frame {}", frame.source, frame.index_in_file);
        let mut warning = None;
        if let Some((before, at)) = &self.last {
            if frame.timestep < *before && !self.said {
                self.said = true;
                warning = Some(format!(
                    "timesteps go backwards: {here} has timestep {} after {before} at {at}; the frames are analysed in file order, and frame statistics (block averages) take that order for time",
                    frame.timestep
                ));
            }
        }
        self.last = Some((frame.timestep, here));
        warning
    }
}

/// How far apart two frames' mean diameters may be before their summed g(r) is warned about:
/// the sum bins every frame alike, in the first frame's units of d.
const DIAMETER_DRIFT: f64 = 0.01;

/// The frames' mean diameters, compared with the first frame's.
#[derive(Default)]
struct SizeDrift {
    first: Option<(f64, String)>,
    said: bool,
}

impl SizeDrift {
    /// The warning for `frame` when it is the first whose mean diameter differs from the
    /// first frame's by more than [`DIAMETER_DRIFT`].
    fn see(&mut self, frame: &crate::frame::Frame) -> Option<String> {
        let d = frame.mean_diameter();
        let Some((d0, at)) = &self.first else {
            self.first = Some((d, format!("{} frame {}", frame.source, frame.index_in_file)));
            return None;
        };
        if self.said || ((d - d0) / d0).abs() <= DIAMETER_DRIFT {
            return None;
        }
        self.said = true;
        Some(format!(
            "the mean diameter changes from {d0:e} ({at}) to {d:e} ({} frame {}), by more than {} %: the g(r) summed over the frames (`all`, combined_rdf) bins every frame alike, so its peaks blur; read each frame's g(r), or sum frames of one size",
            frame.source,
            frame.index_in_file,
            100.0 * DIAMETER_DRIFT
        ))
    }
}

/// Where a frame sits in the run, and how long it took to read.
struct AnalysedAt {
    index: usize,
    read_seconds: f64,
}

/// One frame analysed, its g(r) added to the frames' sum, and handed to `on_frame`.
fn analyse_frame(
    frame: &crate::frame::Frame,
    options: &BatchOptions,
    contacts: Option<&mut crate::io::contacts::ContactStream>,
    at: AnalysedAt,
    combined_rdf: &mut Option<Rdf>,
    on_frame: &mut dyn FnMut(AnalysedFrame<'_>) -> std::io::Result<()>,
) -> Result<(), BatchError> {
    let (file, frame_in_file) = (frame.source.clone(), frame.index_in_file);
    let refused = |message: String| BatchError::Analysis {
        file: file.clone(),
        frame_in_file,
        message,
    };
    let started = std::time::Instant::now();
    let contact_frame = contacts
        .map(|c| {
            let atoms = format!("{file} frame {frame_in_file}");
            c.frame_at(frame.timestep, &atoms)
        })
        .transpose()
        .map_err(BatchError::Input)?;
    let contact_read = started.elapsed().as_secs_f64();
    let mut analysis = match FrameAnalysis::compute_with_contacts(
        frame,
        contact_frame.as_ref(),
        &options.settings,
        &crate::cancel::NoCancel,
    ) {
        Ok(a) => a,
        Err(AnalysisError::Cancelled) => {
            return Err(BatchError::Cancelled {
                file: file.clone(),
                frame_in_file,
            })
        }
        Err(AnalysisError::Refused(message)) => return Err(refused(message)),
    };
    analysis.times.contact_read = contact_read;
    match combined_rdf.as_mut() {
        None => *combined_rdf = Some(analysis.rdf.clone()),
        Some(c) => c.add(&analysis.rdf).map_err(|message| {
            refused(format!(
                "{message}: give {} and {} in d (the default) or use the same box for every frame",
                Setting::Rmax,
                Setting::Dr
            ))
        })?,
    }
    on_frame(AnalysedFrame {
        index: at.index,
        read_seconds: at.read_seconds,
        analysis: &analysis,
    })
    .map_err(|e| refused(format!("writing results failed: {e}")))
}

/// One analysis over many files: the position in the frames, and what it has found.
struct Run<'a> {
    options: &'a BatchOptions,
    contacts: Option<crate::io::contacts::ContactStream>,
    total: Option<usize>,
    /// The last frame index the selection can take.
    last: Option<usize>,
    /// The next frame's index over all the files.
    index: usize,
    time_order: TimeOrder,
    sizes: SizeDrift,
    on_frame: &'a mut dyn FnMut(AnalysedFrame<'_>) -> std::io::Result<()>,
    result: BatchResult,
}

impl Run<'_> {
    /// The selected frames of one file, read one ahead of their analysis; `Break` when the
    /// run ends here (an error, a stop, or the last selected frame passed).
    fn file(&mut self, path: &std::path::Path) -> ControlFlow<()> {
        // Single-frame formats are read whole at open: that time is the first frame's.
        let t_open = std::time::Instant::now();
        let reader = match DumpReader::open(path, self.options.read.clone()) {
            Ok(r) => r,
            Err(e) => {
                self.result.error = Some(BatchError::Input(e));
                return ControlFlow::Break(());
            }
        };
        let plan = Plan {
            frames: self.options.frames.clone(),
            total: self.total,
            last: self.last,
            first_index: self.index,
        };
        let open_seconds = t_open.elapsed().as_secs_f64();
        self.frames_of(path, ReadAhead::start(reader, plan, open_seconds))
    }

    /// Analyses the frames the reader hands over until the file or the run ends. The
    /// reader's warnings join the run's when the file ends or fails to read.
    fn frames_of(&mut self, path: &std::path::Path, mut frames: ReadAhead) -> ControlFlow<()> {
        let mut reader_warnings = Vec::new();
        loop {
            let (ahead, mut warnings) = frames.next();
            reader_warnings.append(&mut warnings);
            let (frame, index, read_seconds) = match ahead {
                Ahead::Frame {
                    frame,
                    index,
                    read_seconds,
                } => (frame, index, read_seconds),
                Ahead::FileEnd { next_index } => {
                    self.index = next_index;
                    self.result.warnings.append(&mut reader_warnings);
                    return ControlFlow::Continue(());
                }
                Ahead::SelectionEnd => return ControlFlow::Break(()),
                Ahead::Cancelled { frame_in_file } => {
                    self.result.error = Some(BatchError::Cancelled {
                        file: path.display().to_string(),
                        frame_in_file,
                    });
                    return ControlFlow::Break(());
                }
                Ahead::Failed(e) => {
                    self.result.warnings.append(&mut reader_warnings);
                    self.result.error = Some(BatchError::Input(e));
                    return ControlFlow::Break(());
                }
            };
            self.result.warnings.extend(self.time_order.see(&frame));
            if frame.is_empty() {
                // LIGGGHTS writes a frame before the first insertion: nothing to analyse.
                self.result.empty_frames += 1;
                self.result.warnings.push(format!(
                    "{}: frame {} (timestep {}) has no atoms; skipped",
                    frame.source, frame.index_in_file, frame.timestep
                ));
                continue;
            }
            self.result.warnings.extend(self.sizes.see(&frame));
            let at = AnalysedAt {
                index,
                read_seconds,
            };
            if let Err(e) = analyse_frame(
                &frame,
                self.options,
                self.contacts.as_mut(),
                at,
                &mut self.result.combined_rdf,
                &mut *self.on_frame,
            ) {
                self.result.error = Some(e);
                return ControlFlow::Break(());
            }
            self.result.frames_analysed += 1;
        }
    }
}
