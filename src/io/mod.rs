//! Reading particle files (LAMMPS/LIGGGHTS text and binary dumps, VTK, `.xyzd`; plain, gzip
//! or zstd, detected by content), writing dumps, and crash-safe file output.

pub mod atomic;
pub mod binary;
pub mod boxspec;
pub mod dump;
pub mod frames;
pub mod single;
pub mod vtk;
pub mod write;

pub use atomic::AtomicFile;
pub use boxspec::BoxSpec;
pub use dump::{DumpError, DumpReader, ReadOptions};
pub use frames::{FrameSelection, Shard};
pub use write::{format_g, write_dump_frame, NumberStyle};
