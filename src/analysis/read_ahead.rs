//! Reading a trajectory one frame ahead of its analysis.
//!
//! As soon as frame k is handed over, the read of frame k + 1 is spawned as a job of the
//! thread pool the analysis runs in, so the read's serial part (system calls, the copy out of
//! the page cache, decompression) runs beside the analysis instead of between two frames, and
//! `--threads` counts it. At most two frames are in memory: the one analysed and the one read.
//!
//! The job never waits for anybody, and the analysis waits for it by running the pool's
//! pending jobs (the read among them) until its result is there. Waiting any other way
//! deadlocks whenever every worker waits: with one thread, or when many files are analysed
//! in parallel. Which frames are read, skipped or refused is decided as the one-thread loop
//! did, in file order, so the results are the same bytes.

use crate::frame::Frame;
use crate::io::{DumpError, DumpReader, FrameSelection};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, TryRecvError};
use std::sync::Arc;
use std::time::Duration;

/// One hand-over of the reader, in file order.
pub(super) enum Ahead {
    /// A selected frame, its index over all the files, and the seconds it took to read (the
    /// file's opening included for its first frame).
    Frame {
        frame: Frame,
        index: usize,
        read_seconds: f64,
    },
    /// The file is read to its end; the next file's first frame has this index.
    FileEnd {
        next_index: usize,
    },
    /// The selection can take no later frame.
    SelectionEnd,
    /// A stop was asked for before the frame at this index in the file was read.
    Cancelled {
        frame_in_file: usize,
    },
    Failed(DumpError),
}

/// Which frames the reader reads: the selection, the run's frame count when it is needed,
/// the last index it can take, and the index of the file's first frame over all the files.
pub(super) struct Plan {
    pub frames: FrameSelection,
    pub total: Option<usize>,
    pub last: Option<usize>,
    pub first_index: usize,
}

/// A file being read, between two frames.
struct Reading {
    reader: DumpReader,
    plan: Plan,
    /// The index of the next frame over all the files.
    index: usize,
    /// The file's opening time, not yet charged to a frame.
    open_seconds: f64,
}

/// What one read job hands back: a hand-over, the reader's warnings since the last one, and
/// the file to go on with after a frame.
struct Step {
    ahead: Ahead,
    warnings: Vec<String>,
    rest: Option<Reading>,
}

/// The frames of one file, each read while the one before it is analysed.
pub(super) struct ReadAhead {
    next: Receiver<std::thread::Result<Step>>,
    /// Cleared when the analysis stops early, so that a read not yet begun is not begun.
    wanted: Arc<AtomicBool>,
}

impl ReadAhead {
    /// Starts reading the first selected frame of `reader`'s file.
    pub fn start(reader: DumpReader, plan: Plan, open_seconds: f64) -> ReadAhead {
        let wanted = Arc::new(AtomicBool::new(true));
        let index = plan.first_index;
        let reading = Reading {
            reader,
            plan,
            index,
            open_seconds,
        };
        ReadAhead {
            next: spawn(reading, wanted.clone()),
            wanted,
        }
    }

    /// The next hand-over, with the reader's warnings since the last; the read of the frame
    /// after it is started before this returns.
    pub fn next(&mut self) -> (Ahead, Vec<String>) {
        let step = match wait(&self.next) {
            Ok(step) => step,
            Err(panic) => std::panic::resume_unwind(panic),
        };
        if let Some(rest) = step.rest {
            self.next = spawn(rest, self.wanted.clone());
        }
        (step.ahead, step.warnings)
    }
}

impl Drop for ReadAhead {
    fn drop(&mut self) {
        self.wanted.store(false, Ordering::Relaxed);
    }
}

/// The read of the next frame as a job of the current pool; a panic in it is handed over.
fn spawn(reading: Reading, wanted: Arc<AtomicBool>) -> Receiver<std::thread::Result<Step>> {
    let (send, receive) = sync_channel(1);
    rayon::spawn(move || {
        if !wanted.load(Ordering::Relaxed) {
            return;
        }
        let step = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| reading.step()));
        // The analysis may have stopped meanwhile; then nobody wants the frame.
        let _ = send.send(step);
    });
    receive
}

/// The job's result, running the pool's pending jobs (the job itself among them) meanwhile.
fn wait<T>(result: &Receiver<T>) -> T {
    loop {
        match result.try_recv() {
            Ok(t) => return t,
            Err(TryRecvError::Disconnected) => panic!("a read job ends with its result"),
            Err(TryRecvError::Empty) => {}
        }
        match rayon::yield_now() {
            Some(rayon::Yield::Executed) => {}
            // Nothing left to run here: the job runs on another worker (or this thread is
            // outside any pool, where the job runs on the global pool's workers).
            _ => {
                if let Ok(t) = result.recv_timeout(Duration::from_micros(200)) {
                    return t;
                }
            }
        }
    }
}

impl Reading {
    /// Reads on to the next selected frame, or to what ends the file or the run.
    fn step(mut self) -> Step {
        let ahead = loop {
            if self.plan.last.is_some_and(|l| self.index > l) {
                break Ahead::SelectionEnd;
            }
            if crate::cancel::stop_requested() {
                break Ahead::Cancelled {
                    frame_in_file: self.reader.frames_read(),
                };
            }
            let started = std::time::Instant::now();
            let read = if self.plan.frames.contains(self.index, self.plan.total) {
                self.reader.next_frame().map(|f| f.map(Some))
            } else {
                self.reader.skip_frame().map(|more| more.then_some(None))
            };
            match read {
                Ok(None) => {
                    break Ahead::FileEnd {
                        next_index: self.index,
                    }
                }
                Ok(Some(None)) => self.index += 1,
                Ok(Some(Some(frame))) => {
                    let read_seconds =
                        started.elapsed().as_secs_f64() + std::mem::take(&mut self.open_seconds);
                    let ahead = Ahead::Frame {
                        frame,
                        index: self.index,
                        read_seconds,
                    };
                    self.index += 1;
                    let warnings = std::mem::take(&mut self.reader.warnings);
                    return Step {
                        ahead,
                        warnings,
                        rest: Some(self),
                    };
                }
                Err(e) => break Ahead::Failed(e),
            }
        };
        Step {
            ahead,
            warnings: std::mem::take(&mut self.reader.warnings),
            rest: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::ReadOptions;

    /// Four frames of two atoms, timesteps 0, 10, 20, 30, the last cut short.
    fn trajectory(dir: &std::path::Path) -> std::path::PathBuf {
        let mut text = String::new();
        for t in 0..4 {
            text += &format!(
                "ITEM: TIMESTEP\n{}\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS pp pp pp\n0 4\n0 4\n0 4\nITEM: ATOMS id x y z radius\n1 1 1 1 0.5\n",
                10 * t
            );
            if t < 3 {
                text += "2 2 2 2 0.5\n";
            }
        }
        let path = dir.join("trajectory.dump");
        std::fs::write(&path, text).unwrap();
        path
    }

    /// Every hand-over until the file ends or fails: (timestep, index) of each frame, and how
    /// it ended.
    fn hand_overs(path: &std::path::Path, frames: &str) -> (Vec<(u64, usize)>, String) {
        let reader = DumpReader::open(path, ReadOptions::default()).unwrap();
        let plan = Plan {
            frames: frames.parse().unwrap(),
            total: None,
            last: None,
            first_index: 5,
        };
        let mut ahead = ReadAhead::start(reader, plan, 0.0);
        let mut seen = Vec::new();
        loop {
            match ahead.next().0 {
                Ahead::Frame { frame, index, .. } => seen.push((frame.timestep, index)),
                Ahead::FileEnd { next_index } => return (seen, format!("end {next_index}")),
                Ahead::Failed(e) => return (seen, format!("failed at line {}", e.line)),
                Ahead::SelectionEnd => return (seen, "selection end".into()),
                Ahead::Cancelled { .. } => return (seen, "cancelled".into()),
            }
        }
    }

    #[test]
    fn frames_come_in_order_in_a_pool_of_one_thread_and_outside_any_pool() {
        let dir = tempfile::tempdir().unwrap();
        let path = trajectory(dir.path());
        // The fourth frame is cut short: three frames, then the error at its end.
        let expected = vec![(0, 5), (10, 6), (20, 7)];
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let in_one = one.install(|| hand_overs(&path, "::1"));
        let outside = hand_overs(&path, "::1");
        assert_eq!(in_one.0, expected);
        assert!(in_one.1.starts_with("failed"), "{}", in_one.1);
        assert_eq!(outside, in_one);
        // Indices count over all the files: 5 is the file's first frame; 6 and 8 are skipped.
        let picked = one.install(|| hand_overs(&path, "5,7"));
        assert_eq!(picked.0, vec![(0, 5), (20, 7)]);
        // The many analyses of a parallel loop all wait on their reads, and all finish.
        use rayon::prelude::*;
        let two = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let all: Vec<_> = two.install(|| {
            (0..16)
                .into_par_iter()
                .map(|_| hand_overs(&path, "5::2"))
                .collect()
        });
        assert!(all.iter().all(|r| r.0 == vec![(0, 5), (20, 7)]));
    }
}
