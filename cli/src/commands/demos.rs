//! `tptf demos`: oracle demonstrations on a pool of simulator workers
//! ([`tptf_runner::demos`]).

use anyhow::{bail, Result};
use std::path::PathBuf;
use tptf_episode::Split;
use tptf_runner::demos::{for_config, Job};

/// Arguments of `tptf demos`: one task and split (`--task`, `--split`, `--n`), or both splits
/// of every task of an experiment config (`--config`).
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Ravens task.
    #[arg(long, required_unless_present = "config", conflicts_with = "config")]
    pub task: Option<String>,
    /// Seed split: train (even seeds) or test (odd seeds).
    #[arg(long, required_unless_present = "config", conflicts_with = "config")]
    pub split: Option<Split>,
    /// Successful episodes wanted.
    #[arg(long, required_unless_present = "config", conflicts_with = "config")]
    pub n: Option<usize>,
    /// Experiment config: the train and test episodes of each of its tasks, with its `data`
    /// counts, root and `workers`.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Simulator worker processes (default: 1, or the config's `workers`).
    #[arg(long)]
    pub workers: Option<usize>,
    /// Dataset root: episodes go to `<root>/<task>-<split>/`.
    #[arg(long, default_value = "data", conflicts_with = "config")]
    pub root: PathBuf,
    /// Also store the raw camera images.
    #[arg(long, conflicts_with = "config")]
    pub raw_images: bool,
    /// Hide the progress bar.
    #[arg(long)]
    pub quiet: bool,
}

impl Args {
    /// The datasets these arguments ask for, in order.
    pub fn jobs(&self) -> Result<Vec<Job>> {
        match (&self.config, &self.task, self.split, self.n) {
            (Some(path), ..) => {
                let cfg = tptf_runner::experiment::ExperimentConfig::from_yaml_file(path)?;
                let mut jobs = for_config(&cfg, self.quiet);
                if let Some(w) = self.workers {
                    jobs.iter_mut().for_each(|j| j.workers = w);
                }
                Ok(jobs)
            }
            (None, Some(task), Some(split), Some(n)) => Ok(vec![Job {
                task: task.clone(),
                split,
                n,
                workers: self.workers.unwrap_or(1),
                root: self.root.clone(),
                raw_images: self.raw_images,
                quiet: self.quiet,
            }]),
            _ => bail!("give --task, --split and --n, or --config"),
        }
    }
}
