//! Results of an analysis, declared once ([`schema`]) and written as files ([`files`]).
//!
//! This layer sits above [`crate::analysis`] (it reads its results) and below everything that
//! reports them: [`crate::study`], [`crate::plot`], the command line and the Python package.

pub mod files;
pub mod frame_stats;
pub mod merge;
pub mod schema;
pub mod summary;

pub use files::*;
pub use schema::{
    cell, column_named, columns, frame_json, metrics_header, metrics_row, rdf_json, Column, Layout,
    CN_DEFINITION, RDF_NORMALISATION,
};
