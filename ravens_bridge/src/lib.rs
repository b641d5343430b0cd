//! Rust side of the Ravens-10 simulator (docs/benchmark.md §2–§4).
//!
//! The simulator itself is the Python package `ravens_sim` (in `ravens_bridge/python`), run as
//! separate worker processes that speak a small framed protocol over their standard streams.
//! This crate holds everything on the Rust side of that boundary.
#![deny(missing_docs)]

/// The agent cameras (docs/benchmark.md §3.1).
pub mod camera;
/// Heightmap reconstruction and fusion (docs/benchmark.md §4.1, §4.2).
pub mod heightmap;

pub mod error;
pub mod pool;
pub mod protocol;
pub mod rollout;
pub mod types;
pub mod worker;

pub use error::{BridgeError, Episode};
pub use pool::{Flow, Job, Pool};
pub use rollout::{EpisodeJob, EpisodeResult};
pub use types::{Observation, Observe, Step};
pub use worker::{Renderer, Worker, WorkerConfig, SIM_SOURCE_DIGEST};
