//! granpack: the structure of sphere packings.
//!
//! `Frame` → [`neighbours::Neighbours`] → [`analysis`] (g(r), contacts, Steinhardt order),
//! with LAMMPS/LIGGGHTS dump reading and writing in [`io`], the growth simulator that makes
//! packings in [`sim`]. The command line is a crate of its own (`cli/`): nothing here sees it.

pub mod analysis;
pub mod buffer;
pub mod cancel;
pub mod frame;
pub mod io;
pub mod named;
pub mod neighbours;
pub mod numbers;
pub mod plot;
pub mod results;
pub mod setting;
pub mod sim;
pub mod simd;
pub mod study;
pub mod synth;
pub mod team;

pub use frame::{Frame, SimBox};
