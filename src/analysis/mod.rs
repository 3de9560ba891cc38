//! Analyses of one frame, each a small object: configure it, `compute` it on a frame's
//! [`Neighbours`](crate::neighbours::Neighbours), read its results.
//!
//! - [`rdf`]: radial distribution function g(r), its peak, first minimum and coordination number;
//! - [`contacts`]: direct contact counts and overlaps;
//! - [`steinhardt`]: bond-orientational order q_l, Lechner–Dellago q̄_l, global Q_l and ŵ_l;
//! - [`frame`]: a frame's results; [`pipeline`] computes them all in named stages on one
//!   neighbour layer, from the [`settings`].

pub mod batch;
pub mod bed;
pub mod chains;
mod checks;
mod compute;
pub mod contacts;
mod edge;
pub mod fabric;
pub mod fast;
pub mod frame;
mod gather;
pub mod load;
pub mod lone;
mod made;
mod pipeline;
pub mod profile;
pub mod rattlers;
pub mod rdf;
mod read_ahead;
pub mod region;
pub mod settings;
pub mod steinhardt;
pub mod voronoi;
pub mod walls;
pub mod wigner;
pub mod window;
pub mod xi;
mod xi_window;
pub mod ylm;

pub use crate::frame::Length;
