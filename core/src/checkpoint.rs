//! Training checkpoints: where their files live, what the JSON half holds, which are complete,
//! and how they are written and read (docs/benchmark.md §12.7 for what is trained).
//!
//! A checkpoint at iteration N of a run directory is three files under `checkpoints/`:
//!
//! * `iter-NNNNNN.safetensors`: the model's weights;
//! * `iter-NNNNNN.adam.safetensors`: Adam's moments and step count ([`crate::optim`]);
//! * `iter-NNNNNN.json`: [`CheckpointState`], written last, so that its presence marks a
//!   complete checkpoint. It records the size and SHA-256 of the two files it completes
//!   ([`FileDigest`]); [`load`] and [`load_weights_verified`] check them before reading the
//!   tensors and refuse a file that differs (a flipped bit, a truncated or half-synced copy),
//!   naming it. A marker written before digests existed records none: such a checkpoint
//!   loads as before, reported as [`Verification::Unrecorded`] for the caller to warn about.
//!
//! Every file is written atomically ([`tptf_episode::atomic`]). On CPU, a run resumed from a
//! checkpoint writes bit-identical later checkpoints: all sampling randomness is the
//! checkpointed [`Rng`], libtorch's generator is used only for the initial weights.

use crate::optim::Adam;
use crate::rng::Rng;
use crate::CoreError;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};
use tch::nn;

/// Size and SHA-256 of one file of a checkpoint, as its marker records them.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FileDigest {
    /// Size in bytes.
    pub bytes: u64,
    /// SHA-256 of the contents, lower-case hex.
    pub sha256: String,
}

impl FileDigest {
    /// Reads `path` and digests it; errors name the file.
    pub fn of_file(path: &Path) -> Result<Self, CoreError> {
        let io = |source| CoreError::Io { path: path.into(), source };
        let mut file = std::fs::File::open(path).map_err(io)?;
        let mut hasher = Sha256::new();
        let mut buffer = vec![0u8; 1 << 20];
        let mut bytes = 0u64;
        loop {
            let n = file.read(&mut buffer).map_err(io)?;
            if n == 0 {
                break;
            }
            hasher.update(&buffer[..n]);
            bytes += n as u64;
        }
        let sha256 = hasher.finalize().iter().map(|b| format!("{b:02x}")).collect();
        Ok(Self { bytes, sha256 })
    }
}

/// Whether a loaded checkpoint file was checked against its marker.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verification {
    /// The file's size and SHA-256 are those its marker records.
    Verified,
    /// The marker predates digests: the file was loaded unchecked.
    Unrecorded,
}

/// The JSON half of a checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckpointState {
    /// Iterations done.
    pub iteration: u64,
    /// The sampler's generator after `iteration` iterations.
    pub rng: Rng,
    /// The run's episode subset (seeds), in draw order (empty in a multi-task run).
    pub demos: Vec<u64>,
    /// The multi-task sampler's whole state (absent in a single-task run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub multi_task: Option<crate::sampler::MultiTaskSampler>,
    /// Mean pick loss since the previous checkpoint.
    pub mean_pick_loss: f64,
    /// Mean place loss since the previous checkpoint.
    pub mean_place_loss: f64,
    /// Size and SHA-256 of the weights and Adam files, by file name. [`save`] fills it in
    /// (whatever the caller's state holds); empty in markers written before digests.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub files: BTreeMap<String, FileDigest>,
}

impl CheckpointState {
    /// The digest the marker records for `file` (one of its checkpoint's files), if any.
    pub fn digest_of(&self, file: &Path) -> Option<&FileDigest> {
        self.files.get(&file_key(file))
    }
}

/// Paths of one checkpoint's three files.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CheckpointPaths {
    /// Weights.
    pub weights: PathBuf,
    /// Adam state.
    pub adam: PathBuf,
    /// JSON state (the completion marker).
    pub state: PathBuf,
}

impl CheckpointPaths {
    /// The files of the checkpoint at `iteration` in `run_dir`.
    pub fn new(run_dir: &Path, iteration: u64) -> Self {
        let dir = checkpoint_dir(run_dir);
        Self {
            weights: dir.join(format!("iter-{iteration:06}.safetensors")),
            adam: dir.join(format!("iter-{iteration:06}.adam.safetensors")),
            state: dir.join(format!("iter-{iteration:06}.json")),
        }
    }
}

/// The iterations a run of `iterations` checkpoints at: every `interval`, and the last one.
pub fn schedule(iterations: u64, interval: u64) -> Vec<u64> {
    let interval = interval.max(1);
    let mut its: Vec<u64> = (1..=iterations / interval).map(|k| k * interval).collect();
    if its.last() != Some(&iterations) {
        its.push(iterations);
    }
    its
}

/// `run_dir/checkpoints`.
pub fn checkpoint_dir(run_dir: &Path) -> PathBuf {
    run_dir.join("checkpoints")
}

/// Iterations of the complete checkpoints (those with their JSON marker) in `run_dir`,
/// ascending; none when the directory does not exist yet.
pub fn complete(run_dir: &Path) -> Result<Vec<u64>, CoreError> {
    let dir = checkpoint_dir(run_dir);
    if !dir.exists() {
        return Ok(Vec::new());
    }
    let io = |source| CoreError::Io { path: dir.clone(), source };
    let mut its = Vec::new();
    for entry in std::fs::read_dir(&dir).map_err(io)? {
        let name = entry.map_err(io)?.file_name().to_string_lossy().into_owned();
        if let Some(it) = name.strip_prefix("iter-").and_then(|r| r.strip_suffix(".json")) {
            if let Ok(it) = it.parse::<u64>() {
                its.push(it);
            }
        }
    }
    its.sort_unstable();
    Ok(its)
}

/// Reads a checkpoint's JSON state; errors name the file.
pub fn read_state(path: &Path) -> Result<CheckpointState, CoreError> {
    let text = std::fs::read_to_string(path)
        .map_err(|source| CoreError::Io { path: path.into(), source })?;
    serde_json::from_str(&text).map_err(|e| CoreError::CheckpointContent {
        path: path.into(),
        message: format!("bad JSON state: {e}"),
    })
}

/// Saves `vs` as a `.safetensors` file, atomically.
pub fn save_weights(vs: &nn::VarStore, path: &Path) -> Result<(), CoreError> {
    tptf_episode::write_atomic_with(path, |tmp| {
        vs.save(tmp).map_err(|source| CoreError::Checkpoint { path: path.into(), source })
    })
}

/// Loads a `.safetensors` file into `vs`; every variable must be present.
pub fn load_weights(vs: &mut nn::VarStore, path: &Path) -> Result<(), CoreError> {
    vs.load(path).map_err(|source| CoreError::Checkpoint { path: path.into(), source })
}

/// The name a marker records a file under (its file name).
fn file_key(path: &Path) -> String {
    path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
}

/// Checks `file` against the digest `state` (read from `marker`) records for it.
pub fn verify_file(
    state: &CheckpointState,
    marker: &Path,
    file: &Path,
) -> Result<Verification, CoreError> {
    if state.files.is_empty() {
        return Ok(Verification::Unrecorded);
    }
    let key = file_key(file);
    let Some(expected) = state.files.get(&key) else {
        return Err(CoreError::CheckpointContent {
            path: marker.into(),
            message: format!("records no digest for {key}"),
        });
    };
    let found = FileDigest::of_file(file)?;
    if &found != expected {
        return Err(CoreError::CheckpointContent {
            path: file.into(),
            message: format!(
                "{} bytes with SHA-256 {}, but its marker {} records {} bytes with SHA-256 {}: \
                 the file is corrupt or not the one this checkpoint wrote",
                found.bytes,
                found.sha256,
                marker.display(),
                expected.bytes,
                expected.sha256
            ),
        });
    }
    Ok(Verification::Verified)
}

/// Writes a complete checkpoint: weights, Adam's state, then the JSON marker with both
/// files' digests ([`CheckpointState::files`]).
pub fn save(
    paths: &CheckpointPaths,
    vs: &nn::VarStore,
    adam: &Adam,
    state: &CheckpointState,
) -> Result<(), CoreError> {
    let written = (|| {
        save_weights(vs, &paths.weights)?;
        adam.save(&paths.adam)?;
        let mut state = state.clone();
        state.files = BTreeMap::new();
        for file in [&paths.weights, &paths.adam] {
            state.files.insert(file_key(file), FileDigest::of_file(file)?);
        }
        let json = serde_json::to_string_pretty(&state).map_err(|e| {
            CoreError::CheckpointContent { path: paths.state.clone(), message: e.to_string() }
        })? + "\n";
        tptf_episode::write_atomic(&paths.state, json.as_bytes())?;
        Ok(())
    })();
    if written.is_err() {
        // No marker, so not a checkpoint: leave no part of it behind (a full disk, say).
        let _ = std::fs::remove_file(&paths.weights);
        let _ = std::fs::remove_file(&paths.adam);
    }
    written
}

/// Loads a complete checkpoint into `vs` and `adam`, each file checked against its marker
/// first ([`verify_file`]); returns its JSON state (whose empty [`CheckpointState::files`]
/// says the files were not checked).
pub fn load(
    paths: &CheckpointPaths,
    vs: &mut nn::VarStore,
    adam: &mut Adam,
) -> Result<CheckpointState, CoreError> {
    let state = read_state(&paths.state)?;
    verify_file(&state, &paths.state, &paths.weights)?;
    verify_file(&state, &paths.state, &paths.adam)?;
    load_weights(vs, &paths.weights)?;
    adam.load(&paths.adam)?;
    Ok(state)
}

/// Loads only the weights of a complete checkpoint into `vs` (for acting), checked against
/// the marker first; returns the marker's digest of them (`None` for a marker without
/// digests) and whether they were verified.
pub fn load_weights_verified(
    paths: &CheckpointPaths,
    vs: &mut nn::VarStore,
) -> Result<(Option<FileDigest>, Verification), CoreError> {
    let state = read_state(&paths.state)?;
    let verification = verify_file(&state, &paths.state, &paths.weights)?;
    load_weights(vs, &paths.weights)?;
    Ok((state.digest_of(&paths.weights).cloned(), verification))
}
