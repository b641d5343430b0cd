//! Whole episodes on one worker: the oracle's demonstrations in the dataset's layout (Ravens
//! docs/benchmark.md §10.1) and a policy's evaluation episodes (docs/benchmark.md §11).

use crate::error::{BridgeError, Episode as Where};
use crate::heightmap::{Fusion, Heightmap};
use crate::pool::Job;
use crate::types::{Observation, Observe, Step};
use crate::worker::Worker;
use serde::{Deserialize, Serialize};
use tptf_episode::{Episode, PickPlace, Split, Step as Entry};

/// One episode to run: a task and a seed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EpisodeJob {
    /// Task name.
    pub task: String,
    /// Seed (train even, test odd).
    pub seed: u64,
}

impl Job for EpisodeJob {
    fn episode(&self) -> Where {
        Where { task: Some(self.task.clone()), seed: Some(self.seed) }
    }
}

fn fuse(fusion: &Fusion, obs: &Observation, job: &EpisodeJob) -> Result<Heightmap, BridgeError> {
    fusion
        .fuse(&obs.color, &obs.depth)
        .map_err(|e| BridgeError::Job(format!("{}: {e}", job.episode())))
}

/// The images of a step that was to be observed (the worker checks that they came).
fn observed<'a>(step: &'a Step, job: &EpisodeJob) -> Result<&'a Observation, BridgeError> {
    step.obs.as_ref().ok_or_else(|| {
        BridgeError::Job(format!("{}: a step to act on has no images", job.episode()))
    })
}

/// Records the oracle on `job` as the original's collection loop does (docs/benchmark.md §10.1): entry k holds
/// the observation before action k, action k, and the reward and info of action k − 1; the final
/// entry holds the last observation with no action. The episode stops when the task is done,
/// the oracle gives up or the task's step limit is reached. Whether it is kept (total reward
/// > 0.99) is the caller's decision.
pub fn record_oracle_episode(
    worker: &mut Worker,
    fusion: &Fusion,
    job: &EpisodeJob,
    split: Split,
    raw_images: bool,
) -> Result<Episode, BridgeError> {
    let mut step = worker.reset(&job.task, job.seed)?;
    let entry = |step: &Step, action, reward, info| -> Result<Entry, BridgeError> {
        let obs = observed(step, job)?;
        let map = fuse(fusion, obs, job)?;
        let raw = raw_images.then(|| obs.clone());
        Ok(Entry { map, action, reward, info, raw })
    };
    let mut steps = Vec::new();
    let (mut reward, mut info) = (0.0, None);
    for _ in 0..step.max_steps {
        let Some(action) = worker.oracle()? else { break };
        steps.push(entry(&step, Some(action), reward, info.take())?);
        step = worker.step(Some(&action))?;
        reward = step.reward;
        info = Some(step.info.clone());
        if step.done {
            break;
        }
    }
    steps.push(entry(&step, None, reward, info)?);
    Ok(Episode {
        task: job.task.clone(),
        split,
        seed: job.seed,
        rows: fusion.rows(),
        cols: fusion.cols(),
        steps,
    })
}

/// The outcome of one evaluation episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeResult {
    /// The episode's seed.
    pub seed: u64,
    /// Sum of the step rewards (the score; 1 = solved).
    pub total_reward: f64,
    /// Actions taken.
    pub steps: usize,
    /// Reward of every step.
    pub rewards: Vec<f64>,
    /// The task reported done before the step limit.
    pub done: bool,
    /// A primitive ran out of its simulation-step budget.
    pub timed_out: bool,
}

/// Runs a policy for at most the task's step limit, stopping when done (docs/benchmark.md §11). `act` maps
/// the fused heightmap of the current observation to an action.
pub fn run_policy_episode(
    worker: &mut Worker,
    fusion: &Fusion,
    job: &EpisodeJob,
    mut act: impl FnMut(&Heightmap) -> Result<PickPlace, BridgeError>,
) -> Result<EpisodeResult, BridgeError> {
    run_episode(worker, fusion, job, |_, map| act(map).map(Some))
}

/// The scripted oracle driven through the evaluation loop of [`run_policy_episode`] instead of
/// the collection loop of [`record_oracle_episode`]: the same resets, observations, step
/// limits and scoring as a trained policy gets, with the oracle's action at every step (it
/// reads the simulator's state, not the heightmap it is handed). It checks the evaluation
/// harness: on the scenes the oracle solved when the test split was recorded it must score
/// as it did there. The flag is whether the oracle gave up (had no action) before the episode
/// was done; the episode ends there.
pub fn run_oracle_as_policy(
    worker: &mut Worker,
    fusion: &Fusion,
    job: &EpisodeJob,
) -> Result<(EpisodeResult, bool), BridgeError> {
    let mut gave_up = false;
    let result = run_episode(worker, fusion, job, |worker, _| {
        let action = worker.oracle()?;
        gave_up = action.is_none();
        Ok(action)
    })?;
    Ok((result, gave_up))
}

/// The evaluation loop of [`run_policy_episode`] with a policy that may consult the worker
/// and may have no action (`None`), which ends the episode.
fn run_episode(
    worker: &mut Worker,
    fusion: &Fusion,
    job: &EpisodeJob,
    mut act: impl FnMut(&mut Worker, &Heightmap) -> Result<Option<PickPlace>, BridgeError>,
) -> Result<EpisodeResult, BridgeError> {
    let mut step = worker.reset(&job.task, job.seed)?;
    let mut result = EpisodeResult {
        seed: job.seed,
        total_reward: 0.0,
        steps: 0,
        rewards: Vec::new(),
        done: false,
        timed_out: false,
    };
    let max_steps = step.max_steps;
    for i in 0..max_steps {
        let map = fuse(fusion, observed(&step, job)?, job)?;
        let Some(action) = act(worker, &map)? else { break };
        // No images of the state an episode ends in: nothing acts on them.
        let observe = if i + 1 == max_steps { Observe::Never } else { Observe::UnlessDone };
        step = worker.step_observing(Some(&action), observe)?;
        result.steps += 1;
        result.rewards.push(step.reward);
        result.total_reward += step.reward;
        result.timed_out |= step.timed_out;
        if step.done {
            result.done = true;
            break;
        }
    }
    Ok(result)
}
