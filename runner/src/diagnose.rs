//! Diagnosis (`tptf diagnose`): checks that tell a bug from a schedule when a task is not
//! learned. Each writes one JSON file with its provenance.
//!
//! * [`steps`]: the training draws of a run replayed without training ([`train::replay_draws`]),
//!   counted per demonstration step: are a multi-step task's moves drawn uniformly?
//! * [`oracle`]: the scripted oracle driven through the *evaluation* loop
//!   ([`ravens_bridge::rollout::run_oracle_as_policy`]) on a task's test seeds, each episode's
//!   score beside the one its recorded demonstration had: does the harness score what the
//!   oracle achieves?
//! * [`replay`]: one checkpoint run on its own demonstrations' scenes (the train-split seeds it
//!   trained on) and on the test seeds: does the policy reproduce what it was shown?

use crate::error::{bail, Context, Result};
use crate::eval::{self, write_json};
use crate::experiment::ExperimentConfig;
use crate::provenance::Provenance;
use crate::train;
use ravens_bridge::heightmap::Fusion;
use ravens_bridge::rollout::{run_oracle_as_policy, EpisodeResult};
use ravens_bridge::Pool;
use serde::Serialize;
use std::path::Path;
use tptf_core::checkpoint::{self, CheckpointPaths};
use tptf_episode::{Dataset, Split};

/// One task's step counts (`tptf diagnose steps`).
#[derive(Debug, Clone, Serialize)]
pub struct StepCounts {
    /// Task.
    pub task: String,
    /// Samples drawn from the task.
    pub draws: usize,
    /// Per step index, the samples drawn from it.
    pub counts: Vec<usize>,
    /// Pearson's chi-square of the counts against the expectation of a uniform step under the
    /// episodes' own lengths (each draw adds `1/T` of its episode to every step below `T`).
    pub chi_square: f64,
    /// Degrees of freedom of `chi_square` (steps with an expectation, less one).
    pub degrees_of_freedom: usize,
}

/// Replays `iterations` iterations of `cfg`'s training draws, counts them per task and step,
/// prints one line per task and writes the record to `out` (`config` names the config file).
pub fn steps(cfg: &ExperimentConfig, config: &Path, iterations: u64, out: &Path) -> Result<()> {
    let draws = train::replay_draws(cfg, iterations)?;
    let mut tasks = Vec::new();
    for (t, task) in cfg.tasks().iter().enumerate() {
        let dataset = Dataset::open(&cfg.dataset_dir(task, Split::Train))?;
        let mine: Vec<_> = draws.iter().filter(|d| d.task == t).collect();
        let mut lengths = std::collections::HashMap::new();
        for d in &mine {
            if let std::collections::hash_map::Entry::Vacant(e) = lengths.entry(d.seed) {
                e.insert(dataset.load(d.seed)?.n_actions());
            }
        }
        let longest = lengths.values().copied().max().unwrap_or(0);
        let (mut counts, mut expected) = (vec![0usize; longest], vec![0f64; longest]);
        for d in &mine {
            counts[d.step] += 1;
            let t = lengths[&d.seed];
            expected[..t].iter_mut().for_each(|e| *e += 1.0 / t as f64);
        }
        let chi_square = counts
            .iter()
            .zip(&expected)
            .filter(|(_, &e)| e > 0.0)
            .map(|(&c, &e)| (c as f64 - e).powi(2) / e)
            .sum();
        let degrees_of_freedom = expected.iter().filter(|&&e| e > 0.0).count().saturating_sub(1);
        println!(
            "{task}: {} draws over {longest} steps: {counts:?} (chi-square {chi_square:.1}, {} \
             degrees of freedom)",
            mine.len(),
            degrees_of_freedom
        );
        tasks.push(StepCounts {
            task: task.clone(),
            draws: mine.len(),
            counts,
            chi_square,
            degrees_of_freedom,
        });
    }
    let record = serde_json::json!({
        "what": "the training draws of the config's run replayed without training: samples per \
                 demonstration step",
        "config": config,
        "iterations": iterations,
        "tasks": tasks,
        "provenance": Provenance::collect(tch::Device::Cpu),
    });
    write_json(out, &record)
}

/// One oracle episode of `tptf diagnose oracle`.
#[derive(Debug, Clone, Serialize)]
pub struct OracleEpisode {
    /// The evaluation loop's outcome.
    pub result: EpisodeResult,
    /// The oracle had no action before the episode was done.
    pub gave_up: bool,
    /// The total reward of the seed's recorded demonstration (the collection loop).
    pub recorded_reward: f64,
    /// Actions of the recorded demonstration.
    pub recorded_steps: usize,
}

/// The oracle as the evaluation loop's policy on the first `episodes` test seeds of `task`
/// (under the dataset root `data`) over `workers` simulator workers; prints the conclusion
/// and writes the record to `record_to`.
pub fn oracle(
    task: &str,
    data: &Path,
    episodes: usize,
    workers: usize,
    record_to: &Path,
) -> Result<()> {
    if !tptf_episode::tasks::is_task(task) {
        bail!("--task {}: not a task (tptf_episode::tasks::TASKS)", task);
    }
    let dir = tptf_episode::dataset::dataset_dir(data, task, Split::Test);
    let test = Dataset::open(&dir)?;
    if test.seeds.len() < episodes {
        bail!("{} holds {} test episodes, {} asked", dir.display(), test.seeds.len(), episodes);
    }
    let seeds = &test.seeds[..episodes];
    let pool = Pool::from_env(workers);
    let fusion = Fusion::agent();
    let started = std::time::Instant::now();
    let mut episodes = eval::episodes_on_pool(
        &pool,
        task,
        seeds,
        |worker, job| run_oracle_as_policy(worker, &fusion, job),
        |_, _| {},
    )
    .with_context(|| format!("the oracle on {task}"))?;
    episodes.sort_by_key(|(r, _)| r.seed);
    let mut out = Vec::with_capacity(episodes.len());
    for (result, gave_up) in episodes {
        let recorded = test.load(result.seed)?;
        let recorded_reward = recorded.steps.iter().map(|s| s.reward).sum();
        let recorded_steps = recorded.n_actions();
        out.push(OracleEpisode { result, gave_up, recorded_reward, recorded_steps });
    }
    let n = out.len() as f64;
    let score = out.iter().map(|e| e.result.total_reward).sum::<f64>() / n;
    let solved = out.iter().filter(|e| e.result.total_reward > 0.99).count();
    let timed_out = out.iter().filter(|e| e.result.timed_out).count();
    let gave_up = out.iter().filter(|e| e.gave_up).count();
    let differ = out
        .iter()
        .filter(|e| (e.result.total_reward - e.recorded_reward).abs() > 1e-6)
        .map(|e| e.result.seed)
        .collect::<Vec<_>>();
    println!(
        "oracle through the evaluation loop on {} ({} test seeds): {:.1}% mean reward, {solved} \
         solved, {timed_out} with a timed-out primitive, {gave_up} given up; {} seeds score \
         otherwise than their recorded demonstration",
        task,
        out.len(),
        100.0 * score,
        differ.len()
    );
    let record = serde_json::json!({
        "what": "the oracle as the policy of the evaluation loop (run_oracle_as_policy) on the \
                 first test seeds, beside each seed's recorded demonstration",
        "task": task,
        "seeds": seeds,
        "mean_reward_percent": 100.0 * score,
        "solved": solved,
        "timed_out": timed_out,
        "gave_up": gave_up,
        "differ_from_recorded": differ,
        "seconds": started.elapsed().as_secs_f64(),
        "workers": workers,
        "episodes": out,
        "provenance": Provenance::collect(tch::Device::Cpu),
    });
    write_json(record_to, &record)
}

/// One set of scenes of `tptf diagnose replay`.
#[derive(Debug, Clone, Serialize)]
pub struct ReplaySet {
    /// Which scenes.
    pub split: Split,
    /// Mean total reward, %.
    pub mean_reward_percent: f64,
    /// Episodes with total reward above 0.99.
    pub solved: usize,
    /// The episodes.
    pub episodes: Vec<EpisodeResult>,
}

/// Runs the checkpoint `iteration` (default: the last complete one) of the single-task run
/// `run` on the scenes of its own demonstrations and on the first `episodes` test seeds
/// (default: the config's `eval.episodes`) over `workers` workers (default: the config's);
/// prints a line per set and writes the record to `out`.
pub fn replay(
    run: &Path,
    iteration: Option<u64>,
    episodes: Option<usize>,
    workers: Option<usize>,
    out: &Path,
) -> Result<()> {
    let cfg = ExperimentConfig::from_run_dir(run)?;
    if cfg.multi_task.is_some() {
        bail!("{}: replay takes a single-task run", run.display());
    }
    let task = cfg.tasks().remove(0);
    let iteration = crate::checkpoints::checkpoint_at(run, iteration)?;
    let agent = crate::checkpoints::load_agent(&cfg, run, iteration)?;
    // The demonstrations it trained on, from the checkpoint's state (no optimiser needed).
    let state = checkpoint::read_state(&CheckpointPaths::new(run, iteration).state)?;
    let mut own = state.demos.clone();
    own.sort_unstable();
    let episodes = episodes.unwrap_or(cfg.eval.episodes);
    let test = Dataset::open(&cfg.dataset_dir(&task, Split::Test))?;
    if test.seeds.len() < episodes {
        bail!("{} holds {} test episodes, {episodes} asked", test.dir.display(), test.seeds.len());
    }
    let pool = Pool::from_env(workers.unwrap_or(cfg.workers));
    let agents = eval::Replicas::of(&cfg, agent, pool.workers)?;
    let fusion = Fusion::agent();
    let mut sets = Vec::new();
    for (split, seeds) in
        [(Split::Train, own.clone()), (Split::Test, test.seeds[..episodes].to_vec())]
    {
        let eps = eval::policy_episodes(&pool, &fusion, &agents, &task, &seeds, |_, _| {})
            .with_context(|| format!("replaying checkpoint {iteration} on {task}"))?;
        let eps: Vec<EpisodeResult> = eps.into_iter().map(|(e, _)| e).collect();
        let mean = 100.0 * eps.iter().map(|e| e.total_reward).sum::<f64>() / eps.len() as f64;
        let solved = eps.iter().filter(|e| e.total_reward > 0.99).count();
        println!(
            "{task} iteration {iteration}, {} {split} scenes: {mean:.1}% mean reward, {solved} \
             solved",
            eps.len()
        );
        sets.push(ReplaySet { split, mean_reward_percent: mean, solved, episodes: eps });
    }
    let record = serde_json::json!({
        "what": "one checkpoint on the scenes of its own demonstrations (train) and on test seeds",
        "run": run,
        "model": cfg.model.name(),
        "task": task,
        "iteration": iteration,
        "sets": sets,
        "provenance": Provenance::collect(cfg.device.resolve()?),
    });
    write_json(out, &record)
}
