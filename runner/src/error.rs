//! The error type of the run loops, with the context of what was being done when a lower
//! layer failed ("reading data/x-train/000002.npz: ...").
//!
//! A lower crate's error converts into [`RunError`] with `?`; [`Context`] adds what the loop
//! was doing in front of it (`RunError::Context`, whose message is `what: cause`, the cause
//! kept as a value to match on). A printed error thus reads every level once, whether it is
//! printed by itself or inside an `anyhow::Error` (`{:#}`, as the `tptf` binary prints).
//! [`bail!`] refuses an input with a message.

use tptf_core::CoreError;
use tptf_episode::EpisodeError;

/// `Result` with [`RunError`].
pub type Result<T, E = RunError> = std::result::Result<T, E>;

/// What can go wrong in a run loop.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    /// A model, agent, checkpoint or sampler operation failed.
    #[error(transparent)]
    Core(#[from] CoreError),
    /// The simulator bridge failed (a worker, a protocol message, a fusion).
    #[error(transparent)]
    Bridge(#[from] ravens_bridge::BridgeError),
    /// A dataset, episode file or atomic write failed.
    #[error(transparent)]
    Episode(#[from] EpisodeError),
    /// A libtorch operation failed.
    #[error(transparent)]
    Torch(#[from] tch::TchError),
    /// A file system operation failed (the context says on which path).
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// JSON could not be read or written.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// YAML could not be read or written.
    #[error(transparent)]
    Yaml(#[from] serde_yaml::Error),
    /// A number in a text file did not parse (the context says which file and field).
    #[error(transparent)]
    ParseFloat(#[from] std::num::ParseFloatError),
    /// An integer in a text file did not parse (the context says which file and field).
    #[error(transparent)]
    ParseInt(#[from] std::num::ParseIntError),
    /// An input the loops refuse: a config field, a run directory, an argument. The message
    /// names the file and field at fault.
    #[error("{0}")]
    Invalid(String),
    /// `what` failed because of `cause` (printed as `what: cause`).
    #[error("{what}: {cause}")]
    Context {
        /// What was being done.
        what: String,
        /// Why it failed.
        cause: Box<RunError>,
    },
}

impl RunError {
    /// An [`RunError::Invalid`] with this message.
    pub fn invalid(message: impl std::fmt::Display) -> Self {
        RunError::Invalid(message.to_string())
    }
}

/// A JSON document that does not fit its type, with the path of the field at fault
/// (`rows[2].median_s: invalid type ...`).
impl From<serde_path_to_error::Error<serde_json::Error>> for RunError {
    fn from(e: serde_path_to_error::Error<serde_json::Error>) -> Self {
        RunError::Invalid(e.to_string())
    }
}

/// Adds what was being done to an error (or to a missing value).
pub trait Context<T> {
    /// Wraps the error in a [`RunError::Context`] saying `what`.
    fn context(self, what: impl std::fmt::Display) -> Result<T>;
    /// [`Context::context`] with the message built only on failure.
    fn with_context<D: std::fmt::Display>(self, what: impl FnOnce() -> D) -> Result<T>;
}

impl<T, E: Into<RunError>> Context<T> for std::result::Result<T, E> {
    fn context(self, what: impl std::fmt::Display) -> Result<T> {
        self.map_err(|e| RunError::Context { what: what.to_string(), cause: Box::new(e.into()) })
    }

    fn with_context<D: std::fmt::Display>(self, what: impl FnOnce() -> D) -> Result<T> {
        self.map_err(|e| RunError::Context { what: what().to_string(), cause: Box::new(e.into()) })
    }
}

impl<T> Context<T> for Option<T> {
    fn context(self, what: impl std::fmt::Display) -> Result<T> {
        self.ok_or_else(|| RunError::invalid(what))
    }

    fn with_context<D: std::fmt::Display>(self, what: impl FnOnce() -> D) -> Result<T> {
        self.ok_or_else(|| RunError::invalid(what()))
    }
}

/// Returns a [`RunError::Invalid`] with a `format!` message.
#[macro_export]
macro_rules! bail {
    ($($arg:tt)*) => {
        return Err($crate::error::RunError::Invalid(format!($($arg)*)))
    };
}
pub use crate::bail;

#[cfg(test)]
mod tests {
    use super::*;

    fn read(path: &str) -> Result<String> {
        std::fs::read_to_string(path).with_context(|| format!("reading {path}"))
    }

    #[test]
    fn context_says_each_level_once_in_order() {
        let e = read("/nonexistent/tptf").context("loading the run").unwrap_err();
        let text = e.to_string();
        assert!(text.starts_with("loading the run: reading /nonexistent/tptf: "), "{text}");
        assert!(text.contains("No such file"), "{text}");
        assert!(std::error::Error::source(&e).is_none(), "the cause is in the message only");
        let RunError::Context { cause, .. } = e else { panic!("not a context: {e:?}") };
        assert!(matches!(*cause, RunError::Context { .. }));
        // Inside anyhow (as the binary prints) nothing is said twice.
        let wrapped = format!("{:#}", anyhow::Error::new(RunError::invalid("x")).context("y"));
        assert_eq!(wrapped, "y: x");
    }

    #[test]
    fn bail_returns_an_invalid_input_with_its_message() {
        fn refuse(n: usize) -> Result<()> {
            if n == 0 {
                bail!("field `data.test_episodes` must be at least 1, got {n}");
            }
            Ok(())
        }
        assert!(matches!(refuse(0), Err(RunError::Invalid(m)) if m.contains("data.test_episodes")));
        assert!(refuse(1).is_ok());
    }
}
