//! The `tptf` command line.

use anyhow::Result;
use clap::{Parser, Subcommand};
use std::process::ExitCode;
use tptf_cli::commands;

/// tptf: Transporter-style pick-and-place policies (Transporter, TpTf, SpTpTf) on Ravens-10.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// One experiment end to end: demos, training, evaluation (resumable).
    Run(commands::run::Args),
    /// Oracle demonstrations of a task on a pool of simulator workers.
    Demos(commands::demos::Args),
    /// Inspect a demonstration dataset.
    #[command(subcommand)]
    Dataset(commands::dataset::Command),
    /// Train a model on a task's demonstrations (resumable).
    Train(commands::train::Args),
    /// Evaluate every checkpoint of a run on held-out test episodes.
    Eval(commands::eval::Args),
    /// Pick and place errors of every checkpoint on held-out train-split episodes.
    Probe(commands::probe::Args),
    /// Checks that tell a bug from a schedule: the sampler's steps, the oracle through the
    /// evaluation loop, a checkpoint on its own demonstrations.
    #[command(subcommand)]
    Diagnose(commands::diagnose::Command),
    /// Check a run's checkpoint files against the size and SHA-256 their markers record.
    #[command(subcommand)]
    Checkpoints(commands::checkpoints::Command),
    /// Copy a run's small outputs (run.json, config, losses, scores, curves) to a results folder.
    Export(commands::run::ExportArgs),
    /// Training-iteration time of every model per precision and batch size (JSON report).
    Bench(commands::bench::Args),
    /// Thesis Table 4.3: FLOPs, MACs, params, peak memory and size of every model.
    Complexity(commands::complexity::Args),
    /// This machine as results record it: its key (the name of its result files), CPU,
    /// instruction sets, bf16 units and CUDA devices.
    Machine(commands::machine::Args),
    /// Thesis tables as grids of runs: plan, run, status, collect.
    #[command(subcommand)]
    Grid(commands::grid::Command),
    /// Render every thesis table from results/ into paper/ (runs nothing).
    Paper(commands::paper::Args),
    /// A checkpoint's pick and place heatmaps on a test scene, with its action (PNG + JSON).
    Viz(commands::viz::Args),
    /// The ten tasks' scenes side by side (SVG + JSON; thesis Figure 1.1).
    Scenes(commands::viz::ScenesArgs),
}

fn dispatch(command: Command) -> Result<()> {
    match command {
        Command::Run(args) => commands::run::run(&args).map(drop),
        Command::Demos(args) => {
            for job in args.jobs()? {
                let r = tptf_runner::demos::run(&job)?;
                println!(
                    "{}: {} episodes kept; {} attempted in {:.1} s ({:.1} episodes/min)",
                    r.dir.display(),
                    r.kept,
                    r.attempted,
                    r.seconds,
                    r.episodes_per_minute
                );
            }
            Ok(())
        }
        Command::Dataset(cmd) => commands::dataset::run(&cmd),
        Command::Train(args) => {
            let r = commands::train::run(&args)?;
            println!(
                "{}: {} iterations in {:.1} s (resumed from {})",
                r.run_dir.display(),
                r.iterations,
                r.seconds,
                r.resumed_from
            );
            Ok(())
        }
        Command::Eval(args) => {
            commands::eval::run(&args)?.print();
            Ok(())
        }
        Command::Probe(args) => {
            commands::probe::run(&args)?.print();
            Ok(())
        }
        Command::Diagnose(cmd) => commands::diagnose::run(&cmd),
        Command::Checkpoints(cmd) => commands::checkpoints::run(&cmd),
        Command::Export(args) => {
            tptf_runner::export::export(&args.run, &args.results)?;
            println!("results in {}", args.results.display());
            Ok(())
        }
        Command::Bench(args) => {
            commands::bench::run(&args)?.print();
            Ok(())
        }
        Command::Complexity(args) => commands::complexity::run(&args),
        Command::Machine(args) => commands::machine::run(&args),
        Command::Grid(cmd) => commands::grid::run(&cmd),
        Command::Paper(args) => commands::paper::run(&args),
        Command::Viz(args) => commands::viz::run(&args).map(|out| println!("{}", out.display())),
        Command::Scenes(args) => {
            commands::viz::scenes(&args).map(|out| println!("{}", out.display()))
        }
    }
}

/// glibc serves every buffer above its mmap threshold (im2col buffers, activations, gradients)
/// with a fresh `mmap` and returns it on `free`, so each training step pays for zeroing new
/// pages: about 40% of a CPU Transporter step here. Its malloc tunables are read only at
/// process start, so the binary re-executes itself once (same PID, same arguments) with mmap
/// allocation and heap trimming turned off. `TPTF_MALLOC_TUNING=0` skips this.
fn tune_malloc() {
    use std::os::unix::process::CommandExt;
    const MARK: &str = "TPTF_MALLOC_TUNING";
    if std::env::var_os(MARK).is_some() || !cfg!(target_env = "gnu") {
        return;
    }
    let Ok(exe) = std::env::current_exe() else { return };
    let err = std::process::Command::new(exe)
        .args(std::env::args_os().skip(1))
        .env(MARK, "1")
        .env("MALLOC_MMAP_MAX_", "0")
        .env("MALLOC_TRIM_THRESHOLD_", usize::MAX.to_string())
        .exec();
    eprintln!("warning: could not re-execute with malloc tuning ({err}); continuing without");
}

fn main() -> ExitCode {
    tune_malloc();
    match dispatch(Cli::parse().command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
