//! A grid's runs on disk: where each run's config, log, executor state and exported outputs
//! live, and what state each run is in (done, stale, running, failed, partial, missing). Every
//! executor (`tptf grid run --executor local|slurm`) records its runs here.

use super::{RunKey, ScaleSpec, ScaledTable};
use crate::error::{bail, Context, Result};
use crate::experiment::ExperimentConfig;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::process::Command;
use tptf_core::checkpoint;
use tptf_episode::write_atomic;

/// A grid resolved: its tables at the scale, its runs and their configs.
pub struct Grid {
    /// The scale file.
    pub scale: ScaleSpec,
    /// The tables at this scale.
    pub tables: Vec<ScaledTable>,
    /// Every run with its experiment config.
    pub runs: Vec<(RunKey, ExperimentConfig)>,
    /// Run directories.
    pub runs_dir: PathBuf,
    /// Results directory.
    pub results_dir: PathBuf,
}

/// What an executor does with a grid's runs: the runs it trains, and how many it skips.
pub struct Queue<'a> {
    /// The runs still to train (missing, partial, failed or stale), in grid order.
    pub todo: Vec<&'a ExperimentConfig>,
    /// Runs skipped because their results are exported and current.
    pub done: usize,
    /// Runs skipped because another executor process or SLURM job holds them.
    pub running: usize,
}

impl Grid {
    /// Reads `configs/grid/<scale>.yaml` and the `tables` (`all` or ids) of
    /// `configs/tables/`, and builds every run's config with its run directory under
    /// `runs_dir`, its data under `data` and its exported outputs under `results_dir`.
    pub fn load(
        configs: &Path,
        scale: &str,
        tables: &str,
        runs_dir: PathBuf,
        data: &Path,
        results_dir: PathBuf,
    ) -> Result<Self> {
        let scale = ScaleSpec::from_yaml_file(&configs.join("grid").join(format!("{scale}.yaml")))?;
        let specs = super::load_tables(&configs.join("tables"), tables)?;
        let tables: Vec<ScaledTable> =
            specs.into_iter().map(|t| ScaledTable::new(t, &scale)).collect();
        let multi = super::multi_task_tasks(&tables, &scale);
        let mut runs = Vec::new();
        for key in super::plan(&tables, &scale) {
            let cfg = super::experiment(&key, &scale, &multi, configs, &runs_dir, data)?;
            runs.push((key, cfg));
        }
        Ok(Self { scale, tables, runs, runs_dir, results_dir })
    }

    /// Keeps only the runs named by one of `only`'s comma-separated patterns (`*` any
    /// characters, `?` one), for `tptf grid run|plan --only`: a machine lent for a few hours
    /// runs, and costs, just the runs that fit in them. Every pattern must name some run of the
    /// grid; one that names none is an error naming it, so a typo never silently runs nothing.
    pub fn retain_runs(&mut self, only: &str) -> Result<()> {
        let patterns: Vec<&str> =
            only.split(',').map(str::trim).filter(|p| !p.is_empty()).collect();
        if patterns.is_empty() {
            bail!("--only {only:?}: no run name pattern (e.g. --only 'cpu-sptptf-multi-*')");
        }
        for p in &patterns {
            if !self.runs.iter().any(|(_, cfg)| name_matches(p, &cfg.name)) {
                bail!("--only {p}: no run of this grid is named so (`tptf grid plan` lists them)");
            }
        }
        self.runs.retain(|(_, cfg)| patterns.iter().any(|p| name_matches(p, &cfg.name)));
        Ok(())
    }

    /// Where a run's exported outputs go.
    pub fn results_of(&self, cfg: &ExperimentConfig) -> PathBuf {
        self.results_dir.join(&cfg.name)
    }

    /// Where a run's resolved config is written.
    pub fn config_path(&self, cfg: &ExperimentConfig) -> PathBuf {
        self.runs_dir.join("configs").join(format!("{}.yaml", cfg.name))
    }

    /// Where the executor records a run's state.
    pub fn state_path(&self, cfg: &ExperimentConfig) -> PathBuf {
        self.runs_dir.join("state").join(format!("{}.json", cfg.name))
    }

    /// A run's log.
    pub fn log_path(&self, cfg: &ExperimentConfig) -> PathBuf {
        self.runs_dir.join("logs").join(format!("{}.log", cfg.name))
    }

    /// Writes every run's resolved config (unchanged files are left alone).
    pub fn write_configs(&self) -> Result<()> {
        for (_, cfg) in &self.runs {
            let path = self.config_path(cfg);
            let text = serde_yaml::to_string(cfg)?;
            if std::fs::read_to_string(&path).ok().as_deref() != Some(text.as_str()) {
                write_atomic(&path, text.as_bytes())?;
            }
        }
        Ok(())
    }

    /// The state of one run.
    pub fn status(&self, cfg: &ExperimentConfig) -> Result<RunStatus> {
        let results = self.results_of(cfg);
        if results.join("run.json").exists() && results_complete(cfg, &results)? {
            let exported = ExperimentConfig::from_yaml_file(&results.join("config.yaml"))?;
            if exported.training_differences(cfg).is_empty() && exported.eval == cfg.eval {
                return Ok(RunStatus::Done);
            }
            return Ok(RunStatus::Stale);
        }
        if let Some(state) = read_state(&self.state_path(cfg))? {
            match state {
                ExecState::Running { pid } if pid_alive(pid) => return Ok(RunStatus::Running),
                ExecState::Slurm { job } if in_queue(&job) => return Ok(RunStatus::Running),
                ExecState::Failed { code } => return Ok(RunStatus::Failed(code)),
                _ => {}
            }
        }
        let done = checkpoint::complete(&cfg.run_dir())?;
        Ok(match done.last() {
            Some(&it) => RunStatus::Partial(it),
            None => RunStatus::Missing,
        })
    }

    /// Sorts every run by its `status` into the runs to train and the counts skipped, printing
    /// one line per skipped run and per stale run (which trains again). Both executors start
    /// here, so they skip and retrain the same runs.
    pub fn queue(&self) -> Result<Queue<'_>> {
        let mut q = Queue { todo: Vec::new(), done: 0, running: 0 };
        for (_, cfg) in &self.runs {
            match self.status(cfg)? {
                RunStatus::Done => {
                    q.done += 1;
                    println!("{}: done, skipped", cfg.name);
                }
                RunStatus::Running => {
                    q.running += 1;
                    println!("{}: running elsewhere, skipped", cfg.name);
                }
                RunStatus::Stale => {
                    println!(
                        "{}: the results in {} come from another config; training it again",
                        cfg.name,
                        self.results_of(cfg).display()
                    );
                    q.todo.push(cfg);
                }
                RunStatus::Failed(_) | RunStatus::Partial(_) | RunStatus::Missing => {
                    q.todo.push(cfg)
                }
            }
        }
        Ok(q)
    }
}

/// Whether `name` matches the glob `pattern` in full: `*` any run of characters, `?` one.
fn name_matches(pattern: &str, name: &str) -> bool {
    let (p, n): (Vec<char>, Vec<char>) = (pattern.chars().collect(), name.chars().collect());
    // Greedy scan; on a mismatch, let the last `*` swallow one more character of the name.
    let (mut i, mut j) = (0, 0);
    let mut star: Option<(usize, usize)> = None;
    while j < n.len() {
        if i < p.len() && (p[i] == '?' || p[i] == n[j]) {
            i += 1;
            j += 1;
        } else if i < p.len() && p[i] == '*' {
            star = Some((i, j));
            i += 1;
        } else if let Some((si, sj)) = star {
            star = Some((si, sj + 1));
            i = si + 1;
            j = sj + 1;
        } else {
            return false;
        }
    }
    p[i..].iter().all(|c| *c == '*')
}

/// Whether an exported run has scores for every checkpoint its schedule makes.
fn results_complete(cfg: &ExperimentConfig, results: &Path) -> Result<bool> {
    let schedule = checkpoint::schedule(cfg.train.iterations, cfg.train.interval);
    let text = std::fs::read_to_string(results.join("run.json"))
        .with_context(|| format!("reading {}", results.join("run.json").display()))?;
    let report: serde_json::Value = serde_json::from_str(&text)
        .with_context(|| format!("parsing {}", results.join("run.json").display()))?;
    let summary = &report["summary"];
    let per_task: Vec<&serde_json::Value> = match summary["tasks"].as_array() {
        Some(tasks) => tasks.iter().collect(),
        None => vec![summary],
    };
    Ok(per_task.len() == cfg.tasks().len()
        && per_task.iter().all(|s| {
            let its: Vec<u64> = s["checkpoints"]
                .as_array()
                .map(|c| c.iter().filter_map(|p| p[0].as_u64()).collect())
                .unwrap_or_default();
            its == schedule
        }))
}

/// A run's state, as `status` reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunStatus {
    /// Results exported for every checkpoint.
    Done,
    /// Results exported for every checkpoint, but by a run of another config (the grid's
    /// config changed since): the run trains again.
    Stale,
    /// An executor process is working on it.
    Running,
    /// The last attempt exited with this status.
    Failed(i32),
    /// Checkpoints up to this iteration exist; it resumes from there.
    Partial(u64),
    /// Nothing yet.
    Missing,
}

impl std::fmt::Display for RunStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunStatus::Done => write!(f, "done"),
            RunStatus::Stale => write!(f, "stale (results of another config)"),
            RunStatus::Running => write!(f, "running"),
            RunStatus::Failed(code) => write!(f, "failed (exit {code})"),
            RunStatus::Partial(it) => write!(f, "partial (checkpoint {it})"),
            RunStatus::Missing => write!(f, "missing"),
        }
    }
}

/// The executor's record of a run (`state/<run>.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "state", rename_all = "kebab-case")]
pub enum ExecState {
    /// A process is running it.
    Running {
        /// Its PID.
        pid: u32,
    },
    /// Submitted to SLURM as this array task (`JOB_INDEX`).
    Slurm {
        /// The array task's id.
        job: String,
    },
    /// The last attempt succeeded.
    Finished,
    /// The last attempt failed.
    Failed {
        /// Its exit status (-1: killed by a signal).
        code: i32,
    },
}

fn read_state(path: &Path) -> Result<Option<ExecState>> {
    if !path.exists() {
        return Ok(None);
    }
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    Ok(Some(serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?))
}

/// Records a run's state, atomically.
pub fn write_state(path: &Path, state: &ExecState) -> Result<()> {
    Ok(write_atomic(path, (serde_json::to_string(state)? + "\n").as_bytes())?)
}

/// Whether `pid` is a live process (a zombie counts as gone).
fn pid_alive(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .ok()
        .and_then(|s| s.rsplit_once(')').map(|(_, rest)| rest.trim_start().starts_with('Z')))
        .is_some_and(|zombie| !zombie)
}

/// Whether a job (or array task, `JOB_INDEX`) is still pending or running.
pub fn in_queue(job: &str) -> bool {
    Command::new("squeue")
        .args(["-h", "-o", "%T", "-j", job])
        .output()
        .is_ok_and(|o| o.status.success() && !String::from_utf8_lossy(&o.stdout).trim().is_empty())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Exports a complete single-checkpoint-schedule run of `cfg` into `dir`: its config and a
    /// `run.json` whose summary lists every checkpoint the schedule makes.
    fn export(cfg: &ExperimentConfig, dir: &Path) {
        let checkpoints: Vec<serde_json::Value> =
            checkpoint::schedule(cfg.train.iterations, cfg.train.interval)
                .into_iter()
                .map(|it| serde_json::json!([it, {"episodes": 1, "mean_percent": 0.0}]))
                .collect();
        let report = serde_json::json!({"summary": {"checkpoints": checkpoints}});
        write_atomic(&dir.join("run.json"), report.to_string().as_bytes()).unwrap();
        write_atomic(&dir.join("config.yaml"), serde_yaml::to_string(cfg).unwrap().as_bytes())
            .unwrap();
    }

    #[test]
    fn results_of_another_config_are_stale_and_a_moved_run_is_still_done() {
        let root = std::env::temp_dir().join(format!("tptf-grid-stale-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let configs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs");
        let g = Grid::load(
            &configs,
            "smoke",
            "4.1",
            root.join("runs"),
            &root.join("data"),
            root.join("results"),
        )
        .unwrap();
        let cfg = &g.runs[0].1;
        let dir = g.results_of(cfg);
        assert_eq!(g.status(cfg).unwrap(), RunStatus::Missing);

        // Trained elsewhere: another run directory, another data root, another name.
        let mut moved = cfg.clone();
        moved.name = format!("{}-old", cfg.name);
        moved.runs_dir = PathBuf::from("elsewhere");
        moved.data.root = PathBuf::from("other-data");
        export(&moved, &dir);
        assert_eq!(g.status(cfg).unwrap(), RunStatus::Done);

        // The grid's model changed since: the exported scores are of another model.
        let mut other = cfg.clone();
        other.train.seed += 1;
        export(&other, &dir);
        assert_eq!(g.status(cfg).unwrap(), RunStatus::Stale);
        assert_eq!(
            other.training_differences(cfg),
            [format!("train.seed: {} -> {}", other.train.seed, cfg.train.seed)]
        );

        // Aggregated over other checkpoints than the grid asks: not its scores either.
        let mut other_eval = cfg.clone();
        other_eval.eval.last = cfg.eval.last % 2 + 1;
        export(&other_eval, &dir);
        assert_eq!(g.status(cfg).unwrap(), RunStatus::Stale);
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn the_queue_skips_done_and_running_runs_and_trains_stale_and_missing_ones() {
        let root = std::env::temp_dir().join(format!("tptf-grid-queue-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let configs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs");
        let g =
            Grid::load(&configs, "smoke", "4.1", root.join("runs"), &root, root.join("results"))
                .unwrap();
        assert!(g.runs.len() >= 4, "the smoke table 4.1 has {} runs", g.runs.len());
        let cfg = |i: usize| &g.runs[i].1;
        export(cfg(0), &g.results_of(cfg(0)));
        let running = ExecState::Running { pid: std::process::id() };
        write_state(&g.state_path(cfg(1)), &running).unwrap();
        let mut other = cfg(2).clone();
        other.train.seed += 1;
        export(&other, &g.results_of(cfg(2)));

        let q = g.queue().unwrap();
        assert_eq!((q.done, q.running), (1, 1));
        let todo: Vec<&str> = q.todo.iter().map(|c| c.name.as_str()).collect();
        let expected: Vec<&str> = g.runs[2..].iter().map(|(_, c)| c.name.as_str()).collect();
        assert_eq!(todo, expected, "the stale run and every missing one, in grid order");
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn a_run_name_pattern_matches_the_whole_name_with_star_and_question_mark() {
        assert!(name_matches("cpu-sptptf-multi-*", "cpu-sptptf-multi-k100-10"));
        assert!(name_matches("*-k1-10", "cpu-tptf-multi-k1-10"));
        assert!(!name_matches("*-k1-10", "cpu-tptf-multi-k100-10"));
        assert!(name_matches("cpu-*-towers-of-hanoi-1?", "cpu-tptf-xs-towers-of-hanoi-10"));
        assert!(name_matches("a*b*c", "aXbYbZc"));
        assert!(!name_matches("cpu-tptf", "cpu-tptf-xs"), "a pattern names the whole run");
        assert!(!name_matches("?", ""));
        assert!(name_matches("**", ""));
    }

    #[test]
    fn only_keeps_the_runs_its_patterns_name_and_refuses_a_pattern_naming_none() {
        let configs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs");
        let load = || {
            let root = std::env::temp_dir().join("tptf-grid-only-unused");
            Grid::load(&configs, "smoke", "4.1,4.2", root.join("r"), &root, root.join("s")).unwrap()
        };
        let all: Vec<String> = load().runs.iter().map(|(_, c)| c.name.clone()).collect();
        let mut g = load();
        g.retain_runs("*-multi-*").unwrap();
        let kept: Vec<String> = g.runs.iter().map(|(_, c)| c.name.clone()).collect();
        let multi: Vec<String> = all.iter().filter(|n| n.contains("-multi-")).cloned().collect();
        assert!(!multi.is_empty() && multi.len() < all.len(), "{all:?}");
        assert_eq!(kept, multi, "the grid's order kept");

        let mut g = load();
        let err = g.retain_runs("*-multi-*, no-such-run").unwrap_err().to_string();
        assert!(err.contains("--only no-such-run: no run of this grid"), "{err}");
        assert_eq!(g.runs.len(), all.len(), "nothing dropped on an error");
        assert!(load().retain_runs(" , ").is_err());
    }
}
