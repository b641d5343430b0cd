//! The benchmark's data, with no libtorch in sight: everything the simulator bridge, the
//! datasets and the learning code exchange (docs/benchmark.md §1, §4.3, §10).
//!
//! * [`workspace`]: the agent's workspace bounds, the heightmap grid and [`Pixel`];
//! * [`pose`]: [`Pose`] and [`PickPlace`] actions, and yaw ↔ quaternion;
//! * [`heightmap`]: [`Heightmap`], the fused colour + height map every consumer shares;
//! * [`tasks`]: the ten task names;
//! * [`episode`]: one demonstration episode and its `.npz` file;
//! * [`npy`]: the `.npy` array codec behind it;
//! * [`dataset`]: a directory of episodes, one file per seed;
//! * [`atomic`]: the one atomic-write helper of the Rust code;
//! * [`lock`]: one writer per run or dataset directory.
#![deny(missing_docs)]

pub mod atomic;
pub mod dataset;
pub mod episode;
pub mod error;
pub mod heightmap;
pub mod lock;
pub mod npy;
pub mod pose;
pub mod tasks;
pub mod workspace;

pub use atomic::{replace_dir_with, write_atomic, write_atomic_with};
pub use dataset::Dataset;
pub use episode::{Episode, Info, ObjectState, RawImages, Split, Step};
pub use error::EpisodeError;
pub use heightmap::Heightmap;
pub use pose::{PickPlace, Pose};
pub use workspace::{Pixel, Workspace, AGENT};
