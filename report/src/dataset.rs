//! `tptf dataset inspect`: statistics of a demonstration dataset and PNGs of sampled steps
//! with the expert's pick (green) and place (red, with the place yaw as a short line) drawn on
//! the fused colour and height maps.

use crate::raster::{Panels, PICK, PLACE, YAW};
use serde::Serialize;
use std::path::{Path, PathBuf};
use tptf_core::decode::Labels;
use tptf_core::rng::Rng;
use tptf_episode::pose::quaternion_yaw;
use tptf_episode::{write_atomic, Dataset, Episode, AGENT};
use tptf_runner::error::{Context, Result};

/// Min, mean and max of a quantity.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Range {
    /// Smallest value.
    pub min: f64,
    /// Mean.
    pub mean: f64,
    /// Largest value.
    pub max: f64,
}

impl Range {
    fn of(values: &[f64]) -> Option<Self> {
        if values.is_empty() {
            return None;
        }
        let min = values.iter().copied().fold(f64::INFINITY, f64::min);
        let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Some(Self { min, mean: values.iter().sum::<f64>() / values.len() as f64, max })
    }
}

/// Statistics of a dataset.
#[derive(Debug, Clone, Serialize)]
pub struct Stats {
    /// Task and split of the first episode.
    pub name: String,
    /// Episodes.
    pub episodes: usize,
    /// Seeds, ascending.
    pub seeds: Vec<u64>,
    /// Actions per episode.
    pub actions: Option<Range>,
    /// Total reward per episode.
    pub total_reward: Option<Range>,
    /// Highest point of each observation, metres.
    pub max_height: Option<Range>,
    /// Fraction of heightmap pixels with colour (covered by some camera).
    pub coverage: Option<Range>,
    /// Place rotation bins (36) of the expert actions: count per bin.
    pub rotation_bins: Vec<usize>,
    /// Episodes that also store raw camera images.
    pub with_raw_images: usize,
    /// PNGs written.
    pub images: Vec<PathBuf>,
}

/// The statistics of the dataset in `dir`, with `samples` steps drawn (generator `seed`) as
/// PNGs into `out` (default: `<dir>/inspect`).
pub fn inspect(dir: &Path, samples: usize, out: Option<&Path>, seed: u64) -> Result<Stats> {
    let dataset = Dataset::open(dir)?;
    let (mut actions, mut totals, mut heights, mut coverage) = (vec![], vec![], vec![], vec![]);
    let mut bins = vec![0usize; 36];
    let (mut name, mut raw) = (String::new(), 0);
    for &seed in &dataset.seeds {
        let ep = dataset.load(seed)?;
        name = format!("{}-{}", ep.task, ep.split);
        actions.push(ep.n_actions() as f64);
        totals.push(ep.total_reward());
        raw += usize::from(ep.steps.iter().any(|s| s.raw.is_some()));
        for step in &ep.steps {
            heights.push(step.map.height.iter().copied().fold(0.0f32, f32::max) as f64);
            let covered =
                step.map.color.chunks_exact(3).filter(|c| c.iter().any(|&v| v > 0)).count();
            coverage.push(covered as f64 / (ep.rows * ep.cols) as f64);
            if let Some(a) = &step.action {
                bins[Labels::from_action(&AGENT, a, 36).rotation as usize] += 1;
            }
        }
    }
    let out = out.map_or_else(|| dir.join("inspect"), Path::to_path_buf);
    let mut images = Vec::new();
    if !dataset.seeds.is_empty() && samples > 0 {
        std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
        let mut rng = Rng::seed_from_u64(seed);
        for _ in 0..samples {
            let seed = dataset.seeds[rng.below(dataset.seeds.len() as u64) as usize];
            let ep = dataset.load(seed)?;
            let k = rng.below(ep.n_actions().max(1) as u64) as usize;
            let path = out.join(format!("{seed:06}-step{k:02}.png"));
            draw_step(&ep, k, &path)?;
            images.push(path);
        }
    }
    Ok(Stats {
        name,
        episodes: dataset.seeds.len(),
        seeds: dataset.seeds.clone(),
        actions: Range::of(&actions),
        total_reward: Range::of(&totals),
        max_height: Range::of(&heights),
        coverage: Range::of(&coverage),
        rotation_bins: bins,
        with_raw_images: raw,
        images,
    })
}

/// Colour map and height map side by side (height grey-scaled to 0–10 cm), with the action's
/// pick and place marked.
fn draw_step(ep: &Episode, k: usize, path: &Path) -> Result<()> {
    let step = &ep.steps[k];
    let mut img = Panels::new(2, ep.rows, ep.cols, 4);
    img.colour(0, &step.map);
    img.height(1, &step.map, 0.1);
    if let Some(a) = &step.action {
        let labels = Labels::from_action(&AGENT, a, 36);
        let yaw = quaternion_yaw(a.pose1.orientation);
        for panel in [0, 1] {
            img.cross(panel, labels.pick, PICK, 3);
            img.cross(panel, labels.place, PLACE, 3);
            img.yaw(panel, labels.place, yaw, 12, YAW);
        }
    }
    Ok(write_atomic(path, &img.png()?)?)
}
