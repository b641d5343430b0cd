//! Error type of the shared crate.

use std::path::PathBuf;

/// Errors raised by the shared transport machinery.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CoreError {
    /// A tensor did not have the shape an operation requires.
    #[error("{what}: expected shape {expected}, got {got:?}")]
    Shape {
        /// Which input was wrong.
        what: &'static str,
        /// A description of the expected shape.
        expected: String,
        /// The shape that was passed.
        got: Vec<i64>,
    },
    /// A configuration value was out of range.
    #[error("invalid config field `{field}`: {reason}")]
    Config {
        /// The offending field, as a dotted path.
        field: String,
        /// Why it is invalid.
        reason: String,
    },
    /// A pixel lies outside the image it indexes.
    #[error("pixel (row {row}, col {col}) is outside a {height}x{width} image")]
    PixelOutOfRange {
        /// Row of the pixel.
        row: i64,
        /// Column of the pixel.
        col: i64,
        /// Image height.
        height: i64,
        /// Image width.
        width: i64,
    },
    /// A rotation label is not one of the model's rotation bins.
    #[error("rotation label {rotation} is outside the model's {n_rotations} rotation bins")]
    RotationOutOfRange {
        /// The label.
        rotation: i64,
        /// The model's bins.
        n_rotations: i64,
    },
    /// Reading or writing a checkpoint failed.
    #[error("checkpoint {path}: {source}")]
    Checkpoint {
        /// The checkpoint file.
        path: PathBuf,
        /// The underlying libtorch error.
        #[source]
        source: tch::TchError,
    },
    /// An I/O operation failed.
    #[error("{path}: {source}")]
    Io {
        /// The file involved.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A checkpoint file is readable but does not hold what the model needs.
    #[error("checkpoint {path}: {message}")]
    CheckpointContent {
        /// The checkpoint file.
        path: PathBuf,
        /// What is wrong, naming the entry or field.
        message: String,
    },
    /// A training step produced a loss that is not finite; no update was made.
    #[error(
        "loss is not finite (pick {pick}, place {place}) on sample {sample} of the batch: {cause}"
    )]
    NonFinite {
        /// Pick loss of the sample.
        pick: f64,
        /// Place loss of the sample.
        place: f64,
        /// Index of the sample in the batch.
        sample: usize,
        /// Where the non-finite value first appears.
        cause: NonFiniteCause,
    },
    /// Reading or writing the benchmark's data failed.
    #[error(transparent)]
    Episode(#[from] tptf_episode::EpisodeError),
    /// Drawing a training sample or an augmentation failed.
    #[error("sampling: {reason}")]
    Sampling {
        /// Why no sample could be drawn.
        reason: String,
    },
    /// A libtorch operation failed.
    #[error(transparent)]
    Torch(#[from] tch::TchError),
}

/// Where a non-finite training loss comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NonFiniteCause {
    /// The sample's input tensor holds a NaN or an infinity.
    Input,
    /// The input is finite, the model's logits are not (diverged or overflowing weights).
    Logits,
    /// Input and logits are finite, the cross-entropy is not.
    Loss,
}

impl std::fmt::Display for NonFiniteCause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            NonFiniteCause::Input => "its input holds non-finite values",
            NonFiniteCause::Logits => "its input is finite, the model's logits are not",
            NonFiniteCause::Loss => "its input and logits are finite, the loss is not",
        })
    }
}

impl CoreError {
    /// Builds a [`CoreError::Config`].
    pub fn config(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::Config { field: field.into(), reason: reason.into() }
    }
}
