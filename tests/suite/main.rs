//! Every integration test in one crate (one binary to link), a module per area.

mod brute_force;
mod centres;
mod cli;
mod cli_generate;
mod cli_run;
mod export;
mod first_use;
mod friction;
mod fuzz_inputs;
mod golden;
mod input_defects;
mod jamming;
mod lattices;
mod polydisperse;
mod reader;
mod shard_merge;
mod sim;
mod tilted;
mod unix;
mod voronoi_regions;
