//! The training loop: single-task training (docs/benchmark.md §10.3, §12.7; thesis
//! §4.1) and multi-task training with S(Φ, κ) (thesis §3.5, Algorithm 1).
//!
//! Each iteration draws one episode ([`tptf_core::sampler`]): single-task, uniformly from the
//! run's `n_demos` episodes; multi-task, the next draw of Algorithm 1 over the tasks' subsets.
//! The agent ([`tptf_core::agent`]) takes a sample of it (a uniform step, the SE(2)
//! augmentation) and makes one Adam step on the pick and place cross-entropies. Every
//! `interval` iterations a checkpoint ([`tptf_core::checkpoint`]) is written, the multi-task
//! sampler's whole state with it.
//!
//! A run that is killed and started again resumes from its newest complete checkpoint (the loss
//! log is cut back to it) and, on CPU, produces bit-identical later checkpoints: all sampling
//! randomness comes from the checkpointed [`Rng`], libtorch's generator is used only for the
//! initial weights.
//!
//! Each call appends to the run's loss log ([`crate::loss_log`]).

use crate::error::{bail, Context, Result, RunError};
use crate::experiment::ExperimentConfig;
use crate::loss_log::{open_loss_log, steal_comment, LOSS_HEADER, MULTI_TASK_LOSS_HEADER};
use crate::provenance::StealMeter;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;
use tptf_core::checkpoint::{self, CheckpointPaths, CheckpointState};
use tptf_core::rng::Rng;
use tptf_core::sampler::{demo_subset, single_task_draw, MultiTaskSampler};
use tptf_core::Agent;
use tptf_episode::lock::{Contention, DirLock};
use tptf_episode::{write_atomic, Dataset, Episode, Split, AGENT};

/// Writes the resolved config into `run_dir/config.yaml`, or checks that the one there
/// describes the same run: a run directory belongs to one config. What
/// [`ExperimentConfig::training_differences`] leaves out may change (a finished run extended,
/// another evaluation, the directory or the demonstrations moved), and `train.iterations` may
/// grow, not shrink. The file is then rewritten with the new values.
pub fn claim_run_dir(cfg: &ExperimentConfig, run_dir: &Path) -> Result<()> {
    let path = run_dir.join("config.yaml");
    if path.exists() {
        let old = std::fs::read_to_string(&path)
            .with_context(|| format!("reading {}", path.display()))?;
        let old: ExperimentConfig =
            serde_yaml::from_str(&old).with_context(|| format!("parsing {}", path.display()))?;
        let differences = old.training_differences(cfg);
        if !differences.is_empty() {
            bail!(
                "{} was made with a different config ({}); give the experiment another `name` \
                 or remove the run directory",
                path.display(),
                differences.join("; ")
            );
        }
        if cfg.train.iterations < old.train.iterations {
            bail!(
                "{} was trained for train.iterations = {}; a run can be extended, not shortened",
                path.display(),
                old.train.iterations
            );
        }
        if &old == cfg {
            return Ok(());
        }
    }
    Ok(write_atomic(&path, serde_yaml::to_string(cfg)?.as_bytes())?)
}

/// What `train` did.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// The run directory.
    pub run_dir: PathBuf,
    /// Iteration the call started from (0, or the checkpoint it resumed).
    pub resumed_from: u64,
    /// Iterations done in this call.
    pub iterations: u64,
    /// Wall time of this call.
    pub seconds: f64,
}

/// The episode sampler of a run and its checkpointed state.
enum Sampler {
    /// The run's demonstrations (draw order).
    Single(Vec<u64>),
    /// S(Φ, κ).
    Multi(MultiTaskSampler),
}

/// The last iteration a training call trains to: `train.iterations`, or `until` where given,
/// which must be one of the config's checkpoints (`train.interval`'s multiples and the last
/// iteration), so that a run trained in chunks writes the checkpoints of a run trained in one
/// call (and, on CPU, the same bits: a chunk resumes as any interrupted run does).
pub fn stop_at(cfg: &ExperimentConfig, until: Option<u64>) -> Result<u64> {
    let Some(until) = until else { return Ok(cfg.train.iterations) };
    let schedule = checkpoint::schedule(cfg.train.iterations, cfg.train.interval);
    if schedule.binary_search(&until).is_err() {
        bail!(
            "--until {until} is not a checkpoint of the config's schedule (every \
             train.interval = {} iterations up to train.iterations = {})",
            cfg.train.interval,
            cfg.train.iterations
        );
    }
    Ok(until)
}

/// Runs (or resumes) the training of `cfg` up to [`stop_at`]`(cfg, until)`.
pub fn train(cfg: &ExperimentConfig, until: Option<u64>, quiet: bool) -> Result<Report> {
    let run_dir = cfg.run_dir();
    let total = stop_at(cfg, until)?;
    // Everything that can be checked is checked before the first write: the datasets, and for
    // a new run every demonstration it will train on, so bad input leaves nothing behind.
    let tasks = cfg.tasks();
    let mut datasets = Vec::with_capacity(tasks.len());
    for task in &tasks {
        let data_dir = cfg.dataset_dir(task, Split::Train);
        let dataset = Dataset::open(&data_dir)?;
        if dataset.seeds.len() < cfg.data.train_episodes {
            bail!(
                "{} holds {} episodes, the config needs data.train_episodes = {}; run `tptf demos \
                 --task {task} --split train --n {}` first",
                data_dir.display(),
                dataset.seeds.len(),
                cfg.data.train_episodes,
                cfg.data.train_episodes
            );
        }
        datasets.push(dataset);
    }
    let mut agent = Agent::new(cfg.build_model()?, AGENT)
        .with_optimizer(cfg.train.learning_rate)
        .with_precision(cfg.check_precision()?);
    let fresh = checkpoint::complete(&run_dir)?.is_empty();
    let mut cache: HashMap<(usize, u64), Episode> = HashMap::new();
    let mut fresh_start = None;
    if fresh {
        fresh_start = Some(first_state(cfg, &datasets, &mut cache)?);
    }
    std::fs::create_dir_all(checkpoint::checkpoint_dir(&run_dir))
        .with_context(|| format!("creating {}", run_dir.display()))?;
    let _lock = DirLock::acquire(&run_dir, &crate::provenance::command_line(), Contention::Fail)?;
    for dir in [run_dir.clone(), checkpoint::checkpoint_dir(&run_dir)] {
        tptf_episode::atomic::remove_stale_temps(&dir)?;
    }
    claim_run_dir(cfg, &run_dir)?;
    let done = checkpoint::complete(&run_dir)?;
    if let Some(&last) = done.last().filter(|&&it| it >= total) {
        // Finished: nothing to train, and the loss log stays as it is (no line for a call
        // that trained nothing). Its last checkpoint is still read, so a damaged one is
        // refused here rather than by the evaluation that loads it next.
        let paths = CheckpointPaths::new(&run_dir, last);
        if agent.load_checkpoint(&paths)?.files.is_empty() {
            crate::checkpoints::warn_unrecorded(&paths.state);
        }
        return Ok(Report { run_dir, resumed_from: last, iterations: 0, seconds: 0.0 });
    }
    let (start, mut rng, mut sampler) = match (done.last(), fresh_start) {
        (Some(&it), _) => {
            let paths = CheckpointPaths::new(&run_dir, it);
            let state = agent.load_checkpoint(&paths)?;
            if state.files.is_empty() {
                crate::checkpoints::warn_unrecorded(&paths.state);
            }
            let sampler = match (state.multi_task, &cfg.multi_task) {
                (None, None) => Sampler::Single(state.demos),
                (Some(s), Some(_)) if s.demos.len() == tasks.len() => Sampler::Multi(s),
                _ => bail!(
                    "{}: its sampler state does not match the config's tasks",
                    paths.state.display()
                ),
            };
            let subsets = match &sampler {
                Sampler::Single(d) => vec![d.clone()],
                Sampler::Multi(s) => s.demos.clone(),
            };
            preload(&datasets, &subsets, &mut cache)?;
            (it, state.rng, sampler)
        }
        (None, Some(start)) => start,
        (None, None) => {
            bail!("{}: its checkpoints disappeared while it was opened", run_dir.display())
        }
    };
    let header = if cfg.multi_task.is_some() { MULTI_TASK_LOSS_HEADER } else { LOSS_HEADER };
    let device = cfg.device.resolve()?;
    let mut log =
        open_loss_log(&run_dir.join("loss.csv"), header, start, device, agent.precision())?;
    let schedule = checkpoint::schedule(cfg.train.iterations, cfg.train.interval);
    let bar = if quiet { ProgressBar::hidden() } else { ProgressBar::new(total) };
    bar.set_style(
        ProgressStyle::with_template(
            "train [{elapsed_precise}] {bar:30} {pos}/{len} it ({per_sec}, ETA {eta}) {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_position(start);
    bar.reset_eta();
    let began = Instant::now();
    let (mut pick_sum, mut place_sum, mut since) = (0.0, 0.0, 0u64);
    // The steal over each checkpoint interval, from its first iteration (steal_comment).
    let (mut steal, mut steal_first) = (StealMeter::start(), start + 1);
    for it in start + 1..=total {
        let t = Instant::now();
        let (batch_tasks, samples) =
            draw_batch(cfg, &agent, &datasets, &mut sampler, &mut rng, &mut cache)?;
        let task = batch_tasks[0].task;
        let one_task = batch_tasks.iter().all(|d| d.task == task);
        let losses = agent.train_batch(&samples).map_err(|e| {
            // A non-finite loss names the demonstration it came from; the run keeps its last
            // checkpoint (none is written for this iteration).
            let sample = match &e {
                tptf_core::CoreError::NonFinite { sample, .. } => batch_tasks.get(*sample),
                _ => None,
            };
            let what = match sample {
                Some(d) => format!(
                    "iteration {it}, task {}, episode {}, step {}",
                    tasks[d.task],
                    datasets[d.task].path(d.seed).display(),
                    d.step
                ),
                None => format!("iteration {it}"),
            };
            RunError::Context { what, cause: Box::new(e.into()) }
        })?;
        let seconds = t.elapsed().as_secs_f64();
        match &sampler {
            Sampler::Single(_) => {
                writeln!(log, "{it},{},{},{seconds:.4}", losses.pick, losses.place)
            }
            Sampler::Multi(_) => {
                // A batch drawn across a block boundary of S(Φ, κ) holds several tasks.
                let name = if one_task { tasks[task].as_str() } else { "mixed" };
                writeln!(log, "{it},{name},{},{},{seconds:.4}", losses.pick, losses.place)
            }
        }
        .and_then(|()| log.flush())
        .with_context(|| format!("appending to {}", run_dir.join("loss.csv").display()))?;
        pick_sum += losses.pick;
        place_sum += losses.place;
        since += 1;
        bar.set_position(it);
        let on =
            if tasks.len() > 1 && one_task { format!("{} ", tasks[task]) } else { String::new() };
        bar.set_message(format!("{on}pick {:.3} place {:.3}", losses.pick, losses.place));
        if schedule.binary_search(&it).is_ok() {
            let (demos, multi_task) = match &sampler {
                Sampler::Single(demos) => (demos.clone(), None),
                Sampler::Multi(s) => (Vec::new(), Some(s.clone())),
            };
            let state = CheckpointState {
                iteration: it,
                rng: rng.clone(),
                demos,
                multi_task,
                mean_pick_loss: pick_sum / since as f64,
                mean_place_loss: place_sum / since as f64,
                files: Default::default(), // the digests, filled in by the save
            };
            agent.save_checkpoint(&CheckpointPaths::new(&run_dir, it), &state)?;
            (pick_sum, place_sum, since) = (0.0, 0.0, 0);
            if let Some(f) = steal.lap() {
                writeln!(log, "{}", steal_comment(steal_first, it, f))
                    .and_then(|()| log.flush())
                    .with_context(|| {
                        format!("appending to {}", run_dir.join("loss.csv").display())
                    })?;
            }
            steal_first = it + 1;
        }
    }
    bar.finish_and_clear();
    Ok(Report {
        run_dir,
        resumed_from: start,
        iterations: total - start,
        seconds: began.elapsed().as_secs_f64(),
    })
}

/// A fresh run's generator and sampler (iteration 0): per task, the demonstration subset
/// drawn with the run's seed; every demonstration it will train on is read into `cache`.
fn first_state(
    cfg: &ExperimentConfig,
    datasets: &[Dataset],
    cache: &mut HashMap<(usize, u64), Episode>,
) -> Result<(u64, Rng, Sampler)> {
    let mut rng = Rng::seed_from_u64(cfg.train.seed);
    let mut subsets = Vec::with_capacity(datasets.len());
    for dataset in datasets {
        let pool_seeds = &dataset.seeds[..cfg.data.train_episodes];
        subsets.push(demo_subset(pool_seeds, cfg.train.n_demos, &mut rng)?);
    }
    preload(datasets, &subsets, cache)?;
    let sampler = match &cfg.multi_task {
        None => Sampler::Single(subsets.remove(0)),
        Some(m) => Sampler::Multi(MultiTaskSampler::new(subsets, m.kappa)?),
    };
    Ok((0, rng, sampler))
}

/// What one sample of a batch was drawn from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Drawn {
    /// Index of the task (in the config's task order).
    pub task: usize,
    /// Seed of the demonstration.
    pub seed: u64,
    /// Step of the demonstration.
    pub step: usize,
}

/// One iteration's batch: `train.batch_size` draws, each episode then its sample (step and
/// augmentation), in the order a batch of one has always drawn them.
fn draw_batch(
    cfg: &ExperimentConfig,
    agent: &Agent,
    datasets: &[Dataset],
    sampler: &mut Sampler,
    rng: &mut Rng,
    cache: &mut HashMap<(usize, u64), Episode>,
) -> Result<(Vec<Drawn>, Vec<tptf_core::augment::Sample>)> {
    let mut samples = Vec::with_capacity(cfg.train.batch_size);
    let mut drawn = Vec::with_capacity(cfg.train.batch_size);
    for _ in 0..cfg.train.batch_size {
        let (task, seed) = match sampler {
            Sampler::Single(demos) => (0, single_task_draw(demos, rng)),
            Sampler::Multi(s) => {
                let draw = s.next(rng);
                (draw.task, draw.seed)
            }
        };
        let episode = match cache.entry((task, seed)) {
            std::collections::hash_map::Entry::Occupied(e) => e.into_mut(),
            std::collections::hash_map::Entry::Vacant(e) => e.insert(datasets[task].load(seed)?),
        };
        let (step, sample) = agent.get_sample_indexed(episode, cfg.train.augment, rng)?;
        samples.push(sample);
        drawn.push(Drawn { task, seed, step });
    }
    Ok((drawn, samples))
}

/// The draws of the first `iterations` iterations of a fresh run of `cfg`, exactly as
/// [`train`] makes them (the same generator, sampler and augmentation calls), without
/// training: which task, demonstration and step every sample came from. For checking the
/// sampler on a real run's demonstrations (`tptf diagnose steps`).
pub fn replay_draws(cfg: &ExperimentConfig, iterations: u64) -> Result<Vec<Drawn>> {
    let mut datasets = Vec::new();
    for task in &cfg.tasks() {
        let dataset = Dataset::open(&cfg.dataset_dir(task, Split::Train))?;
        if dataset.seeds.len() < cfg.data.train_episodes {
            bail!(
                "{} holds {} episodes, the config needs data.train_episodes = {}",
                dataset.dir.display(),
                dataset.seeds.len(),
                cfg.data.train_episodes
            );
        }
        datasets.push(dataset);
    }
    let agent = Agent::new(cfg.build_model()?, AGENT);
    let mut cache = HashMap::new();
    let (_, mut rng, mut sampler) = first_state(cfg, &datasets, &mut cache)?;
    let mut all = Vec::new();
    for _ in 0..iterations {
        all.extend(draw_batch(cfg, &agent, &datasets, &mut sampler, &mut rng, &mut cache)?.0);
    }
    Ok(all)
}

/// Reads every demonstration of `subsets` (per task) into `cache`: a bad episode file fails
/// the run before it writes anything, not in the middle of training.
fn preload(
    datasets: &[Dataset],
    subsets: &[Vec<u64>],
    cache: &mut HashMap<(usize, u64), Episode>,
) -> Result<()> {
    for (task, (dataset, seeds)) in datasets.iter().zip(subsets).enumerate() {
        for &seed in seeds {
            if let std::collections::hash_map::Entry::Vacant(e) = cache.entry((task, seed)) {
                e.insert(dataset.load(seed)?);
            }
        }
    }
    Ok(())
}
