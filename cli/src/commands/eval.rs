//! `tptf eval --run DIR`: scores every checkpoint of a run ([`tptf_runner::eval`]) and draws
//! the curves of what changed ([`tptf_report::plot::draw_curves`]).

use anyhow::Result;
use std::path::PathBuf;
use tptf_runner::eval::{evaluate, RunSummary};
use tptf_runner::experiment::ExperimentConfig;

/// Arguments of `tptf eval`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Run directory (holding `config.yaml` and `checkpoints/`).
    #[arg(long)]
    pub run: PathBuf,
    /// Simulator worker processes (default: the config's `workers`).
    #[arg(long)]
    pub workers: Option<usize>,
    /// Test episodes per checkpoint (default: the config's `eval.episodes`).
    #[arg(long)]
    pub episodes: Option<usize>,
    /// Read the test episodes under this dataset root instead of the config's `data.root`:
    /// for a run trained on another machine, whose demonstrations are elsewhere here.
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Device (default: the config's `device`, else cpu).
    #[arg(long, value_enum)]
    pub device: Option<tptf_runner::experiment::DeviceChoice>,
    /// Precision (default: the config's `precision`, else fp32).
    #[arg(long, value_enum)]
    pub precision: Option<tptf_runner::experiment::PrecisionArg>,
    /// Hide the progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Evaluates the run's checkpoints, writes the summary and draws the curves.
pub fn run(args: &Args) -> Result<RunSummary> {
    let mut cfg = ExperimentConfig::from_run_dir(&args.run)?;
    cfg.apply_overrides(args.device, args.precision);
    if let Some(data) = &args.data {
        cfg.data.root.clone_from(data);
    }
    let workers = args.workers.unwrap_or(cfg.workers);
    let episodes = args.episodes.unwrap_or(cfg.eval.episodes);
    let evaluation = evaluate(&cfg, workers, episodes, args.quiet)?;
    tptf_report::plot::draw_curves(&evaluation.curves)?;
    Ok(evaluation.summary)
}
