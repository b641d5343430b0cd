//! `tptf eval --run DIR`: scores every checkpoint of a run on held-out test episodes
//! (docs/benchmark.md §11; thesis §4.1).
//!
//! The test scenes are the seeds of the test dataset (the scenes the oracle could solve). Each
//! checkpoint's score is the mean total reward over those episodes (×100 = "success rate" in
//! the thesis's tables, partial credit included) with its standard deviation (population SD,
//! as the original's plotting script). Two aggregates pool the episodes of several
//! checkpoints: "L4" over the last `eval.last` checkpoints (the final 10% of the thesis's
//! 40 000 iterations) and "all" over every checkpoint.
//!
//! `eval/summary.json` holds the scores and aggregates, `eval/curves.svg` the loss and score
//! curves. Per checkpoint, `eval/iter-NNNNNN.json` holds every episode's rewards and steps; checkpoints
//! already evaluated on the same seeds are skipped, so an interrupted evaluation resumes.

use crate::experiment::ExperimentConfig;
use crate::provenance::Provenance;
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use ravens_bridge::heightmap::Fusion;
use ravens_bridge::rollout::{run_policy_episode, EpisodeJob, EpisodeResult};
use ravens_bridge::{BridgeError, Flow, Pool, WorkerConfig};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;
use tptf_core::checkpoint::{self, CheckpointPaths};
use tptf_core::Agent;
use tptf_episode::{write_atomic, Dataset, Split, AGENT};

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
    /// Hide the progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Mean and SD of total rewards, in percent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Score {
    /// Episodes pooled.
    pub episodes: usize,
    /// Mean total reward × 100.
    pub mean_percent: f64,
    /// Population standard deviation of total reward × 100.
    pub sd_percent: f64,
}

impl Score {
    /// The score of a set of episodes.
    pub fn of<'a>(episodes: impl IntoIterator<Item = &'a EpisodeResult>) -> Self {
        let rewards: Vec<f64> = episodes.into_iter().map(|e| e.total_reward * 100.0).collect();
        let n = rewards.len().max(1) as f64;
        let mean = rewards.iter().sum::<f64>() / n;
        let var = rewards.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / n;
        Self { episodes: rewards.len(), mean_percent: mean, sd_percent: var.sqrt() }
    }
}

/// One checkpoint's evaluation (`eval/iter-NNNNNN.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckpointEval {
    /// Training iteration of the checkpoint.
    pub iteration: u64,
    /// Its score.
    pub score: Score,
    /// Wall time of the evaluation in seconds.
    pub seconds: f64,
    /// Every episode, by seed.
    pub episodes: Vec<EpisodeResult>,
    /// Where and how this checkpoint was evaluated (absent in files of older versions).
    #[serde(default)]
    pub provenance: Option<Provenance>,
}

/// `eval/summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Task.
    pub task: String,
    /// Model kind.
    pub model: String,
    /// Scale label of the config.
    pub scale: crate::experiment::Scale,
    /// Test seeds.
    pub seeds: Vec<u64>,
    /// Per checkpoint: iteration and score.
    pub checkpoints: Vec<(u64, Score)>,
    /// Iterations pooled in [`Summary::last`].
    pub last_iterations: Vec<u64>,
    /// The last `eval.last` checkpoints pooled ("L4").
    pub last: Score,
    /// All checkpoints pooled.
    pub all: Score,
    /// Evaluation throughput of this call, episodes per minute (None when nothing was run).
    pub episodes_per_minute: Option<f64>,
    /// Simulator workers.
    pub workers: usize,
    /// Where and how this was computed.
    pub provenance: Provenance,
}

impl Summary {
    /// Prints one line per checkpoint and the two aggregates.
    pub fn print(&self) {
        for (it, score) in &self.checkpoints {
            println!(
                "iteration {it:>6}: {:.1}% mean reward (SD {:.1}) over {} test episodes",
                score.mean_percent, score.sd_percent, score.episodes
            );
        }
        println!(
            "{} on {}: last {} checkpoints {:.1}% (SD {:.1}); all checkpoints {:.1}% (SD {:.1})",
            self.model,
            self.task,
            self.last_iterations.len(),
            self.last.mean_percent,
            self.last.sd_percent,
            self.all.mean_percent,
            self.all.sd_percent
        );
    }
}

fn eval_path(run_dir: &Path, iteration: u64) -> PathBuf {
    run_dir.join("eval").join(format!("iter-{iteration:06}.json"))
}

/// Evaluates the run's checkpoints and writes the summary.
pub fn run(args: &Args) -> Result<Summary> {
    let cfg = ExperimentConfig::from_run_dir(&args.run)?;
    let workers = args.workers.unwrap_or(cfg.workers);
    let episodes = args.episodes.unwrap_or(cfg.eval.episodes);
    evaluate(&cfg, workers, episodes, args.quiet)
}

/// Evaluates every complete checkpoint of `cfg`'s run on the first `episodes` test seeds.
pub fn evaluate(
    cfg: &ExperimentConfig,
    workers: usize,
    episodes: usize,
    quiet: bool,
) -> Result<Summary> {
    let run_dir = cfg.run_dir();
    let test_dir = cfg.dataset_dir(Split::Test);
    let test = Dataset::open(&test_dir)?;
    if test.seeds.len() < episodes {
        bail!(
            "{} holds {} test episodes, {episodes} needed; run `tptf demos --task {} --split test \
             --n {episodes}` first",
            test_dir.display(),
            test.seeds.len(),
            cfg.task
        );
    }
    let seeds = test.seeds[..episodes].to_vec();
    let iterations = checkpoint::complete(&run_dir)?;
    if iterations.is_empty() {
        bail!("{} has no complete checkpoint; run `tptf train` first", run_dir.display());
    }
    let mut agent = Agent::new(cfg.build_model()?, AGENT);
    let fusion = Fusion::agent();
    let pool = Pool::new(WorkerConfig::from_env(), workers);
    let mut results = Vec::new();
    let (mut ran, mut ran_seconds) = (0usize, 0.0f64);
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new((iterations.len() * seeds.len()) as u64)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "eval [{elapsed_precise}] {bar:30} {pos}/{len} episodes ({per_sec}, ETA {eta}) {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    for &it in &iterations {
        let out = eval_path(&run_dir, it);
        if let Some(done) = read_eval(&out)?
            .filter(|e| e.episodes.iter().map(|r| r.seed).collect::<Vec<_>>() == seeds)
        {
            bar.inc(seeds.len() as u64);
            results.push(done);
            continue;
        }
        agent.load_weights(&CheckpointPaths::new(&run_dir, it))?;
        let started = Instant::now();
        let shared = Mutex::new(agent);
        let mut episodes: Vec<EpisodeResult> = Vec::new();
        let mut failure: Option<BridgeError> = None;
        let jobs = seeds.iter().map(|&seed| EpisodeJob { task: cfg.task.clone(), seed });
        pool.run(
            jobs,
            |worker, job| {
                run_policy_episode(worker, &fusion, job, |map| {
                    let agent = shared.lock().unwrap_or_else(|p| p.into_inner());
                    agent.act(map).map_err(|e| BridgeError::Job(e.to_string()))
                })
            },
            |job, result| match result {
                Ok(r) => {
                    bar.inc(1);
                    bar.set_message(format!(
                        "iter {it} seed {} reward {:.2}",
                        job.seed, r.total_reward
                    ));
                    episodes.push(r);
                    Flow::Continue
                }
                Err(e) => {
                    failure.get_or_insert(e);
                    Flow::Stop
                }
            },
        );
        agent = shared.into_inner().unwrap_or_else(|p| p.into_inner());
        if let Some(e) = failure {
            return Err(anyhow::Error::new(e).context(format!("evaluating checkpoint {it}")));
        }
        episodes.sort_by_key(|e| e.seed);
        let seconds = started.elapsed().as_secs_f64();
        ran += episodes.len();
        ran_seconds += seconds;
        let eval = CheckpointEval {
            iteration: it,
            score: Score::of(&episodes),
            seconds,
            episodes,
            provenance: Some(Provenance::collect(tch::Device::Cpu)),
        };
        write_atomic(&out, (serde_json::to_string_pretty(&eval)? + "\n").as_bytes())?;
        results.push(eval);
    }
    bar.finish_and_clear();
    let last_n = cfg.eval.last.min(results.len());
    let last = &results[results.len() - last_n..];
    let summary = Summary {
        task: cfg.task.clone(),
        model: cfg.model.name().to_string(),
        scale: cfg.scale,
        seeds,
        checkpoints: results.iter().map(|e| (e.iteration, e.score.clone())).collect(),
        last_iterations: last.iter().map(|e| e.iteration).collect(),
        last: Score::of(last.iter().flat_map(|e| &e.episodes)),
        all: Score::of(results.iter().flat_map(|e| &e.episodes)),
        episodes_per_minute: (ran > 0).then(|| ran as f64 * 60.0 / ran_seconds),
        workers,
        provenance: Provenance::collect(tch::Device::Cpu),
    };
    let path = run_dir.join("eval").join("summary.json");
    write_atomic(&path, (serde_json::to_string_pretty(&summary)? + "\n").as_bytes())?;
    let scores: Vec<(u64, f64, f64)> =
        summary.checkpoints.iter().map(|(it, s)| (*it, s.mean_percent, s.sd_percent)).collect();
    let title = format!("{} on {}", summary.model, summary.task);
    crate::plot::run_curves(&run_dir, &title, &scores, &run_dir.join("eval").join("curves.svg"))?;
    Ok(summary)
}

fn read_eval(path: &Path) -> Result<Option<CheckpointEval>> {
    if !path.exists() {
        return Ok(None);
    }
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    Ok(Some(serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?))
}
