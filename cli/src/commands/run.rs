//! `tptf run --config FILE`: the whole pipeline of one experiment
//! ([`tptf_runner::pipeline`]), with the curves drawn by [`tptf_report::plot`].

use anyhow::Result;
use std::path::PathBuf;
use tptf_report::plot::draw_curves;
use tptf_runner::experiment::ExperimentConfig;
use tptf_runner::pipeline::{run_experiment, RunReport};

/// Arguments of `tptf run`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Experiment config (YAML).
    #[arg(long)]
    pub config: PathBuf,
    /// Copy the run's small outputs (config, losses, scores, summary) here.
    #[arg(long)]
    pub results: Option<PathBuf>,
    /// Device (default: the config's `device`, else cpu).
    #[arg(long, value_enum)]
    pub device: Option<tptf_runner::experiment::DeviceChoice>,
    /// Precision (default: the config's `precision`, else fp32).
    #[arg(long, value_enum)]
    pub precision: Option<tptf_runner::experiment::PrecisionArg>,
    /// Keep the run directory under this folder instead of the config's `runs_dir` (a long
    /// run belongs outside the work tree; the resolved config beside the run records it).
    #[arg(long)]
    pub runs: Option<PathBuf>,
    /// Read and write the demonstrations under this dataset root instead of the config's
    /// `data.root`.
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Train only up to this checkpoint of the config's schedule, then evaluate what exists:
    /// a long run in chunks, each scored before the next (`tptf train --until`).
    #[arg(long)]
    pub until: Option<u64>,
    /// Hide progress bars.
    #[arg(long)]
    pub quiet: bool,
}

/// Runs every stage and prints the success rate.
pub fn run(args: &Args) -> Result<RunReport> {
    let mut cfg = ExperimentConfig::from_yaml_file(&args.config)?;
    cfg.apply_overrides(args.device, args.precision);
    if let Some(runs) = &args.runs {
        cfg.runs_dir.clone_from(runs);
    }
    if let Some(data) = &args.data {
        cfg.data.root.clone_from(data);
    }
    let report =
        run_experiment(&cfg, args.until, args.results.as_deref(), args.quiet, draw_curves)?;
    report.summary.print();
    if let Some(dir) = &args.results {
        println!("results in {}", dir.display());
    }
    Ok(report)
}

/// Arguments of `tptf export`.
#[derive(Debug, Clone, clap::Args)]
pub struct ExportArgs {
    /// Run directory (made by `tptf run`, holding `run.json`).
    #[arg(long)]
    pub run: PathBuf,
    /// Where to copy the run's small outputs.
    #[arg(long)]
    pub results: PathBuf,
}
