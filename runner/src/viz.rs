//! What `tptf viz` and `tptf scenes` show, collected from the simulator and a checkpoint
//! (the figures are drawn by `tptf_report::viz`): the scene a test seed starts from, one
//! forward pass over it, or every step of an evaluation episode with its heatmaps.

use crate::error::{bail, Context, Result, RunError};
use crate::experiment::ExperimentConfig;
use ravens_bridge::heightmap::Fusion;
use ravens_bridge::rollout::{run_policy_episode, EpisodeJob, EpisodeResult};
use ravens_bridge::{BridgeError, Worker};
use std::path::Path;
use tptf_core::agent::Heatmaps;
use tptf_core::Agent;
use tptf_episode::{Dataset, Heightmap, Split};

/// Which checkpoint, task and scene to show.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Target {
    /// Task (one of the run's).
    pub task: String,
    /// Test seed.
    pub seed: u64,
    /// Checkpoint iteration.
    pub iteration: u64,
}

/// The [`Target`] of the run `run` (its config `cfg`): `task` (default: the run's first),
/// `seed` (default: the first seed of the task's test dataset) and `iteration` (default: the
/// last complete checkpoint), each checked against what the run has.
pub fn target(
    cfg: &ExperimentConfig,
    run: &Path,
    task: Option<&str>,
    seed: Option<u64>,
    iteration: Option<u64>,
) -> Result<Target> {
    let tasks = cfg.tasks();
    let task = match task {
        Some(t) if tasks.iter().any(|k| k == t) => t.to_string(),
        Some(t) => bail!(
            "{}: the run was not trained on {t} (its tasks: {})",
            run.display(),
            tasks.join(", ")
        ),
        None => tasks[0].clone(),
    };
    let seed = match seed {
        Some(s) => s,
        None => {
            let dir = cfg.dataset_dir(&task, Split::Test);
            let test = Dataset::open(&dir)?;
            *test
                .seeds
                .first()
                .with_context(|| format!("{} holds no test episode; pass --seed", dir.display()))?
        }
    };
    Ok(Target { task, seed, iteration: crate::checkpoints::checkpoint_at(run, iteration)? })
}

/// The agent's heightmap of `task`'s scene at `seed`, as a reset observes it.
pub fn first_scene(
    worker: &mut Worker,
    fusion: &Fusion,
    task: &str,
    seed: u64,
) -> Result<Heightmap> {
    let step = worker.reset(task, seed)?;
    let obs = step.obs.context("a reset always observes")?;
    fusion
        .fuse(&obs.color, &obs.depth)
        .map_err(|e| RunError::invalid(format!("{task} seed {seed}: fusing the cameras: {e}")))
}

/// One evaluation episode of `agent` on `task` at `seed` through the evaluation loop
/// ([`run_policy_episode`]): every step's heightmap with the heatmaps of its forward pass, and
/// the episode's outcome.
pub fn film_episode(
    worker: &mut Worker,
    agent: &Agent,
    task: &str,
    seed: u64,
) -> Result<(Vec<(Heightmap, Heatmaps)>, EpisodeResult)> {
    let job = EpisodeJob { task: task.to_string(), seed };
    let mut frames = Vec::new();
    let result = run_policy_episode(worker, &Fusion::agent(), &job, |map| {
        let maps = agent.heatmaps(map).map_err(|e| BridgeError::Job(e.to_string()))?;
        let action = maps.action;
        frames.push((map.clone(), maps));
        Ok(action)
    })?;
    Ok((frames, result))
}
