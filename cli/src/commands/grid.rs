//! `tptf grid plan|run|status|collect`: the runs a set of thesis tables needs at one scale
//! ([`tptf_runner::grid`]), run where the compute is, tracked, and collected into `results/`.
//!
//! Every subcommand is safe to repeat: `run` skips runs whose results are complete and resumes
//! interrupted ones from their last checkpoint (each run is an ordinary `tptf run`), `collect`
//! re-exports what finished.
//!
//! Layout (`<scale>`: the grid file's name): run directories under `--runs` (default
//! `runs/grid-<scale>`, outside version
//! control), with `configs/<run>.yaml` (the resolved config of each run), `logs/<run>.log`
//! and `state/<run>.json` (the executor's record: running with its PID, finished, failed with
//! the exit status); the small outputs of each finished run in `--results` (default
//! `results/grid/<scale>/<run>/`, as `tptf export` writes them).

use anyhow::{bail, Context, Result};
use std::path::PathBuf;
use tptf_runner::grid::local;
use tptf_runner::grid::plan::make_plan;
use tptf_runner::grid::runs::{Grid, RunStatus};

/// Arguments shared by every `tptf grid` subcommand.
#[derive(Debug, Clone, clap::Args)]
pub struct GridArgs {
    /// The grid: `configs/grid/<scale>.yaml` (smoke, cpu, paper, or another grid of a scale
    /// such as a longer cpu protocol); its name prefixes its runs.
    #[arg(long)]
    pub scale: String,
    /// Tables: `all` or a comma-separated list of ids (`4.1,4.2,A.5`).
    #[arg(long, default_value = "all")]
    pub tables: String,
    /// The configs directory (holding `tables/`, `grid/` and `models/`).
    #[arg(long, default_value = "configs")]
    pub configs: PathBuf,
    /// Where the run directories go (default: `runs/grid-<scale>`).
    #[arg(long)]
    pub runs: Option<PathBuf>,
    /// Dataset root shared by every run.
    #[arg(long, default_value = "data")]
    pub data: PathBuf,
    /// Where finished runs' small outputs go (default: `results/grid/<scale>`).
    #[arg(long)]
    pub results: Option<PathBuf>,
}

/// `tptf grid` subcommands.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum Command {
    /// The runs the tables need at the scale, with their estimated cost.
    Plan {
        /// Which tables and scale.
        #[command(flatten)]
        grid: GridArgs,
        /// Print the plan as JSON.
        #[arg(long)]
        json: bool,
        /// Only the runs named by these comma-separated patterns (`*`, `?`): their cost.
        #[arg(long)]
        only: Option<String>,
    },
    /// Run every run that has not finished.
    Run {
        /// Which tables and scale.
        #[command(flatten)]
        grid: GridArgs,
        /// Where: `local` (this machine) or `slurm` (one `sbatch --array`).
        #[arg(long, default_value = "local")]
        executor: Executor,
        /// Local executor: runs at a time (each gets `cores / jobs` torch threads).
        #[arg(long, default_value_t = 1)]
        jobs: usize,
        /// SLURM executor: the profile (`configs/slurm/<name>.yaml`: partition, time limit,
        /// GPUs, CPUs, memory, account).
        #[arg(long)]
        profile: Option<PathBuf>,
        /// SLURM executor: wait until the array has left the queue, then report.
        #[arg(long)]
        wait: bool,
        /// Only the runs named by these comma-separated patterns (`*` any characters, `?`
        /// one), in the grid's order, e.g. `--only 'cpu-sptptf-multi-*'`: the runs that fit in
        /// the hours a machine is lent for (`tptf grid plan --only` prints their cost).
        #[arg(long)]
        only: Option<String>,
    },
    /// Done, running, failed, partial or missing, per run and per table.
    Status {
        /// Which tables and scale.
        #[command(flatten)]
        grid: GridArgs,
    },
    /// Export every finished run's small outputs to the results directory.
    Collect {
        /// Which tables and scale.
        #[command(flatten)]
        grid: GridArgs,
    },
}

/// Where runs execute.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Executor {
    /// Child processes on this machine.
    Local,
    /// A SLURM array job.
    Slurm,
}

impl GridArgs {
    /// The grid these arguments name, with the default run and results directories.
    pub fn load(&self) -> Result<Grid> {
        let runs =
            self.runs.clone().unwrap_or_else(|| PathBuf::from(format!("runs/grid-{}", self.scale)));
        let results =
            self.results.clone().unwrap_or_else(|| PathBuf::from("results/grid").join(&self.scale));
        Ok(Grid::load(&self.configs, &self.scale, &self.tables, runs, &self.data, results)?)
    }

    /// The grid, restricted to the runs `only`'s patterns name (`Grid::retain_runs`) if given.
    fn load_only(&self, only: Option<&str>) -> Result<Grid> {
        let mut g = self.load()?;
        if let Some(only) = only {
            g.retain_runs(only)?;
        }
        Ok(g)
    }
}

/// Runs a `tptf grid` subcommand.
pub fn run(command: &Command) -> Result<()> {
    match command {
        Command::Plan { grid, json, only } => plan(&grid.load_only(only.as_deref())?, *json),
        Command::Run { grid, executor, jobs, profile, wait, only } => {
            let g = grid.load_only(only.as_deref())?;
            g.write_configs()?;
            match executor {
                Executor::Local => run_local(&g, *jobs),
                Executor::Slurm => {
                    let Some(profile) = profile else {
                        bail!("--executor slurm needs --profile configs/slurm/<name>.yaml");
                    };
                    let profile = tptf_runner::slurm::Profile::from_yaml_file(profile)?;
                    Ok(tptf_runner::slurm::submit(&g, &profile, *wait)?)
                }
            }
        }
        Command::Status { grid } => status(&grid.load()?),
        Command::Collect { grid } => collect(&grid.load()?),
    }
}

fn plan(g: &Grid, json: bool) -> Result<()> {
    let p = make_plan(g);
    if json {
        println!("{}", serde_json::to_string_pretty(&p)?);
        return Ok(());
    }
    let hours = |s: Option<f64>| s.map_or("?".to_string(), |s| format!("{:.2}", s / 3600.0));
    println!("{:<48} {:>9} {:>6} {:>8} {:>8}", "run", "iters", "ckpts", "episodes", "hours");
    for r in &p.runs {
        let total = r.train_seconds.zip(r.eval_seconds).map(|(a, b)| a + b);
        println!(
            "{:<48} {:>9} {:>6} {:>8} {:>8}",
            r.name,
            r.iterations,
            r.checkpoints,
            r.eval_episodes,
            hours(total)
        );
    }
    println!(
        "tables {} at scale {:?}: {} runs, {} iterations, {} evaluation episodes, {} hours",
        p.tables.join(", "),
        p.scale,
        p.runs.len(),
        p.iterations,
        p.eval_episodes,
        p.hours.map_or("unknown".into(), |h| format!("{h:.1}"))
    );
    println!("cost basis ({}):", g.scale.description.lines().next().unwrap_or_default());
    for b in &p.cost_basis {
        println!("  {b}");
    }
    if p.cost_basis.is_empty() {
        println!("  no measured times named in configs/grid/ for this scale");
    }
    if let Some(path) = g.scale.cost.as_ref().and_then(|c| c.step_iterations.as_ref()) {
        if !path.exists() {
            println!(
                "  not yet measured: {} (cost.step_iterations; `make gpu-check` writes it on a \
                 CUDA machine), so the step times above are the fallback's",
                path.display()
            );
        }
    }
    Ok(())
}

/// Prints the state of every run and how many runs of each table are done.
pub fn status(g: &Grid) -> Result<()> {
    let mut counts = std::collections::BTreeMap::<String, usize>::new();
    for (_, cfg) in &g.runs {
        let s = g.status(cfg)?;
        let kind = s.to_string().split(' ').next().unwrap_or_default().to_string();
        *counts.entry(kind).or_default() += 1;
        println!("{:<48} {s}", cfg.name);
    }
    for t in &g.tables {
        let runs = t.runs(&g.scale);
        let mut done = 0;
        for key in &runs {
            let cfg =
                &g.runs.iter().find(|(k, _)| k == key).context("internal: run not planned")?.1;
            if g.status(cfg)? == RunStatus::Done {
                done += 1;
            }
        }
        println!("table {}: {done} of {} runs done", t.spec.table, runs.len());
    }
    let summary: Vec<String> = counts.iter().map(|(k, n)| format!("{n} {k}")).collect();
    println!("{} runs: {}", g.runs.len(), summary.join(", "));
    Ok(())
}

fn collect(g: &Grid) -> Result<()> {
    let exported = local::collect(g)?;
    println!("{exported} of {} runs exported to {}", g.runs.len(), g.results_dir.display());
    Ok(())
}

fn run_local(g: &Grid, jobs: usize) -> Result<()> {
    let ran =
        local::run_local(g, jobs, || crate::this_executable().map_err(std::io::Error::other))?;
    println!(
        "{} runs trained here, {} done before, {} running elsewhere (of {}); results in {}",
        ran.trained,
        ran.done_before,
        ran.elsewhere,
        g.runs.len(),
        g.results_dir.display()
    );
    Ok(())
}
