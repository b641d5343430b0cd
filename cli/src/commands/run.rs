//! `tptf run --config FILE`: the whole pipeline of one experiment, resumable at every stage:
//! oracle demonstrations for the train and test splits of every task, training, evaluation of every
//! checkpoint, and (with `--results DIR`) a copy of the small outputs with their provenance:
//! resolved config, loss log, per-checkpoint scores, summary, wall time per stage, and
//! `curves.svg` (loss and score curves).

use crate::commands::{demos, eval, train};
use crate::experiment::ExperimentConfig;
use crate::provenance::Provenance;
use anyhow::{Context, Result};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;
use tptf_episode::write_atomic;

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
    pub device: Option<crate::experiment::DeviceChoice>,
    /// Precision (default: the config's `precision`, else fp32).
    #[arg(long, value_enum)]
    pub precision: Option<crate::experiment::PrecisionArg>,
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

/// Wall time of each stage of this call, seconds.
#[derive(Debug, Clone, Serialize)]
pub struct Stages {
    /// Demonstrations: per task, the train split and then the test split.
    pub demos: Vec<demos::Report>,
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
    /// Stage timings of the call that wrote this file (a resumed call times only what it did;
    /// a call that found the run finished does not rewrite the file).
    pub stages: Stages,
    /// The evaluation summary.
    pub summary: eval::RunSummary,
    /// Where and how this was computed: the machine and the commit when this call started.
    pub provenance: Provenance,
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
    // Taken before the first stage: a run can take hours, and the work tree may move on
    // meanwhile (the loss log's header records the same commit for the training).
    let provenance = Provenance::collect(cfg.device.resolve()?);
    let start = Instant::now();
    let mut demos = Vec::new();
    for job in demos::for_config(&cfg, args.quiet) {
        let report = demos::run(&job)?;
        eprintln!(
            "demos: {} {} episodes in {} ({:.1} attempted episodes/min)",
            report.kept,
            job.split,
            report.dir.display(),
            report.episodes_per_minute
        );
        demos.push(report);
    }
    let trained = train::train(&cfg, args.until, args.quiet)?;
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
            demos,
            train: trained,
            eval_seconds,
            total_seconds: start.elapsed().as_secs_f64(),
        },
        summary,
        provenance,
    };
    let path = cfg.run_dir().join("run.json");
    // A call that found the run finished (nothing trained, nothing evaluated) keeps the
    // record of the calls that did the work: their stage times and provenance.
    let did_nothing = report.stages.train.iterations == 0 && report.summary.evaluated_nothing();
    if !(did_nothing && path.exists()) {
        write_atomic(&path, (serde_json::to_string_pretty(&report)? + "\n").as_bytes())?;
    }
    if let Some(dir) = &args.results {
        export(&cfg.run_dir(), dir)?;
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

/// Copies the small outputs of a run directory into `dir`: `run.json` (stages, summary and
/// provenance of the `tptf run` call), `config.yaml`, `loss.csv`, `eval/*.json` (and a
/// multi-task run's `eval/<task>/*.json` and curves) and the curves (`curves.svg`, and
/// `curves.png` where the run has one). A loss log without provenance comments (written before
/// training recorded them) gets one naming `run.json` and its commit. `dir` is replaced as a
/// whole ([`tptf_episode::replace_dir_with`]): files of an earlier export are not kept.
pub fn export(run_dir: &Path, dir: &Path) -> Result<()> {
    // The directory changes as a whole: no reader sees a new run.json beside old scores.
    tptf_episode::replace_dir_with(dir, |dir: &Path| export_into(run_dir, dir))
}

fn export_into(run_dir: &Path, dir: &Path) -> Result<()> {
    let read =
        |from: &Path| std::fs::read(from).with_context(|| format!("reading {}", from.display()));
    let run_json = read(&run_dir.join("run.json"))?;
    let report: serde_json::Value = serde_json::from_slice(&run_json)
        .with_context(|| format!("parsing {}", run_dir.join("run.json").display()))?;
    write_atomic(&dir.join("run.json"), &run_json)?;
    write_atomic(&dir.join("config.yaml"), &read(&run_dir.join("config.yaml"))?)?;
    let mut losses = read(&run_dir.join("loss.csv"))?;
    if !losses.starts_with(b"#") {
        let p = &report["provenance"];
        let line = format!(
            "# loss log of the run in run.json: commit {}, host {}, cpu {}; config: config.yaml\n",
            p["commit"].as_str().unwrap_or("unknown"),
            p["hostname"].as_str().unwrap_or("unknown"),
            p["cpu"].as_str().unwrap_or("unknown"),
        );
        losses.splice(0..0, line.into_bytes());
    }
    write_atomic(&dir.join("loss.csv"), &losses)?;
    let eval_dir = run_dir.join("eval");
    copy_eval_files(&eval_dir, &dir.join("eval"))?;
    write_atomic(&dir.join("curves.svg"), &read(&eval_dir.join("curves.svg"))?)?;
    // Runs evaluated before figures had a PNG have only the SVG.
    copy_if_present(&eval_dir, dir, "curves.png")
}

/// Copies `from/file` into `to/file`, where it exists.
fn copy_if_present(from: &Path, to: &Path, file: &str) -> Result<()> {
    let source = from.join(file);
    if source.exists() {
        let bytes =
            std::fs::read(&source).with_context(|| format!("reading {}", source.display()))?;
        write_atomic(&to.join(file), &bytes)?;
    }
    Ok(())
}

/// Copies the JSON files of `from` into `to`, and those of each subdirectory (a multi-task
/// run's tasks) with its curves.
fn copy_eval_files(from: &Path, to: &Path) -> Result<()> {
    let listing = std::fs::read_dir(from).with_context(|| format!("listing {}", from.display()))?;
    for entry in listing {
        let path = entry.with_context(|| format!("listing {}", from.display()))?.path();
        let Some(name) = path.file_name() else { continue };
        if path.is_dir() {
            copy_eval_files(&path, &to.join(name))?;
            for curves in ["curves.svg", "curves.png"] {
                copy_if_present(&path, &to.join(name), curves)?;
            }
        } else if path.extension().is_some_and(|e| e == "json") {
            let bytes =
                std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?;
            write_atomic(&to.join(name), &bytes)?;
        }
    }
    Ok(())
}
