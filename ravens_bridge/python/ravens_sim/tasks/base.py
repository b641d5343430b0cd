"""Task framework shared by all ten tasks (docs/benchmark.md section 7).

A task builds its scene in `reset(env)` (objects via `env.add_object`,
placed with `random_pose`), declares what success means as an ordered list
of `Goal` stages (`add_goal`), and inherits:

* the partial-credit delta reward over the first unfinished stage (7.3);
* `done` (7.4);
* the free-space pose sampler (7.5);
* the scripted oracle (7.6), which derives its actions from the goals;
* the random helpers of 7.7.

Per-task constants (7.8) are class attributes. All randomness is drawn from
`self.rng`, one `numpy.random.RandomState` (MT19937) seeded with the episode
seed (docs/benchmark.md §14); nothing else in the package draws random numbers.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from ..constants import PIXEL_SIZE, TASK_BOUNDS
from ..geometry import IDENTITY_QUAT, Pose, compose, invert, rotate, yaw_of, yaw_quat
from ..heightmap import pix_to_xyz

if TYPE_CHECKING:
    from ..env import Environment

#: The zone metric's height limit (docs/benchmark.md §1, 7.3).
ZONE_Z_MAX = 0.30
#: Spacing of the zone metric's object point grid (docs/benchmark.md §7.3).
ZONE_POINT_SPACING = 0.02


@dataclass
class Goal:
    """One goal stage (docs/benchmark.md §7.2).

    Attributes:
        objects: (body ID, symmetry in radians) per object; 0 ignores
            rotation, 2π means no symmetry, π/2 means 4-fold, ...
        matches: (N_obj, N_tgt) 0/1 matrix of allowed object -> target pairs.
        targets: target poses.
        replace: several objects may use one target (the oracle retires none).
        rotations: if False the oracle commands an identity place orientation.
        metric: "pose" or "zone".
        max_reward: this stage's share of the episode's total reward of 1.
        zones: for "zone": [(zone pose, zone size (sx, sy, sz))].
        points: for "zone": body ID -> (N, 3) points in the object frame.
    """

    objects: list[tuple[int, float]]
    matches: np.ndarray
    targets: list[Pose]
    replace: bool
    rotations: bool
    metric: str
    max_reward: float
    zones: list[tuple[Pose, tuple[float, float, float]]] | None = None
    points: dict[int, np.ndarray] | None = None


def seeds(split: str, n: int, start: int = 0) -> list[int]:
    """Episode seeds of a split: train even (0, 2, ...), test odd (1, 3, ...) (docs/benchmark.md §10.1, 14).

    Args:
        split: "train" or "test".
        n: number of seeds.
        start: index of the first seed in the split's sequence.

    Returns:
        The seeds.

    Raises:
        ValueError: for an unknown split.
    """
    offsets = {"train": 0, "test": 1}
    if split not in offsets:
        raise ValueError(f"unknown split {split!r}; valid: train, test")
    return [2 * (start + i) + offsets[split] for i in range(n)]


def grid_points(dims, spacing: float = ZONE_POINT_SPACING) -> np.ndarray:
    """The original's zone-metric point set of an object with extents `dims` (docs/benchmark.md §7.3).

    Per axis `np.arange(-d/2, d/2, spacing)`: from −d/2 in steps of `spacing`
    while strictly below d/2, so the grid is anchored at the −x, −y, −z
    corner and is not centred. A 1 cm cube gets the single point
    (−5, −5, −5) mm, its corner (docs/benchmark.md §8.10); a 4 cm cube gets
    2 x 2 x 2 = 8 points at −2 and 0 cm per axis.

    Args:
        dims: (dx, dy, dz) extents in metres, as PyBullet reports them for the
            body's first visual shape.
        spacing: grid spacing.

    Returns:
        (N, 3) points in the object frame, x slowest and z fastest.

    Raises:
        ValueError: unless `dims` holds three positive extents.
    """
    dims = np.asarray(dims, np.float64)
    if dims.shape != (3,) or not np.all(dims > 0):
        raise ValueError(f"grid_points needs three positive extents, got {dims.tolist()}")
    axes = [np.arange(-d / 2, d / 2, spacing) for d in dims]
    grid = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.reshape(-1) for g in grid], axis=1)


def erode(free: np.ndarray, k: int) -> np.ndarray:
    """Binary erosion by a k x k square with OpenCV semantics (docs/benchmark.md §7.5 step 4).

    The anchor is the kernel centre (k // 2), so output (i, j) is the minimum
    over rows i - k//2 ... i + k - 1 - k//2 (same for columns); pixels outside
    the image do not erode.

    Args:
        free: 2-D boolean/0-1 array.
        k: kernel side in pixels.

    Returns:
        Boolean array of the same shape.
    """
    free = np.asarray(free).astype(bool)
    if k <= 1:
        return free.copy()
    a = k // 2
    blocked = np.pad(~free, ((a, k - 1 - a), (a, k - 1 - a)), constant_values=False)
    integral = np.zeros((blocked.shape[0] + 1, blocked.shape[1] + 1), np.int64)
    integral[1:, 1:] = np.cumsum(np.cumsum(blocked, axis=0), axis=1)
    rows, cols = free.shape
    window = (integral[k:k + rows, k:k + cols] - integral[:rows, k:k + cols]
              - integral[k:k + rows, :cols] + integral[:rows, :cols])
    return window == 0


class Task:
    """Base class of all tasks; subclasses set the class constants and implement `reset`.

    Args:
        seed: episode seed; seeds `self.rng`.

    Class attributes (docs/benchmark.md §7.8):
        name: registry name, e.g. "block-insertion".
        max_steps: episode step limit enforced by outer loops.
        pos_eps: planar position tolerance of the pose metric (m).
        rot_eps: yaw tolerance of the pose metric (rad).
        end_effector: "suction" or "spatula".
        primitive: "pick_place" or "push".
        lift_height: pick-and-place lift height h.
        speed: pick-and-place speed σ for the lift and place descent.
    """

    name: ClassVar[str] = ""
    max_steps: ClassVar[int] = 10
    pos_eps: ClassVar[float] = 0.01
    rot_eps: ClassVar[float] = float(np.deg2rad(15))
    end_effector: ClassVar[str] = "suction"
    primitive: ClassVar[str] = "pick_place"
    lift_height: ClassVar[float] = 0.32
    speed: ClassVar[float] = 0.01

    def __init__(self, seed: int):
        self.seed = int(seed)
        self.rng = np.random.RandomState(self.seed)
        self.goals: list[Goal] = []
        self.progress = 0.0
        self.total_reward = 0.0

    # --- To implement -----------------------------------------------------

    def reset(self, env: Environment) -> None:
        """Build the scene and declare the goals; called once per episode.

        Args:
            env: the environment, with the fixed scene and robot loaded.
        """
        raise NotImplementedError(f"{type(self).__name__} must implement reset(env)")

    # --- Goals and reward (7.2-7.4) ------------------------------------------

    def add_goal(self, objects: list[tuple[int, float]], matches: np.ndarray, targets: list[Pose],
                 replace: bool, rotations: bool, metric: str, max_reward: float,
                 zones: list[tuple[Pose, tuple[float, float, float]]] | None = None,
                 points: dict[int, np.ndarray] | None = None) -> Goal:
        """Append a goal stage (see `Goal` for the fields).

        Args:
            objects: (body ID, symmetry) pairs.
            matches: (N_obj, N_tgt) allowed pairs.
            targets: target poses.
            replace: several objects may share a target.
            rotations: oracle commands target yaw (else identity).
            metric: "pose" or "zone".
            max_reward: stage share of the total reward.
            zones: zone metric: [(pose, size)].
            points: zone metric: object point sets (`object_points` builds them).

        Returns:
            The new goal.

        Raises:
            ValueError: for inconsistent shapes or an unknown metric.
        """
        matches = np.asarray(matches, np.int64)
        if metric not in ("pose", "zone"):
            raise ValueError(f"unknown metric {metric!r}; valid: pose, zone")
        if matches.shape != (len(objects), len(targets)):
            raise ValueError(f"matches has shape {matches.shape}, expected "
                             f"({len(objects)}, {len(targets)})")
        if metric == "zone" and (zones is None or points is None):
            raise ValueError("the zone metric needs `zones` and `points`")
        targets = [(np.asarray(t[0], np.float64), np.asarray(t[1], np.float64)) for t in targets]
        goal = Goal(list(objects), matches, targets, replace, rotations, metric, float(max_reward),
                    zones, points)
        self.goals.append(goal)
        return goal

    def is_match(self, pose: Pose, target: Pose, symmetry: float) -> bool:
        """Pose-metric match: planar distance < pos_eps and, if symmetry > 0, yaw error < rot_eps.

        Args:
            pose: object pose.
            target: target pose.
            symmetry: rotational symmetry in radians (0 ignores rotation).

        Returns:
            Whether the object is in place.
        """
        if np.linalg.norm(np.asarray(pose[0][:2]) - np.asarray(target[0][:2])) >= self.pos_eps:
            return False
        if symmetry > 0:
            err = abs(yaw_of(pose[1]) - yaw_of(target[1])) % symmetry
            if err > symmetry / 2:
                err = symmetry - err
            return err < self.rot_eps
        return True

    def stage_credit(self, env: Environment, goal: Goal) -> float:
        """Credit of one stage under its metric (docs/benchmark.md §7.3).

        Args:
            env: the environment.
            goal: the stage.

        Returns:
            Credit in [0, goal.max_reward].
        """
        if goal.metric == "pose":
            placed = 0
            for i, (body, symmetry) in enumerate(goal.objects):
                pose = env.pose(body)
                if any(goal.matches[i, j] and self.is_match(pose, target, symmetry)
                       for j, target in enumerate(goal.targets)):
                    placed += 1
            return goal.max_reward * placed / len(goal.objects)
        inside, total = 0, 0
        for body, _ in goal.objects:
            pts = goal.points[body]
            world = rotate(env.pose(body)[1], pts) + env.pose(body)[0]
            total += len(pts)
            for zone_pose, zone_size in goal.zones:
                inv = invert(zone_pose)
                local = rotate(inv[1], world) + inv[0]
                inside += int(np.sum((np.abs(local[:, 0]) < zone_size[0] / 2)
                                     & (np.abs(local[:, 1]) < zone_size[1] / 2)
                                     & (local[:, 2] < ZONE_Z_MAX)))
        return goal.max_reward * inside / max(total, 1)

    def reward(self, env: Environment) -> float:
        """Delta reward after an action; completes and removes the stage when due (docs/benchmark.md §7.3).

        Args:
            env: the environment.

        Returns:
            This step's reward (may be negative).
        """
        if not self.goals:
            return 0.0
        goal = self.goals[0]
        credit = self.stage_credit(env, goal)
        reward = self.progress + credit - self.total_reward
        self.total_reward = self.progress + credit
        if abs(goal.max_reward - credit) < 0.01:
            self.progress += goal.max_reward
            self.goals.pop(0)
        return reward

    def done(self) -> bool:
        """Whether all stages are complete or the cumulative reward exceeds 0.99 (docs/benchmark.md §7.4).

        Returns:
            Done flag.
        """
        return not self.goals or self.total_reward > 0.99

    # --- Sampler and helpers (7.5, 7.7) -----------------------------------

    def random_pose(self, env: Environment, size: tuple[float, float, float]) -> Pose | None:
        """Free-space pose sampler (docs/benchmark.md §7.5).

        Args:
            env: the environment (renders the oracle camera).
            size: footprint (sx, sy, sz).

        Returns:
            (position (x, y, sz/2), yaw-only quaternion), or None when no free
            pixel is left.
        """
        _, height, mask = env.oracle_view()
        free = np.ones(mask.shape, bool)
        for body in env.object_ids():
            free[mask == (body % 256)] = False
        free[0, :] = free[-1, :] = free[:, 0] = free[:, -1] = False
        k = int(np.round(np.sqrt(size[0] ** 2 + size[1] ** 2) / PIXEL_SIZE))
        free = erode(free, k)
        candidates = np.flatnonzero(free)
        if candidates.size == 0:
            return None
        u, v = np.unravel_index(candidates[self.rng.randint(candidates.size)], free.shape)
        pos = pix_to_xyz((u, v), height, TASK_BOUNDS)
        pos[2] = size[2] / 2
        theta = self.rng.rand() * 2 * np.pi
        return pos, yaw_quat(theta)

    def random_size(self, lo: tuple[float, float, float], hi: tuple[float, float, float],
                    ) -> np.ndarray:
        """Random box size from one 3-uniform draw in x, y, z order (docs/benchmark.md §7.7).

        Args:
            lo: minimum (x, y, z).
            hi: maximum (x, y, z).

        Returns:
            The size.
        """
        lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
        return lo + self.rng.rand(3) * (hi - lo)

    def random_brown(self) -> tuple[float, float, float, float]:
        """Random brown: shade ~ U[0.5, 1.5) times (156, 117, 95) (docs/benchmark.md §7.7).

        Returns:
            rgba in [0, 1].
        """
        shade = self.rng.rand() + 0.5
        return (156 * shade / 255, 117 * shade / 255, 95 * shade / 255, 1.0)

    @staticmethod
    def object_points(env: Environment, body: int, spacing: float = ZONE_POINT_SPACING) -> np.ndarray:
        """Zone-metric point set of a body: `grid_points` of its first visual shape's extents.

        Every zone task builds its objects' points here (docs/benchmark.md §7.3).

        Args:
            env: the environment.
            body: body ID.
            spacing: grid spacing.

        Returns:
            (N, 3) points in the body frame.
        """
        return grid_points(env.dimensions(body), spacing)

    # --- Oracle (7.6) -------------------------------------------------------

    def oracle(self, env: Environment) -> dict[str, Any] | None:
        """Scripted demonstrator action for the first unfinished stage (docs/benchmark.md §7.6).

        Args:
            env: the environment (renders the oracle camera).

        Returns:
            {"pose0": (pos, quat), "pose1": (pos, quat)}, or None when no
            candidate object is visible (the goals are then cleared, which
            ends the episode as a failure).
        """
        if not self.goals:
            return None
        _, height, mask = env.oracle_view()
        goal = self.goals[0]
        matches = goal.matches.copy()
        poses = [env.pose(body) for body, _ in goal.objects]
        if not goal.replace:
            for i, (_, symmetry) in enumerate(goal.objects):
                for j in np.flatnonzero(matches[i]):
                    if self.is_match(poses[i], goal.targets[j], symmetry):
                        matches[i, :] = 0
                        matches[:, j] = 0
        nearest, distances = [], []
        for i in range(len(goal.objects)):
            allowed = np.flatnonzero(matches[i])
            dists = [float(np.linalg.norm(poses[i][0] - goal.targets[j][0])) for j in allowed]
            nearest.append(int(allowed[np.argmin(dists)]) if dists else -1)
            distances.append(min(dists) if dists else 0.0)
        order = [i for i in np.argsort(distances, kind="stable")[::-1] if distances[i] > 0]
        for i in order:
            body = goal.objects[i][0]
            pixels = np.flatnonzero(mask == (body % 256))
            if pixels.size == 0:
                continue
            u, v = np.unravel_index(pixels[self.rng.randint(pixels.size)], mask.shape)
            pick = (pix_to_xyz((u, v), height, TASK_BOUNDS), IDENTITY_QUAT.copy())
            obj_yaw = (poses[i][0], yaw_quat(yaw_of(poses[i][1])))
            place = compose(compose(goal.targets[nearest[i]], invert(obj_yaw)), pick)
            if not goal.rotations:
                place = (place[0], IDENTITY_QUAT.copy())
            return {"pose0": pick, "pose1": place}
        self.goals = []
        return None


class EmptyTask(Task):
    """The workspace mat on the ground plane and nothing else: no objects, no goals. Not a
    benchmark task (not in `TASKS`); for checks of the cameras, the grippers and the
    renderers."""

    name = "empty"

    def reset(self, env: Environment) -> None:
        """Add nothing.

        Args:
            env: the environment.
        """
