//! Shared transport machinery of tptf.
//!
//! Everything that the Transporter baseline and the thesis's TpTf/SpTpTf models have in common
//! lives here once (thesis §3.1–3.2; docs/benchmark.md §12). The benchmark's data (workspace,
//! poses, heightmaps, episodes) live in the torch-free `tptf-episode` crate:
//!
//! * [`geometry`]: zero padding and rotated crops about a pivot with an explicit angle convention;
//! * [`correlate`]: cross-correlation of place features, by direct convolution or by FFT;
//! * [`preprocess`]: the original agent's input normalisation;
//! * [`layers`]: countable layers (convolution, linear, layer norm) shared by the backbones;
//! * [`heads`]: pick (attention) and place (transport) heads generic over a [`heads::Backbone`];
//! * [`model`]: the [`model::PickPlaceModel`] interface every model implements;
//! * [`loss`]: softmax cross-entropy over all pixels and rotations;
//! * [`decode`]: argmax → pixel → world pose and yaw, and the rotation labels;
//! * [`rng`]: a deterministic generator with a serialisable state, for sampling and augmentation;
//! * [`sampler`]: which demonstration each iteration trains on: single-task and S(Φ, κ);
//! * [`augment`]: the training sample of an episode and the SE(2) augmentation;
//! * [`optim`]: Adam with a checkpointable state;
//! * [`train`]: the losses and one optimisation step;
//! * [`checkpoint`]: a run's checkpoints: paths, JSON state, completion marker, saving, loading;
//! * [`agent`]: a model's observation-to-action path and training step, in one place;
//! * [`testing`]: fixtures and checks shared by every model crate's tests and benches;
//! * [`thesis`]: the numbers the thesis publishes (Table 4.3), kept apart and labelled;
//! * [`complexity`]: FLOP/MAC accounting under the thesis convention and the true per-step count;
//! * [`count`]: that accounting for the shared layers and heads.
#![deny(missing_docs)]

pub mod agent;
pub mod augment;
pub mod checkpoint;
pub mod complexity;
pub mod correlate;
pub mod count;
pub mod decode;
pub mod error;
pub mod geometry;
pub mod heads;
pub mod layers;
pub mod loss;
pub mod model;
pub mod optim;
pub mod precision;
pub mod preprocess;
pub mod rng;
pub mod sampler;
pub mod testing;
pub mod thesis;
pub mod train;

pub use agent::Agent;
pub use error::{CoreError, NonFiniteCause};
