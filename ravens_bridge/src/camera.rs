//! The three agent cameras, the "RealSense D415" setup (docs/benchmark.md §3.1).
//!
//! Pinhole cameras without skew or distortion; extrinsics are camera-to-world. The quaternions are
//! the exact `float64` values that `ravens_sim.constants.AGENT_CAMERAS` computes from the spec's
//! PyBullet rpy angles, so that reconstructions match the numpy reference bit for bit.

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

/// A pinhole camera: image size, intrinsics and camera-to-world pose.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    /// Image size `(rows, cols)`, i.e. (H, W) in pixels.
    pub image_size: (usize, usize),
    /// Focal length along image x (columns), pixels.
    pub fx: f64,
    /// Focal length along image y (rows), pixels.
    pub fy: f64,
    /// Principal point column, pixels.
    pub cx: f64,
    /// Principal point row, pixels.
    pub cy: f64,
    /// Camera position in world coordinates, metres.
    pub position: Vector3<f64>,
    /// Camera-to-world orientation; its matrix's columns are the camera x (right), y (down) and
    /// z (forward) axes in world coordinates.
    pub rotation: UnitQuaternion<f64>,
}

impl Camera {
    /// A D415-like camera of the spec (480 × 640, fx = fy = 450, cx = 320, cy = 240) at
    /// `position`, oriented by the quaternion `xyzw` (x, y, z, w), which is normalised.
    pub fn d415(position: [f64; 3], xyzw: [f64; 4]) -> Self {
        // Normalised in (x, y, z, w) order like the numpy reference, not by nalgebra's own norm.
        let [x, y, z, w] = xyzw;
        let n = (x * x + y * y + z * z + w * w).sqrt();
        Self {
            image_size: (480, 640),
            fx: 450.0,
            fy: 450.0,
            cx: 320.0,
            cy: 240.0,
            position: Vector3::from(position),
            rotation: UnitQuaternion::new_unchecked(Quaternion::new(w / n, x / n, y / n, z / n)),
        }
    }

    /// Rotation matrix of [`Camera::rotation`], with the same formula as the numpy reference
    /// (`ravens_sim.geometry.quat_to_matrix`), so that the two agree to the last bit in practice.
    pub fn rotation_matrix(&self) -> Matrix3<f64> {
        let q = self.rotation.quaternion();
        let (x, y, z, w) = (q.i, q.j, q.k, q.w);
        Matrix3::new(
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - z * w),
            2.0 * (x * z + y * w),
            2.0 * (x * y + z * w),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - x * w),
            2.0 * (x * z - y * w),
            2.0 * (y * z + x * w),
            1.0 - 2.0 * (x * x + y * y),
        )
    }
}

/// The three agent cameras in observation order (front, left, right), docs/benchmark.md §3.1.
pub fn agent_cameras() -> [Camera; 3] {
    [
        Camera::d415(
            [1.0, 0.0, 0.75],
            [0.6532814824381882, 0.6532814824381883, -0.27059805007309856, -0.2705980500730984],
        ),
        Camera::d415(
            [0.0, 0.5, 0.75],
            [-0.3596047974904982, 0.8681627791959909, -0.3159854101251621, 0.1308854423858669],
        ),
        Camera::d415(
            [0.0, -0.5, 0.75],
            [-0.8681627791959909, 0.3596047974904982, -0.13088544238586683, 0.3159854101251621],
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn optical_axes_match_spec_table() {
        // docs/benchmark.md §3.1: optical axis (camera z) of front, left, right.
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let expected = [[-h, 0.0, -h], [0.45452, -0.45452, -0.76604], [0.45452, 0.45452, -0.76604]];
        for (camera, axis) in agent_cameras().iter().zip(expected) {
            let z = camera.rotation_matrix().column(2).into_owned();
            for k in 0..3 {
                assert!((z[k] - axis[k]).abs() < 1e-4, "{z:?} vs {axis:?}");
            }
            let nz = (camera.rotation * Vector3::z()).into_owned();
            assert!((nz - z).norm() < 1e-12);
        }
    }
}
