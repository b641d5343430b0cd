//! Errors of the bridge: every one names the worker and, when known, the task and seed.

use std::path::PathBuf;

/// Where in the benchmark an error happened: a task and seed, when an episode was running.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Episode {
    /// Task name.
    pub task: Option<String>,
    /// Episode seed.
    pub seed: Option<u64>,
}

impl std::fmt::Display for Episode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (&self.task, self.seed) {
            (Some(task), Some(seed)) => write!(f, "{task} seed {seed}"),
            (Some(task), None) => write!(f, "{task}"),
            _ => write!(f, "no episode"),
        }
    }
}

/// What can go wrong while driving the simulator.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// The worker process could not be started.
    #[error("cannot start simulator worker `{python} -m ravens_sim worker` (set TPTF_PYTHON or run `make setup`): {source}")]
    Spawn {
        /// The Python interpreter tried.
        python: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The worker process exited or closed its streams (crash, kill, out of memory).
    #[error("simulator worker pid {pid} died ({episode}): {message}")]
    Died {
        /// Process ID of the dead worker.
        pid: u32,
        /// The episode it was running.
        episode: Episode,
        /// What was observed (EOF, broken pipe, exit status).
        message: String,
    },
    /// Python raised an exception while serving a request; the worker is still usable.
    #[error("simulator error in {episode} ({kind}): {message}")]
    Python {
        /// The episode it was running.
        episode: Episode,
        /// The exception's type name.
        kind: String,
        /// The exception's message.
        message: String,
        /// The Python traceback.
        traceback: String,
    },
    /// The worker sent something that does not follow the protocol.
    #[error("protocol error from simulator worker pid {pid} ({episode}): {message}")]
    Protocol {
        /// Process ID of the worker.
        pid: u32,
        /// The episode it was running.
        episode: Episode,
        /// What was wrong.
        message: String,
    },
    /// The worker imports `ravens_sim` source other than the tree this crate was built from
    /// (`build.rs`), so its episodes would not be the ones this binary's results claim.
    #[error(
        "the simulator worker's ravens_sim at {package} has source digest {theirs:.12}, \
             this binary was built with {ours:.12}: rebuild the binary from that tree, or start \
             the worker from the binary's own source (e.g. PYTHONPATH=<a checkout of the \
             binary's commit>/ravens_bridge/python)"
    )]
    SourceMismatch {
        /// Where the worker's `ravens_sim` is.
        package: String,
        /// The worker's source digest.
        theirs: String,
        /// The digest this crate was built with ([`crate::SIM_SOURCE_DIGEST`]).
        ours: String,
    },
    /// A job kept killing its workers.
    #[error("{episode}: simulator worker died {attempts} times in a row; last: {last}")]
    RestartsExhausted {
        /// The job's episode.
        episode: Episode,
        /// How many attempts were made.
        attempts: usize,
        /// The last death.
        last: Box<BridgeError>,
    },
    /// Anything else a job run on the pool reports (e.g. a model or file error).
    #[error("{0}")]
    Job(String),
}

impl BridgeError {
    /// True when the worker process is gone and must be restarted.
    pub fn is_worker_death(&self) -> bool {
        matches!(self, BridgeError::Died { .. })
    }
}
