//! Error type of the episode crate: every variant names the file or field involved.

use std::path::PathBuf;

/// Errors reading or writing the benchmark's data.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EpisodeError {
    /// An I/O operation failed.
    #[error("{path}: {source}")]
    Io {
        /// The file involved.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A dataset file is missing, malformed or inconsistent, or an episode cannot be written.
    #[error("dataset file {path}: {message}")]
    Dataset {
        /// The episode file involved.
        path: PathBuf,
        /// What is wrong, naming the array or field.
        message: String,
    },
    /// Another process holds the directory's lock.
    #[error("{dir} is locked by {holder}: one writer per directory (wait for it, or stop it)")]
    Locked {
        /// The locked directory.
        dir: PathBuf,
        /// The holder, as its lock file names it (PID and command).
        holder: String,
    },
    /// A value given by name (a split, a task) is not one of the valid ones.
    #[error("invalid `{field}`: {reason}")]
    Invalid {
        /// The field, as a dotted path.
        field: String,
        /// Why it is invalid.
        reason: String,
    },
}

impl EpisodeError {
    pub(crate) fn dataset(path: &std::path::Path, message: impl Into<String>) -> Self {
        Self::Dataset { path: path.to_path_buf(), message: message.into() }
    }

    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        Self::Io { path: path.to_path_buf(), source }
    }
}
