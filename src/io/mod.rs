//! Reading particle files (LAMMPS/LIGGGHTS text and binary dumps, VTK, CSV tables, (extended)
//! XYZ, `.xyzd`; plain, gzip, zstd, bzip2 or xz, detected by content), writing dumps, and
//! crash-safe file output.

pub mod atomic;
pub mod binary;
pub mod boxspec;
pub mod compressed;
pub mod contacts;
pub(crate) mod decimal;
pub mod dump;
pub mod error;
pub mod frames;
pub mod liggghts_local;
pub mod single;
pub mod vtk;
pub mod write;

pub use atomic::AtomicFile;
pub use boxspec::BoxSpec;
pub use dump::{DumpError, DumpReader, ReadOptions};
pub use frames::{FrameSelection, Shard};
pub use write::{format_g, write_dump_frame, NumberStyle};
