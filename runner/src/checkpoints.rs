//! A run's checkpoints as the loops use them: which one, and loading its weights checked
//! against the digests its marker records ([`tptf_core::checkpoint`]). A checkpoint written
//! before digests existed still loads, with a warning on standard error. [`verify_run`]
//! checks every file of a run's checkpoints at once (`tptf checkpoints verify`), for a run
//! directory copied from another machine before it is evaluated here.

use crate::error::{bail, Context, Result};
use crate::experiment::ExperimentConfig;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;
use tptf_core::checkpoint::{self, CheckpointPaths, FileDigest, Verification};
use tptf_core::Agent;
use tptf_episode::AGENT;

/// The complete checkpoint `iteration` of the run `run`, checked; the last complete one when
/// `None`.
pub fn checkpoint_at(run: &Path, iteration: Option<u64>) -> Result<u64> {
    let complete = checkpoint::complete(run)?;
    Ok(match iteration {
        Some(it) if complete.contains(&it) => it,
        Some(it) => bail!(
            "{}: no complete checkpoint at iteration {it} (complete: {complete:?})",
            run.display()
        ),
        None => *complete
            .last()
            .with_context(|| format!("{} has no complete checkpoint", run.display()))?,
    })
}

/// Says on standard error that the checkpoint whose marker is `marker` records no digests,
/// so its files were loaded unchecked.
pub fn warn_unrecorded(marker: &Path) {
    eprintln!(
        "warning: {} records no file digests (written before checkpoints were checksummed): \
         its files are loaded unchecked",
        marker.display()
    );
}

/// Loads the weights of checkpoint `iteration` of `run` into `agent`, verified against its
/// marker (a mismatch is an error naming the file); returns the marker's digest of them,
/// `None` (with a warning) for a marker without digests.
pub fn load_weights(agent: &mut Agent, run: &Path, iteration: u64) -> Result<Option<FileDigest>> {
    let paths = CheckpointPaths::new(run, iteration);
    let (digest, verification) = agent.load_weights(&paths)?;
    if verification == Verification::Unrecorded {
        warn_unrecorded(&paths.state);
    }
    Ok(digest)
}

/// The agent of `cfg` with the weights of checkpoint `iteration` of the run `run`.
pub fn load_agent(cfg: &ExperimentConfig, run: &Path, iteration: u64) -> Result<Agent> {
    let mut agent = Agent::new(cfg.build_model()?, AGENT).with_precision(cfg.check_precision()?);
    load_weights(&mut agent, run, iteration)?;
    Ok(agent)
}

/// What checking one checkpoint file against its marker found.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case", tag = "status", content = "error")]
pub enum FileStatus {
    /// Size and SHA-256 are those the marker records.
    Verified,
    /// The marker records no digests (written before checkpoints were checksummed).
    Unrecorded,
    /// The file differs from its record, is missing, or the marker cannot be read.
    Failed(String),
}

/// One checkpoint file checked: its path, size, the time reading and digesting it took.
#[derive(Debug, Clone, Serialize)]
pub struct FileCheck {
    /// The checkpoint's iteration.
    pub iteration: u64,
    /// The file checked (its weights or Adam state; the marker when it cannot be read).
    pub file: PathBuf,
    /// Its size in bytes (0 when it cannot be read).
    pub bytes: u64,
    /// Wall seconds spent reading and digesting it.
    pub seconds: f64,
    /// What the check found.
    #[serde(flatten)]
    pub status: FileStatus,
}

/// Checks the files of checkpoint `iteration` of `run` (or of every complete checkpoint when
/// `None`) against the digests their markers record, without loading any tensor. A mismatch
/// is reported in its [`FileCheck`], not returned as an error, so that one call lists every
/// bad file of a copied run; an error means the run has no such checkpoint.
pub fn verify_run(run: &Path, iteration: Option<u64>) -> Result<Vec<FileCheck>> {
    let iterations = match iteration {
        Some(it) => vec![checkpoint_at(run, Some(it))?],
        None => checkpoint::complete(run)?,
    };
    if iterations.is_empty() {
        bail!("{} has no complete checkpoint", run.display());
    }
    let mut checks = Vec::new();
    for it in iterations {
        let paths = CheckpointPaths::new(run, it);
        let state = match checkpoint::read_state(&paths.state) {
            Ok(state) => state,
            Err(e) => {
                checks.push(FileCheck {
                    iteration: it,
                    file: paths.state.clone(),
                    bytes: 0,
                    seconds: 0.0,
                    status: FileStatus::Failed(e.to_string()),
                });
                continue;
            }
        };
        for file in [&paths.weights, &paths.adam] {
            let began = Instant::now();
            let status = match checkpoint::verify_file(&state, &paths.state, file) {
                Ok(Verification::Verified) => FileStatus::Verified,
                Ok(Verification::Unrecorded) => FileStatus::Unrecorded,
                Err(e) => FileStatus::Failed(e.to_string()),
            };
            let seconds = began.elapsed().as_secs_f64();
            let bytes = std::fs::metadata(file).map(|m| m.len()).unwrap_or(0);
            checks.push(FileCheck { iteration: it, file: file.clone(), bytes, seconds, status });
        }
    }
    Ok(checks)
}
