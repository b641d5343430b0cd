//! The ten Ravens tasks (docs/benchmark.md §8), by name. The simulator worker reports its own
//! list when it starts, and the bridge refuses a worker whose list differs.

/// The ten task names, sorted.
pub const TASKS: [&str; 10] = [
    "align-box-corner",
    "assembling-kits",
    "block-insertion",
    "manipulating-rope",
    "packing-boxes",
    "palletizing-boxes",
    "place-red-in-green",
    "stack-block-pyramid",
    "sweeping-piles",
    "towers-of-hanoi",
];

/// Whether `name` is one of [`TASKS`].
pub fn is_task(name: &str) -> bool {
    TASKS.contains(&name)
}
