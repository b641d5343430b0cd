"""place-red-in-green (docs/benchmark.md §8.2): put every red block into a green bowl, among distractors.

The bowls have the original's off-centre geometry (`assets.bowl`, docs/benchmark.md
§9.2, 17.12): the bowl itself (visual and collision) is centred at
(−0.0254, +0.0089, 0) in its body frame and its inertial frame is at
(−0.01, 0, 0.02). The goal targets are the bowls' sampled poses, i.e. the body
origins, so each goal point lies about 2.7 cm from the visible bowl centre, in
a direction that turns with the bowl's (invisible) yaw; the oracle drops each
block's centre on that goal point, as the original's does, and the 5 cm
tolerance still counts it. A centred bowl would make the goal point visible and
the task easier for a learned policy than the original.
"""

from __future__ import annotations

import numpy as np

from .. import assets
from ..constants import COLORS
from .base import Task

BOWL_SIZE = (0.12, 0.12, 0.0)
BLOCK_SIZE = (0.04, 0.04, 0.04)
N_DISTRACTORS = 10
#: Give up (with an error) after this many consecutive failed distractor samples.
MAX_SAMPLER_FAILURES = 1000
#: Distractor colour cycles: the palette without green (bowls) / without red (blocks).
BOWL_COLORS = [c for name, c in COLORS.items() if name != "green"]
BLOCK_COLORS = [c for name, c in COLORS.items() if name != "red"]


def red_block() -> assets.Asset:
    """The light 4 cm cube of this task (mass 0.01, friction 1.0)."""
    return assets.box(BLOCK_SIZE, mass=0.01, friction=1.0, rgba=assets.RED)


class PlaceRedInGreen(Task):
    """1-3 fixed green bowls, 1..n_bowls red blocks, 10 movable distractors; s = 0, 5 cm tolerance."""

    name = "place-red-in-green"
    max_steps = 10
    pos_eps = 0.05

    def reset(self, env) -> None:
        """Sample counts, bowls, blocks, the goal, then the distractors (in that order).

        Args:
            env: the environment.

        Raises:
            RuntimeError: if no free space is left for a distractor after many tries.
        """
        n_bowls = self.rng.randint(1, 4)
        n_blocks = self.rng.randint(1, n_bowls + 1)
        bowl_poses = []
        for _ in range(n_bowls):
            pose = self.random_pose(env, BOWL_SIZE)
            env.add_object(assets.bowl(), pose, category="fixed")
            bowl_poses.append(pose)
        blocks = []
        for _ in range(n_blocks):
            pose = self.random_pose(env, BLOCK_SIZE)
            blocks.append((env.add_object(red_block(), pose), 0.0))
        self.add_goal(objects=blocks, matches=np.ones((n_blocks, n_bowls)), targets=bowl_poses,
                      replace=False, rotations=True, metric="pose", max_reward=1.0)
        added, failures = 0, 0
        while added < N_DISTRACTORS:
            is_block = self.rng.rand() > 0.5
            pose = self.random_pose(env, BLOCK_SIZE if is_block else BOWL_SIZE)
            if pose is None:
                failures += 1
                if failures >= MAX_SAMPLER_FAILURES:
                    raise RuntimeError("place-red-in-green: no free space left for distractors")
                continue
            failures = 0
            body = env.add_object(red_block() if is_block else assets.bowl(), pose)
            palette = BLOCK_COLORS if is_block else BOWL_COLORS
            env.set_color(body, palette[added % len(palette)])
            added += 1
