//! Action decoding and labels (docs/benchmark.md §12.3 and §12.8).
//!
//! Rotation index `k` means "turn the end effector by −k·2π/R about +z between pick and
//! place": the crop rotated by +θ shows the scene turned by −θ.

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use tch::Tensor;
use tptf_episode::pose::{quaternion_yaw, yaw_quaternion};
use tptf_episode::{PickPlace, Pixel, Pose, Workspace};

/// A location in a `[R, H, W]` logit map.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct MapIndex {
    /// Rotation bin.
    pub rotation: i64,
    /// Pixel.
    pub pixel: Pixel,
}

/// The argmax of a `[R, H, W]` logit map.
pub fn argmax(logits: &Tensor) -> MapIndex {
    let size = logits.size();
    let (h, w) = (size[size.len() - 2], size[size.len() - 1]);
    let flat = logits.flatten(0, -1).argmax(0, false).int64_value(&[]);
    MapIndex { rotation: flat / (h * w), pixel: Pixel::new(flat % (h * w) / w, flat % w) }
}

/// The argmax of each sample's map of a batch of `[B, R, H, W]` logit maps, as [`argmax`] of
/// each (the first maximum on ties), read back from the device once.
pub fn argmax_each(logits: &Tensor) -> Result<Vec<MapIndex>, crate::CoreError> {
    let size = logits.size();
    if size.len() != 4 {
        return Err(crate::CoreError::Shape {
            what: "argmax_each(logits)",
            expected: "[B, R, H, W]".into(),
            got: size,
        });
    }
    let (h, w) = (size[2], size[3]);
    let flat = Vec::<i64>::try_from(&logits.flatten(1, -1).argmax(1, false))?;
    Ok(flat
        .into_iter()
        .map(|f| MapIndex { rotation: f / (h * w), pixel: Pixel::new(f % (h * w) / w, f % w) })
        .collect())
}

/// Rotation bin of a relative angle: `round(Δ / (2π/n)) mod n`.
pub fn rotation_index(delta: f64, n: i64) -> i64 {
    ((delta / (2.0 * PI / n as f64)).round() as i64).rem_euclid(n)
}

/// Training labels of one expert action.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Labels {
    /// Expert pick pixel.
    pub pick: Pixel,
    /// Expert place pixel.
    pub place: Pixel,
    /// Place rotation bin of the pick-relative angle.
    pub rotation: i64,
}

impl Labels {
    /// Labels of an expert action (docs/benchmark.md §12.3): pixels by `xyz_to_pix`, θ = −yaw, and the bin of
    /// `Δ = θ1 − θ0`.
    pub fn from_action(ws: &Workspace, action: &PickPlace, n_rotations: i64) -> Self {
        let theta0 = -quaternion_yaw(action.pose0.orientation);
        let theta1 = -quaternion_yaw(action.pose1.orientation);
        Self {
            pick: ws.xyz_to_pix(action.pose0.position),
            place: ws.xyz_to_pix(action.pose1.position),
            rotation: rotation_index(theta1 - theta0, n_rotations),
        }
    }
}

/// Turns the argmax of the pick map (`[1, H, W]`) and of the place map (`[R, H, W]`) into an
/// action (docs/benchmark.md §12.8): positions from the current heightmap `heights` (`[H, W]`, metres),
/// orientations yaw-only of −θ.
pub fn decode_action(
    ws: &Workspace,
    heights: &Tensor,
    pick: MapIndex,
    place: MapIndex,
    n_rotations: i64,
) -> PickPlace {
    let height_at = |p: Pixel| heights.double_value(&[p.row, p.col]);
    let theta0 = 0.0;
    let theta1 = place.rotation as f64 * 2.0 * PI / n_rotations as f64;
    PickPlace {
        pose0: Pose {
            position: ws.pix_to_xyz(pick.pixel, height_at(pick.pixel)),
            orientation: yaw_quaternion(-theta0),
        },
        pose1: Pose {
            position: ws.pix_to_xyz(place.pixel, height_at(place.pixel)),
            orientation: yaw_quaternion(-theta1),
        },
    }
}
