//! Reading and writing LAMMPS/LIGGGHTS text dumps, and crash-safe file output.

pub mod atomic;
pub mod binary;
pub mod dump;
pub mod frames;
pub mod results;
pub mod write;

pub use atomic::AtomicFile;
pub use dump::{DumpError, DumpReader, ReadOptions};
pub use frames::FrameSelection;
pub use write::{format_g, write_dump_frame, NumberStyle};
