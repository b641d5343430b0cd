//! Library half of the `tptf` command: configs, provenance and the subcommands, so that
//! integration tests can call them directly.

pub mod bench;
pub mod claims;
pub mod commands;
pub mod config;
pub mod experiment;
pub mod grid;
pub mod paper;
pub mod plot;
pub mod provenance;
pub mod raster;
pub mod scores;
pub mod slurm;
