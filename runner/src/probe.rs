//! Probing: where a run's errors come from, pick head or place head,
//! measured on held-out training-distribution episodes, never on test seeds.
//!
//! The validation episodes are the `N` train-split episodes that follow the run's demonstration
//! pool (`data.train_episodes`): the same distribution as the demonstrations, none of them ever
//! sampled in training. Every step of every validation episode is probed without augmentation
//! ([`tptf_core::agent::Agent::probe`]): the pick argmax against the expert pick, and the place
//! argmax *given the expert pick* against the expert place and rotation bin, with both losses.
//!
//! Per checkpoint, `eval/probe-iter-NNNNNN.json` holds every step's probe and the means;
//! `eval/probe.json` the table over checkpoints. Checkpoints already probed on the same episodes
//! are skipped.

use crate::error::{bail, Context, Result};
use crate::experiment::ExperimentConfig;
use crate::provenance::Provenance;
use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;
use tptf_core::agent::{GradNorms, Probe};
use tptf_core::augment::Sample;
use tptf_core::checkpoint;
use tptf_core::decode::Labels;
use tptf_core::Agent;
use tptf_episode::{write_atomic, Dataset, Split, AGENT};

/// Pixels within which an argmax counts as on target (1.6 cm at 3.125 mm per pixel).
pub const HIT_RADIUS_PX: f64 = 5.0;

/// One probed step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepProbe {
    /// Episode seed.
    pub seed: u64,
    /// Step of the episode.
    pub step: usize,
    /// The probe.
    pub probe: Probe,
}

/// Means over the probed steps of one checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProbeMeans {
    /// Steps probed.
    pub steps: usize,
    /// Mean pick error in pixels.
    pub pick_error_px: f64,
    /// Fraction of picks within [`HIT_RADIUS_PX`].
    pub pick_hit: f64,
    /// Mean place error in pixels (given the expert pick).
    pub place_error_px: f64,
    /// Fraction of places within [`HIT_RADIUS_PX`] (given the expert pick).
    pub place_hit: f64,
    /// Fraction of places in the expert's rotation bin.
    pub rotation_exact: f64,
    /// Mean pick cross-entropy.
    pub pick_loss: f64,
    /// Mean place cross-entropy.
    pub place_loss: f64,
    /// Mean gradient norm of every parameter block under each loss (`--grad-norms`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grad_norms: Option<BTreeMap<String, GradNorms>>,
}

impl ProbeMeans {
    /// The means of `steps` (all zero when there are none).
    pub fn of(steps: &[StepProbe]) -> Self {
        let n = steps.len().max(1) as f64;
        let mean = |f: &dyn Fn(&Probe) -> f64| steps.iter().map(|s| f(&s.probe)).sum::<f64>() / n;
        let hit = |e: f64| f64::from(u8::from(e <= HIT_RADIUS_PX));
        Self {
            steps: steps.len(),
            pick_error_px: mean(&|p| p.pick_error_px),
            pick_hit: mean(&|p| hit(p.pick_error_px)),
            place_error_px: mean(&|p| p.place_error_px),
            place_hit: mean(&|p| hit(p.place_error_px)),
            rotation_exact: mean(&|p| f64::from(u8::from(p.rotation_error_bins == 0))),
            pick_loss: mean(&|p| p.pick_loss),
            place_loss: mean(&|p| p.place_loss),
            grad_norms: None,
        }
    }
}

/// One checkpoint's probe (`eval/probe-iter-NNNNNN.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckpointProbe {
    /// Training iteration of the checkpoint.
    pub iteration: u64,
    /// The validation seeds.
    pub seeds: Vec<u64>,
    /// The means.
    pub means: ProbeMeans,
    /// Every step.
    pub steps: Vec<StepProbe>,
    /// Where and how this was computed.
    pub provenance: Provenance,
}

/// `eval/probe.json`: the means of every checkpoint.
#[derive(Debug, Clone, Serialize)]
pub struct ProbeSummary {
    /// Task.
    pub task: String,
    /// Model kind.
    pub model: String,
    /// Scale label of the config.
    pub scale: crate::experiment::Scale,
    /// The validation seeds (train split, outside the demonstration pool).
    pub seeds: Vec<u64>,
    /// Per checkpoint: iteration and means.
    pub checkpoints: Vec<(u64, ProbeMeans)>,
    /// Per checkpoint: iteration and the means of each step index (move 1, 2, ... of a
    /// multi-step task), so that a move the policy never learns shows as its own row.
    pub by_step: Vec<(u64, Vec<ProbeMeans>)>,
    /// Where and how this was computed.
    pub provenance: Provenance,
}

impl ProbeMeans {
    /// The means of `steps` per step index, from step 0 to the largest probed.
    pub fn by_step(steps: &[StepProbe]) -> Vec<Self> {
        let n = steps.iter().map(|s| s.step + 1).max().unwrap_or(0);
        (0..n)
            .map(|k| {
                let at: Vec<StepProbe> = steps.iter().filter(|s| s.step == k).cloned().collect();
                Self::of(&at)
            })
            .collect()
    }
}

fn probe_path(run_dir: &Path, iteration: u64) -> PathBuf {
    run_dir.join("eval").join(format!("probe-iter-{iteration:06}.json"))
}

/// Probes every complete checkpoint of `cfg`'s run on `validation` held-out train episodes
/// (with the gradient norms per block when `grad_norms`).
pub fn probe(
    cfg: &ExperimentConfig,
    validation: usize,
    grad_norms: bool,
    quiet: bool,
) -> Result<ProbeSummary> {
    if validation == 0 {
        bail!("--validation must be >= 1");
    }
    let run_dir = cfg.run_dir();
    let Some(task) = cfg.task.clone() else {
        bail!("{}: probe measures single-task runs, this one is multi-task", run_dir.display());
    };
    let data_dir = cfg.dataset_dir(&task, Split::Train);
    let dataset = Dataset::open(&data_dir)?;
    let pool = cfg.data.train_episodes;
    if dataset.seeds.len() < pool + validation {
        bail!(
            "{} holds {} episodes; {validation} validation episodes after the {pool} of the \
             demonstration pool need {}: run `tptf demos --task {task} --split train --n {}`",
            data_dir.display(),
            dataset.seeds.len(),
            pool + validation,
            pool + validation
        );
    }
    let seeds = dataset.seeds[pool..pool + validation].to_vec();
    let _lock = tptf_episode::lock::DirLock::acquire(
        &run_dir,
        &crate::provenance::command_line(),
        tptf_episode::lock::Contention::Fail,
    )?;
    let iterations = checkpoint::complete(&run_dir)?;
    if iterations.is_empty() {
        bail!("{} has no complete checkpoint; run `tptf train` first", run_dir.display());
    }
    let mut agent = Agent::new(cfg.build_model()?, AGENT).with_precision(cfg.check_precision()?);
    let n_rotations = agent.model().n_rotations();
    let mut samples = Vec::new();
    for &seed in &seeds {
        let episode = dataset.load(seed)?;
        for (k, step) in episode.steps.iter().enumerate() {
            if let Some(action) = &step.action {
                let labels = Labels::from_action(&AGENT, action, n_rotations);
                samples.push((seed, k, Sample { map: step.map.clone(), labels }));
            }
        }
    }
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new((iterations.len() * samples.len()) as u64)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "probe [{elapsed_precise}] {bar:30} {pos}/{len} steps ({per_sec}, ETA {eta}) {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let (mut results, mut by_step) = (Vec::new(), Vec::new());
    for &it in &iterations {
        let out = probe_path(&run_dir, it);
        let reusable =
            |p: &CheckpointProbe| p.seeds == seeds && (!grad_norms || p.means.grad_norms.is_some());
        if let Some(done) = read_probe(&out)?.filter(reusable) {
            bar.inc(samples.len() as u64);
            by_step.push((it, ProbeMeans::by_step(&done.steps)));
            results.push((it, done.means));
            continue;
        }
        crate::checkpoints::load_weights(&mut agent, &run_dir, it)?;
        let started = Instant::now();
        let mut steps = Vec::with_capacity(samples.len());
        for (seed, step, sample) in &samples {
            let probe =
                agent.probe(sample).with_context(|| format!("checkpoint {it}, seed {seed}"))?;
            steps.push(StepProbe { seed: *seed, step: *step, probe });
            bar.inc(1);
        }
        let mut means = ProbeMeans::of(&steps);
        if grad_norms {
            let mut sums: BTreeMap<String, GradNorms> = BTreeMap::new();
            for (seed, _, sample) in &samples {
                let norms = agent
                    .grad_norms(sample)
                    .with_context(|| format!("checkpoint {it}, seed {seed}: gradient norms"))?;
                for (block, g) in norms {
                    let sum = sums.entry(block).or_default();
                    sum.pick += g.pick / samples.len() as f64;
                    sum.place += g.place / samples.len() as f64;
                }
            }
            means.grad_norms = Some(sums);
        }
        bar.set_message(format!(
            "iter {it}: pick {:.1} px, place {:.1} px ({:.1} s)",
            means.pick_error_px,
            means.place_error_px,
            started.elapsed().as_secs_f64()
        ));
        by_step.push((it, ProbeMeans::by_step(&steps)));
        let record = CheckpointProbe {
            iteration: it,
            seeds: seeds.clone(),
            means: means.clone(),
            steps,
            provenance: Provenance::collect(cfg.device.resolve()?),
        };
        write_atomic(&out, (serde_json::to_string_pretty(&record)? + "\n").as_bytes())?;
        results.push((it, means));
    }
    bar.finish_and_clear();
    let summary = ProbeSummary {
        task,
        model: cfg.model.name().to_string(),
        scale: cfg.scale,
        seeds,
        checkpoints: results,
        by_step,
        provenance: Provenance::collect(cfg.device.resolve()?),
    };
    let path = run_dir.join("eval").join("probe.json");
    write_atomic(&path, (serde_json::to_string_pretty(&summary)? + "\n").as_bytes())?;
    Ok(summary)
}

impl ProbeSummary {
    /// One line per checkpoint.
    pub fn print(&self) {
        println!(
            "{} on {}, {} validation episodes (train split, seeds {:?}):",
            self.model,
            self.task,
            self.seeds.len(),
            self.seeds
        );
        for (it, m) in &self.checkpoints {
            println!(
                "iteration {it:>6}: pick {:.1} px ({:.0}% within {HIT_RADIUS_PX} px), place | \
                 expert pick {:.1} px ({:.0}%), rotation exact {:.0}%, losses {:.3} / {:.3} \
                 ({} steps)",
                m.pick_error_px,
                100.0 * m.pick_hit,
                m.place_error_px,
                100.0 * m.place_hit,
                100.0 * m.rotation_exact,
                m.pick_loss,
                m.place_loss,
                m.steps
            );
        }
        for (it, steps) in self.by_step.iter().filter(|(_, s)| s.len() > 1) {
            for (k, m) in steps.iter().enumerate() {
                println!(
                    "iteration {it:>6}, step {}: pick {:.1} px, place | expert pick {:.1} px, \
                     rotation exact {:.0}%, losses {:.3} / {:.3} ({} steps)",
                    k + 1,
                    m.pick_error_px,
                    m.place_error_px,
                    100.0 * m.rotation_exact,
                    m.pick_loss,
                    m.place_loss,
                    m.steps
                );
            }
        }
    }
}

fn read_probe(path: &Path) -> Result<Option<CheckpointProbe>> {
    if !path.exists() {
        return Ok(None);
    }
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    Ok(Some(serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?))
}
