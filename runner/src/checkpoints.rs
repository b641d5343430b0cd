//! A run's checkpoints as the loops use them: which one, and loading its weights checked
//! against the digests its marker records ([`tptf_core::checkpoint`]). A checkpoint written
//! before digests existed still loads, with a warning on standard error.

use crate::error::{bail, Context, Result};
use crate::experiment::ExperimentConfig;
use std::path::Path;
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
