//! The figures of `tptf viz` and `tptf scenes` (drawn from what the runner collected,
//! [`tptf_runner::viz`]): one forward pass as three panels, a filmed episode as a contact
//! sheet, the ten tasks' scenes as one SVG, and the JSON records written beside them.

use crate::raster::{base64, contact_sheet, Panels, PICK, PLACE, YAW};
use ravens_bridge::rollout::EpisodeResult;
use serde::Serialize;
use std::path::{Path, PathBuf};
use tptf_core::agent::Heatmaps;
use tptf_episode::pose::quaternion_yaw;
use tptf_episode::{write_atomic, Heightmap, PickPlace, Pixel};
use tptf_runner::error::Result;
use tptf_runner::provenance::Provenance;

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
    pub result: EpisodeResult,
    /// Where and how this was computed.
    pub provenance: Provenance,
}

/// Steps per row of a film's contact sheet.
pub const FILM_STEPS_PER_ROW: usize = 4;

/// The three panels of one forward pass: the scene with the pick and place, the pick map, the
/// place map.
pub fn frame(map: &Heightmap, maps: &Heatmaps) -> Panels {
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
pub fn argmaxes(maps: &Heatmaps) -> ((Pixel, f32), (Pixel, i64, f32)) {
    let at = |m: &[f32], p: Pixel| m[p.row as usize * maps.cols + p.col as usize];
    let place = maps.place_index.pixel;
    (
        (maps.pick_pixel, at(&maps.pick, maps.pick_pixel)),
        (place, maps.place_index.rotation, at(&maps.place, place)),
    )
}

/// Where a figure's JSON record goes: beside it, with the extension `json`.
pub fn json_beside(figure: &Path) -> PathBuf {
    figure.with_extension("json")
}

/// Writes `bytes` to `figure` and `record` as pretty JSON beside it ([`json_beside`]).
pub fn write_with_record(figure: &Path, bytes: &[u8], record: &impl Serialize) -> Result<()> {
    let json = serde_json::to_string_pretty(record)? + "\n";
    write_atomic(figure, bytes)?;
    write_atomic(&json_beside(figure), json.as_bytes())?;
    Ok(())
}

/// A filmed episode as a contact sheet (PNG bytes): every step's three panels ([`frame`]),
/// [`FILM_STEPS_PER_ROW`] to a row, each marked by whether its step earned reward; and the
/// steps of its record.
pub fn film_sheet(
    frames: &[(Heightmap, Heatmaps)],
    result: &EpisodeResult,
) -> Result<(Vec<u8>, Vec<FilmStep>)> {
    let panels: Vec<Panels> = frames.iter().map(|(map, maps)| frame(map, maps)).collect();
    let steps = frames
        .iter()
        .zip(result.rewards.iter().chain(std::iter::repeat(&0.0)))
        .map(|((_, maps), &reward)| {
            let (pick, place) = argmaxes(maps);
            FilmStep { action: maps.action, pick, place, reward }
        })
        .collect();
    let rewarded: Vec<bool> = result.rewards.iter().map(|&r| r > 0.0).collect();
    Ok((contact_sheet(&panels, &rewarded, FILM_STEPS_PER_ROW, 12)?, steps))
}

/// The ten tasks' first scenes side by side in one SVG, each an embedded PNG under its name.
pub fn scenes_svg(scenes: &[(&str, Heightmap)]) -> Result<String> {
    let (cols, gap, label) = (5usize, 16usize, 22usize);
    let mut tiles = Vec::new();
    for (task, map) in scenes {
        let mut img = Panels::new(1, map.rows, map.cols, 0);
        img.colour(0, map);
        tiles.push((task, img.size(), base64(&img.png()?)));
    }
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
    Ok(svg)
}
