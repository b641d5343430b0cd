//! The grid's SLURM executor: one `sbatch --array` per submission, one array task per
//! unfinished run (`tptf grid run --executor slurm --profile configs/slurm/<name>.yaml`).
//!
//! Each array task runs `tptf run` on its run's resolved config, so a task that is preempted,
//! requeued (`--requeue`) or resubmitted resumes from the run's last checkpoint and skips the
//! checkpoints already evaluated; its output goes to the run's own log
//! (`<runs>/logs/<run>.log`, appended), and it records `finished` or `failed` with the exit
//! status in `<runs>/state/<run>.json`. The batch script, with the job id and the runs of each
//! submission, is kept under `<runs>/slurm/`.

use crate::error::{bail, Context, Result};
use crate::grid::runs::{in_queue, write_state, ExecState, Grid, RunStatus};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::process::Command;
use tptf_episode::write_atomic;

/// Where and how the array runs (`configs/slurm/*.yaml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Profile {
    /// Partition (`--partition`; the cluster's default when absent).
    #[serde(default)]
    pub partition: Option<String>,
    /// Time limit per array task (`--time`, e.g. `1-00:00:00`).
    pub time: String,
    /// GPUs per task (`--gpus`; 0: none).
    #[serde(default)]
    pub gpus: u32,
    /// CPUs per task (`--cpus-per-task`; also the task's torch threads).
    pub cpus_per_task: u32,
    /// Memory per task (`--mem`, e.g. `16G`).
    #[serde(default)]
    pub mem: Option<String>,
    /// Account to charge (`--account`).
    #[serde(default)]
    pub account: Option<String>,
    /// At most this many array tasks at once (`--array=...%N`).
    #[serde(default)]
    pub max_parallel: Option<u32>,
    /// Further `#SBATCH` options, verbatim (e.g. `--qos=long`).
    #[serde(default)]
    pub extra: Vec<String>,
}

impl Profile {
    /// Reads and checks a profile; errors name the file and field.
    pub fn from_yaml_file(path: &Path) -> Result<Self> {
        crate::config::read_yaml(path, Self::validate)
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        if self.cpus_per_task == 0 {
            bail!("invalid field `cpus_per_task`: must be >= 1");
        }
        let ok = |c: char| c.is_ascii_digit() || c == ':' || c == '-';
        if self.time.is_empty() || !self.time.chars().all(ok) {
            bail!(
                "invalid field `time`: expected a SLURM time limit such as 1-00:00:00, got {:?}",
                self.time
            );
        }
        if self.max_parallel == Some(0) {
            bail!("invalid field `max_parallel`: must be >= 1");
        }
        for (i, e) in self.extra.iter().enumerate() {
            if !e.starts_with("--") || e.contains('\n') {
                bail!("invalid field `extra[{i}]`: expected one `--option[=value]`, got {e:?}");
            }
        }
        Ok(())
    }
}

/// Single-quotes `s` for bash.
fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

fn absolute(p: &Path) -> Result<PathBuf> {
    std::path::absolute(p).with_context(|| format!("resolving {}", p.display()))
}

/// The batch script for `runs` (names and their config, results, state and log paths).
pub fn batch_script(
    g: &Grid,
    profile: &Profile,
    runs: &[&crate::experiment::ExperimentConfig],
) -> Result<String> {
    let exe = std::env::current_exe().context("locating the tptf executable")?;
    let cwd = std::env::current_dir().context("reading the working directory")?;
    let logs = absolute(&g.runs_dir.join("logs"))?;
    let mut s = String::from("#!/bin/bash\n");
    let array = match profile.max_parallel {
        Some(n) => format!("0-{}%{n}", runs.len() - 1),
        None => format!("0-{}", runs.len() - 1),
    };
    let mut opt = |o: String| s.push_str(&format!("#SBATCH {o}\n"));
    opt(format!("--job-name=tptf-grid-{}", g.scale.scale.label()));
    opt(format!("--array={array}"));
    opt(format!("--chdir={}", cwd.display()));
    opt(format!("--output={}/slurm-%A_%a.log", logs.display()));
    opt("--open-mode=append".into());
    opt("--requeue".into());
    opt(format!("--time={}", profile.time));
    opt(format!("--cpus-per-task={}", profile.cpus_per_task));
    opt("--ntasks=1".into());
    if let Some(p) = &profile.partition {
        opt(format!("--partition={p}"));
    }
    if profile.gpus > 0 {
        opt(format!("--gpus={}", profile.gpus));
    }
    if let Some(m) = &profile.mem {
        opt(format!("--mem={m}"));
    }
    if let Some(a) = &profile.account {
        opt(format!("--account={a}"));
    }
    for e in &profile.extra {
        opt(e.clone());
    }
    s.push_str(
        "# One tptf grid run per array task; `tptf run` resumes from the run's last checkpoint,\n\
         # so a requeued or resubmitted task continues where it stopped.\nset -u\n",
    );
    let list =
        |f: &dyn Fn(&crate::experiment::ExperimentConfig) -> Result<String>| -> Result<String> {
            let items: Result<Vec<String>> = runs.iter().map(|c| f(c).map(|x| quote(&x))).collect();
            Ok(format!("({})", items?.join(" ")))
        };
    s.push_str(&format!("names={}\n", list(&|c| Ok(c.name.clone()))?));
    s.push_str(&format!(
        "configs={}\n",
        list(&|c| Ok(absolute(&g.config_path(c))?.display().to_string()))?
    ));
    s.push_str(&format!(
        "results={}\n",
        list(&|c| Ok(absolute(&g.results_of(c))?.display().to_string()))?
    ));
    s.push_str(&format!(
        "states={}\n",
        list(&|c| Ok(absolute(&g.state_path(c))?.display().to_string()))?
    ));
    s.push_str(&format!(
        "i=$SLURM_ARRAY_TASK_ID\nlog={}/\"${{names[$i]}}.log\"\n\
         echo \"== SLURM job ${{SLURM_ARRAY_JOB_ID}}_$i on $(hostname) at $(date -u +%FT%TZ) (restart ${{SLURM_RESTART_COUNT:-0}})\" >>\"$log\"\n\
         OMP_NUM_THREADS={} {} run --quiet --config \"${{configs[$i]}}\" --results \"${{results[$i]}}\" >>\"$log\" 2>&1\n\
         rc=$?\n\
         state=\"${{states[$i]}}\"\n\
         if [ $rc -eq 0 ]; then echo '{{\"state\":\"finished\"}}' >\"$state.tmp\"; \
         else echo \"{{\\\"state\\\":\\\"failed\\\",\\\"code\\\":$rc}}\" >\"$state.tmp\"; fi\n\
         mv \"$state.tmp\" \"$state\"\nexit $rc\n",
        logs.display(),
        profile.cpus_per_task,
        quote(&exe.display().to_string()),
    ));
    Ok(s)
}

/// What one submission sent (`<runs>/slurm/submissions.jsonl`, one line each).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Submission {
    /// The array job's id.
    pub job: String,
    /// The runs, by array index.
    pub runs: Vec<String>,
    /// When.
    pub utc: String,
}

/// Submits every unfinished run of `g` as one array job; with `wait`, polls the queue until
/// the array is gone and fails if any run failed.
pub fn submit(g: &Grid, profile: &Profile, wait: bool) -> Result<()> {
    let todo = g.queue()?.todo;
    if todo.is_empty() {
        println!("nothing to submit: every run is done or queued");
        return Ok(());
    }
    std::fs::create_dir_all(g.runs_dir.join("logs"))
        .with_context(|| format!("creating {}", g.runs_dir.join("logs").display()))?;
    let script_path = g.runs_dir.join("slurm").join("array.sbatch");
    write_atomic(&script_path, batch_script(g, profile, &todo)?.as_bytes())?;
    let out = Command::new("sbatch")
        .arg("--parsable")
        .arg(&script_path)
        .output()
        .context("running sbatch (is SLURM installed and SLURM_CONF set?)")?;
    if !out.status.success() {
        bail!(
            "sbatch {} failed: {}",
            script_path.display(),
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    let job = String::from_utf8_lossy(&out.stdout)
        .trim()
        .split(';')
        .next()
        .unwrap_or_default()
        .to_string();
    for (i, cfg) in todo.iter().enumerate() {
        write_state(&g.state_path(cfg), &ExecState::Slurm { job: format!("{job}_{i}") })?;
    }
    let record = Submission {
        job: job.clone(),
        runs: todo.iter().map(|c| c.name.clone()).collect(),
        utc: crate::provenance::Provenance::collect(tch::Device::Cpu).utc,
    };
    let path = g.runs_dir.join("slurm").join("submissions.jsonl");
    let mut lines = std::fs::read_to_string(&path).unwrap_or_default();
    lines.push_str(&(serde_json::to_string(&record)? + "\n"));
    write_atomic(&path, lines.as_bytes())?;
    println!("submitted {} runs as SLURM array job {job} ({})", todo.len(), script_path.display());
    if !wait {
        return Ok(());
    }
    while in_queue(&job) {
        std::thread::sleep(std::time::Duration::from_millis(250));
    }
    let mut failed = Vec::new();
    for cfg in &todo {
        let s = g.status(cfg)?;
        if s != RunStatus::Done {
            failed.push(format!("{} ({s}; log: {})", cfg.name, g.log_path(cfg).display()));
        }
    }
    if !failed.is_empty() {
        bail!("SLURM job {job}: {} runs did not finish: {}", failed.len(), failed.join("; "));
    }
    println!(
        "SLURM job {job}: {} runs finished; results in {}",
        todo.len(),
        g.results_dir.display()
    );
    Ok(())
}
