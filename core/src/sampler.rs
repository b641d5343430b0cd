//! Which demonstration each training iteration uses: the original agent's single-task sampler
//! (docs/benchmark.md §10.3) and the thesis's multi-task sampler S(Φ, κ) (thesis §3.5,
//! Algorithm 1, eq. 3.11). Both draw only from the run's [`Rng`], so their state is
//! checkpointed with it and a resumed run continues the same sequence.
//!
//! # The multi-task sampler, and what the thesis leaves open
//!
//! Algorithm 1: while `t < T`, shuffle the task datasets Φ; for each task in that order draw κ
//! demonstrations without replacement, train one iteration on each, `t ← t + κ`, and stop as
//! soon as `t ≥ T`. [`MultiTaskSampler`] follows it, one draw per iteration, so a run of `T`
//! iterations stops at `T` also in the middle of a block. Where the thesis is silent it decides:
//!
//! * **The demonstration subsets**: per task, in the config's task order, `n_demos` episodes
//!   drawn with [`demo_subset`] from that task's pool, all with the run's generator before the
//!   first training draw.
//! * **Without replacement, across blocks**: each task has a pool of its demonstrations that
//!   persists across blocks and rounds and is refilled with a fresh permutation when empty, so
//!   every demonstration is used once before any is used twice (the thesis: "every sample
//!   across all tasks has been utilized for training at least once").
//! * **Distinct within a block**: the κ draws of a block are distinct whenever κ ≤ `n_demos`,
//!   also when a pool runs out in the middle of a block (the refilled pool first gives the
//!   demonstrations the block has not used yet). When κ > `n_demos` (κ = 100 with 10 demos) a
//!   block runs through the demonstrations in cycles of `n_demos` draws, distinct within each
//!   cycle, so every demonstration appears `⌊κ / n_demos⌋` or one more times.
//! * **One iteration per draw**: the sample of a drawn episode (its step and the SE(2)
//!   augmentation) is chosen exactly as in single-task training.

use crate::rng::Rng;
use crate::CoreError;
use serde::{Deserialize, Serialize};

/// Draws the episode subset of a training run (docs/benchmark.md §10.3): `n_demos` seeds without
/// replacement from `seeds` (sorted ascending first, so the listing order does not matter). The
/// result is in draw order.
pub fn demo_subset(seeds: &[u64], n_demos: usize, rng: &mut Rng) -> Result<Vec<u64>, CoreError> {
    if n_demos == 0 || n_demos > seeds.len() {
        return Err(CoreError::Sampling {
            reason: format!("cannot draw {n_demos} demonstrations from {} episodes", seeds.len()),
        });
    }
    let mut sorted = seeds.to_vec();
    sorted.sort_unstable();
    let picks = rng.sample_without_replacement(sorted.len(), n_demos);
    Ok(picks.into_iter().map(|i| sorted[i]).collect())
}

/// The original agent's sampler: each iteration one of the run's demonstrations, uniformly,
/// with replacement.
pub fn single_task_draw(demos: &[u64], rng: &mut Rng) -> u64 {
    demos[rng.below(demos.len() as u64) as usize]
}

/// One draw of the multi-task sampler.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Draw {
    /// Index of the task (in the config's task order).
    pub task: usize,
    /// Seed of the demonstration.
    pub seed: u64,
}

/// S(Φ, κ) of Algorithm 1 with its whole state (see the module docs for the rules); it is
/// serialised into every checkpoint of a multi-task run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MultiTaskSampler {
    /// Demonstrations drawn per block.
    pub kappa: u64,
    /// Per task: the run's demonstration subset, in draw order.
    pub demos: Vec<Vec<u64>>,
    /// Per task: the demonstrations of the current pass not drawn yet, next first.
    pub pools: Vec<Vec<u64>>,
    /// The current round's task order (empty before the first draw).
    pub order: Vec<usize>,
    /// Position of the current block in `order`.
    pub position: usize,
    /// The current block's draws so far.
    pub block: Vec<u64>,
}

impl MultiTaskSampler {
    /// A sampler over `demos` (per task, each non-empty) with blocks of `kappa >= 1`.
    pub fn new(demos: Vec<Vec<u64>>, kappa: u64) -> Result<Self, CoreError> {
        if kappa == 0 {
            return Err(CoreError::Sampling { reason: "kappa must be >= 1".into() });
        }
        if demos.is_empty() || demos.iter().any(Vec::is_empty) {
            return Err(CoreError::Sampling {
                reason: "every task needs at least one demonstration".into(),
            });
        }
        let pools = vec![Vec::new(); demos.len()];
        Ok(Self { kappa, demos, pools, order: Vec::new(), position: 0, block: Vec::new() })
    }

    /// The next iteration's task and demonstration.
    pub fn next(&mut self, rng: &mut Rng) -> Draw {
        if self.position >= self.order.len() {
            let m = self.demos.len();
            self.order = rng.sample_without_replacement(m, m);
            self.position = 0;
            self.block.clear();
        }
        let task = self.order[self.position];
        let seed = self.draw(task, rng);
        self.block.push(seed);
        if self.block.len() as u64 == self.kappa {
            self.position += 1;
            self.block.clear();
        }
        Draw { task, seed }
    }

    /// Takes the next demonstration of `task`'s pool that the current cycle of the block has
    /// not used (see the module docs), refilling the pool with a permutation when it is empty.
    fn draw(&mut self, task: usize, rng: &mut Rng) -> u64 {
        let n = self.demos[task].len();
        if self.pools[task].is_empty() {
            let perm = rng.sample_without_replacement(n, n);
            self.pools[task] = perm.into_iter().map(|i| self.demos[task][i]).collect();
        }
        let cycle = &self.block[self.block.len() - self.block.len() % n..];
        let pool = &mut self.pools[task];
        // A pool always holds a demonstration outside the cycle: the cycle's draws from the
        // current pass are no longer in it, and it is larger than the cycle's earlier draws.
        let at = pool.iter().position(|s| !cycle.contains(s)).unwrap_or(0);
        pool.remove(at)
    }
}
