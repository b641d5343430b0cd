//! Plain values crossing the bridge (docs/benchmark.md §2.6–§2.8).

use tptf_episode::Info;

/// Camera image height.
pub const IMAGE_ROWS: usize = 480;
/// Camera image width.
pub const IMAGE_COLS: usize = 640;
/// Agent cameras, in the order (front, left, right).
pub const N_CAMERAS: usize = 3;

/// The three agent cameras' images (docs/benchmark.md §2.7): RGB `(3, 480, 640, 3)` and metric depth
/// `(3, 480, 640)`, row-major; the same values a dataset stores as its raw images.
pub type Observation = tptf_episode::RawImages;

/// When a step's reply carries the agent cameras' images (the step request's `"observe"`).
/// Rendering does not touch the simulation: the choice changes the time a step takes, never
/// its outcome.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Observe {
    /// After every step (demonstrations record the state an episode ends in).
    Always,
    /// Only while the episode goes on: a policy acts on no image of the state it ended in.
    UnlessDone,
    /// Never (a policy's step at the task's step limit).
    Never,
}

impl Observe {
    /// The request's value.
    pub fn wire(self) -> &'static str {
        match self {
            Observe::Always => "always",
            Observe::UnlessDone => "unless-done",
            Observe::Never => "never",
        }
    }

    /// Whether a step that ended (`done`) or not is to carry images.
    pub fn expects_images(self, done: bool) -> bool {
        match self {
            Observe::Always => true,
            Observe::UnlessDone => !done,
            Observe::Never => false,
        }
    }
}

/// The outcome of a reset or one primitive (docs/benchmark.md §2.6).
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// Images after the step; `None` when the step was not to be observed ([`Observe`]). A
    /// reset and [`crate::Worker::step`] always observe.
    pub obs: Option<Observation>,
    /// Reward of this step (partial credit; 0 at reset).
    pub reward: f64,
    /// The task is done (solved, gave up or timed out).
    pub done: bool,
    /// The primitive ran out of its simulation-step budget.
    pub timed_out: bool,
    /// Poses and dimensions of every task object (docs/benchmark.md §2.8).
    pub info: Info,
    /// The task's step limit.
    pub max_steps: usize,
}
