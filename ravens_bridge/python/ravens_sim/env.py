"""The Ravens simulation environment on PyBullet (docs/benchmark.md sections 2, 3, 5, 6).

`Environment` owns one PyBullet DIRECT client at 480 Hz. `reset(task, seed)`
rebuilds the scene in the original's load order (plane 0, workspace 1, UR5 2,
end-effector bodies 3-4, task objects from 5) and `step(action)` runs one
motion primitive, waits for the rigid objects to settle, and returns plain
data (dicts of NumPy arrays, floats and bools) for the Rust bridge:

    {"obs": {"color": uint8 (3, 480, 640, 3), "depth": float32 (3, 480, 640)} or None
             (not rendered: see `step`'s `observe`),
     "reward": float, "done": bool, "timed_out": bool,
     "info": {body_id: (position[3], quaternion xyzw[4], dimensions[3])}}

Cameras are stacked in the order (front, left, right) of docs/benchmark.md §2.7.

Deviations from the original, all deliberate:

* **Step budget instead of wall-clock timeout** (docs/benchmark.md §2.5, 17.1). Each movej
  may take at most `movej_step_budget(d, speed)` physics steps instead of 5 s
  of real time: twice the move's nominal step count d / speed (d its
  joint-space length), and never fewer than `MOVEJ_STEP_BUDGET` = 2400 (5 s of
  simulated time). Results then no longer depend on machine load, the same
  seed gives the same trajectory bit for bit, and slow long moves (a 180°
  place rotation at 0.001 rad per step) complete as in the original.
* **Settling cap** (docs/benchmark.md §2.6, 17.3): the settle loop stops after
  `SETTLE_STEP_CAP` steps (20 s simulated) instead of looping forever; it is
  never reached in normal episodes.
* **PyBullet file caching stays on.** The original disables it because one
  mesh file loaded at two scales reuses the first collision shape. Our
  assets bake the scale into content-hashed file names (see `assets.py`), so
  a cached file name always denotes the same geometry.
* **Rendering economies with identical outputs**: the agent cameras are
  rendered without a segmentation buffer (it is not part of the
  observation); the oracle camera (docs/benchmark.md §3.3) is rendered without shadows
  (it only uses depth and segmentation), without the ground plane (which the
  workspace mat covers everywhere inside the task bounds), and only over
  its central 320 of 480 rows, which cover the bounds' 0.5 m in x on
  exactly the same pixel rays (`constants.ORACLE_CAMERA_RENDERED`).
* Observations always carry real images, also after a timeout (the later
  code's behaviour, docs/benchmark.md §17.20).

Renderer: TinyRenderer (CPU) by default, as used for the published data
(docs/benchmark.md §3.2); `renderer="egl"` loads PyBullet's EGL plugin and fails loudly if
it cannot. EGL is a different benchmark rendering, not a faster copy of TinyRenderer's:

* once loaded, the plugin serves every `getCameraImage` call, the oracle camera's included
  (PyBullet ignores the TinyRenderer flag then), and OpenGL puts object edges up to a pixel
  from where TinyRenderer puts them. The oracle view decides where objects are placed at
  reset and where the oracle grasps, so a seed's episode under EGL is not its episode under
  TinyRenderer (for most tasks the objects already start elsewhere);
* the agent cameras' colours are shaded differently, and their near plane is
  `EGL_AGENT_NEAR` instead of 0.01 m.

`scripts/egl_probe.py` measures these differences (results/ravens/renderer/probe/egl.json).

Demos, training and evaluation must therefore use one renderer; TinyRenderer is the
benchmark's.
"""

from __future__ import annotations

import dataclasses
import importlib.util
from typing import Any

import numpy as np
import pybullet as p

from . import assets
from .constants import (
    AGENT_CAMERAS,
    ARM_JOINTS,
    DEFAULT_SPEED,
    EGL_AGENT_NEAR,
    GRAVITY,
    HOME_JOINTS,
    IK_LOWER,
    IK_MAX_ITERATIONS,
    IK_RANGES,
    IK_RESIDUAL,
    IK_UPPER,
    JOINT_TOLERANCE,
    MOVEJ_BUDGET_MARGIN,
    MOVEJ_STEP_BUDGET,
    ORACLE_CAMERA_RENDERED,
    SETTLE_SPEED,
    SETTLE_STEP_CAP,
    TASK_BOUNDS,
    TIME_STEP,
    TOOL_TIP_LINK,
    CameraConfig,
)
from .geometry import Pose, quat_to_matrix
from .grippers import END_EFFECTORS
from .heightmap import camera_points, heightmap_from_points, linearize_depth
from .primitives import PRIMITIVES
from .tasks import Task, make_task
from .timing import Timers

RENDERERS = ("tiny", "egl")
OBJECT_CATEGORIES = ("fixed", "rigid", "deformable")


class Environment:
    """PyBullet Ravens environment.

    Args:
        assets_root: asset cache directory (default: see `assets.default_cache_dir`).
        renderer: "tiny" (CPU TinyRenderer, default) or "egl" (GPU/EGL plugin).
        time_step: physics time step (docs/benchmark.md §2.1: 1/480 s).
        step_budget: the floor of every movej call's step budget (see
            `movej_step_budget`).
        render_observations: if False, `step`/`reset` return no images
            (`obs` is None); useful for oracle-only runs.

    Raises:
        ValueError: for an unknown renderer.
        RuntimeError: if the EGL plugin cannot be loaded.
    """

    def __init__(self, assets_root: str | None = None, renderer: str = "tiny",
                 time_step: float = TIME_STEP, step_budget: int = MOVEJ_STEP_BUDGET,
                 render_observations: bool = True):
        if renderer not in RENDERERS:
            raise ValueError(f"unknown renderer {renderer!r}; valid: {', '.join(RENDERERS)}")
        self.assets = assets.AssetCache(assets_root)
        self.time_step = time_step
        self.step_budget = step_budget
        self.default_speed = DEFAULT_SPEED
        self.render_observations = render_observations
        self.timers = Timers()
        self.physics_steps = 0
        self.client = p.connect(p.DIRECT)
        self.renderer = renderer
        self._render_flag = p.ER_TINY_RENDERER
        if renderer == "egl":
            self._load_egl()
            self._render_flag = p.ER_BULLET_HARDWARE_OPENGL
        self.task = None
        self.plane = -1
        self.robot = -1
        self.ee = None
        self.objects: dict[str, list[int]] = {c: [] for c in OBJECT_CATEGORIES}

    def _load_egl(self) -> None:
        """Load PyBullet's EGL renderer plugin or raise a clear error."""
        spec = importlib.util.find_spec("eglRenderer")
        if spec is None or spec.origin is None:
            raise RuntimeError("renderer='egl' requested but pybullet's eglRenderer module is missing")
        plugin = p.loadPlugin(spec.origin, "_eglRendererPlugin", physicsClientId=self.client)
        if plugin < 0:
            raise RuntimeError(
                f"renderer='egl' requested but the EGL plugin at {spec.origin} failed to load "
                "(no EGL device/driver?); use renderer='tiny'")

    def close(self) -> None:
        """Disconnect the PyBullet client."""
        if self.client >= 0:
            p.disconnect(physicsClientId=self.client)
            self.client = -1

    def __enter__(self) -> Environment:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # --- Scene -----------------------------------------------------------

    def load_body(self, asset: assets.Asset, pose: Pose, fixed: bool = False) -> int:
        """Load a generated asset without registering it as a task object.

        Args:
            asset: the asset.
            pose: base pose (position, quaternion).
            fixed: load with a fixed base.

        Returns:
            The body unique ID.
        """
        return p.loadURDF(self.assets.path(asset), tuple(map(float, pose[0])),
                          tuple(map(float, pose[1])), useFixedBase=fixed,
                          physicsClientId=self.client)

    def add_object(self, asset: assets.Asset, pose: Pose, category: str = "rigid") -> int:
        """Load a task object and register it (docs/benchmark.md §7.1).

        Args:
            asset: the asset.
            pose: base pose.
            category: "fixed" (static, not graspable), "rigid" (free body) or
                "deformable".

        Returns:
            The body unique ID.

        Raises:
            ValueError: for an unknown category.
        """
        if category not in OBJECT_CATEGORIES:
            raise ValueError(f"unknown category {category!r}; valid: {', '.join(OBJECT_CATEGORIES)}")
        body = self.load_body(asset, pose, fixed=category == "fixed")
        self.objects[category].append(body)
        return body

    def object_ids(self) -> list[int]:
        """All registered task objects: fixed, rigid, deformable, in that order.

        Returns:
            Body IDs.
        """
        return [i for c in OBJECT_CATEGORIES for i in self.objects[c]]

    def set_color(self, body: int, rgba: tuple[float, ...]) -> None:
        """Recolour every visual shape of a body.

        Args:
            body: body ID.
            rgba: colour; an RGB triple gets alpha 1.
        """
        rgba = tuple(rgba) + (1.0,) * (4 - len(rgba))
        for link in range(-1, p.getNumJoints(body, physicsClientId=self.client)):
            p.changeVisualShape(body, link, rgbaColor=rgba, physicsClientId=self.client)

    def pose(self, body: int) -> Pose:
        """Base (centre-of-mass) pose of a body.

        Args:
            body: body ID.

        Returns:
            (position, quaternion) arrays.
        """
        pos, quat = p.getBasePositionAndOrientation(body, physicsClientId=self.client)
        return np.array(pos), np.array(quat)

    # --- Episode API -----------------------------------------------------

    def reset(self, task: str | Task, seed: int | None = None) -> dict[str, Any]:
        """Start an episode of `task` whose randomness comes from `seed` (docs/benchmark.md §2.2, 14).

        Args:
            task: task name, one of `ravens_sim.tasks.TASKS`, or a freshly
                constructed `Task` instance (already seeded; `seed` is then ignored).
            seed: episode seed (train even, test odd; see `tasks.seeds`);
                required with a task name.

        Returns:
            The step result of the initial no-action step (reward 0).

        Raises:
            KeyError: for an unknown task name (the message lists the valid ones).
            ValueError: for a task name without a seed.
        """
        if isinstance(task, str):
            if seed is None:
                raise ValueError("reset(task_name, seed) needs a seed")
            task = make_task(task, seed)
        self.task = task
        cid = self.client
        p.resetSimulation(physicsClientId=cid)
        p.setPhysicsEngineParameter(enableFileCaching=1, physicsClientId=cid)
        p.setTimeStep(self.time_step, physicsClientId=cid)
        p.setGravity(*GRAVITY, physicsClientId=cid)
        self.objects = {c: [] for c in OBJECT_CATEGORIES}
        self.plane = self.load_body(assets.plane(), ((0, 0, -0.001), (0, 0, 0, 1)), fixed=True)
        self.load_body(assets.workspace(), ((0.5, 0, 0), (0, 0, 0, 1)), fixed=True)
        self.robot = self.load_body(assets.ur5(), ((0, 0, 0), (0, 0, 0, 1)), fixed=True)
        self.ee = END_EFFECTORS[self.task.end_effector](self)
        for joint, angle in zip(ARM_JOINTS, HOME_JOINTS, strict=True):
            p.resetJointState(self.robot, joint, float(angle), physicsClientId=cid)
        self.ee.release()
        self.task.reset(self)
        return self.step(None)

    def step(self, action: dict[str, Any] | None = None,
             observe: str = "always") -> dict[str, Any]:
        """Execute one primitive and report the outcome (docs/benchmark.md §2.6).

        Args:
            action: {"pose0": (position[3], quaternion[4]), "pose1": (...)}, or
                None for a no-op step (used at reset and when the oracle gives up).
            observe: when to render the agent cameras afterwards: "always",
                "unless-done" (not when the episode has ended) or "never". Rendering
                does not touch the simulation, so the choice changes nothing else.

        Returns:
            {"obs", "reward", "done", "timed_out", "info"}; see the module docstring.

        Raises:
            RuntimeError: if called before `reset`.
            ValueError: for a malformed action.
        """
        if self.task is None:
            raise RuntimeError("call reset(task, seed) before step()")
        timed_out = False
        if action is not None:
            pose0, pose1 = _parse_action(action)
            primitive = PRIMITIVES[self.task.primitive]
            timed_out = primitive(self, pose0, pose1, height=self.task.lift_height,
                                  speed=self.task.speed)
        if timed_out:
            reward, done = 0.0, True
        else:
            self._settle()
            reward = float(self.task.reward(self)) if action is not None else 0.0
            done = bool(self.task.done())
        render = self.render_observations and (
            observe == "always" or (observe == "unless-done" and not done))
        return {"obs": self.observation() if render else None,
                "reward": reward, "done": done, "timed_out": timed_out, "info": self.info()}

    def info(self) -> dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """Pose and first-visual-shape dimensions of every task object (docs/benchmark.md §2.8).

        Returns:
            Mapping body ID -> (position, quaternion, dimensions).
        """
        return {body: (*self.pose(body), self.dimensions(body)) for body in self.object_ids()}

    def dimensions(self, body: int) -> np.ndarray:
        """Dimensions of a body's first visual shape as PyBullet reports them (docs/benchmark.md §2.8).

        Args:
            body: body ID.

        Returns:
            Box extents, (radius, 0, 0), (length, radius, 0) or the mesh scale.
        """
        return np.array(p.getVisualShapeData(body, physicsClientId=self.client)[0][3])

    def observation(self) -> dict[str, np.ndarray]:
        """Colour and depth images of the three agent cameras (docs/benchmark.md §2.7).

        Returns:
            {"color": uint8 (3, 480, 640, 3), "depth": float32 (3, 480, 640)}.
        """
        colors, depths = [], []
        with self.timers.section("render_agent"):
            for config in AGENT_CAMERAS:
                color, depth, _ = self.render(config)
                colors.append(color)
                depths.append(depth)
        return {"color": np.stack(colors), "depth": np.stack(depths)}

    # --- Rendering (docs/benchmark.md §3) ---------------------------------------------

    def render(self, config: CameraConfig, segmentation: bool = False,
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Render one camera.

        Args:
            config: the camera.
            segmentation: also return the uint8 object-ID mask.

        Returns:
            (color uint8 (H, W, 3), depth float32 (H, W), mask uint8 (H, W) or None).
        """
        if self.renderer == "egl" and config.zrange[0] < EGL_AGENT_NEAR:
            # EGL's 16-bit depth buffer needs a farther near plane (see EGL_AGENT_NEAR); the
            # depth is linearised with the same range, so it stays metric.
            config = dataclasses.replace(config, zrange=(EGL_AGENT_NEAR, config.zrange[1]))
        height, width = config.image_size
        rot = quat_to_matrix(config.rotation)
        eye = np.asarray(config.position, np.float64)
        view = p.computeViewMatrix(tuple(eye), tuple(eye + rot[:, 2]), tuple(-rot[:, 1]),
                                   physicsClientId=self.client)
        fov = np.degrees(2 * np.arctan((height / 2) / config.intrinsics[1]))
        near, far = config.zrange
        proj = p.computeProjectionMatrixFOV(fov, width / height, near, far,
                                            physicsClientId=self.client)
        flags = 0 if segmentation else p.ER_NO_SEGMENTATION_MASK
        _, _, rgba, zbuffer, seg = p.getCameraImage(
            width, height, view, proj, shadow=int(config.shadow), flags=flags,
            renderer=self._render_flag, physicsClientId=self.client)
        color = np.asarray(rgba, np.uint8).reshape(height, width, 4)[..., :3]
        depth = linearize_depth(np.asarray(zbuffer, np.float32).reshape(height, width), config.zrange)
        mask = np.asarray(seg).reshape(height, width).astype(np.uint8) if segmentation else None
        return color, depth, mask

    def oracle_view(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Top-down oracle heightmap with task bounds z <= 0.30 (docs/benchmark.md §3.3).

        Returns:
            (colormap uint8 (320, 160, 3), heightmap float32 (320, 160),
            object-ID mask uint8 (320, 160)).
        """
        with self.timers.section("render_oracle"):
            config = ORACLE_CAMERA_RENDERED
            # The mat hides the plane everywhere inside the bounds; skipping
            # the plane halves TinyRenderer's fill cost for this view.
            p.changeVisualShape(self.plane, -1, rgbaColor=(1, 1, 1, 0), physicsClientId=self.client)
            color, depth, mask = self.render(config, segmentation=True)
            p.changeVisualShape(self.plane, -1, rgbaColor=(1, 1, 1, 1), physicsClientId=self.client)
            channels = np.concatenate([color, mask[..., None]], axis=-1)
            height, cmap = heightmap_from_points(camera_points(depth, config), channels, TASK_BOUNDS)
        return cmap[..., :3], height, cmap[..., 3]

    # --- Motion (docs/benchmark.md §2.4, 2.5) -------------------------------------------

    def joint_positions(self) -> np.ndarray:
        """Current positions of the six arm joints.

        Returns:
            Array of 6 angles.
        """
        states = p.getJointStates(self.robot, ARM_JOINTS, physicsClientId=self.client)
        return np.array([s[0] for s in states])

    def solve_ik(self, pose: Pose) -> np.ndarray:
        """Null-space IK for the tool tip (link 10), wrist angles wrapped (docs/benchmark.md §2.4).

        Args:
            pose: target (position, quaternion); identity points the tool down.

        Returns:
            Six joint angles.
        """
        with self.timers.section("ik"):
            joints = np.array(p.calculateInverseKinematics(
                self.robot, TOOL_TIP_LINK, tuple(map(float, pose[0])), tuple(map(float, pose[1])),
                lowerLimits=IK_LOWER, upperLimits=IK_UPPER, jointRanges=IK_RANGES,
                restPoses=tuple(HOME_JOINTS), maxNumIterations=IK_MAX_ITERATIONS,
                residualThreshold=IK_RESIDUAL, physicsClientId=self.client))
        joints[2:] = (joints[2:] + np.pi) % (2 * np.pi) - np.pi
        return joints

    def movej(self, target: np.ndarray, speed: float = DEFAULT_SPEED) -> bool:
        """Move the arm in joint space toward `target` at `speed` rad per step (docs/benchmark.md §2.5).

        The call may take `movej_step_budget` physics steps, computed from
        the distance between the joints at the call and `target`.

        Args:
            target: six joint angles.
            speed: joint-space step length per physics step.

        Returns:
            True if the step budget ran out before convergence (timeout).
        """
        target = np.asarray(target, np.float64)
        gains = (1.0,) * len(ARM_JOINTS)
        budget = movej_step_budget(float(np.linalg.norm(target - self.joint_positions())), speed,
                                   self.step_budget)
        for _ in range(budget):
            current = self.joint_positions()
            diff = target - current
            if np.all(np.abs(diff) < JOINT_TOLERANCE):
                return False
            step = current + speed * diff / np.linalg.norm(diff)
            p.setJointMotorControlArray(self.robot, ARM_JOINTS, p.POSITION_CONTROL,
                                        targetPositions=tuple(step), positionGains=gains,
                                        physicsClientId=self.client)
            self._step_physics()
        return not np.all(np.abs(target - self.joint_positions()) < JOINT_TOLERANCE)

    def movep(self, pose: Pose, speed: float = DEFAULT_SPEED) -> bool:
        """Move the tool tip to a pose: IK, then movej (docs/benchmark.md §2.5).

        Args:
            pose: target (position, quaternion).
            speed: joint-space speed.

        Returns:
            True on timeout.
        """
        return self.movej(self.solve_ik(pose), speed)

    def _step_physics(self) -> None:
        """One `stepSimulation`, timed and counted."""
        with self.timers.section("physics"):
            p.stepSimulation(physicsClientId=self.client)
        self.physics_steps += 1

    def _settle(self) -> None:
        """Step until every rigid object's linear speed is below 5 mm/s (docs/benchmark.md §2.6)."""
        rigid = self.objects["rigid"]
        for _ in range(SETTLE_STEP_CAP):
            speeds = [np.linalg.norm(p.getBaseVelocity(b, physicsClientId=self.client)[0])
                      for b in rigid]
            if all(s < SETTLE_SPEED for s in speeds):
                return
            self._step_physics()


def movej_step_budget(distance: float, speed: float, floor: int = MOVEJ_STEP_BUDGET) -> int:
    """Physics steps a movej of joint-space length `distance` at `speed` may take.

    The rule of `constants.MOVEJ_STEP_BUDGET`: MOVEJ_BUDGET_MARGIN times the
    nominal step count distance / speed, and never fewer than `floor`.

    Args:
        distance: Euclidean joint-space distance (rad) from the start joints to
            the target; a non-finite one (a NaN IK solution) gets `floor`, the
            budget such a move always had.
        speed: joint-space step length per physics step (rad), > 0.
        floor: the smallest budget (default `MOVEJ_STEP_BUDGET`).

    Returns:
        The step budget.

    Raises:
        ValueError: for a non-positive or non-finite speed.
    """
    if not (np.isfinite(speed) and speed > 0):
        raise ValueError(f"movej speed must be a positive number of rad per step, got {speed!r}")
    if not np.isfinite(distance):
        return int(floor)
    return max(int(floor), int(np.ceil(MOVEJ_BUDGET_MARGIN * distance / speed)))


def _parse_action(action: dict[str, Any]) -> tuple[Pose, Pose]:
    """Validate an action dict and convert it to two float64 poses."""
    poses = []
    for key in ("pose0", "pose1"):
        if key not in action:
            raise ValueError(f"action needs keys 'pose0' and 'pose1', got {sorted(action)}")
        try:
            pos, quat = action[key]
            pos = np.asarray(pos, np.float64).reshape(3)
            quat = np.asarray(quat, np.float64).reshape(4)
        except (TypeError, ValueError) as err:
            raise ValueError(f"action[{key!r}] must be (position[3], quaternion xyzw[4])") from err
        if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(quat))):
            raise ValueError(f"action[{key!r}] contains non-finite values")
        poses.append((pos, quat))
    return poses[0], poses[1]
