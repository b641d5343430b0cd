"""block-insertion (docs/benchmark.md §8.1): insert the red L-block into the grey L-shaped fixture."""

from __future__ import annotations

import numpy as np

from .. import assets
from .base import Task


class BlockInsertion(Task):
    """One L-block and its fixture; one pose stage with no symmetry; one oracle step."""

    name = "block-insertion"
    max_steps = 3

    def reset(self, env) -> None:
        """Place the block, then the fixture (excluded from each other's free space).

        Args:
            env: the environment.
        """
        size = (0.10, 0.10, 0.04)
        block_pose = self.random_pose(env, size)
        block = env.add_object(assets.l_block(), block_pose)
        fixture_pose = self.random_pose(env, size)
        env.add_object(assets.l_fixture(), fixture_pose, category="fixed")
        self.add_goal(objects=[(block, 2 * np.pi)], matches=np.ones((1, 1)),
                      targets=[fixture_pose], replace=False, rotations=True, metric="pose",
                      max_reward=1.0)
