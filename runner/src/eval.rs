//! Evaluation: scores every checkpoint of a run on held-out test episodes
//! (docs/benchmark.md §11; thesis §4.1).
//!
//! The test scenes are the seeds of the test dataset (the scenes the oracle could solve). Each
//! checkpoint's score is the mean total reward over those episodes (×100 = "success rate" in
//! the thesis's tables, partial credit included) with its standard deviation (population SD,
//! as the original's plotting script). Two aggregates pool the episodes of several
//! checkpoints: "L4" over the last `eval.last` checkpoints (the final 10% of the thesis's
//! 40 000 iterations) and "all" over every checkpoint. Each aggregate also carries the
//! thesis's SD convention, the mean of the per-checkpoint SDs (block-insertion's
//! "99.5 (3.5)" cannot be a pooled SD), labelled as such beside the pooled SD.
//!
//! `eval/summary.json` holds the scores and aggregates; the loss and score curves beside it
//! (`eval/curves.svg`) are drawn by the caller from [`Evaluation::curves`] (`tptf_report::plot`). Per checkpoint, `eval/iter-NNNNNN.json` holds every episode's rewards and steps;
//! checkpoints already evaluated on the same seeds are skipped, so an interrupted evaluation
//! resumes.
//!
//! A multi-task run is evaluated on every task's own test seeds: `eval/<task>/` holds that
//! task's files as above, and `eval/summary.json` the per-task summaries with the cross-task
//! aggregates the thesis reports (Tables 4.2, A.4, A.5): the mean over tasks of the task means,
//! and as SD the mean over tasks of the task SDs (thesis convention).

use crate::error::{bail, Context, Result};
use crate::experiment::ExperimentConfig;
use crate::provenance::{Provenance, StealMeter};
use crate::scores::{Aggregate, CheckpointEval, CrossTask, Score};
use indicatif::{ProgressBar, ProgressStyle};
use ravens_bridge::heightmap::Fusion;
use ravens_bridge::rollout::{run_policy_episode, EpisodeJob, EpisodeResult};
use ravens_bridge::{BridgeError, Flow, Pool};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;
use tptf_core::checkpoint::{self, CheckpointPaths};
use tptf_core::Agent;
use tptf_episode::lock::{Contention, DirLock};
use tptf_episode::{write_atomic, Dataset, Split, AGENT};

/// One task's evaluation of a run: `eval/summary.json` of a single-task run, and
/// `eval/<task>/summary.json` of a multi-task run.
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
    pub last: Aggregate,
    /// All checkpoints pooled.
    pub all: Aggregate,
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
            "{} on {}: last {} checkpoints {:.1}% (SD {:.1} pooled, {:.1} thesis); all \
             checkpoints {:.1}% (SD {:.1} pooled, {:.1} thesis)",
            self.model,
            self.task,
            self.last_iterations.len(),
            self.last.mean_percent,
            self.last.sd_percent,
            self.last.sd_thesis_percent,
            self.all.mean_percent,
            self.all.sd_percent,
            self.all.sd_thesis_percent
        );
    }
}

/// `eval/summary.json` of a multi-task run.
#[derive(Debug, Clone, Serialize)]
pub struct MultiTaskSummary {
    /// Model kind.
    pub model: String,
    /// Scale label of the config.
    pub scale: crate::experiment::Scale,
    /// κ of the sampler.
    pub kappa: u64,
    /// Every task's evaluation, in the config's task order.
    pub tasks: Vec<Summary>,
    /// Per checkpoint: iteration and the mean over tasks of the task scores.
    pub checkpoints: Vec<(u64, f64)>,
    /// Cross-task aggregate of the tasks' L4 aggregates.
    pub last: CrossTask,
    /// Cross-task aggregate of the tasks' all-checkpoint aggregates.
    pub all: CrossTask,
    /// Evaluation throughput of this call, episodes per minute (None when nothing was run).
    pub episodes_per_minute: Option<f64>,
    /// Where and how this was computed.
    pub provenance: Provenance,
}

/// What evaluating a run gives: one task's summary, or the multi-task summary.
#[derive(Debug, Clone, Serialize)]
#[serde(untagged)]
pub enum RunSummary {
    /// A single-task run.
    SingleTask(Summary),
    /// A multi-task run.
    MultiTask(MultiTaskSummary),
}

impl RunSummary {
    /// Whether the call that made this summary evaluated no episode (every checkpoint's
    /// scores were on disk already).
    pub fn evaluated_nothing(&self) -> bool {
        match self {
            RunSummary::SingleTask(s) => s.episodes_per_minute.is_none(),
            RunSummary::MultiTask(m) => m.episodes_per_minute.is_none(),
        }
    }

    /// Prints every task's lines and, for a multi-task run, the cross-task aggregates.
    pub fn print(&self) {
        match self {
            RunSummary::SingleTask(s) => s.print(),
            RunSummary::MultiTask(m) => {
                m.tasks.iter().for_each(Summary::print);
                println!(
                    "{} on {} tasks (κ = {}): last checkpoints {:.1}% (SD {:.1} thesis); all \
                     checkpoints {:.1}% (SD {:.1} thesis), means over tasks",
                    m.model,
                    m.last.tasks,
                    m.kappa,
                    m.last.mean_percent,
                    m.last.sd_thesis_percent,
                    m.all.mean_percent,
                    m.all.sd_thesis_percent
                );
            }
        }
    }
}

/// Where a task's evaluation files live: `eval/` of a single-task run, `eval/<task>/` of a
/// multi-task run.
pub fn task_eval_dir(cfg: &ExperimentConfig, task: &str) -> PathBuf {
    let eval = cfg.run_dir().join("eval");
    if cfg.multi_task.is_some() {
        eval.join(task)
    } else {
        eval
    }
}

fn eval_path(dir: &Path, iteration: u64) -> PathBuf {
    dir.join(format!("iter-{iteration:06}.json"))
}

/// Torch threads of the policy's forward pass in an evaluation, set on each pool thread (its own
/// OpenMP setting): idle OpenMP threads spin, and on a small machine they took the cores the
/// simulator workers need. One thread also makes the actions independent of the number of
/// workers.
const POLICY_THREADS: i32 = 1;

/// Provenance of an evaluation result: the torch threads are the policy's, not the main
/// thread's.
fn eval_provenance(cfg: &ExperimentConfig) -> Result<Provenance> {
    let mut p = Provenance::collect(cfg.device.resolve()?);
    p.torch_threads = POLICY_THREADS;
    Ok(p)
}

/// A score curve whose data changed in an [`evaluate`] call, for the caller to draw beside
/// the run's loss log (`tptf_report::plot::run_curves`).
#[derive(Debug, Clone)]
pub struct Curve {
    /// The run directory (its `loss.csv` is the loss half of the figure).
    pub run_dir: PathBuf,
    /// The task whose loss rows to plot, for a multi-task run's per-task curve.
    pub only: Option<String>,
    /// The figure's title.
    pub title: String,
    /// Per checkpoint: iteration, mean and SD of the score, in percent.
    pub scores: Vec<(u64, f64, f64)>,
    /// Where the figure goes (`eval/curves.svg`, beside the summary).
    pub path: PathBuf,
}

/// What [`evaluate`] gives: the run's summary and the curves to redraw.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// The summary written to `eval/summary.json`.
    pub summary: RunSummary,
    /// The figures whose data this call changed (none when every score was on disk and the
    /// summaries existed).
    pub curves: Vec<Curve>,
}

/// What one evaluation call has run so far, for its throughput.
#[derive(Debug, Default, Clone, Copy)]
struct Ran {
    episodes: usize,
    seconds: f64,
}

impl Ran {
    fn episodes_per_minute(self) -> Option<f64> {
        (self.episodes > 0).then(|| self.episodes as f64 * 60.0 / self.seconds)
    }
}

/// The evaluation's shared parts: the agent (weights reloaded per checkpoint), the simulator
/// pool and fusion, the progress bar.
struct Evaluator<'a> {
    cfg: &'a ExperimentConfig,
    agents: Replicas,
    pool: Pool,
    fusion: Fusion,
    bar: ProgressBar,
    workers: usize,
    ran: Ran,
}

/// Evaluates every complete checkpoint of `cfg`'s run on the first `episodes` test seeds of
/// each of its tasks and writes the summaries; checkpoints already scored on the same seeds
/// are read back, not run again.
pub fn evaluate(
    cfg: &ExperimentConfig,
    workers: usize,
    episodes: usize,
    quiet: bool,
) -> Result<Evaluation> {
    let run_dir = cfg.run_dir();
    let _lock = DirLock::acquire(&run_dir, &crate::provenance::command_line(), Contention::Fail)?;
    let tasks = cfg.tasks();
    let test_seeds = test_seeds(cfg, &tasks, episodes)?;
    let iterations = checkpoint::complete(&run_dir)?;
    if iterations.is_empty() {
        bail!("{} has no complete checkpoint; run `tptf train` first", run_dir.display());
    }
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new((tasks.len() * iterations.len() * episodes) as u64)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "eval [{elapsed_precise}] {bar:30} {pos}/{len} episodes ({per_sec}, ETA {eta}) {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut ev = Evaluator {
        cfg,
        agents: Replicas::new(cfg, workers)?,
        pool: Pool::from_env(workers),
        fusion: Fusion::agent(),
        bar,
        workers,
        ran: Ran::default(),
    };
    let (mut summaries, mut curves) = (Vec::with_capacity(tasks.len()), Vec::new());
    for (task, seeds) in tasks.iter().zip(test_seeds) {
        let (summary, curve) = ev.task(task, seeds, &iterations)?;
        summaries.push(summary);
        curves.extend(curve);
    }
    ev.bar.finish_and_clear();
    let Some(m) = &cfg.multi_task else {
        return Ok(Evaluation { summary: RunSummary::SingleTask(summaries.remove(0)), curves });
    };
    let summary = MultiTaskSummary {
        model: cfg.model.name().to_string(),
        scale: cfg.scale,
        kappa: m.kappa,
        last: CrossTask::of(summaries.iter().map(|s| &s.last)),
        all: CrossTask::of(summaries.iter().map(|s| &s.all)),
        checkpoints: means_over_tasks(&iterations, &summaries),
        tasks: summaries,
        episodes_per_minute: ev.ran.episodes_per_minute(),
        provenance: eval_provenance(cfg)?,
    };
    let eval_dir = run_dir.join("eval");
    if ev.ran.episodes > 0 || !eval_dir.join("summary.json").exists() {
        write_json(&eval_dir.join("summary.json"), &summary)?;
        curves.push(Curve {
            run_dir,
            only: None,
            title: format!("{} on {}, mean over tasks", summary.model, cfg.task_label()),
            scores: summary.checkpoints.iter().map(|&(it, mean)| (it, mean, 0.0)).collect(),
            path: eval_dir.join("curves.svg"),
        });
    }
    Ok(Evaluation { summary: RunSummary::MultiTask(summary), curves })
}

/// Per task, the first `episodes` seeds of its test dataset.
fn test_seeds(cfg: &ExperimentConfig, tasks: &[String], episodes: usize) -> Result<Vec<Vec<u64>>> {
    let mut all = Vec::with_capacity(tasks.len());
    for task in tasks {
        let test_dir = cfg.dataset_dir(task, Split::Test);
        let test = Dataset::open(&test_dir)?;
        if test.seeds.len() < episodes {
            bail!(
                "{} holds {} test episodes, {episodes} needed; run `tptf demos --task {task} \
                 --split test --n {episodes}` first",
                test_dir.display(),
                test.seeds.len(),
            );
        }
        all.push(test.seeds[..episodes].to_vec());
    }
    Ok(all)
}

/// Per checkpoint, the mean over tasks of the task scores.
fn means_over_tasks(iterations: &[u64], summaries: &[Summary]) -> Vec<(u64, f64)> {
    iterations
        .iter()
        .enumerate()
        .map(|(i, &it)| {
            let mean = summaries.iter().map(|s| s.checkpoints[i].1.mean_percent).sum::<f64>();
            (it, mean / summaries.len() as f64)
        })
        .collect()
}

impl Evaluator<'_> {
    /// One task's checkpoints: scored (or read back), summarised, and its summary written
    /// with the curve to draw where anything changed.
    fn task(
        &mut self,
        task: &str,
        seeds: Vec<u64>,
        iterations: &[u64],
    ) -> Result<(Summary, Option<Curve>)> {
        let cfg = self.cfg;
        let dir = task_eval_dir(cfg, task);
        let ran_before = self.ran.episodes;
        let mut results = Vec::with_capacity(iterations.len());
        for &it in iterations {
            results.push(self.checkpoint(task, &seeds, it, &eval_path(&dir, it))?);
        }
        let last_n = cfg.eval.last.min(results.len());
        let last = &results[results.len() - last_n..];
        let summary = Summary {
            task: task.to_string(),
            model: cfg.model.name().to_string(),
            scale: cfg.scale,
            seeds,
            checkpoints: results.iter().map(|e| (e.iteration, e.score.clone())).collect(),
            last_iterations: last.iter().map(|e| e.iteration).collect(),
            last: Aggregate::of(last),
            all: Aggregate::of(&results),
            episodes_per_minute: self.ran.episodes_per_minute(),
            workers: self.workers,
            provenance: eval_provenance(cfg)?,
        };
        // A call that evaluated nothing new leaves the summary (its provenance and throughput
        // are those of the call that evaluated) and the curves as they are.
        if self.ran.episodes == ran_before && dir.join("summary.json").exists() {
            return Ok((summary, None));
        }
        write_json(&dir.join("summary.json"), &summary)?;
        let curve = Curve {
            run_dir: cfg.run_dir(),
            only: cfg.multi_task.as_ref().map(|_| task.to_string()),
            title: format!("{} on {}", summary.model, summary.task),
            scores: summary
                .checkpoints
                .iter()
                .map(|(it, s)| (*it, s.mean_percent, s.sd_percent))
                .collect(),
            path: dir.join("curves.svg"),
        };
        Ok((summary, Some(curve)))
    }

    /// One checkpoint on `seeds`: read back from `out` where it was scored on the same seeds,
    /// else run and written there.
    fn checkpoint(
        &mut self,
        task: &str,
        seeds: &[u64],
        it: u64,
        out: &Path,
    ) -> Result<CheckpointEval> {
        // A finished evaluation is kept if it scored these seeds on these weights (the digest
        // its file names against the one the checkpoint's marker records, where both have one).
        let paths = CheckpointPaths::new(&self.cfg.run_dir(), it);
        let recorded = checkpoint::read_state(&paths.state)?.digest_of(&paths.weights).cloned();
        if let Some(done) = read_eval(out)?.filter(|e| {
            e.episodes.iter().map(|r| r.seed).collect::<Vec<_>>() == seeds
                && (e.weights.is_none() || recorded.is_none() || e.weights == recorded)
        }) {
            self.bar.inc(seeds.len() as u64);
            return Ok(done);
        }
        let weights = self.agents.load_weights(&self.cfg.run_dir(), it)?;
        let started = Instant::now();
        let mut steal = StealMeter::start();
        let bar = &self.bar;
        let episodes =
            policy_episodes(&self.pool, &self.fusion, &self.agents, task, seeds, |seed, reward| {
                bar.inc(1);
                bar.set_message(format!("{task} iter {it} seed {seed} reward {reward:.2}"));
            })
            .with_context(|| format!("evaluating checkpoint {it} on {task}"))?;
        let (episodes, episode_seconds): (Vec<EpisodeResult>, Vec<f64>) =
            episodes.into_iter().unzip();
        let seconds = started.elapsed().as_secs_f64();
        self.ran.episodes += episodes.len();
        self.ran.seconds += seconds;
        let eval = CheckpointEval {
            iteration: it,
            score: Score::of(&episodes),
            seconds,
            steal_fraction: steal.lap(),
            episodes,
            episode_seconds,
            provenance: Some(eval_provenance(self.cfg)?),
            weights,
        };
        write_atomic(out, (serde_json::to_string_pretty(&eval)? + "\n").as_bytes())?;
        Ok(eval)
    }
}

/// One agent per simulator worker of an evaluation, all with the same weights, so that the pool
/// threads' forward passes run side by side instead of queueing for one agent (a tensor is not
/// shared between threads). Which replica computes an action does not change it: each forward
/// pass runs on one torch thread (`POLICY_THREADS`) over the same weights.
#[derive(Debug)]
pub struct Replicas {
    agents: Vec<Mutex<Agent>>,
}

impl Replicas {
    /// `n` (at least one) agents of `cfg`'s model in its precision, with initial weights.
    pub fn new(cfg: &ExperimentConfig, n: usize) -> Result<Self> {
        let first = Agent::new(cfg.build_model()?, AGENT).with_precision(cfg.check_precision()?);
        Self::of(cfg, first, n)
    }

    /// `first` and `n - 1` more agents of `cfg`'s model holding `first`'s weights.
    pub fn of(cfg: &ExperimentConfig, first: Agent, n: usize) -> Result<Self> {
        let mut agents = Vec::with_capacity(n.max(1));
        for _ in 1..n {
            let mut agent = Agent::new(cfg.build_model()?, AGENT).with_precision(first.precision());
            agent.copy_weights_from(&first)?;
            agents.push(Mutex::new(agent));
        }
        agents.insert(0, Mutex::new(first));
        Ok(Self { agents })
    }

    /// Loads the weights of checkpoint `iteration` of the run `run` into the first replica,
    /// checked against their recorded digest ([`crate::checkpoints::load_weights`]), and copies
    /// them into the others; returns the digest.
    pub fn load_weights(
        &mut self,
        run: &Path,
        iteration: u64,
    ) -> Result<Option<checkpoint::FileDigest>> {
        let (first, rest) = self.agents.split_first_mut().expect("at least one replica");
        let first = first.get_mut().unwrap_or_else(|p| p.into_inner());
        let digest = crate::checkpoints::load_weights(first, run, iteration)?;
        for other in rest {
            other.get_mut().unwrap_or_else(|p| p.into_inner()).copy_weights_from(first)?;
        }
        Ok(digest)
    }

    /// [`Agent::act`] on a replica no other thread is using, else (more threads than
    /// replicas) on the first once it is free.
    fn act(
        &self,
        map: &tptf_episode::Heightmap,
    ) -> Result<tptf_episode::PickPlace, tptf_core::CoreError> {
        let free = self.agents.iter().find_map(|a| a.try_lock().ok());
        let agent = match free {
            Some(agent) => agent,
            None => self.agents[0].lock().unwrap_or_else(|p| p.into_inner()),
        };
        agent.act(map)
    }
}

/// Runs the policy of `agents` on `task`'s `seeds` over the pool's workers
/// ([`run_policy_episode`], one torch thread per pool thread, each action on a free replica);
/// `done(seed, total_reward)` after each episode. Returns the episodes in seed order, each
/// with its wall seconds on its worker (the workers run episodes side by side), or the first
/// failure.
pub fn policy_episodes(
    pool: &Pool,
    fusion: &Fusion,
    agents: &Replicas,
    task: &str,
    seeds: &[u64],
    mut done: impl FnMut(u64, f64),
) -> Result<Vec<(EpisodeResult, f64)>> {
    let mut episodes = episodes_on_pool(
        pool,
        task,
        seeds,
        |worker, job| {
            tch::set_num_threads(POLICY_THREADS);
            let started = Instant::now();
            let episode = run_policy_episode(worker, fusion, job, |map| {
                agents.act(map).map_err(|e| BridgeError::Job(e.to_string()))
            })?;
            Ok((episode, started.elapsed().as_secs_f64()))
        },
        |job, (r, _)| done(job.seed, r.total_reward),
    )?;
    episodes.sort_by_key(|(e, _)| e.seed);
    Ok(episodes)
}

/// One `episode` per seed of `task` over the pool's workers, in the order they finish;
/// `done(job, result)` after each. The first failure stops the pool and is returned.
pub fn episodes_on_pool<R: Send>(
    pool: &Pool,
    task: &str,
    seeds: &[u64],
    episode: impl Fn(&mut ravens_bridge::Worker, &EpisodeJob) -> Result<R, BridgeError> + Sync,
    mut done: impl FnMut(&EpisodeJob, &R),
) -> Result<Vec<R>> {
    let mut results = Vec::with_capacity(seeds.len());
    let mut failure: Option<BridgeError> = None;
    let jobs = seeds.iter().map(|&seed| EpisodeJob { task: task.to_string(), seed });
    pool.run(jobs, episode, |job, result| match result {
        Ok(r) => {
            done(&job, &r);
            results.push(r);
            Flow::Continue
        }
        Err(e) => {
            failure.get_or_insert(e);
            Flow::Stop
        }
    });
    match failure {
        Some(e) => Err(e.into()),
        None => Ok(results),
    }
}

/// Writes `value` to `path` as pretty JSON with a final newline, atomically.
pub(crate) fn write_json(path: &Path, value: &impl Serialize) -> Result<()> {
    Ok(write_atomic(path, (serde_json::to_string_pretty(value)? + "\n").as_bytes())?)
}

fn read_eval(path: &Path) -> Result<Option<CheckpointEval>> {
    if !path.exists() {
        return Ok(None);
    }
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    Ok(Some(serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?))
}
