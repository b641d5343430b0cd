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

use crate::experiment::ExperimentConfig;
use crate::provenance::Provenance;
use crate::raster::{base64, Panels, PICK, PLACE, YAW};
use anyhow::{bail, Context, Result};
use ravens_bridge::heightmap::Fusion;
use ravens_bridge::{Worker, WorkerConfig};
use serde::Serialize;
use std::path::{Path, PathBuf};
use tptf_core::checkpoint::{self, CheckpointPaths};
use tptf_core::Agent;
use tptf_episode::pose::quaternion_yaw;
use tptf_episode::{write_atomic, Dataset, Heightmap, PickPlace, Pixel, Split, AGENT};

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
    pub device: Option<crate::experiment::DeviceChoice>,
    /// Film the whole episode (a contact sheet of every step) instead of its first scene.
    #[arg(long)]
    pub episode: bool,
}

/// One step of a filmed episode (`tptf viz --episode`).
#[derive(Debug, Clone, Serialize)]
pub struct FilmStep {
    /// The action the checkpoint took.
    pub action: PickPlace,
    /// Pick argmax (row, column) and its probability.
    pub pick: (Pixel, f32),
    /// Place argmax (row, column), rotation bin and the place map's value there.
    pub place: (Pixel, i64, f32),
    /// The reward of the step.
    pub reward: f64,
}

/// The JSON written beside a `tptf viz --episode` contact sheet.
#[derive(Debug, Clone, Serialize)]
pub struct Film {
    /// Run directory.
    pub run: PathBuf,
    /// Model kind.
    pub model: String,
    /// Checkpoint iteration.
    pub iteration: u64,
    /// Task.
    pub task: String,
    /// Seed.
    pub seed: u64,
    /// Steps per row of the contact sheet.
    pub steps_per_row: usize,
    /// Every step, in order.
    pub steps: Vec<FilmStep>,
    /// The episode's outcome.
    pub result: ravens_bridge::rollout::EpisodeResult,
    /// Where and how this was computed.
    pub provenance: Provenance,
}

/// Steps per row of a film's contact sheet.
const FILM_STEPS_PER_ROW: usize = 4;

/// The three panels of one forward pass: the scene with the pick and place, the pick map, the
/// place map.
fn frame(map: &Heightmap, maps: &tptf_core::agent::Heatmaps) -> Panels {
    let mut img = Panels::new(3, map.rows, map.cols, 6);
    img.colour(0, map);
    img.heat(1, map, &maps.pick);
    img.heat(2, map, &maps.place);
    let place = maps.place_index.pixel;
    let yaw = quaternion_yaw(maps.action.pose1.orientation);
    for panel in [0, 1, 2] {
        img.cross(panel, maps.pick_pixel, PICK, 4);
        img.cross(panel, place, PLACE, 4);
        img.yaw(panel, place, yaw, 14, YAW);
    }
    img
}

/// The argmaxes of `maps` with the probabilities there.
fn argmaxes(maps: &tptf_core::agent::Heatmaps) -> ((Pixel, f32), (Pixel, i64, f32)) {
    let at = |m: &[f32], p: Pixel| m[p.row as usize * maps.cols + p.col as usize];
    let place = maps.place_index.pixel;
    (
        (maps.pick_pixel, at(&maps.pick, maps.pick_pixel)),
        (place, maps.place_index.rotation, at(&maps.place, place)),
    )
}

/// The JSON written beside a `tptf viz` PNG.
#[derive(Debug, Clone, Serialize)]
pub struct Record {
    /// Run directory.
    pub run: PathBuf,
    /// Model kind.
    pub model: String,
    /// Checkpoint iteration.
    pub iteration: u64,
    /// Task and seed of the scene.
    pub task: String,
    /// Seed.
    pub seed: u64,
    /// The action the checkpoint takes.
    pub action: PickPlace,
    /// Pick argmax (row, column) and its probability.
    pub pick: (Pixel, f32),
    /// Place argmax (row, column), rotation bin and the place map's value there.
    pub place: (Pixel, i64, f32),
    /// Where and how this was computed.
    pub provenance: Provenance,
}

fn json_beside(png: &Path) -> PathBuf {
    png.with_extension("json")
}

fn first_scene(worker: &mut Worker, fusion: &Fusion, task: &str, seed: u64) -> Result<Heightmap> {
    let step = worker.reset(task, seed)?;
    let obs = step.obs.context("a reset always observes")?;
    fusion
        .fuse(&obs.color, &obs.depth)
        .map_err(|e| anyhow::anyhow!("{task} seed {seed}: fusing the cameras: {e}"))
}

/// Runs `tptf viz`; returns the PNG written.
pub fn run(args: &Args) -> Result<PathBuf> {
    let mut cfg = ExperimentConfig::from_run_dir(&args.run)?;
    cfg.apply_overrides(args.device, None);
    let tasks = cfg.tasks();
    let task = match &args.task {
        Some(t) if tasks.contains(t) => t.clone(),
        Some(t) => bail!(
            "{}: the run was not trained on {t} (its tasks: {})",
            args.run.display(),
            tasks.join(", ")
        ),
        None => tasks[0].clone(),
    };
    let seed = match args.seed {
        Some(s) => s,
        None => {
            let dir = cfg.dataset_dir(&task, Split::Test);
            let test = Dataset::open(&dir)?;
            *test
                .seeds
                .first()
                .with_context(|| format!("{} holds no test episode; pass --seed", dir.display()))?
        }
    };
    let complete = checkpoint::complete(&args.run)?;
    let iteration = match args.iteration {
        Some(it) if complete.contains(&it) => it,
        Some(it) => bail!(
            "{}: no complete checkpoint at iteration {it} (complete: {complete:?})",
            args.run.display()
        ),
        None => *complete
            .last()
            .with_context(|| format!("{} has no complete checkpoint", args.run.display()))?,
    };
    let mut agent = Agent::new(cfg.build_model()?, AGENT).with_precision(cfg.check_precision()?);
    agent.load_weights(&CheckpointPaths::new(&args.run, iteration))?;
    let mut worker = Worker::spawn(&WorkerConfig::from_env())?;
    if args.episode {
        let out = args.out.clone().unwrap_or_else(|| {
            args.run.join("viz").join(format!("{task}-{seed}-iter-{iteration:06}-episode.png"))
        });
        let film = film(&mut worker, &agent, &cfg, args, &task, seed, iteration, &out);
        let _ = worker.close();
        return film.map(|()| out);
    }
    let map = first_scene(&mut worker, &Fusion::agent(), &task, seed)?;
    let _ = worker.close();
    let maps = agent.heatmaps(&map)?;
    let img = frame(&map, &maps);
    let out = args.out.clone().unwrap_or_else(|| {
        args.run.join("viz").join(format!("{task}-{seed}-iter-{iteration:06}.png"))
    });
    let (pick, place) = argmaxes(&maps);
    let record = Record {
        run: args.run.clone(),
        model: cfg.model.name().to_string(),
        iteration,
        task,
        seed,
        action: maps.action,
        pick,
        place,
        provenance: Provenance::collect(cfg.device.resolve()?),
    };
    let json = serde_json::to_string_pretty(&record)? + "\n";
    write_atomic(&out, &img.png()?)?;
    write_atomic(&json_beside(&out), json.as_bytes())?;
    Ok(out)
}

/// Films one evaluation episode of `agent` into the contact sheet `out` and its JSON.
#[allow(clippy::too_many_arguments)]
fn film(
    worker: &mut Worker,
    agent: &Agent,
    cfg: &ExperimentConfig,
    args: &Args,
    task: &str,
    seed: u64,
    iteration: u64,
    out: &Path,
) -> Result<()> {
    let job = ravens_bridge::rollout::EpisodeJob { task: task.to_string(), seed };
    let mut frames = Vec::new();
    let mut steps = Vec::new();
    let result =
        ravens_bridge::rollout::run_policy_episode(worker, &Fusion::agent(), &job, |map| {
            let maps =
                agent.heatmaps(map).map_err(|e| ravens_bridge::BridgeError::Job(e.to_string()))?;
            frames.push(frame(map, &maps));
            let (pick, place) = argmaxes(&maps);
            steps.push(FilmStep { action: maps.action, pick, place, reward: 0.0 });
            Ok(maps.action)
        })?;
    for (step, reward) in steps.iter_mut().zip(&result.rewards) {
        step.reward = *reward;
    }
    let rewarded: Vec<bool> = result.rewards.iter().map(|&r| r > 0.0).collect();
    let sheet = crate::raster::contact_sheet(&frames, &rewarded, FILM_STEPS_PER_ROW, 12)?;
    let record = Film {
        run: args.run.clone(),
        model: cfg.model.name().to_string(),
        iteration,
        task: task.to_string(),
        seed,
        steps_per_row: FILM_STEPS_PER_ROW,
        steps,
        result,
        provenance: Provenance::collect(cfg.device.resolve()?),
    };
    write_atomic(out, &sheet)?;
    let json = serde_json::to_string_pretty(&record)? + "\n";
    write_atomic(&json_beside(out), json.as_bytes())?;
    Ok(())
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
    let (cols, gap, label) = (5usize, 16usize, 22usize);
    let mut tiles = Vec::new();
    for task in tasks {
        let map = first_scene(&mut worker, &fusion, task, args.seed)?;
        let mut img = Panels::new(1, map.rows, map.cols, 0);
        img.colour(0, &map);
        tiles.push((task, img.size(), base64(&img.png()?)));
    }
    let _ = worker.close();
    let (w, h) = tiles.first().map_or((160, 320), |t| t.1);
    let rows = tiles.len().div_ceil(cols);
    let (width, height) = (cols * (w + gap) + gap, rows * (h + gap + label) + gap);
    let mut svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width}\" height=\"{height}\" \
         viewBox=\"0 0 {width} {height}\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    );
    for (k, (task, _, data)) in tiles.iter().enumerate() {
        let (x, y) = (gap + (k % cols) * (w + gap), gap + (k / cols) * (h + gap + label));
        svg.push_str(&format!(
            "<text x=\"{}\" y=\"{}\" font-family=\"sans-serif\" font-size=\"13\" \
             text-anchor=\"middle\">{task}</text>\n<image x=\"{x}\" y=\"{}\" width=\"{w}\" \
             height=\"{h}\" href=\"data:image/png;base64,{data}\"/>\n",
            x + w / 2,
            y + 14,
            y + label
        ));
    }
    svg.push_str("</svg>\n");
    let record = serde_json::json!({
        "what": "the first observation of every task, fused to the agent's colour heightmap",
        "seed": args.seed,
        "tasks": tasks,
        "provenance": Provenance::collect(tch::Device::Cpu),
    });
    write_atomic(&args.out, svg.as_bytes())?;
    write_atomic(
        &json_beside(&args.out),
        (serde_json::to_string_pretty(&record)? + "\n").as_bytes(),
    )?;
    Ok(args.out.clone())
}
