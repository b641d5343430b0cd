//! The whole pipeline of one experiment (`tptf run`), resumable at every stage:
//! oracle demonstrations for the train and test splits of every task, training, evaluation of every
//! checkpoint, and (with `--results DIR`) a copy of the small outputs with their provenance:
//! resolved config, loss log, per-checkpoint scores, summary, wall time per stage, and
//! `curves.svg` (loss and score curves).

use crate::error::Result;
use crate::eval::{evaluate, Curve, RunSummary};
use crate::experiment::ExperimentConfig;
use crate::export::export;
use crate::provenance::Provenance;
use crate::{demos, train};
use serde::Serialize;
use std::path::Path;
use std::time::Instant;
use tptf_episode::write_atomic;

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
    pub summary: RunSummary,
    /// Where and how this was computed: the machine and the commit when this call started.
    pub provenance: Provenance,
}

/// Runs every stage of `cfg`'s experiment, each resuming what an earlier call left: the
/// demonstrations, training up to [`train::stop_at`]`(cfg, until)`, the evaluation of every
/// checkpoint (`draw` gets the curves whose data changed, before the results are copied), and
/// with `results` the export of the small outputs. Progress goes to stderr.
pub fn run_experiment(
    cfg: &ExperimentConfig,
    until: Option<u64>,
    results: Option<&Path>,
    quiet: bool,
    draw: impl FnOnce(&[Curve]) -> Result<()>,
) -> Result<RunReport> {
    // Taken before the first stage: a run can take hours, and the work tree may move on
    // meanwhile (the loss log's header records the same commit for the training).
    let provenance = Provenance::collect(cfg.device.resolve()?);
    let start = Instant::now();
    let mut demos = Vec::new();
    for job in demos::for_config(cfg, quiet) {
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
    let trained = train::train(cfg, until, quiet)?;
    eprintln!(
        "train: {} iterations in {:.0} s (resumed from {})",
        trained.iterations, trained.seconds, trained.resumed_from
    );
    let t = Instant::now();
    let evaluation = evaluate(cfg, cfg.workers, cfg.eval.episodes, quiet)?;
    draw(&evaluation.curves)?;
    let eval_seconds = t.elapsed().as_secs_f64();
    let report = RunReport {
        name: cfg.name.clone(),
        stages: Stages {
            demos,
            train: trained,
            eval_seconds,
            total_seconds: start.elapsed().as_secs_f64(),
        },
        summary: evaluation.summary,
        provenance,
    };
    let path = cfg.run_dir().join("run.json");
    // A call that found the run finished (nothing trained, nothing evaluated) keeps the
    // record of the calls that did the work: their stage times and provenance.
    let did_nothing = report.stages.train.iterations == 0 && report.summary.evaluated_nothing();
    if !(did_nothing && path.exists()) {
        write_atomic(&path, (serde_json::to_string_pretty(&report)? + "\n").as_bytes())?;
    }
    if let Some(dir) = results {
        export(&cfg.run_dir(), dir)?;
    }
    Ok(report)
}
