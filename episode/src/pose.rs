//! Poses and pick-and-place actions (docs/benchmark.md §0, §2.6), and the yaw conventions of
//! the task code.

use serde::{Deserialize, Serialize};

/// A rigid pose: position in metres and quaternion `(x, y, z, w)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position `(x, y, z)`.
    pub position: [f64; 3],
    /// Orientation quaternion `(x, y, z, w)`.
    pub orientation: [f64; 4],
}

/// A pick-and-place action (for sweeping-piles: push start and end).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PickPlace {
    /// Pick pose.
    pub pose0: Pose,
    /// Place pose.
    pub pose1: Pose,
}

/// Yaw-only quaternion `(0, 0, sin(yaw/2), cos(yaw/2))`.
pub fn yaw_quaternion(yaw: f64) -> [f64; 4] {
    let (s, c) = (yaw / 2.0).sin_cos();
    [0.0, 0.0, s, c]
}

/// The yaw (rz) of a quaternion under the task code's `R = Ry·Rx·Rz` decomposition
/// (docs/benchmark.md §0): `atan2(R[1][0], R[1][1])`.
pub fn quaternion_yaw(q: [f64; 4]) -> f64 {
    let [x, y, z, w] = q;
    let r10 = 2.0 * (x * y + w * z);
    let r11 = 1.0 - 2.0 * (x * x + z * z);
    r10.atan2(r11)
}
