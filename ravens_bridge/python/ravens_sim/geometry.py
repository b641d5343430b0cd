"""Rigid-pose helpers in NumPy (docs/benchmark.md section 0).

Poses are pairs (position[3], quaternion[4]) with quaternions in PyBullet's
(x, y, z, w) order. "A ∘ B" is `compose(A, B)`. Yaw follows the task
convention of docs/benchmark.md §0: the rz of R = Ry(ry)·Rx(rx)·Rz(rz).
"""

from __future__ import annotations

import numpy as np

Pose = tuple[np.ndarray, np.ndarray]

IDENTITY_QUAT = np.array([0.0, 0.0, 0.0, 1.0])


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a·b of two (x, y, z, w) quaternions.

    Args:
        a: left quaternion.
        b: right quaternion.

    Returns:
        The product quaternion.
    """
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ])


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit (x, y, z, w) quaternion.

    Args:
        q: quaternion.

    Returns:
        A 3x3 rotation matrix.
    """
    x, y, z, w = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vector(s) v (shape (3,) or (N, 3)) by quaternion q.

    Args:
        q: quaternion.
        v: vector or array of row vectors.

    Returns:
        The rotated vector(s), same shape as v.
    """
    return np.asarray(v, dtype=np.float64) @ quat_to_matrix(q).T


def invert(pose: Pose) -> Pose:
    """Rigid inverse of a pose.

    Args:
        pose: (position, quaternion).

    Returns:
        inv(pose).
    """
    q_inv = np.array([-pose[1][0], -pose[1][1], -pose[1][2], pose[1][3]], dtype=np.float64)
    return -rotate(q_inv, pose[0]), q_inv


def compose(a: Pose, b: Pose) -> Pose:
    """Pose composition a ∘ b (b expressed in a's frame).

    Args:
        a: outer pose.
        b: inner pose.

    Returns:
        The composed pose.
    """
    return np.asarray(a[0], dtype=np.float64) + rotate(a[1], b[0]), quat_multiply(a[1], b[1])


def yaw_quat(theta: float) -> np.ndarray:
    """Yaw-only quaternion q(θ) = (0, 0, sin θ/2, cos θ/2).

    Args:
        theta: rotation about world +z in radians.

    Returns:
        The quaternion.
    """
    return np.array([0.0, 0.0, np.sin(theta / 2), np.cos(theta / 2)])


def quat_to_euler(q: np.ndarray) -> np.ndarray:
    """Task-convention Euler angles (rx, ry, rz) with R = Ry(ry)·Rx(rx)·Rz(rz).

    Args:
        q: quaternion.

    Returns:
        Array (rx, ry, rz).
    """
    r = quat_to_matrix(q)
    rx = np.arcsin(np.clip(-r[1, 2], -1.0, 1.0))
    ry = np.arctan2(r[0, 2], r[2, 2])
    rz = np.arctan2(r[1, 0], r[1, 1])
    return np.array([rx, ry, rz])


def yaw_of(q: np.ndarray) -> float:
    """Yaw (the rz of `quat_to_euler`) of a quaternion.

    Args:
        q: quaternion.

    Returns:
        Yaw in (-π, π].
    """
    return float(quat_to_euler(q)[2])
