"""align-box-corner (docs/benchmark.md §8.4): push a random box's corner into a green L-shaped marker."""

from __future__ import annotations

import numpy as np

from .. import assets
from ..geometry import compose, yaw_of, yaw_quat
from .base import Task


class AlignBoxCorner(Task):
    """A random brown box and a corner marker; four equivalent target poses; one oracle step."""

    name = "align-box-corner"
    max_steps = 3

    def reset(self, env) -> None:
        """Sample the box size, the marker, the four targets, then the box.

        Args:
            env: the environment.
        """
        size = self.random_size((0.05, 0.05, 0.01), (0.15, 0.15, 0.06))
        sx, sy = float(size[0]), float(size[1])
        marker_pose = self.random_pose(env, (sx, sy, 0.0))
        env.add_object(assets.corner_marker((sx, sy)), marker_pose, category="fixed")
        theta = yaw_of(marker_pose[1])
        a, b = sx / 2 - sy / 2, sy / 2 - sx / 2
        offset = np.array([a, b, 0.0])
        targets = [
            marker_pose,
            (marker_pose[0], yaw_quat(theta + np.pi)),
            compose(marker_pose, (offset, yaw_quat(np.pi / 2))),
            compose(marker_pose, (offset, yaw_quat(3 * np.pi / 2))),
        ]
        box_pose = self.random_pose(env, tuple(size))
        box = env.add_object(assets.box(tuple(size), mass=0.1, friction=1.0), box_pose)
        env.set_color(box, self.random_brown())
        self.add_goal(objects=[(box, 2 * np.pi)], matches=np.ones((1, 4)), targets=targets,
                      replace=False, rotations=True, metric="pose", max_reward=1.0)
