//! `tptf probe --run DIR --validation N`: a run's pick and place errors on held-out
//! train-split episodes ([`tptf_runner::probe`]).

use anyhow::Result;
use std::path::PathBuf;
use tptf_runner::experiment::ExperimentConfig;
use tptf_runner::probe::{probe, ProbeSummary};

/// Arguments of `tptf probe`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Run directory (holding `config.yaml` and `checkpoints/`).
    #[arg(long)]
    pub run: PathBuf,
    /// Validation episodes: the train-split episodes after the run's `data.train_episodes`.
    #[arg(long, default_value_t = 5)]
    pub validation: usize,
    /// Device (default: the config's `device`, else cpu).
    #[arg(long, value_enum)]
    pub device: Option<tptf_runner::experiment::DeviceChoice>,
    /// Also measure the gradient norm of every parameter block under each loss (the mean over
    /// the probed steps, batch 1; [`tptf_core::Agent::grad_norms`]).
    #[arg(long)]
    pub grad_norms: bool,
    /// Hide the progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Probes every complete checkpoint of the run.
pub fn run(args: &Args) -> Result<ProbeSummary> {
    let mut cfg = ExperimentConfig::from_run_dir(&args.run)?;
    cfg.apply_overrides(args.device, None);
    Ok(probe(&cfg, args.validation, args.grad_norms, args.quiet)?)
}
