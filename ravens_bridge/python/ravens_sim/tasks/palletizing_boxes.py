"""palletizing-boxes (docs/benchmark.md §8.6): stack 18 boxes, spawned one at a time, onto a pallet.

Asset (docs/benchmark.md §9.2) generated here: `pallet`, a solid 0.30 x 0.25 x 0.0375
collision slab (the original's single convex hull) with slatted visuals
(7 top deck boards along y, 3 stringers along x, 3 bottom boards).

Reset (docs/benchmark.md §8.6):

1. the pallet at ((0.5, 0.25, 0.02), identity);
2. 18 boxes in three layers of a 0.19 m stack with 1 cm gaps, x/y counts and
   sizes swapped before each layer, all with identity orientation, each with
   a random brown;
3. depalletising without physics: repeatedly render the oracle view, draw one
   pixel among those within 3 cm of the maximum height, and if it shows a box
   not yet removed, record that box's pose as the next target and teleport the
   box 10 m along -y; the spawn order is the reverse of the removal order;
4. one zone stage over all 18 boxes (identity match matrix: object k, in
   creation order, is paired with the k-th removed slot, docs/benchmark.md §17.9);
5. the first spawn.

Spawning (`_spawn`) runs at the end of reset and after every reward
computation (this class wraps `Task.reward`), before the observation is
rendered: with stages left, an empty spawn order ends the episode (the
"last box" rule), otherwise the next box is teleported to (0.5, -0.25, 0.1)
with a random yaw when no goal box lies in y in [-0.5, 0]; then 480 physics
steps (1 s) run in every case. The inherited oracle then sees only the
spawned box (the others are 10 m away) and drops it above its paired slot.
"""

from __future__ import annotations

import numpy as np
import pybullet as p

from .. import assets
from ..constants import TASK_BOUNDS
from ..geometry import IDENTITY_QUAT, compose, yaw_quat
from .base import Task

PALLET_POSE = (np.array([0.5, 0.25, 0.02]), np.array([0.0, 0.0, 0.0, 1.0]))
PALLET_SIZE = (0.30, 0.25, 0.0375)
PALLET_RGBA = (0.8706, 0.7216, 0.5294, 1.0)
ZONE_SIZE = (0.30, 0.25, 0.25)
#: Box counts along (x, y, z) before the first layer's swap, stack side, gap.
STACK_COUNTS = (2, 3, 3)
STACK_SIDE, STACK_GAP = 0.19, 0.01
#: Height of the first layer's offset above the pallet origin (pallet frame).
STACK_Z0 = 0.03
#: Depalletising: pixels within this of the maximum height are candidates.
TOP_BAND = 0.03
#: Where removed boxes are parked: 10 m along -y.
PARK_OFFSET = np.array([0.0, -10.0, 0.0])
SPAWN_POSITION = np.array([0.5, -0.25, 0.1])
#: Physics steps after every spawn check (1 s at 480 Hz).
SPAWN_STEPS = 480
#: Safety cap on depalletising renders (each removes a box with probability > 0).
MAX_DEPALLETISE_RENDERS = 10000


def pallet() -> assets.Asset:
    """Pallet: solid slab collision, slatted wooden visual (docs/benchmark.md §9.2)."""
    sx, sy, sz = PALLET_SIZE
    board = 0.005
    top_z, bottom_z = sz / 2 - board / 2, -sz / 2 + board / 2
    visuals = []
    for x, width in [(0.0, 0.025), (0.0425, 0.025), (-0.0425, 0.025), (0.085, 0.025),
                     (-0.085, 0.025), (0.1325, 0.035), (-0.1325, 0.035)]:
        visuals.append(assets.Shape("box", (width, sy, board), (x, 0.0, top_z), rgba=PALLET_RGBA))
    stringer_h = sz - 2 * board
    for y in (-0.12, 0.0, 0.12):
        visuals.append(assets.Shape("box", (sx, 0.01, stringer_h), (0.0, y, 0.0), rgba=PALLET_RGBA))
    for x in (-0.1325, 0.0, 0.1325):
        visuals.append(assets.Shape("box", (0.035, sy, board), (x, 0.0, bottom_z), rgba=PALLET_RGBA))
    collision = assets.Shape("box", PALLET_SIZE)
    return assets.single_link_asset("pallet", [collision], visuals, mass=0.0, friction=1.0)


def stack_slots() -> list[tuple[tuple[float, float, float], tuple[float, float, float]]]:
    """Box sizes and pallet-frame centres of the 18-box stack, in creation order.

    Returns:
        (size, position) per box; layer by layer, x index outer, y index inner.
    """
    counts = list(STACK_COUNTS)
    size = [(STACK_SIDE - (c - 1) * STACK_GAP) / c for c in counts]
    slots = []
    for iz in range(counts[2]):
        counts[0], counts[1] = counts[1], counts[0]
        size[0], size[1] = size[1], size[0]
        for ix in range(counts[0]):
            for iy in range(counts[1]):
                pos = ((ix + 0.5) * size[0] + ix * STACK_GAP - STACK_SIDE / 2,
                       (iy + 0.5) * size[1] + iy * STACK_GAP - STACK_SIDE / 2,
                       (iz + 0.5) * size[2] + iz * STACK_GAP + STACK_Z0)
                slots.append((tuple(size), pos))
    return slots


class PalletizingBoxes(Task):
    """18 boxes spawned one by one; one zone stage over the pallet; 18 oracle steps."""

    name = "palletizing-boxes"
    max_steps = 30

    def reset(self, env) -> None:
        """Pallet, the full stack, depalletising, the zone goal, then the first spawn.

        Args:
            env: the environment.

        Raises:
            RuntimeError: if depalletising does not finish within the render cap.
        """
        env.add_object(pallet(), PALLET_POSE, category="fixed")
        boxes, points = [], {}
        for size, pos in stack_slots():
            pose = compose(PALLET_POSE, (np.array(pos), IDENTITY_QUAT))
            body = env.add_object(assets.box(size, mass=0.1, friction=1.0), pose)
            env.set_color(body, self.random_brown())
            boxes.append(body)
            points[body] = self.object_points(env, body)
        self.boxes = boxes
        targets, removed = [], []
        for _ in range(MAX_DEPALLETISE_RENDERS):
            if len(removed) == len(boxes):
                break
            _, height, mask = env.oracle_view()
            top = np.flatnonzero(height > np.max(height) - TOP_BAND)
            pixel = top[self.rng.randint(top.size)]
            body = next((b for b in boxes if int(mask.flat[pixel]) == b % 256), None)
            if body is None or body in removed:
                continue
            pos, quat = env.pose(body)
            targets.append((pos.copy(), quat.copy()))
            self._teleport(env, body, (pos + PARK_OFFSET, quat))
            removed.append(body)
        else:
            raise RuntimeError("palletizing-boxes: depalletising did not finish")
        self.spawn_order = removed[::-1]
        n = len(boxes)
        self.add_goal(objects=[(b, 0.0) for b in boxes], matches=np.eye(n), targets=targets,
                      replace=False, rotations=True, metric="zone", max_reward=1.0,
                      zones=[(PALLET_POSE, ZONE_SIZE)], points=points)
        self._spawn(env)

    def reward(self, env) -> float:
        """The base delta reward, then the spawn check and 480 physics steps (docs/benchmark.md §8.6).

        Args:
            env: the environment.

        Returns:
            This step's reward.
        """
        reward = super().reward(env)
        self._spawn(env)
        return reward

    def _spawn(self, env) -> None:
        """Spawn the next box if the near half is empty; end the episode when none is left."""
        if self.goals:
            if not self.spawn_order:
                self.goals = []
                return
            near = TASK_BOUNDS[1, 0], 0.0
            if not any(near[0] <= env.pose(b)[0][1] <= near[1] for b, _ in self.goals[0].objects):
                body = self.spawn_order.pop(0)
                theta = self.rng.rand() * 2 * np.pi
                self._teleport(env, body, (SPAWN_POSITION, yaw_quat(theta)))
        for _ in range(SPAWN_STEPS):
            env._step_physics()

    @staticmethod
    def _teleport(env, body: int, pose) -> None:
        """Reset a body's pose and zero its velocity."""
        p.resetBasePositionAndOrientation(body, tuple(map(float, pose[0])),
                                          tuple(map(float, pose[1])), physicsClientId=env.client)
        p.resetBaseVelocity(body, (0, 0, 0), (0, 0, 0), physicsClientId=env.client)
