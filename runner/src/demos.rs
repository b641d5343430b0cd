//! Oracle demonstrations on a pool of simulator workers (docs/benchmark.md §10.1).
//!
//! Seeds are tried in the split's order (train 0, 2, 4, …; test 1, 3, 5, …); an episode is
//! kept only when the oracle succeeds (total reward > 0.99), and a failed attempt consumes its
//! seed. Every finished attempt is recorded at once (episode file and `attempts.json`, both
//! written atomically), so an interrupted run resumes where it stopped. With several workers,
//! attempts finish out of order; the kept set is always the first `n` successful seeds, so the
//! dataset does not depend on the number of workers.

use crate::error::{bail, Context, Result};
use crate::experiment::ExperimentConfig;
use indicatif::{ProgressBar, ProgressStyle};
use ravens_bridge::heightmap::Fusion;
use ravens_bridge::rollout::{record_oracle_episode, EpisodeJob};
use ravens_bridge::{Flow, Pool};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;
use tptf_episode::dataset::{dataset_dir, episode_file_name};
use tptf_episode::lock::{Contention, DirLock};
use tptf_episode::tasks::{is_task, TASKS};
use tptf_episode::write_atomic;
use tptf_episode::{Dataset, Split};

/// One dataset to fill: `n` successful episodes of `task`'s `split`.
#[derive(Debug, Clone)]
pub struct Job {
    /// Ravens task.
    pub task: String,
    /// Seed split.
    pub split: Split,
    /// Successful episodes wanted.
    pub n: usize,
    /// Simulator worker processes.
    pub workers: usize,
    /// Dataset root.
    pub root: PathBuf,
    /// Also store the raw camera images.
    pub raw_images: bool,
    /// Hide the progress bar.
    pub quiet: bool,
}

/// The datasets an experiment needs: for each of its tasks, the train split and then the test
/// split, with the config's counts.
pub fn for_config(cfg: &ExperimentConfig, quiet: bool) -> Vec<Job> {
    let job = |task: &String, split, n| Job {
        task: task.clone(),
        split,
        n,
        workers: cfg.workers,
        root: cfg.data.root.clone(),
        raw_images: cfg.data.raw_images,
        quiet,
    };
    cfg.tasks()
        .iter()
        .flat_map(|t| {
            [
                job(t, Split::Train, cfg.data.train_episodes),
                job(t, Split::Test, cfg.data.test_episodes),
            ]
        })
        .collect()
}

/// One attempted seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Attempt {
    /// Total reward of the oracle.
    pub total_reward: f64,
    /// Actions taken.
    pub steps: usize,
    /// Kept in the dataset (total reward > 0.99).
    pub success: bool,
    /// Wall time of the episode in seconds (simulation, fusion and writing).
    pub seconds: f64,
}

/// `attempts.json`: every seed tried so far.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Task.
    pub task: String,
    /// Split.
    pub split: Split,
    /// Attempts by seed.
    pub attempts: BTreeMap<u64, Attempt>,
}

/// What filling one dataset did.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Dataset directory.
    pub dir: PathBuf,
    /// Episodes kept now.
    pub kept: usize,
    /// Episodes attempted by this call.
    pub attempted: usize,
    /// Wall time of this call.
    pub seconds: f64,
    /// Attempted episodes per minute in this call.
    pub episodes_per_minute: f64,
}

fn manifest_path(dir: &Path) -> PathBuf {
    dir.join("attempts.json")
}

fn load_manifest(dir: &Path, task: &str, split: Split) -> Result<Manifest> {
    let path = manifest_path(dir);
    if !path.exists() {
        return Ok(Manifest { task: task.into(), split, attempts: BTreeMap::new() });
    }
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let m: Manifest =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
    if m.task != task || m.split != split {
        bail!("{} belongs to {}-{}, not {task}-{split}", path.display(), m.task, m.split);
    }
    Ok(m)
}

/// Generates demonstrations until `args.n` successful episodes exist.
pub fn run(args: &Job) -> Result<Report> {
    if !is_task(&args.task) {
        bail!("unknown task {:?}; valid: {}", args.task, TASKS.join(", "));
    }
    let dir = dataset_dir(&args.root, &args.task, args.split);
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    // Several runs may fill one dataset at once (grid array tasks): the later ones wait, then
    // find it complete.
    let _lock = DirLock::acquire(&dir, &crate::provenance::command_line(), Contention::Wait)?;
    tptf_episode::atomic::remove_stale_temps(&dir)?;
    let mut manifest = load_manifest(&dir, &args.task, args.split)?;
    let dataset = Dataset::open(&dir)?;
    let on_disk = dataset.seeds.clone();
    let recorded = manifest.attempts.len();
    for seed in &on_disk {
        if !manifest.attempts.contains_key(seed) {
            // Written before its attempt was recorded (a kill between the two writes): the
            // record is rebuilt from the episode itself (its wall time is lost).
            let episode = dataset.load(*seed)?;
            let attempt = Attempt {
                total_reward: episode.total_reward(),
                steps: episode.n_actions(),
                success: true,
                seconds: 0.0,
            };
            manifest.attempts.insert(*seed, attempt);
        }
    }
    let mut kept: Vec<u64> = on_disk;
    if kept.len() >= args.n && manifest.attempts.len() == recorded {
        // Complete and recorded: nothing to write (several runs may read the dataset at once).
        return Ok(Report {
            dir,
            kept: kept.len(),
            attempted: 0,
            seconds: 0.0,
            episodes_per_minute: 0.0,
        });
    }
    let start = Instant::now();
    let bar = progress_bar(args, kept.len());
    let parity = match args.split {
        Split::Train => 0,
        Split::Test => 1,
    };
    let decided: Vec<u64> = manifest.attempts.keys().copied().collect();
    let jobs = (0u64..)
        .map(move |k| 2 * k + parity)
        .filter(move |s| decided.binary_search(s).is_err())
        .map(|seed| EpisodeJob { task: args.task.clone(), seed });
    let fusion = Fusion::agent();
    let pool = Pool::from_env(args.workers);
    let mut attempted = 0usize;
    let mut new_seeds: Vec<u64> = Vec::new();
    let mut failure: Option<crate::error::RunError> = None;
    if kept.len() < args.n {
        pool.run(
            jobs,
            |worker, job| {
                let t = Instant::now();
                let episode =
                    record_oracle_episode(worker, &fusion, job, args.split, args.raw_images)?;
                let success = episode.total_reward() > 0.99;
                if success {
                    episode
                        .write_npz(&dir.join(episode_file_name(job.seed)))
                        .map_err(|e| ravens_bridge::BridgeError::Job(e.to_string()))?;
                }
                let attempt = Attempt {
                    total_reward: episode.total_reward(),
                    steps: episode.n_actions(),
                    success,
                    seconds: t.elapsed().as_secs_f64(),
                };
                Ok(attempt)
            },
            |job, result| match result {
                Ok(attempt) => {
                    attempted += 1;
                    if attempt.success {
                        kept.push(job.seed);
                        new_seeds.push(job.seed);
                    }
                    bar.set_position(kept.len().min(args.n) as u64);
                    bar.set_message(format!(
                        "seed {} reward {:.3}",
                        job.seed, attempt.total_reward
                    ));
                    manifest.attempts.insert(job.seed, attempt);
                    if let Err(e) = save_manifest(&dir, &manifest) {
                        failure = Some(e);
                        return Flow::Stop;
                    }
                    if kept.len() >= args.n {
                        Flow::Stop
                    } else {
                        Flow::Continue
                    }
                }
                Err(e) => {
                    failure.get_or_insert_with(|| e.into());
                    Flow::Stop
                }
            },
        );
    }
    bar.finish_and_clear();
    if let Some(e) = failure {
        return Err(e).context(format!("generating demonstrations in {}", dir.display()));
    }
    // Keep the first n successful seeds: episodes this call finished after the n-th success
    // are dropped again (file and record), so the kept set does not depend on the number of
    // workers and a later call with a larger n redoes them. Episodes that were already on disk
    // are never removed.
    kept.sort_unstable();
    let first_n: Vec<u64> = kept.iter().copied().take(args.n).collect();
    for seed in new_seeds.iter().filter(|s| !first_n.contains(s)) {
        let path = dir.join(episode_file_name(*seed));
        std::fs::remove_file(&path).with_context(|| format!("removing {}", path.display()))?;
        manifest.attempts.remove(seed);
        kept.retain(|k| k != seed);
    }
    save_manifest(&dir, &manifest)?;
    let seconds = start.elapsed().as_secs_f64();
    Ok(Report {
        dir,
        kept: kept.len(),
        attempted,
        seconds,
        episodes_per_minute: if seconds > 0.0 { attempted as f64 * 60.0 / seconds } else { 0.0 },
    })
}

fn save_manifest(dir: &Path, manifest: &Manifest) -> Result<()> {
    let json = serde_json::to_string_pretty(manifest)? + "\n";
    Ok(write_atomic(&manifest_path(dir), json.as_bytes())?)
}

fn progress_bar(args: &Job, kept: usize) -> ProgressBar {
    let bar = if args.quiet { ProgressBar::hidden() } else { ProgressBar::new(args.n as u64) };
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix} [{elapsed_precise}] {bar:30} {pos}/{len} kept ({per_sec}, ETA {eta}) {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_prefix(format!("demos {}-{}", args.task, args.split));
    bar.set_position(kept.min(args.n) as u64);
    bar.reset_eta();
    bar
}
