//! The on-disk demonstration format (Ravens spec §10).
//!
//! One episode (spec §10.1) is one deflate-compressed `.npz` file, readable by
//! `numpy.load(path)`, named by its seed ([`episode_file_name`]). An episode with T actions
//! stores T + 1 entries: entry k holds the observation before action k, action k, the reward of
//! action k − 1 (0 for k = 0) and the info after action k − 1 (none for k = 0); the final entry
//! has no action. Unlike the original pickles (spec §10.2) the observation is stored already
//! fused (spec §12.1), with the three raw camera images optional.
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

use crate::decode::{PickPlace, Pose};
use crate::workspace::AGENT;
use crate::CoreError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// Number of cameras of the raw images (front, left, right; spec §3).
pub const RAW_CAMERAS: usize = 3;
/// Rows of one raw camera image.
pub const RAW_HEIGHT: usize = 480;
/// Columns of one raw camera image.
pub const RAW_WIDTH: usize = 640;

/// Value of the `format` field of an episode's metadata.
pub const FORMAT_NAME: &str = "tptf-episode";
/// Version of the episode format written by [`Episode::write_npz`].
pub const FORMAT_VERSION: u32 = 1;

/// The state of one object in an info dictionary (spec §2.8).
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

/// One entry of an episode (spec §10.1).
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// Fused colour map, row-major `(rows, cols, 3)`.
    pub color: Vec<u8>,
    /// Fused height map in metres, row-major `(rows, cols)`.
    pub height: Vec<f32>,
    /// The action taken from this observation; `None` exactly for the final entry.
    pub action: Option<PickPlace>,
    /// Reward of the previous action (0 for the first entry).
    pub reward: f64,
    /// Info after the previous action (`None` for the first entry).
    pub info: Option<Info>,
    /// The raw camera images, when stored.
    pub raw: Option<RawImages>,
}

/// Which half of the benchmark an episode belongs to (spec §10.1: even seeds train, odd test).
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
    type Err = CoreError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "train" => Ok(Split::Train),
            "test" => Ok(Split::Test),
            other => {
                Err(CoreError::config("split", format!("expected train or test, got {other:?}")))
            }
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
    /// Heightmap rows.
    pub rows: usize,
    /// Heightmap columns.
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

/// File name of the episode collected with `seed`: `{seed:06}.npz`.
pub fn episode_file_name(seed: u64) -> String {
    format!("{seed:06}.npz")
}

/// The seed named by an episode file name, if it is one.
fn parse_episode_file_name(name: &str) -> Option<u64> {
    let digits = name.strip_suffix(".npz")?;
    if digits.len() < 6 || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let seed = digits.parse().ok()?;
    (episode_file_name(seed) == name).then_some(seed)
}

fn dataset_error(path: &Path, message: impl Into<String>) -> CoreError {
    CoreError::Dataset { path: path.to_path_buf(), message: message.into() }
}

fn io_error(path: &Path, source: std::io::Error) -> CoreError {
    CoreError::Io { path: path.to_path_buf(), source }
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
    fn validate(&self, path: &Path) -> Result<(), CoreError> {
        let err = |m: String| Err(dataset_error(path, m));
        if self.steps.is_empty() {
            return err("steps: an episode needs at least the final entry".into());
        }
        if self.rows == 0 || self.cols == 0 {
            return err(format!("rows/cols: empty grid {}x{}", self.rows, self.cols));
        }
        let pixels = self.rows * self.cols;
        let raw_pixels = RAW_CAMERAS * RAW_HEIGHT * RAW_WIDTH;
        let with_raw = self.steps[0].raw.is_some();
        let last = self.steps.len() - 1;
        for (k, step) in self.steps.iter().enumerate() {
            if step.color.len() != pixels * 3 {
                return err(format!(
                    "steps[{k}].color: {} values, expected {}x{}x3 = {}",
                    step.color.len(),
                    self.rows,
                    self.cols,
                    pixels * 3
                ));
            }
            if step.height.len() != pixels {
                return err(format!(
                    "steps[{k}].height: {} values, expected {}x{} = {pixels}",
                    step.height.len(),
                    self.rows,
                    self.cols
                ));
            }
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
        Ok(())
    }

    /// Writes the episode to `path` as a compressed `.npz` file.
    ///
    /// The shapes are validated first (the error names the offending field), then the file is
    /// written to the hidden sibling `.<name>.tmp`, synced and renamed over `path`, so a reader
    /// never sees a partial file and a failed write leaves no file at `path`. The metadata's
    /// bounds and pixel size are those of [`AGENT`], the grid the episodes are fused on.
    pub fn write_npz(&self, path: &Path) -> Result<(), CoreError> {
        self.validate(path)?;
        let name = path
            .file_name()
            .ok_or_else(|| dataset_error(path, "the path has no file name"))?
            .to_string_lossy();
        let tmp = path.with_file_name(format!(".{name}.tmp"));
        let result = self
            .write_members(&tmp)
            .and_then(|()| std::fs::rename(&tmp, path).map_err(|e| io_error(path, e)));
        if result.is_err() {
            let _ = std::fs::remove_file(&tmp);
        }
        result
    }

    /// Writes every member to `tmp`.
    fn write_members(&self, tmp: &Path) -> Result<(), CoreError> {
        let file = std::fs::File::create(tmp).map_err(|e| io_error(tmp, e))?;
        let mut zip = zip::ZipWriter::new(std::io::BufWriter::new(file));
        let n = self.steps.len();
        let (rows, cols) = (self.rows, self.cols);
        let zip_err = |e: zip::result::ZipError| dataset_error(tmp, format!("zip: {e}"));

        let mut add = |member: &str, array: npy::Array| -> Result<(), CoreError> {
            let bytes = npy::encode(&array);
            let options = zip::write::SimpleFileOptions::default()
                .compression_method(zip::CompressionMethod::Deflated)
                .large_file(bytes.len() as u64 >= u32::MAX as u64);
            zip.start_file(format!("{member}.npy"), options).map_err(zip_err)?;
            zip.write_all(&bytes).map_err(|e| io_error(tmp, e))
        };

        let color = self.steps.iter().flat_map(|s| s.color.iter().copied()).collect();
        add("color", npy::Array::new(vec![n, rows, cols, 3], npy::Data::U1(color)))?;
        let height = self.steps.iter().flat_map(|s| s.height.iter().copied()).collect();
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
            serde_json::to_vec(&info).map_err(|e| dataset_error(tmp, format!("info: {e}")))?;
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
            serde_json::to_vec(&meta).map_err(|e| dataset_error(tmp, format!("meta: {e}")))?;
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
        let file = writer.into_inner().map_err(|e| io_error(tmp, e.into_error()))?;
        file.sync_all().map_err(|e| io_error(tmp, e))
    }

    /// Reads an episode written by [`Episode::write_npz`]; errors name the file and the member
    /// or field that is missing, malformed or inconsistent.
    pub fn read_npz(path: &Path) -> Result<Self, CoreError> {
        let file = std::fs::File::open(path).map_err(|e| io_error(path, e))?;
        let mut zip = zip::ZipArchive::new(std::io::BufReader::new(file))
            .map_err(|e| dataset_error(path, format!("not a readable npz archive: {e}")))?;
        let names: Vec<String> = zip.file_names().map(str::to_owned).collect();
        let mut member = |name: &str| -> Result<npy::Array, CoreError> {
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
                color: color[k * pixels * 3..(k + 1) * pixels * 3].to_vec(),
                height: height[k * pixels..(k + 1) * pixels].to_vec(),
                action,
                reward: reward[k],
                info,
                raw,
            });
        }
        Ok(Self { task: meta.task, split: meta.split, seed: meta.seed, rows, cols, steps })
    }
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

/// A directory of episode files, one per seed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Dataset {
    /// The directory.
    pub dir: PathBuf,
    /// Seeds of the episodes found, ascending.
    pub seeds: Vec<u64>,
}

impl Dataset {
    /// Lists the episode files (`<6 or more digits>.npz`) of `dir`, ignoring anything else
    /// (hidden temporary files included); fails if `dir` cannot be read.
    pub fn open(dir: &Path) -> Result<Self, CoreError> {
        let entries = std::fs::read_dir(dir).map_err(|e| io_error(dir, e))?;
        let mut seeds = Vec::new();
        for entry in entries {
            let entry = entry.map_err(|e| io_error(dir, e))?;
            if let Some(seed) = entry.file_name().to_str().and_then(parse_episode_file_name) {
                seeds.push(seed);
            }
        }
        seeds.sort_unstable();
        Ok(Self { dir: dir.to_path_buf(), seeds })
    }

    /// Path of the episode of `seed`.
    pub fn path(&self, seed: u64) -> PathBuf {
        self.dir.join(episode_file_name(seed))
    }

    /// Reads the episode of `seed`; fails if the file's recorded seed differs.
    pub fn load(&self, seed: u64) -> Result<Episode, CoreError> {
        let path = self.path(seed);
        let episode = Episode::read_npz(&path)?;
        if episode.seed != seed {
            return Err(dataset_error(
                &path,
                format!("meta.npy: seed {} does not match the file name", episode.seed),
            ));
        }
        Ok(episode)
    }
}

/// A minimal reader and writer of `.npy` arrays (format 1.0, C order, little endian).
mod npy {
    const MAGIC: &[u8] = b"\x93NUMPY";

    /// Element data of an array.
    #[derive(Debug, Clone, PartialEq)]
    pub(super) enum Data {
        U1(Vec<u8>),
        F4(Vec<f32>),
        F8(Vec<f64>),
        I8(Vec<i64>),
    }

    impl Data {
        fn descr(&self) -> &'static str {
            match self {
                Data::U1(_) => "|u1",
                Data::F4(_) => "<f4",
                Data::F8(_) => "<f8",
                Data::I8(_) => "<i8",
            }
        }
    }

    /// An n-dimensional array.
    #[derive(Debug, Clone, PartialEq)]
    pub(super) struct Array {
        pub shape: Vec<usize>,
        pub data: Data,
    }

    impl Array {
        pub fn new(shape: Vec<usize>, data: Data) -> Self {
            Self { shape, data }
        }

        pub fn expect(self, shape: &[usize]) -> Result<Self, String> {
            if self.shape != shape {
                return Err(format!("shape {:?}, expected {shape:?}", self.shape));
            }
            Ok(self)
        }

        fn dtype_error(&self, want: &str) -> String {
            format!("dtype {}, expected {want}", self.data.descr())
        }

        pub fn into_u1(self) -> Result<Vec<u8>, String> {
            match self.data {
                Data::U1(v) => Ok(v),
                _ => Err(self.dtype_error("|u1")),
            }
        }

        pub fn into_f4(self) -> Result<Vec<f32>, String> {
            match self.data {
                Data::F4(v) => Ok(v),
                _ => Err(self.dtype_error("<f4")),
            }
        }

        pub fn into_f8(self) -> Result<Vec<f64>, String> {
            match self.data {
                Data::F8(v) => Ok(v),
                _ => Err(self.dtype_error("<f8")),
            }
        }
    }

    /// The `.npy` bytes of an array.
    pub(super) fn encode(array: &Array) -> Vec<u8> {
        let shape = match array.shape.len() {
            1 => format!("({},)", array.shape[0]),
            _ => {
                let dims: Vec<String> = array.shape.iter().map(usize::to_string).collect();
                format!("({})", dims.join(", "))
            }
        };
        let mut header = format!(
            "{{'descr': '{}', 'fortran_order': False, 'shape': {shape}, }}",
            array.data.descr()
        );
        // magic (6) + version (2) + length (2) + header + '\n' is a multiple of 64
        let unpadded = MAGIC.len() + 4 + header.len() + 1;
        header.push_str(&" ".repeat(unpadded.next_multiple_of(64) - unpadded));
        header.push('\n');
        let mut out = Vec::with_capacity(10 + header.len() + data_len(&array.data));
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&[1, 0]);
        out.extend_from_slice(&(header.len() as u16).to_le_bytes());
        out.extend_from_slice(header.as_bytes());
        match &array.data {
            Data::U1(v) => out.extend_from_slice(v),
            Data::F4(v) => v.iter().for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
            Data::F8(v) => v.iter().for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
            Data::I8(v) => v.iter().for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
        }
        out
    }

    fn data_len(data: &Data) -> usize {
        match data {
            Data::U1(v) => v.len(),
            Data::F4(v) => v.len() * 4,
            Data::F8(v) => v.len() * 8,
            Data::I8(v) => v.len() * 8,
        }
    }

    /// The value following `'key':` in a header dictionary.
    fn field<'a>(header: &'a str, key: &str) -> Result<&'a str, String> {
        let pattern = format!("'{key}':");
        let start = header.find(&pattern).ok_or_else(|| format!("header lacks '{key}'"))?;
        Ok(header[start + pattern.len()..].trim_start())
    }

    /// Parses `.npy` bytes (format 1.x, 2.x or 3.x; C order; the four dtypes above).
    pub(super) fn decode(bytes: &[u8]) -> Result<Array, String> {
        if bytes.len() < 10 || &bytes[..6] != MAGIC {
            return Err("not an npy array (bad magic)".into());
        }
        let (header_len, offset): (usize, usize) = match bytes[6] {
            1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
            2 | 3 if bytes.len() >= 12 => {
                (u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize, 12)
            }
            v => return Err(format!("unsupported npy version {v}")),
        };
        let end = offset
            .checked_add(header_len)
            .filter(|&e| e <= bytes.len())
            .ok_or("truncated header")?;
        let header = std::str::from_utf8(&bytes[offset..end]).map_err(|_| "header not UTF-8")?;

        let descr = field(header, "descr")?;
        let descr = descr
            .strip_prefix('\'')
            .and_then(|d| d.get(..3))
            .ok_or_else(|| format!("malformed descr in {header:?}"))?;
        let fortran = field(header, "fortran_order")?;
        if !fortran.starts_with("False") {
            return Err("Fortran-order arrays are not supported".into());
        }
        let shape = field(header, "shape")?;
        let shape = shape
            .strip_prefix('(')
            .and_then(|s| s.split_once(')'))
            .map(|(inner, _)| inner)
            .ok_or_else(|| format!("malformed shape in {header:?}"))?;
        let shape = shape
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(|s| s.parse::<usize>().map_err(|_| format!("bad dimension {s:?}")))
            .collect::<Result<Vec<_>, _>>()?;

        let count =
            shape.iter().try_fold(1usize, |a, &d| a.checked_mul(d)).ok_or("shape overflows")?;
        let item = match descr {
            "|u1" | "<u1" => 1,
            "<f4" => 4,
            "<f8" | "<i8" => 8,
            other => return Err(format!("unsupported dtype {other:?}")),
        };
        let body = &bytes[end..];
        let want = count.checked_mul(item).ok_or("shape overflows")?;
        if body.len() != want {
            return Err(format!(
                "{} data bytes for shape {shape:?} of {descr}, expected {want}",
                body.len()
            ));
        }
        let data = match descr {
            "<f4" => Data::F4(
                body.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect(),
            ),
            "<f8" => Data::F8(
                body.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect(),
            ),
            "<i8" => Data::I8(
                body.chunks_exact(8).map(|c| i64::from_le_bytes(c.try_into().unwrap())).collect(),
            ),
            _ => Data::U1(body.to_vec()),
        };
        Ok(Array { shape, data })
    }
}
