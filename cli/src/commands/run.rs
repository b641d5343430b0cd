//! `tptf run --config FILE`: the whole pipeline of one experiment, resumable at every stage:
//! oracle demonstrations for the train and test splits, training, evaluation of every
//! checkpoint, and (with `--results DIR`) a copy of the small outputs with their provenance:
//! resolved config, loss log, per-checkpoint scores, summary, wall time per stage, and
//! `curves.svg` (loss and score curves).

use crate::commands::{demos, eval, train};
use crate::experiment::ExperimentConfig;
use crate::io::write_atomic;
use crate::provenance::Provenance;
use anyhow::{Context, Result};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;
use tptf_core::dataset::Split;

/// Arguments of `tptf run`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Experiment config (YAML).
    #[arg(long)]
    pub config: PathBuf,
    /// Copy the run's small outputs (config, losses, scores, summary) here.
    #[arg(long)]
    pub results: Option<PathBuf>,
    /// Hide progress bars.
    #[arg(long)]
    pub quiet: bool,
}

/// Wall time of each stage of this call, seconds.
#[derive(Debug, Clone, Serialize)]
pub struct Stages {
    /// Train-split demonstrations.
    pub demos_train: demos::Report,
    /// Test-split demonstrations.
    pub demos_test: demos::Report,
    /// Training.
    pub train: train::Report,
    /// Evaluation wall time.
    pub eval_seconds: f64,
    /// Whole call.
    pub total_seconds: f64,
}

/// `run.json` in the results directory.
#[derive(Debug, Clone, Serialize)]
pub struct RunReport {
    /// Experiment name.
    pub name: String,
    /// Stage timings of the call that wrote this file (a resumed call times only what it did).
    pub stages: Stages,
    /// The evaluation summary.
    pub summary: eval::Summary,
    /// Where and how this was computed.
    pub provenance: Provenance,
}

/// Runs every stage and prints the success rate.
pub fn run(args: &Args) -> Result<RunReport> {
    let cfg = ExperimentConfig::from_yaml_file(&args.config)?;
    let start = Instant::now();
    let demos_for = |split, n| demos::Args {
        task: cfg.task.clone(),
        split,
        n,
        workers: cfg.workers,
        root: cfg.data.root.clone(),
        raw_images: cfg.data.raw_images,
        quiet: args.quiet,
    };
    let demos_train = demos::run(&demos_for(Split::Train, cfg.data.train_episodes))?;
    eprintln!(
        "demos: {} train episodes in {} ({:.1} attempted episodes/min)",
        demos_train.kept,
        demos_train.dir.display(),
        demos_train.episodes_per_minute
    );
    let demos_test = demos::run(&demos_for(Split::Test, cfg.data.test_episodes))?;
    eprintln!("demos: {} test episodes in {}", demos_test.kept, demos_test.dir.display());
    let trained = train::train(&cfg, args.quiet)?;
    eprintln!(
        "train: {} iterations in {:.0} s (resumed from {})",
        trained.iterations, trained.seconds, trained.resumed_from
    );
    let t = Instant::now();
    let summary = eval::evaluate(&cfg, cfg.workers, cfg.eval.episodes, args.quiet)?;
    let eval_seconds = t.elapsed().as_secs_f64();
    summary.print();
    let report = RunReport {
        name: cfg.name.clone(),
        stages: Stages {
            demos_train,
            demos_test,
            train: trained,
            eval_seconds,
            total_seconds: start.elapsed().as_secs_f64(),
        },
        summary,
        provenance: Provenance::collect(tch::Device::Cpu),
    };
    if let Some(dir) = &args.results {
        export(&cfg.run_dir(), dir, &report)?;
        println!("results in {}", dir.display());
    }
    Ok(report)
}

/// Copies the run's small files into `dir` and writes `run.json`.
fn export(run_dir: &Path, dir: &Path, report: &RunReport) -> Result<()> {
    let copy = |from: &Path, to: &Path| -> Result<()> {
        let bytes = std::fs::read(from).with_context(|| format!("reading {}", from.display()))?;
        write_atomic(to, &bytes)
    };
    copy(&run_dir.join("config.yaml"), &dir.join("config.yaml"))?;
    copy(&run_dir.join("loss.csv"), &dir.join("loss.csv"))?;
    let eval_dir = run_dir.join("eval");
    for entry in
        std::fs::read_dir(&eval_dir).with_context(|| format!("listing {}", eval_dir.display()))?
    {
        let path = entry?.path();
        if path.extension().is_some_and(|e| e == "json") {
            if let Some(name) = path.file_name() {
                copy(&path, &dir.join("eval").join(name))?;
            }
        }
    }
    write_atomic(&dir.join("run.json"), (serde_json::to_string_pretty(report)? + "\n").as_bytes())?;
    crate::plot::run_curves(run_dir, &report.summary, &dir.join("curves.svg"))
}
