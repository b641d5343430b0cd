//! One demonstration episode and its on-disk format (docs/benchmark.md §10).
//!
//! One episode (docs/benchmark.md §10.1) is one deflate-compressed `.npz` file, readable by
//! `numpy.load(path)`, named by its seed ([`crate::dataset::episode_file_name`]). An episode with T actions
//! stores T + 1 entries: entry k holds the observation before action k, action k, the reward of
//! action k − 1 (0 for k = 0) and the info after action k − 1 (none for k = 0); the final entry
//! has no action. Unlike the original pickles (§10.2) the observation is stored already
//! fused (§12.1), with the three raw camera images optional.
//!
//! | array | dtype | shape | content |
//! |---|---|---|---|
//! | `color` | uint8 | (T+1, rows, cols, 3) | fused colour map |
//! | `height` | float32 | (T+1, rows, cols) | fused height in metres |
//! | `action` | float64 | (T+1, 14) | pose0 xyz, pose0 xyzw, pose1 xyz, pose1 xyzw; last row NaN |
//! | `reward` | float64 | (T+1,) | reward of the previous action |
//! | `info` | uint8 | (n,) | UTF-8 JSON list of T+1 entries: `null` or {body id: object} |
//! | `meta` | uint8 | (n,) | UTF-8 JSON: format, version, task, split, seed, bounds, … |
//! | `raw_color` | uint8 | (T+1, 3, 480, 640, 3) | optional: the three RGB images |
//! | `raw_depth` | float32 | (T+1, 3, 480, 640) | optional: the three depth images |
//!
//! The `.npy` members use format version 1.0, written and parsed here.

use crate::heightmap::Heightmap;
use crate::npy;
use crate::pose::{PickPlace, Pose};
use crate::workspace::AGENT;
use crate::EpisodeError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::io::{Read, Write};
use std::path::Path;
use std::str::FromStr;

/// Number of cameras of the raw images (front, left, right; docs/benchmark.md §3).
pub const RAW_CAMERAS: usize = 3;
/// Rows of one raw camera image.
pub const RAW_HEIGHT: usize = 480;
/// Columns of one raw camera image.
pub const RAW_WIDTH: usize = 640;

/// Value of the `format` field of an episode's metadata.
pub const FORMAT_NAME: &str = "tptf-episode";
/// Version of the episode format written by [`Episode::write_npz`].
pub const FORMAT_VERSION: u32 = 1;

/// The state of one object in an info dictionary (docs/benchmark.md §2.8).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ObjectState {
    /// Position `(x, y, z)` in metres.
    pub position: [f64; 3],
    /// Orientation quaternion `(x, y, z, w)`.
    pub orientation: [f64; 4],
    /// Bounding-box dimensions in metres.
    pub dimensions: [f64; 3],
}

/// The info of one step: object state by simulator body id.
pub type Info = BTreeMap<u32, ObjectState>;

/// The three raw camera images of one entry.
#[derive(Debug, Clone, PartialEq)]
pub struct RawImages {
    /// RGB images, row-major `(3, 480, 640, 3)`.
    pub color: Vec<u8>,
    /// Metric depth images, row-major `(3, 480, 640)`.
    pub depth: Vec<f32>,
}

/// One entry of an episode (docs/benchmark.md §10.1).
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// The fused colour and height map of the observation (the episode's grid).
    pub map: Heightmap,
    /// The action taken from this observation; `None` exactly for the final entry.
    pub action: Option<PickPlace>,
    /// Reward of the previous action (0 for the first entry).
    pub reward: f64,
    /// Info after the previous action (`None` for the first entry).
    pub info: Option<Info>,
    /// The raw camera images, when stored.
    pub raw: Option<RawImages>,
}

/// Which half of the benchmark an episode belongs to (docs/benchmark.md §10.1: even seeds train, odd test).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    /// Training demonstrations.
    Train,
    /// Test episodes.
    Test,
}

impl fmt::Display for Split {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Split::Train => "train",
            Split::Test => "test",
        })
    }
}

impl FromStr for Split {
    type Err = EpisodeError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "train" => Ok(Split::Train),
            "test" => Ok(Split::Test),
            other => Err(EpisodeError::Invalid {
                field: "split".into(),
                reason: format!("expected train or test, got {other:?}"),
            }),
        }
    }
}

/// One demonstration episode: T actions, T + 1 entries.
#[derive(Debug, Clone, PartialEq)]
pub struct Episode {
    /// Task name, e.g. `block-insertion`.
    pub task: String,
    /// Train or test.
    pub split: Split,
    /// The seed the episode was collected with.
    pub seed: u64,
    /// Rows of every entry's map.
    pub rows: usize,
    /// Columns of every entry's map.
    pub cols: usize,
    /// The T + 1 entries.
    pub steps: Vec<Step>,
}

/// The `meta` member of an episode file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Meta {
    format: String,
    version: u32,
    task: String,
    split: Split,
    seed: u64,
    bounds: [[f64; 2]; 3],
    pixel_size: f64,
    total_reward: f64,
}

fn dataset_error(path: &Path, message: impl Into<String>) -> EpisodeError {
    EpisodeError::dataset(path, message)
}

fn io_error(path: &Path, source: std::io::Error) -> EpisodeError {
    EpisodeError::io(path, source)
}

impl Episode {
    /// Sum of the rewards of all entries.
    pub fn total_reward(&self) -> f64 {
        self.steps.iter().map(|s| s.reward).sum()
    }

    /// Number of actions T (one less than the number of entries).
    pub fn n_actions(&self) -> usize {
        self.steps.len().saturating_sub(1)
    }

    /// Checks the shapes and the action pattern; names the offending field.
    fn validate(&self, path: &Path) -> Result<(), EpisodeError> {
        let err = |m: String| Err(dataset_error(path, m));
        if self.steps.is_empty() {
            return err("steps: an episode needs at least the final entry".into());
        }
        if self.rows == 0 || self.cols == 0 {
            return err(format!("rows/cols: empty grid {}x{}", self.rows, self.cols));
        }
        let raw_pixels = RAW_CAMERAS * RAW_HEIGHT * RAW_WIDTH;
        let with_raw = self.steps[0].raw.is_some();
        let last = self.steps.len() - 1;
        for (k, step) in self.steps.iter().enumerate() {
            if (step.map.rows, step.map.cols) != (self.rows, self.cols) {
                return err(format!(
                    "steps[{k}].map: {}x{} grid, the episode's is {}x{}",
                    step.map.rows, step.map.cols, self.rows, self.cols
                ));
            }
            step.map.check().map_err(|m| dataset_error(path, format!("steps[{k}].map.{m}")))?;
            check_values(step).map_err(|m| dataset_error(path, format!("steps[{k}].{m}")))?;
            match (&step.action, k == last) {
                (None, false) => return err(format!("steps[{k}].action: missing before the end")),
                (Some(_), true) => {
                    return err(format!("steps[{k}].action: the final entry has no action"))
                }
                (Some(a), false) if action_row(a).iter().any(|v| v.is_nan()) => {
                    return err(format!("steps[{k}].action: contains NaN"))
                }
                _ => {}
            }
            match &step.raw {
                None if with_raw => {
                    return err(format!("steps[{k}].raw: missing (steps[0] has it)"))
                }
                Some(_) if !with_raw => {
                    return err(format!("steps[{k}].raw: present but steps[0] has none"))
                }
                Some(raw) if raw.color.len() != raw_pixels * 3 => {
                    return err(format!(
                        "steps[{k}].raw.color: {} values, expected {}",
                        raw.color.len(),
                        raw_pixels * 3
                    ))
                }
                Some(raw) if raw.depth.len() != raw_pixels => {
                    return err(format!(
                        "steps[{k}].raw.depth: {} values, expected {raw_pixels}",
                        raw.depth.len()
                    ))
                }
                _ => {}
            }
        }
        if self.steps[0].reward != 0.0 || self.steps[0].info.is_some() {
            return err(
                "steps[0]: the first entry has no previous action (reward 0, no info)".into()
            );
        }
        Ok(())
    }

    /// Writes the episode to `path` as a compressed `.npz` file.
    ///
    /// The shapes are validated first (the error names the offending field), then the file is
    /// written atomically ([`crate::atomic::write_atomic_with`]), so a reader never sees a
    /// partial file and a failed write leaves no file at `path`. The metadata's bounds and pixel
    /// size are those of [`AGENT`], the grid the episodes are fused on.
    pub fn write_npz(&self, path: &Path) -> Result<(), EpisodeError> {
        self.validate(path)?;
        crate::atomic::write_atomic_with(path, |tmp| self.write_members(tmp, path))
    }

    /// Writes every member to `tmp`, the temporary sibling of `path` (which errors name).
    fn write_members(&self, tmp: &Path, path: &Path) -> Result<(), EpisodeError> {
        let file = std::fs::File::create(tmp).map_err(|e| io_error(path, e))?;
        let mut zip = zip::ZipWriter::new(std::io::BufWriter::new(file));
        let n = self.steps.len();
        let (rows, cols) = (self.rows, self.cols);
        let zip_err = |e: zip::result::ZipError| match e {
            zip::result::ZipError::Io(e) => io_error(path, e),
            other => dataset_error(path, format!("zip: {other}")),
        };

        let mut add = |member: &str, array: npy::Array| -> Result<(), EpisodeError> {
            let bytes = npy::encode(&array);
            let options = zip::write::SimpleFileOptions::default()
                .compression_method(zip::CompressionMethod::Deflated)
                .large_file(bytes.len() as u64 >= u32::MAX as u64);
            zip.start_file(format!("{member}.npy"), options).map_err(zip_err)?;
            zip.write_all(&bytes).map_err(|e| io_error(path, e))
        };

        let color = self.steps.iter().flat_map(|s| s.map.color.iter().copied()).collect();
        add("color", npy::Array::new(vec![n, rows, cols, 3], npy::Data::U1(color)))?;
        let height = self.steps.iter().flat_map(|s| s.map.height.iter().copied()).collect();
        add("height", npy::Array::new(vec![n, rows, cols], npy::Data::F4(height)))?;
        let action = self
            .steps
            .iter()
            .flat_map(|s| s.action.as_ref().map_or([f64::NAN; 14], action_row))
            .collect();
        add("action", npy::Array::new(vec![n, 14], npy::Data::F8(action)))?;
        let reward = self.steps.iter().map(|s| s.reward).collect();
        add("reward", npy::Array::new(vec![n], npy::Data::F8(reward)))?;

        let info: Vec<Option<&Info>> = self.steps.iter().map(|s| s.info.as_ref()).collect();
        let info =
            serde_json::to_vec(&info).map_err(|e| dataset_error(path, format!("info: {e}")))?;
        add("info", npy::Array::new(vec![info.len()], npy::Data::U1(info)))?;
        let meta = Meta {
            format: FORMAT_NAME.into(),
            version: FORMAT_VERSION,
            task: self.task.clone(),
            split: self.split,
            seed: self.seed,
            bounds: [AGENT.x, AGENT.y, AGENT.z],
            pixel_size: AGENT.pixel_size,
            total_reward: self.total_reward(),
        };
        let meta =
            serde_json::to_vec(&meta).map_err(|e| dataset_error(path, format!("meta: {e}")))?;
        add("meta", npy::Array::new(vec![meta.len()], npy::Data::U1(meta)))?;

        if self.steps[0].raw.is_some() {
            let raws = || self.steps.iter().filter_map(|s| s.raw.as_ref());
            let shape = vec![n, RAW_CAMERAS, RAW_HEIGHT, RAW_WIDTH];
            let color = raws().flat_map(|r| r.color.iter().copied()).collect();
            let mut color_shape = shape.clone();
            color_shape.push(3);
            add("raw_color", npy::Array::new(color_shape, npy::Data::U1(color)))?;
            let depth = raws().flat_map(|r| r.depth.iter().copied()).collect();
            add("raw_depth", npy::Array::new(shape, npy::Data::F4(depth)))?;
        }

        let writer = zip.finish().map_err(zip_err)?;
        // flushed here; synced and renamed by `write_atomic_with`
        writer.into_inner().map_err(|e| io_error(path, e.into_error()))?;
        Ok(())
    }

    /// Reads an episode written by [`Episode::write_npz`]; errors name the file and the member
    /// or field that is missing, malformed or inconsistent.
    pub fn read_npz(path: &Path) -> Result<Self, EpisodeError> {
        let file = std::fs::File::open(path).map_err(|e| io_error(path, e))?;
        let mut zip = zip::ZipArchive::new(std::io::BufReader::new(file))
            .map_err(|e| dataset_error(path, format!("not a readable npz archive: {e}")))?;
        let names: Vec<String> = zip.file_names().map(str::to_owned).collect();
        let mut member = |name: &str| -> Result<npy::Array, EpisodeError> {
            let mut entry = zip
                .by_name(&format!("{name}.npy"))
                .map_err(|e| dataset_error(path, format!("{name}.npy: {e}")))?;
            let mut bytes = Vec::new();
            entry
                .read_to_end(&mut bytes)
                .map_err(|e| dataset_error(path, format!("{name}.npy: {e}")))?;
            npy::decode(&bytes).map_err(|m| dataset_error(path, format!("{name}.npy: {m}")))
        };
        let err = |m: String| dataset_error(path, m);

        let meta = member("meta")?.into_u1().map_err(|m| err(format!("meta.npy: {m}")))?;
        let meta: Meta =
            serde_json::from_slice(&meta).map_err(|e| err(format!("meta.npy: bad JSON: {e}")))?;
        if meta.format != FORMAT_NAME || meta.version != FORMAT_VERSION {
            return Err(err(format!(
                "meta.npy: format {:?} version {}, expected {FORMAT_NAME:?} version \
                 {FORMAT_VERSION}",
                meta.format, meta.version
            )));
        }

        let height = member("height")?;
        let [n, rows, cols] = height.shape[..] else {
            return Err(err(format!(
                "height.npy: shape {:?}, expected (T+1, rows, cols)",
                height.shape
            )));
        };
        if n == 0 || rows == 0 || cols == 0 {
            return Err(err(format!("height.npy: empty shape {:?}", height.shape)));
        }
        let height = height.into_f4().map_err(|m| err(format!("height.npy: {m}")))?;
        let color = member("color")?;
        let color =
            color.expect(&[n, rows, cols, 3]).map_err(|m| err(format!("color.npy: {m}")))?;
        let color = color.into_u1().map_err(|m| err(format!("color.npy: {m}")))?;
        let action = member("action")?;
        let action = action.expect(&[n, 14]).map_err(|m| err(format!("action.npy: {m}")))?;
        let action = action.into_f8().map_err(|m| err(format!("action.npy: {m}")))?;
        let reward = member("reward")?;
        let reward = reward.expect(&[n]).map_err(|m| err(format!("reward.npy: {m}")))?;
        let reward = reward.into_f8().map_err(|m| err(format!("reward.npy: {m}")))?;
        let info = member("info")?.into_u1().map_err(|m| err(format!("info.npy: {m}")))?;
        let info: Vec<Option<Info>> =
            serde_json::from_slice(&info).map_err(|e| err(format!("info.npy: bad JSON: {e}")))?;
        if info.len() != n {
            return Err(err(format!("info.npy: {} entries, expected {n}", info.len())));
        }

        let raw_pixels = RAW_CAMERAS * RAW_HEIGHT * RAW_WIDTH;
        let has_raw = names.iter().any(|m| m == "raw_color.npy" || m == "raw_depth.npy");
        let raw = if has_raw {
            let shape = [n, RAW_CAMERAS, RAW_HEIGHT, RAW_WIDTH];
            let c = member("raw_color")?;
            let c = c.expect(&[n, RAW_CAMERAS, RAW_HEIGHT, RAW_WIDTH, 3]);
            let c =
                c.and_then(npy::Array::into_u1).map_err(|m| err(format!("raw_color.npy: {m}")))?;
            let d = member("raw_depth")?;
            let d = d.expect(&shape).and_then(npy::Array::into_f4);
            let d = d.map_err(|m| err(format!("raw_depth.npy: {m}")))?;
            Some((c, d))
        } else {
            None
        };

        let pixels = rows * cols;
        let mut steps = Vec::with_capacity(n);
        for (k, info) in info.into_iter().enumerate() {
            let row = &action[k * 14..(k + 1) * 14];
            let action = if k + 1 == n {
                if !row.iter().all(|v| v.is_nan()) {
                    return Err(err(format!("action.npy: row {k} (final entry) is not all NaN")));
                }
                None
            } else {
                if row.iter().any(|v| v.is_nan()) {
                    return Err(err(format!("action.npy: row {k} contains NaN")));
                }
                Some(action_from_row(row))
            };
            let raw = raw.as_ref().map(|(c, d)| RawImages {
                color: c[k * raw_pixels * 3..(k + 1) * raw_pixels * 3].to_vec(),
                depth: d[k * raw_pixels..(k + 1) * raw_pixels].to_vec(),
            });
            steps.push(Step {
                map: Heightmap {
                    rows,
                    cols,
                    color: color[k * pixels * 3..(k + 1) * pixels * 3].to_vec(),
                    height: height[k * pixels..(k + 1) * pixels].to_vec(),
                },
                action,
                reward: reward[k],
                info,
                raw,
            });
        }
        let episode =
            Self { task: meta.task, split: meta.split, seed: meta.seed, rows, cols, steps };
        episode.validate(path)?;
        let total = episode.total_reward();
        if (total - meta.total_reward).abs() > 1e-9 {
            return Err(err(format!(
                "meta.npy: total_reward {} but the rewards sum to {total}",
                meta.total_reward
            )));
        }
        Ok(episode)
    }
}

/// Rounding allowed beyond a step reward's `[-1, 1]`: a reward is the change of the episode's
/// progress, which lies in `[0, 1]` (docs/benchmark.md §7.3), so it may be negative.
pub const REWARD_SLACK: f64 = 1e-9;

/// Largest deviation of a quaternion's norm from 1 that counts as a unit quaternion.
pub const UNIT_QUATERNION_TOLERANCE: f64 = 1e-6;

/// Checks the values of one entry (docs/benchmark.md §10.1): heights finite and within the
/// agent workspace's height span `[0, z1 − z0]` (the fusion drops points outside it), the
/// action's poses finite with unit quaternions and positions inside [`AGENT`]'s bounds, the
/// reward finite and in `[-1, 1]` ([`REWARD_SLACK`]). Colours are `u8`, in range by their type. The error names
/// the field and, for a map, the first offending pixel.
fn check_values(step: &Step) -> Result<(), String> {
    let span = (AGENT.z[1] - AGENT.z[0]) as f32;
    if let Some((i, h)) = step
        .map
        .height
        .iter()
        .enumerate()
        .find(|(_, h)| !(h.is_finite() && (0.0..=span).contains(*h)))
    {
        return Err(format!(
            "map.height: {h} at pixel (row {}, col {}); heights are metres above the workspace \
             floor, finite and in [0, {span}]",
            i / step.map.cols,
            i % step.map.cols
        ));
    }
    if !(step.reward.is_finite() && step.reward.abs() <= 1.0 + REWARD_SLACK) {
        return Err(format!("reward: {}; a step's reward is finite and in [-1, 1]", step.reward));
    }
    let Some(action) = &step.action else { return Ok(()) };
    for (name, pose) in [("pose0", &action.pose0), ("pose1", &action.pose1)] {
        let q = pose.orientation;
        if q.iter().any(|v| !v.is_finite()) {
            return Err(format!("action.{name}.orientation: {q:?} is not finite"));
        }
        let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        if (norm - 1.0).abs() > UNIT_QUATERNION_TOLERANCE {
            return Err(format!(
                "action.{name}.orientation: {q:?} has norm {norm}, not a unit quaternion"
            ));
        }
        let bounds = [("x", AGENT.x), ("y", AGENT.y), ("z", AGENT.z)];
        for ((axis, [lo, hi]), v) in bounds.into_iter().zip(pose.position) {
            if !(v.is_finite() && (lo..=hi).contains(&v)) {
                return Err(format!(
                    "action.{name}.position: {axis} = {v} m is outside the workspace \
                     [{lo}, {hi}] (docs/benchmark.md §1)"
                ));
            }
        }
    }
    Ok(())
}

/// The 14 numbers of an action row.
fn action_row(a: &PickPlace) -> [f64; 14] {
    let mut row = [0.0; 14];
    row[0..3].copy_from_slice(&a.pose0.position);
    row[3..7].copy_from_slice(&a.pose0.orientation);
    row[7..10].copy_from_slice(&a.pose1.position);
    row[10..14].copy_from_slice(&a.pose1.orientation);
    row
}

/// The action of a 14-number row.
fn action_from_row(row: &[f64]) -> PickPlace {
    let pose =
        |r: &[f64]| Pose { position: [r[0], r[1], r[2]], orientation: [r[3], r[4], r[5], r[6]] };
    PickPlace { pose0: pose(&row[0..7]), pose1: pose(&row[7..14]) }
}
