"""sweeping-piles (docs/benchmark.md §8.10): push a pile of 50 small red cubes into a green square zone.

Scene, in load order (docs/benchmark.md §8.10):

1. the goal zone: a fixed, visual-only green square frame (0.12 m outer,
   6 mm border, 1 mm tall), sampled with footprint (0.12, 0.12, 0) *before*
   the pile, so it may overlap the pile region (docs/benchmark.md §17.11, copied);
2. 50 rigid 1 cm cubes (mass 0.001, friction 0.5, red), each drawn as
   x ~ U[0.40, 0.60), y ~ U[−0.10, 0.10), yaw ~ U[0, 2π) in that order, at
   z = 0.01, with no collision avoidance (the first settle separates them).

Goal: one zone stage over the 50 cubes, zone (zone pose, (0.12, 0.12, 0)),
all-ones 50 x 1 matches, replace on, rotations off, max 1; each cube is worth
0.02 and completion needs all 50 inside (49/50 misses the 0.01 tolerance;
docs/benchmark.md §17.11). Each cube's zone test point is the original's
(`Task.object_points`, docs/benchmark.md §7.3, 8.10): the arange grid of a 1 cm
cube is the single point (−5, −5, −5) mm of the cube's frame, a corner about
8.7 mm from the centre that turns with the cube, so a cube whose centre is just
inside the zone may still count as outside and vice versa. The end effector is the
spatula and the primitive the push (docs/benchmark.md §5.2, 6.2). The generic oracle (7.6)
pushes from the cube farthest from the zone centre toward the zone centre.
"""

from __future__ import annotations

import numpy as np

from .. import assets
from ..assets import MARKER_GREEN, RED
from ..geometry import yaw_quat
from .base import Task

#: Zone: outer side, border width and strip height.
ZONE_SIDE = 0.12
ZONE_BORDER = 0.006
ZONE_HEIGHT = 0.001
#: Pile: count, cube side, mass, friction, and the sampling box of the centres.
N_PARTICLES = 50
PARTICLE_SIDE = 0.01
PARTICLE_MASS = 0.001
PARTICLE_FRICTION = 0.5
PILE_X = (0.40, 0.60)
PILE_Y = (-0.10, 0.10)
PILE_Z = 0.01
#: Push primitive parameters (docs/benchmark.md §6.2): approach height of the tool tip and
#: the joint-space speed (rad/step) of the stroke.
PUSH_APPROACH_HEIGHT = 0.31
PUSH_STROKE_SPEED = 0.003


def goal_zone(side: float = ZONE_SIDE, border: float = ZONE_BORDER) -> assets.Asset:
    """Green visual-only square frame: four 1 mm tall strips, `side` outer, `border` wide.

    Args:
        side: outer side length.
        border: strip width.

    Returns:
        The asset.
    """
    h = side / 2 - border / 2
    inner = side - 2 * border
    strips = [((side, border, ZONE_HEIGHT), (0.0, -h, 0.0)),
              ((side, border, ZONE_HEIGHT), (0.0, h, 0.0)),
              ((border, inner, ZONE_HEIGHT), (-h, 0.0, 0.0)),
              ((border, inner, ZONE_HEIGHT), (h, 0.0, 0.0))]
    return assets.visual_boxes("sweep_zone", strips, rgba=MARKER_GREEN)


def particle() -> assets.Asset:
    """A 1 cm red cube of the pile (mass 0.001, friction 0.5)."""
    return assets.box((PARTICLE_SIDE,) * 3, mass=PARTICLE_MASS, friction=PARTICLE_FRICTION,
                      rgba=RED)


class SweepingPiles(Task):
    """50 small cubes pushed by a spatula into a 12 cm zone; 0.02 per cube inside."""

    name = "sweeping-piles"
    max_steps = 20
    end_effector = "spatula"
    primitive = "push"
    #: The environment hands `lift_height`/`speed` to every primitive; for the
    #: push they are the approach height and the stroke speed (docs/benchmark.md §6.2).
    lift_height = PUSH_APPROACH_HEIGHT
    speed = PUSH_STROKE_SPEED

    def reset(self, env) -> None:
        """Sample the zone, then drop the pile, then declare the zone goal.

        Args:
            env: the environment.
        """
        zone_size = (ZONE_SIDE, ZONE_SIDE, 0.0)
        zone_pose = self.random_pose(env, zone_size)
        env.add_object(goal_zone(), zone_pose, category="fixed")
        cube = particle()
        bodies = []
        for _ in range(N_PARTICLES):
            x = PILE_X[0] + self.rng.rand() * (PILE_X[1] - PILE_X[0])
            y = PILE_Y[0] + self.rng.rand() * (PILE_Y[1] - PILE_Y[0])
            theta = self.rng.rand() * 2 * np.pi
            bodies.append(env.add_object(cube, (np.array([x, y, PILE_Z]), yaw_quat(theta)),
                                         category="rigid"))
        points = {body: self.object_points(env, body) for body in bodies}
        self.add_goal(objects=[(body, 0.0) for body in bodies],
                      matches=np.ones((N_PARTICLES, 1)), targets=[zone_pose], replace=True,
                      rotations=False, metric="zone", max_reward=1.0,
                      zones=[(zone_pose, zone_size)], points=points)
