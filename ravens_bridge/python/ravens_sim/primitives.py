"""Motion primitives: pick-and-place (docs/benchmark.md §6.1) and push (docs/benchmark.md §6.2).

A primitive takes the environment and the two action poses and returns True
if any motion ran out of its step budget ("timeout", docs/benchmark.md §6.3).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .geometry import IDENTITY_QUAT, Pose, compose, yaw_quat

if TYPE_CHECKING:
    from .env import Environment

#: Height of the pre-pick / post-place approach poses (m).
APPROACH_HEIGHT = 0.32
#: Target decrement of the contact-seeking descent (m).
DESCENT_STEP = 0.001


def _raised(pose: Pose, dz: float) -> Pose:
    """The pose offset by dz along its own z axis."""
    return compose(pose, (np.array([0.0, 0.0, dz]), IDENTITY_QUAT))


def _descend(env: Environment, start: Pose, speed: float) -> bool:
    """Lower the target 1 mm at a time from `start` until the gripper reports contact.

    Returns:
        True on a motion timeout.
    """
    target = start
    while not env.ee.detect_contact():
        target = _raised(target, -DESCENT_STEP)
        if env.movep(target, speed):
            return True
    return False


def pick_place(env: Environment, pose0: Pose, pose1: Pose, height: float = APPROACH_HEIGHT,
               speed: float = 0.01) -> bool:
    """Suction pick-and-place (docs/benchmark.md §6.1).

    Args:
        env: the environment.
        pose0: pick pose (only x, y and yaw really matter).
        pose1: place pose.
        height: lift height h after picking and above the place pose.
        speed: joint-space speed σ for the lift and the place descent.

    Returns:
        True if a motion timed out.
    """
    prepick = _raised(pose0, APPROACH_HEIGHT)
    timeout = env.movep(prepick)
    if _descend(env, prepick, env.default_speed):
        return True
    env.ee.activate()
    timeout |= env.movep(_raised(pose0, height), speed)
    if env.ee.check_grasp():
        if _descend(env, _raised(pose1, height), speed):
            return True
        env.ee.release()
        timeout |= env.movep(_raised(pose1, APPROACH_HEIGHT))
    else:
        env.ee.release()
        timeout |= env.movep(prepick)
    return timeout


def push(env: Environment, pose0: Pose, pose1: Pose, height: float = 0.31,
         speed: float = 0.003) -> bool:
    """Spatula push from pose0 toward pose1 (docs/benchmark.md §6.2), bug-compatible.

    The stroke starts 2 cm behind pose0 and stops 5 cm short of pose1; its
    n intermediate moves all target the same point (the original's loop bug,
    docs/benchmark.md §17.5). Deviation: a zero-length push, which produces NaNs in the
    original, does nothing here and reports no timeout.

    Args:
        env: the environment.
        pose0: start pose (x, y used).
        pose1: end pose (x, y used).
        height: approach height above the table.
        speed: joint-space speed of the stroke.

    Returns:
        True if a motion timed out.
    """
    p0 = np.array([pose0[0][0], pose0[0][1], 0.005])
    p1 = np.array([pose1[0][0], pose1[0][1], 0.005])
    length = np.linalg.norm(p1 - p0)
    if length == 0:
        return False
    e = (p1 - p0) / length
    p0 = p0 - 0.02 * e
    p1 = p1 - 0.05 * e
    rot = yaw_quat(np.arctan2(e[1], e[0]))
    timeout = env.movep((np.array([p0[0], p0[1], height]), rot))
    timeout |= env.movep((p0, rot))
    n = int(np.floor(np.linalg.norm(p1 - p0) / 0.01))
    for _ in range(n):
        timeout |= env.movep((p0 + e * n * 0.01, rot), speed)
    timeout |= env.movep((p1, rot), speed)
    timeout |= env.movep((np.array([p1[0], p1[1], height]), rot))
    return timeout


PRIMITIVES = {"pick_place": pick_place, "push": push}
