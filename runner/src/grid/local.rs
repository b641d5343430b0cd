//! The local executor of a grid (`tptf grid run --executor local`): each unfinished run as a
//! `tptf run` child process, a few at a time, each recorded in the grid's state files.

use super::runs::{write_state, ExecState, Grid, Queue};
use crate::error::{bail, Context, Result};
use crate::experiment::ExperimentConfig;
use crate::export::export;

/// Exports every run of `g` that has a `run.json` into its results directory; returns how
/// many.
pub fn collect(g: &Grid) -> Result<usize> {
    let mut exported = 0;
    for (_, cfg) in &g.runs {
        if cfg.run_dir().join("run.json").exists() {
            export(&cfg.run_dir(), &g.results_of(cfg))?;
            exported += 1;
        }
    }
    Ok(exported)
}

/// What [`run_local`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Ran {
    /// Runs trained by this call.
    pub trained: usize,
    /// Runs done before it.
    pub done_before: usize,
    /// Runs another executor is running.
    pub elsewhere: usize,
}

/// The local executor: each unfinished run as a `tptf run` child process, `jobs` at a time,
/// each with `cores / jobs` torch threads; a failed run is recorded and the others go on.
/// `tptf` gives the command that starts the `tptf` binary (the caller's own executable, for
/// the command line), to which the run's arguments are added.
pub fn run_local(
    g: &Grid,
    jobs: usize,
    tptf: impl Fn() -> std::io::Result<std::process::Command>,
) -> Result<Ran> {
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    let threads = (cores / jobs.max(1)).max(1);
    let Queue { todo, done: done_before, running: elsewhere } = g.queue()?;
    let bar = indicatif::ProgressBar::new(todo.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "grid [{elapsed_precise}] {bar:30} {pos}/{len} runs (ETA {eta}) {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    // Every run queued here has trained once the loop ends without a failure.
    let trained = todo.len();
    let mut failed = Vec::new();
    let mut running: Vec<(&ExperimentConfig, std::process::Child)> = Vec::new();
    let mut queue = todo.into_iter();
    loop {
        while running.len() < jobs.max(1) {
            let Some(cfg) = queue.next() else { break };
            let log = g.log_path(cfg);
            if let Some(dir) = log.parent() {
                std::fs::create_dir_all(dir)
                    .with_context(|| format!("creating {}", dir.display()))?;
            }
            let out = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&log)
                .with_context(|| format!("opening {}", log.display()))?;
            let child = tptf()
                .context("locating the tptf executable")?
                .args(["run", "--quiet", "--config"])
                .arg(g.config_path(cfg))
                .arg("--results")
                .arg(g.results_of(cfg))
                .env("OMP_NUM_THREADS", threads.to_string())
                .stdout(out.try_clone()?)
                .stderr(out)
                .spawn()
                .with_context(|| format!("starting {}", cfg.name))?;
            write_state(&g.state_path(cfg), &ExecState::Running { pid: child.id() })?;
            bar.set_message(cfg.name.clone());
            running.push((cfg, child));
        }
        if running.is_empty() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(200));
        let mut k = 0;
        while k < running.len() {
            if let Some(exit) = running[k].1.try_wait()? {
                let (cfg, _) = running.remove(k);
                let state = if exit.success() {
                    ExecState::Finished
                } else {
                    failed.push(format!("{} (log: {})", cfg.name, g.log_path(cfg).display()));
                    ExecState::Failed { code: exit.code().unwrap_or(-1) }
                };
                write_state(&g.state_path(cfg), &state)?;
                bar.inc(1);
            } else {
                k += 1;
            }
        }
    }
    bar.finish_and_clear();
    if !failed.is_empty() {
        bail!("{} runs failed: {}", failed.len(), failed.join("; "));
    }
    Ok(Ran { trained, done_before, elsewhere })
}
