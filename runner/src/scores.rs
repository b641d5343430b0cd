//! Scores of evaluated checkpoints (docs/benchmark.md §11; thesis §4.1): the mean total reward
//! of a set of episodes with its population SD, the aggregates over several checkpoints ("L4",
//! "all") with the thesis's SD convention beside the pooled SD, the cross-task means of the
//! thesis's summary tables, and the per-checkpoint file that holds every episode.

use crate::provenance::Provenance;
use ravens_bridge::rollout::EpisodeResult;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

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

/// Episodes of several checkpoints pooled, with the thesis's SD convention beside the pooled SD.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Aggregate {
    /// Episodes pooled.
    pub episodes: usize,
    /// Checkpoints pooled.
    pub checkpoints: usize,
    /// Mean total reward × 100 over the pooled episodes.
    pub mean_percent: f64,
    /// Population SD of the pooled episodes' total reward × 100.
    pub sd_percent: f64,
    /// The thesis's convention: the mean of the per-checkpoint SDs.
    pub sd_thesis_percent: f64,
}

impl Aggregate {
    /// The aggregate of `evals`.
    pub fn of(evals: &[CheckpointEval]) -> Self {
        let pooled = Score::of(evals.iter().flat_map(|e| &e.episodes));
        let n = evals.len().max(1) as f64;
        Self {
            episodes: pooled.episodes,
            checkpoints: evals.len(),
            mean_percent: pooled.mean_percent,
            sd_percent: pooled.sd_percent,
            sd_thesis_percent: evals.iter().map(|e| e.score.sd_percent).sum::<f64>() / n,
        }
    }
}

/// Per test seed, the mean total reward × 100 over the checkpoints of `evals` that played it.
///
/// The checkpoints of a run replay the same test seeds, and every model plays the same ones,
/// so a seed (not an episode) is the independent unit of a comparison (`tptf_report::claims`).
pub fn seed_means(evals: &[CheckpointEval]) -> BTreeMap<u64, f64> {
    let mut sums: BTreeMap<u64, (f64, usize)> = BTreeMap::new();
    for e in evals.iter().flat_map(|c| &c.episodes) {
        let s = sums.entry(e.seed).or_default();
        s.0 += e.total_reward * 100.0;
        s.1 += 1;
    }
    sums.into_iter().map(|(seed, (sum, n))| (seed, sum / n as f64)).collect()
}

/// An aggregate over tasks, as the thesis's cross-task tables report it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CrossTask {
    /// Tasks averaged.
    pub tasks: usize,
    /// Mean over tasks of the task means.
    pub mean_percent: f64,
    /// The thesis's convention: the mean over tasks of the task SDs (each the mean of its
    /// per-checkpoint SDs).
    pub sd_thesis_percent: f64,
    /// The mean over tasks of the pooled task SDs.
    pub sd_pooled_percent: f64,
}

impl CrossTask {
    /// The cross-task aggregate of one aggregate per task.
    pub fn of<'a>(per_task: impl IntoIterator<Item = &'a Aggregate>) -> Self {
        let all: Vec<&Aggregate> = per_task.into_iter().collect();
        let n = all.len().max(1) as f64;
        let mean = |f: fn(&Aggregate) -> f64| all.iter().map(|a| f(a)).sum::<f64>() / n;
        Self {
            tasks: all.len(),
            mean_percent: mean(|a| a.mean_percent),
            sd_thesis_percent: mean(|a| a.sd_thesis_percent),
            sd_pooled_percent: mean(|a| a.sd_percent),
        }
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
    /// The share of the machine's CPU time the hypervisor stole during it
    /// ([`crate::provenance::CpuTimes`]; absent in files of older versions).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steal_fraction: Option<f64>,
    /// Every episode, by seed.
    pub episodes: Vec<EpisodeResult>,
    /// Each episode's wall seconds on its simulator worker, in the order of `episodes` (the
    /// workers run episodes side by side, so these add up to about `seconds` times the
    /// workers; empty in files of older versions).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub episode_seconds: Vec<f64>,
    /// Where and how this checkpoint was evaluated (absent in files of older versions).
    #[serde(default)]
    pub provenance: Option<Provenance>,
    /// Size and SHA-256 of the weights file scored, as its checkpoint's marker records and
    /// the load verified them: the exact weights the score came from (absent in files of
    /// older versions and for checkpoints written before digests).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weights: Option<tptf_core::checkpoint::FileDigest>,
}
