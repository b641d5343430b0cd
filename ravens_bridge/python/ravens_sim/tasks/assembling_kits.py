"""assembling-kits (docs/benchmark.md §8.7): put five shaped objects onto their silhouettes on a kit board.

Scene, in draw order: the kit board (sample(0.28, 0.20, 0.005)); five shape
indices with replacement from the mode's set (train 0-13, test 14-19); one
fixed 2 mm silhouette per slot at kit ∘ slot with its own independent random
yaw (quirk 17.8: bumps, not recesses, and not tied to the kit's yaw); then
the five movable objects, each sample(0.08, 0.08, 0.02), coloured purple,
blue, green, yellow, red. One pose stage (1 cm / 15°) with per-shape
symmetry (quirk 17.7: the isosceles triangle is declared 3-fold); object i
may occupy any slot of the same shape. The inherited oracle (7.6) moves the
object farthest from its nearest free matching slot first, to the exact slot
yaw: five steps, +0.2 each.

Mode: the original's data script sets "train"/"test" on the task; here the
task takes it from the seed's split by default (even seeds = train shapes,
odd seeds = test shapes, docs/benchmark.md §10.1/14), or from the `mode` argument.
"""

from __future__ import annotations

import numpy as np

from .. import assets_kits
from ..constants import COLORS
from ..geometry import compose, yaw_quat
from .base import Task

#: Slot positions in the kit frame (docs/benchmark.md §8.7).
SLOTS = ((-0.09, 0.045, 0.0014), (0.0, 0.045, 0.0014), (0.09, 0.045, 0.0014),
         (-0.045, -0.045, 0.0014), (0.045, -0.045, 0.0014))
N_OBJECTS = 5
OBJECT_FOOTPRINT = (0.08, 0.08, 0.02)
OBJECT_COLORS = ("purple", "blue", "green", "yellow", "red")
MODES = {"train": assets_kits.TRAIN_SHAPES, "test": assets_kits.TEST_SHAPES}


class AssemblingKits(Task):
    """Kit board, five silhouettes and five matching objects; one 5-object pose stage.

    Args:
        seed: episode seed.
        mode: "train" or "test" shape set; default from the seed's parity
            (even = train, odd = test).

    Raises:
        ValueError: for an unknown mode.
    """

    name = "assembling-kits"
    max_steps = 10

    def __init__(self, seed: int, mode: str | None = None):
        super().__init__(seed)
        if mode is None:
            mode = "train" if self.seed % 2 == 0 else "test"
        if mode not in MODES:
            raise ValueError(f"unknown mode {mode!r}; valid: train, test")
        self.mode = mode
        self.shapes: list[int] = []

    def reset(self, env) -> None:
        """Kit, shape draw, silhouettes with their yaws, then the objects (docs/benchmark.md §8.7 order).

        Args:
            env: the environment.
        """
        kit_pose = self.random_pose(env, assets_kits.KIT_SIZE)
        env.add_object(assets_kits.kit_board(), kit_pose, category="fixed")
        shapes = [int(s) for s in self.rng.choice(MODES[self.mode], N_OBJECTS)]
        self.shapes = shapes
        targets = []
        for slot, shape in zip(SLOTS, shapes, strict=True):
            position = compose(kit_pose, (np.array(slot), yaw_quat(0.0)))[0]
            theta = self.rng.rand() * 2 * np.pi
            pose = (position, yaw_quat(theta))
            env.add_object(assets_kits.kit_silhouette(shape), pose, category="fixed")
            targets.append(pose)
        objects = []
        for shape, color in zip(shapes, OBJECT_COLORS, strict=True):
            pose = self.random_pose(env, OBJECT_FOOTPRINT)
            body = env.add_object(assets_kits.kit_object(shape, (*COLORS[color], 1.0)), pose)
            objects.append((body, float(assets_kits.SYMMETRY[shape])))
        matches = np.array([[int(a == b) for b in shapes] for a in shapes])
        self.add_goal(objects=objects, matches=matches, targets=targets, replace=False,
                      rotations=True, metric="pose", max_reward=1.0)
