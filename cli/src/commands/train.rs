//! `tptf train --config FILE`: trains (or resumes) a run ([`tptf_runner::train`]).

use anyhow::Result;
use std::path::PathBuf;
use tptf_runner::experiment::ExperimentConfig;
use tptf_runner::train::{train, Report};

/// Arguments of `tptf train`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Experiment config (YAML).
    #[arg(long)]
    pub config: PathBuf,
    /// Device (default: the config's `device`, else cpu).
    #[arg(long, value_enum)]
    pub device: Option<tptf_runner::experiment::DeviceChoice>,
    /// Precision (default: the config's `precision`, else fp32).
    #[arg(long, value_enum)]
    pub precision: Option<tptf_runner::experiment::PrecisionArg>,
    /// Stop at this checkpoint of the config's schedule instead of at `train.iterations` (a
    /// long run trained in chunks, each evaluated before the next; see [`tptf_runner::train::train`]).
    #[arg(long)]
    pub until: Option<u64>,
    /// Hide the progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Runs (or resumes) training.
pub fn run(args: &Args) -> Result<Report> {
    let mut cfg = ExperimentConfig::from_yaml_file(&args.config)?;
    cfg.apply_overrides(args.device, args.precision);
    Ok(train(&cfg, args.until, args.quiet)?)
}
