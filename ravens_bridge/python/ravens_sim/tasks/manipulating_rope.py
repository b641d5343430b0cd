"""manipulating-rope (docs/benchmark.md §8.9): lay a 20-bead rope along the open side of a green U.

Scene, in load order (docs/benchmark.md §8.9):

1. a fixed, visual-only three-sided square (green strips 1 mm tall, side
   L = 2·r·n·√2), sampled with footprint (L, L, 0);
2. the rope: 20 free beads (1 cm box collision, r 7.5 mm sphere visual,
   mass 0.1, PyBullet default friction 0.5), built as a vertical column on the
   xy of one sample(0.1, 0.1, 0.1) and chained by point-to-point constraints
   of max force 100; then 480 physics steps let the column collapse.

Goal: one pose stage, s = 0, pos_eps 2 cm, rotations off, replace off. Slot
k = c0 + (k + ½)·δ on the missing fourth side; bead i may occupy slot i or
slot 19 − i, each bead independently of the others (docs/benchmark.md §17.10, copied). Each
bead is worth 1/20. The generic oracle (docs/benchmark.md §7.6) is the demonstrator.

Deviation, deliberate: the beads are loaded from a generated one-link URDF
(no `<contact>` block, so PyBullet's defaults apply: lateral friction 0.5,
rolling/spinning friction 0, no inertia scaling), which is physically the
same body as the original's in-code `createMultiBody` bead.
"""

from __future__ import annotations

import numpy as np
import pybullet as p

from .. import assets
from ..assets import MARKER_GREEN, RED, Shape
from ..geometry import IDENTITY_QUAT, compose
from .base import Task

#: Number of beads and bead "radius" (half the collision cube side), docs/benchmark.md §8.9.
N_BEADS = 20
BEAD_RADIUS = 0.005
#: Side of the three-sided square: 2·r·n·√2 ≈ 0.28284 m.
SQUARE_SIDE = 2 * BEAD_RADIUS * N_BEADS * np.sqrt(2)
#: Visual radius of a bead.
BEAD_VISUAL_RADIUS = 0.0075
BEAD_MASS = 0.1
#: Max force of the point-to-point constraints between consecutive beads.
LINK_FORCE = 100.0
#: Physics steps run after building the rope (1 s at 480 Hz).
COLLAPSE_STEPS = 480
#: Height of the rope column's base before the first bead is raised.
COLUMN_BASE_Z = 0.05
WHITE = (1.0, 1.0, 1.0, 1.0)


def rope_square(side: float = SQUARE_SIDE) -> assets.Asset:
    """Green visual-only U: one L x 0.01 strip at y = −H and two 0.01 x L strips at x = ±H.

    H = L/2 − 0.005; the open side faces the body's +y. Strips are 1 mm tall.

    Args:
        side: L.

    Returns:
        The asset.
    """
    h = side / 2 - 0.005
    return assets.visual_boxes("rope_square", [((side, 0.01, 0.001), (0.0, -h, 0.0)),
                                               ((0.01, side, 0.001), (h, 0.0, 0.0)),
                                               ((0.01, side, 0.001), (-h, 0.0, 0.0))],
                               rgba=MARKER_GREEN)


def rope_bead(rgba: tuple[float, float, float, float]) -> assets.Asset:
    """One rope bead: 1 cm cube collision, r 7.5 mm sphere visual, mass 0.1, default friction.

    Args:
        rgba: visual colour (red for the inner beads, white for the two ends).

    Returns:
        The asset.
    """
    collision = Shape("box", (2 * BEAD_RADIUS,) * 3)
    visual = Shape("sphere", (BEAD_VISUAL_RADIUS,), rgba=rgba)
    return assets.single_link_asset("rope_bead", [collision], [visual], mass=BEAD_MASS,
                                    friction=None)


class ManipulatingRope(Task):
    """20-bead rope to be straightened along the open side of a U; 0.05 per bead in place."""

    name = "manipulating-rope"
    max_steps = 20
    pos_eps = 0.02
    lift_height = 0.02
    speed = 0.001

    def reset(self, env) -> None:
        """Sample the square, build the rope column, declare the slots, let it collapse.

        Args:
            env: the environment.
        """
        side = SQUARE_SIDE
        square_pose = self.random_pose(env, (side, side, 0.0))
        env.add_object(rope_square(side), square_pose, category="fixed")
        c0 = compose(square_pose, (np.array([side / 2, side / 2, 0.001]), IDENTITY_QUAT))[0]
        c1 = compose(square_pose, (np.array([-side / 2, side / 2, 0.001]), IDENTITY_QUAT))[0]
        delta = (c1 - c0) / N_BEADS
        spacing = float(np.linalg.norm(delta))

        start = self.random_pose(env, (0.1, 0.1, 0.1))
        position = np.array([start[0][0], start[0][1], COLUMN_BASE_Z])
        beads, previous = [], None
        red_bead, white_bead = rope_bead(RED), rope_bead(WHITE)
        for i in range(N_BEADS):
            position[2] += spacing
            is_end = i in (0, N_BEADS - 1)
            bead = env.add_object(white_bead if is_end else red_bead,
                                  (position.copy(), IDENTITY_QUAT), category="rigid")
            if previous is not None:
                link = p.createConstraint(previous, -1, bead, -1, p.JOINT_POINT2POINT, (0, 0, 0),
                                          (0, 0, spacing), (0, 0, 0), physicsClientId=env.client)
                p.changeConstraint(link, maxForce=LINK_FORCE, physicsClientId=env.client)
            beads.append((bead, 0.0))
            previous = bead

        targets = [(c0 + (k + 0.5) * delta, IDENTITY_QUAT.copy()) for k in range(N_BEADS)]
        matches = np.eye(N_BEADS, dtype=np.int64) + np.fliplr(np.eye(N_BEADS, dtype=np.int64))
        self.add_goal(objects=beads, matches=matches, targets=targets, replace=False,
                      rotations=False, metric="pose", max_reward=1.0)
        for _ in range(COLLAPSE_STEPS):
            env._step_physics()
