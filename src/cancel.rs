//! Stopping long work on request (Ctrl-C).
//!
//! One place decides how a stop reaches every kernel: a process-wide flag that a front end
//! raises (the command line's SIGINT handler; the Python package when Python sees a
//! KeyboardInterrupt) and that the long parallel loops poll between small chunks of work — a
//! row of the pair sweep's grid, a chunk of 256 Voronoi cells, one particle's bond order — so
//! that a stop is seen within milliseconds even in a stage that takes seconds at 10⁶ spheres.
//! A flag rather than a token handed down: the kernels sit below the analysis layer, in
//! parallel loops, and Ctrl-C is addressed to the process, not to one call.
//!
//! A loop that sees the flag skips its remaining chunks and returns what it has; its caller
//! ([`Cancel`] checks between the stages of an analysis) then reports the frame as
//! cancelled, so a partial result never leaves the stage.

use std::sync::atomic::{AtomicBool, Ordering};

static STOP: AtomicBool = AtomicBool::new(false);

/// Asks every running kernel to stop.
pub fn request_stop() {
    STOP.store(true, Ordering::Relaxed);
}

/// Whether a stop was asked for (a relaxed load: cheap enough to poll per chunk).
pub fn stop_requested() -> bool {
    STOP.load(Ordering::Relaxed)
}

/// Forgets a stop request, before new work starts (the Python package, after the interrupted
/// call returned).
pub fn clear_stop() {
    STOP.store(false, Ordering::Relaxed);
}

/// Asked between the stages of an analysis whether to stop: a call's own request (the Python
/// package's, per call), or the process-wide one.
pub trait Cancel: Sync {
    fn cancelled(&self) -> bool;
}

/// Stops only on the process-wide request.
pub struct NoCancel;

impl Cancel for NoCancel {
    fn cancelled(&self) -> bool {
        stop_requested()
    }
}

impl Cancel for AtomicBool {
    fn cancelled(&self) -> bool {
        self.load(Ordering::Relaxed) || stop_requested()
    }
}
