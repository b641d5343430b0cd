//! Trains and scores an experiment from a program, without the command line: the oracle's
//! demonstrations, training (resumable), the evaluation of every checkpoint.
//!
//! ```text
//! cargo run -p tptf-runner --example train_smoke -- configs/smoke/block-insertion.yaml RUNS DATA
//! ```
//!
//! `runner/tests/example.rs` runs this file's [`run`] on the smoke config.

use std::path::{Path, PathBuf};
use tptf_runner::error::Result;
use tptf_runner::eval::{evaluate, RunSummary};
use tptf_runner::experiment::ExperimentConfig;
use tptf_runner::{demos, train};

/// Runs `config` with its run directory under `runs` and its datasets under `data`.
pub fn run(config: &Path, runs: &Path, data: &Path) -> Result<(train::Report, RunSummary)> {
    let mut cfg = ExperimentConfig::from_yaml_file(config)?;
    cfg.runs_dir = runs.to_path_buf();
    cfg.data.root = data.to_path_buf();
    for job in demos::for_config(&cfg, true) {
        demos::run(&job)?;
    }
    let trained = train::train(&cfg, None, true)?;
    let scored = evaluate(&cfg, cfg.workers, cfg.eval.episodes, true)?;
    Ok((trained, scored.summary))
}

fn main() -> std::process::ExitCode {
    let args: Vec<PathBuf> = std::env::args_os().skip(1).map(PathBuf::from).collect();
    let [config, runs, data] = args.as_slice() else {
        eprintln!("usage: train_smoke CONFIG RUNS DATA");
        return std::process::ExitCode::FAILURE;
    };
    match run(config, runs, data) {
        Ok((trained, summary)) => {
            println!("{} iterations trained", trained.iterations);
            summary.print();
            std::process::ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
