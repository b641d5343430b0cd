"""stack-block-pyramid (docs/benchmark.md §8.5): stack six coloured cubes into a 3-2-1 pyramid on a base.

Asset (docs/benchmark.md §9.2) generated here: `pyramid_base`, three 0.05 x 0.05 x 0.005
plates on three links (light brown at y = -0.05, brown at 0, dark brown at
+0.05). The centre (root) plate has friction 1.0; the two side links carry no
`<contact>` block, so they keep PyBullet's default lateral friction 0.5, as
in the original.

Three sequential pose stages (bottom row 1/2, middle row 1/3, top 1/6), s =
π/2, 1 cm / 15°; the metric ignores z (docs/benchmark.md §17.6), so an upper-row block only
needs the right xy and yaw. The inherited oracle moves the farthest block of
the current stage first.
"""

from __future__ import annotations

import numpy as np

from .. import assets
from ..constants import COLORS
from ..geometry import IDENTITY_QUAT, compose
from .base import Task

BASE_SIZE = (0.05, 0.15, 0.005)
PLATE = (0.05, 0.05, 0.005)
BLOCK_SIZE = (0.04, 0.04, 0.04)
LIGHT_BROWN = (0.918, 0.688, 0.559, 1.0)
BROWN = (*COLORS["brown"], 1.0)
DARK_BROWN = (0.306, 0.229, 0.186, 1.0)
#: Block colours in creation order (docs/benchmark.md §8.5).
BLOCK_COLORS = ("purple", "blue", "green", "yellow", "orange", "red")
#: Slot positions in the base frame: bottom row 0-2, middle row 3-4, top 5.
SLOTS = ((0.0, -0.05, 0.03), (0.0, 0.0, 0.03), (0.0, 0.05, 0.03),
         (0.0, -0.025, 0.08), (0.0, 0.025, 0.08), (0.0, 0.0, 0.13))
#: (block indices, slot indices, max_reward) per stage.
STAGES = (((0, 1, 2), (0, 1, 2), 1 / 2), ((3, 4), (3, 4), 1 / 3), ((5,), (5,), 1 / 6))


def pyramid_base() -> assets.Asset:
    """The 0.05 x 0.15 x 0.005 three-plate base (docs/benchmark.md §8.5, 9.2)."""
    centre = assets.Shape("box", PLATE, rgba=BROWN)
    near = assets.Shape("box", PLATE, rgba=LIGHT_BROWN)
    far = assets.Shape("box", PLATE, rgba=DARK_BROWN)
    links = [assets.Link("base_link", 0.0, (centre,), (centre,), friction=1.0),
             assets.Link("plate_near", 0.0, (near,), (near,), friction=None),
             assets.Link("plate_far", 0.0, (far,), (far,), friction=None)]
    joints = [assets.Joint("near_joint", "base_link", "plate_near", xyz=(0.0, -0.05, 0.0)),
              assets.Joint("far_joint", "base_link", "plate_far", xyz=(0.0, 0.05, 0.0))]
    return assets.make_urdf("pyramid_base", links, joints)


def pyramid_block(color: str) -> assets.Asset:
    """A light 4 cm cube (mass 0.01, friction 1.0) in a palette colour."""
    return assets.box(BLOCK_SIZE, mass=0.01, friction=1.0, rgba=(*COLORS[color], 1.0))


class StackBlockPyramid(Task):
    """Base and six cubes; three sequential stages; six oracle steps when nothing slips."""

    name = "stack-block-pyramid"
    max_steps = 12

    def reset(self, env) -> None:
        """Sample the base, then the six blocks, then declare the three stages.

        Args:
            env: the environment.
        """
        base_pose = self.random_pose(env, BASE_SIZE)
        env.add_object(pyramid_base(), base_pose, category="fixed")
        blocks = []
        for color in BLOCK_COLORS:
            pose = self.random_pose(env, BLOCK_SIZE)
            blocks.append(env.add_object(pyramid_block(color), pose))
        self.blocks = blocks
        slots = [compose(base_pose, (np.array(s), IDENTITY_QUAT)) for s in SLOTS]
        for block_ids, slot_ids, max_reward in STAGES:
            self.add_goal(objects=[(blocks[i], np.pi / 2) for i in block_ids],
                          matches=np.ones((len(block_ids), len(slot_ids))),
                          targets=[slots[j] for j in slot_ids], replace=False, rotations=True,
                          metric="pose", max_reward=max_reward)
