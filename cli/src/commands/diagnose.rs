//! `tptf diagnose`: checks that tell a bug from a schedule when a task is not learned
//! ([`tptf_runner::diagnose`]).

use anyhow::Result;
use std::path::PathBuf;
use tptf_runner::diagnose;
use tptf_runner::experiment::ExperimentConfig;

/// `tptf diagnose` subcommands.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum Command {
    /// Per task and step, how often a run's training draws pick each demonstration step.
    Steps(StepsArgs),
    /// The oracle as the policy of the evaluation loop, on a task's test seeds.
    Oracle(OracleArgs),
    /// A checkpoint on the scenes of its own demonstrations and on the test seeds.
    Replay(ReplayArgs),
}

/// Arguments of `tptf diagnose steps`.
#[derive(Debug, Clone, clap::Args)]
pub struct StepsArgs {
    /// Experiment config (YAML) of the run to replay.
    #[arg(long)]
    pub config: PathBuf,
    /// Iterations to replay (default: the config's `train.iterations`).
    #[arg(long)]
    pub iterations: Option<u64>,
    /// Read the demonstrations under this dataset root instead of the config's `data.root`.
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Output JSON.
    #[arg(long)]
    pub out: PathBuf,
}

/// Arguments of `tptf diagnose oracle`.
#[derive(Debug, Clone, clap::Args)]
pub struct OracleArgs {
    /// Task.
    #[arg(long)]
    pub task: String,
    /// Dataset root holding `<task>-test/` (its seeds are the test scenes).
    #[arg(long, default_value = "data")]
    pub data: PathBuf,
    /// Test episodes (the first seeds of the test dataset).
    #[arg(long, default_value_t = 50)]
    pub episodes: usize,
    /// Simulator worker processes.
    #[arg(long, default_value_t = 2)]
    pub workers: usize,
    /// Output JSON.
    #[arg(long)]
    pub out: PathBuf,
}

/// Arguments of `tptf diagnose replay`.
#[derive(Debug, Clone, clap::Args)]
pub struct ReplayArgs {
    /// Run directory (holding `config.yaml` and `checkpoints/`).
    #[arg(long)]
    pub run: PathBuf,
    /// Checkpoint iteration (default: the last complete one).
    #[arg(long)]
    pub iteration: Option<u64>,
    /// Test episodes (the first seeds of the test dataset; default: the config's
    /// `eval.episodes`).
    #[arg(long)]
    pub episodes: Option<usize>,
    /// Simulator worker processes (default: the config's `workers`).
    #[arg(long)]
    pub workers: Option<usize>,
    /// Output JSON.
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs a `tptf diagnose` subcommand and prints its one-line conclusion.
pub fn run(cmd: &Command) -> Result<()> {
    match cmd {
        Command::Steps(a) => {
            let mut cfg = ExperimentConfig::from_yaml_file(&a.config)?;
            if let Some(data) = &a.data {
                cfg.data.root.clone_from(data);
            }
            let iterations = a.iterations.unwrap_or(cfg.train.iterations);
            diagnose::steps(&cfg, &a.config, iterations, &a.out)?;
        }
        Command::Oracle(a) => diagnose::oracle(&a.task, &a.data, a.episodes, a.workers, &a.out)?,
        Command::Replay(a) => diagnose::replay(&a.run, a.iteration, a.episodes, a.workers, &a.out)?,
    }
    Ok(())
}
