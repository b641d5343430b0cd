"""packing-boxes: pack the boxes of a random k-d split back into their open container.

See docs/benchmark.md §8.8.

Draw order: the container size (x, y ~ U[0.05, 0.30], z = 0.05), its pose
sample(sx, sy, 0.05), the recursive k-d split of the interior (axis, then
cut, depth first, lower child first), one palette colour per leaf box (brown
excluded), then, box by box in creation order, a free-space pose. Each box's
pose inside the container is recorded as its target before it is teleported
out; the sampler sees the container and the boxes not yet moved. One zone
stage over all boxes (zone = container pose, (sx, sy, 0.05)), so each box
earns credit in proportion to its point count. The inherited oracle (7.6)
retires boxes within 1 cm of their own target and puts the farthest box back
at its recorded slot, one step per box.
"""

from __future__ import annotations

import numpy as np
import pybullet as p

from .. import assets
from ..assets import Shape
from ..constants import COLORS
from ..geometry import IDENTITY_QUAT, compose
from .base import Task

CONTAINER_BROWN = (156 / 255, 117 / 255, 95 / 255, 1.0)
WALL = 0.002
HEIGHT = 0.05
#: Interior margin and minimum box dimension of the k-d split (docs/benchmark.md §8.8).
MARGIN = 0.01
MIN_DIM = 0.05
#: Half of the gap left between two children of a split.
HALF_GAP = 0.005
BOX_COLORS = [c for name, c in COLORS.items() if name != "brown"]


def container(size: tuple[float, float, float]) -> assets.Asset:
    """Open brown box of 2 mm plates (floor + four walls), centred on its origin (friction 0.3).

    Args:
        size: (sx, sy, sz) outer extents.

    Returns:
        The asset.
    """
    sx, sy, sz = (float(s) for s in size)
    plates = [Shape("box", (sx, sy, WALL), (0.0, 0.0, -sz / 2)),
              Shape("box", (sx, WALL, sz), (0.0, sy / 2, 0.0)),
              Shape("box", (sx, WALL, sz), (0.0, -sy / 2, 0.0)),
              Shape("box", (WALL, sy, sz), (sx / 2, 0.0, 0.0)),
              Shape("box", (WALL, sy, sz), (-sx / 2, 0.0, 0.0))]
    return assets.single_link_asset("container", plates, mass=0.0, friction=0.3,
                                    rgba=CONTAINER_BROWN)


def split_boxes(rng: np.random.RandomState, lo: np.ndarray, hi: np.ndarray,
                ) -> list[tuple[np.ndarray, np.ndarray]]:
    """Random k-d split of the region [lo, hi] into boxes (docs/benchmark.md §8.8), depth first.

    An axis is a candidate when its length exceeds 2 * MIN_DIM; with no
    candidate the region is a leaf. Otherwise one candidate axis is drawn
    uniformly, then the cut c = lo + MIN_DIM + u * (L - 2 * MIN_DIM); the
    children are separated by a 1 cm gap around c.

    Args:
        rng: the task's generator.
        lo: region minimum corner.
        hi: region maximum corner.

    Returns:
        Leaves as (lo, hi) corner pairs, in creation order.
    """
    size = hi - lo
    candidates = np.flatnonzero(size > 2 * MIN_DIM)
    if candidates.size == 0:
        return [(lo, hi)]
    axis = int(rng.choice(candidates))
    cut = lo[axis] + MIN_DIM + rng.rand() * (size[axis] - 2 * MIN_DIM)
    lower_hi, upper_lo = hi.copy(), lo.copy()
    lower_hi[axis] = cut - HALF_GAP
    upper_lo[axis] = cut + HALF_GAP
    return split_boxes(rng, lo, lower_hi) + split_boxes(rng, upper_lo, hi)


class PackingBoxes(Task):
    """Random open container and the boxes of its k-d split; one zone stage over all boxes."""

    name = "packing-boxes"
    max_steps = 20

    def reset(self, env) -> None:
        """Container, split, boxes in the container, targets, then scatter (docs/benchmark.md §8.8 order).

        A box for which the sampler finds no free space stays in its slot (the
        original would crash there); it then counts as packed from the start.

        Args:
            env: the environment.
        """
        size = self.random_size((0.05, 0.05, HEIGHT), (0.30, 0.30, HEIGHT))
        sx, sy = float(size[0]), float(size[1])
        container_pose = self.random_pose(env, (sx, sy, HEIGHT))
        env.add_object(container((sx, sy, HEIGHT)), container_pose, category="fixed")
        root_lo = np.array([MARGIN, MARGIN, 0.0])
        root_hi = np.array([sx - MARGIN, sy - MARGIN, HEIGHT])
        leaves = split_boxes(self.rng, root_lo, root_hi)
        boxes = []
        for lo, hi in leaves:
            dims = tuple(float(d) for d in hi - lo)
            centre = (lo + hi) / 2 - np.array([sx / 2, sy / 2, 0.0])
            pose = compose(container_pose, (centre, IDENTITY_QUAT))
            color = BOX_COLORS[self.rng.randint(len(BOX_COLORS))]
            body = env.add_object(assets.box(dims, mass=0.1, friction=1.0, rgba=(*color, 1.0)), pose)
            boxes.append((body, dims))
        self.unplaced = 0
        targets, points = [], {}
        for body, dims in boxes:
            targets.append(env.pose(body))
            points[body] = self.object_points(env, body)
            pose = self.random_pose(env, dims)
            if pose is None:
                self.unplaced += 1
                continue
            p.resetBasePositionAndOrientation(body, tuple(map(float, pose[0])),
                                              tuple(map(float, pose[1])), physicsClientId=env.client)
        zone = (container_pose, (sx, sy, HEIGHT))
        self.add_goal(objects=[(body, 0.0) for body, _ in boxes], matches=np.eye(len(boxes)),
                      targets=targets, replace=False, rotations=True, metric="zone",
                      max_reward=1.0, zones=[zone], points=points)
