//! `tptf viz`: what a trained checkpoint sees and chooses on one test scene, and `tptf scenes`:
//! the ten tasks' scenes side by side (thesis Figure 1.1).
//!
//! `viz` resets the simulator to a test seed, fuses the three cameras into the agent's
//! heightmap (docs/benchmark.md §4), and runs one forward pass of the checkpoint
//! ([`tptf_core::Agent::heatmaps`]): the PNG holds three panels of the map, (1) its colour with
//! the chosen pick (green) and place (red, yaw in yellow), (2) the pick distribution, (3) the
//! place distribution for that pick (the largest over rotations per pixel), each over the
//! dimmed scene. A JSON beside it records the action, the argmaxes, the probabilities there
//! and the provenance.
//!
//! With `--episode`, `viz` films a whole evaluation episode instead: the checkpoint acts
//! through the evaluation loop ([`ravens_bridge::rollout::run_policy_episode`]) and every
//! step's three panels go into one contact sheet, steps left to right and top to bottom, a
//! strip over each step green where it earned reward and red where it did not; the JSON
//! records every step's action, argmaxes, probabilities and reward.
//!
//! `scenes` renders the first observation of every task at one seed into one SVG (each scene a
//! PNG embedded beside its name), with a JSON of provenance beside it.
//!
//! The scenes and episodes come from [`tptf_runner::viz`], the figures from
//! [`tptf_report::viz`].

use anyhow::Result;
use ravens_bridge::heightmap::Fusion;
use ravens_bridge::{Worker, WorkerConfig};
use std::path::PathBuf;
use tptf_report::viz::{argmaxes, film_sheet, frame, scenes_svg, write_with_record};
use tptf_report::viz::{Film, Record, FILM_STEPS_PER_ROW};
use tptf_runner::checkpoints::load_agent;
use tptf_runner::experiment::ExperimentConfig;
use tptf_runner::provenance::Provenance;
use tptf_runner::viz::{film_episode, first_scene, target};

/// Arguments of `tptf viz`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Run directory (holding `config.yaml` and `checkpoints/`).
    #[arg(long)]
    pub run: PathBuf,
    /// Checkpoint iteration (default: the last complete one).
    #[arg(long)]
    pub iteration: Option<u64>,
    /// Task (default: the run's first task).
    #[arg(long)]
    pub task: Option<String>,
    /// Test seed (default: the first seed of the task's test dataset).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Output PNG (default: `<run>/viz/<task>-<seed>-iter-<N>.png`); a JSON goes beside it.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Device (default: the config's `device`, else cpu).
    #[arg(long, value_enum)]
    pub device: Option<tptf_runner::experiment::DeviceChoice>,
    /// Film the whole episode (a contact sheet of every step) instead of its first scene.
    #[arg(long)]
    pub episode: bool,
}

/// Runs `tptf viz`; returns the PNG written.
pub fn run(args: &Args) -> Result<PathBuf> {
    let mut cfg = ExperimentConfig::from_run_dir(&args.run)?;
    cfg.apply_overrides(args.device, None);
    let t = target(&cfg, &args.run, args.task.as_deref(), args.seed, args.iteration)?;
    let agent = load_agent(&cfg, &args.run, t.iteration)?;
    let suffix = if args.episode { "-episode" } else { "" };
    let out = args.out.clone().unwrap_or_else(|| {
        let name = format!("{}-{}-iter-{:06}{suffix}.png", t.task, t.seed, t.iteration);
        args.run.join("viz").join(name)
    });
    let mut worker = Worker::spawn(&WorkerConfig::from_env())?;
    let provenance = Provenance::collect(cfg.device.resolve()?);
    let (run, model) = (args.run.clone(), cfg.model.name().to_string());
    if args.episode {
        let filmed = film_episode(&mut worker, &agent, &t.task, t.seed);
        let _ = worker.close();
        let (frames, result) = filmed?;
        let (sheet, steps) = film_sheet(&frames, &result)?;
        let (task, seed, iteration) = (t.task, t.seed, t.iteration);
        let steps_per_row = FILM_STEPS_PER_ROW;
        let film =
            Film { run, model, iteration, task, seed, steps_per_row, steps, result, provenance };
        write_with_record(&out, &sheet, &film)?;
        return Ok(out);
    }
    let map = first_scene(&mut worker, &Fusion::agent(), &t.task, t.seed);
    let _ = worker.close();
    let map = map?;
    let maps = agent.heatmaps(&map)?;
    let (pick, place) = argmaxes(&maps);
    let (task, seed, iteration, action) = (t.task, t.seed, t.iteration, maps.action);
    let record = Record { run, model, iteration, task, seed, action, pick, place, provenance };
    write_with_record(&out, &frame(&map, &maps).png()?, &record)?;
    Ok(out)
}

/// Arguments of `tptf scenes`.
#[derive(Debug, Clone, clap::Args)]
pub struct ScenesArgs {
    /// The seed of every task's scene (odd: a test scene).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output SVG; a JSON of provenance goes beside it.
    #[arg(long, default_value = "results/viz/scenes.svg")]
    pub out: PathBuf,
}

/// Runs `tptf scenes`; returns the SVG written.
pub fn scenes(args: &ScenesArgs) -> Result<PathBuf> {
    let mut worker = Worker::spawn(&WorkerConfig::from_env())?;
    let fusion = Fusion::agent();
    let tasks = tptf_episode::tasks::TASKS;
    let mut maps = Vec::new();
    for task in tasks {
        match first_scene(&mut worker, &fusion, task, args.seed) {
            Ok(map) => maps.push((task, map)),
            Err(e) => {
                let _ = worker.close();
                return Err(e.into());
            }
        }
    }
    let _ = worker.close();
    let record = serde_json::json!({
        "what": "the first observation of every task, fused to the agent's colour heightmap",
        "seed": args.seed,
        "tasks": tasks,
        "provenance": Provenance::collect(tch::Device::Cpu),
    });
    write_with_record(&args.out, scenes_svg(&maps)?.as_bytes(), &record)?;
    Ok(args.out.clone())
}
