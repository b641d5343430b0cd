"""Benchmark-wide constants, defined once (docs/benchmark.md sections 1, 2, 3).

Everything that the environment, the heightmap code, the tasks and the tests
share lives here: workspace bounds, the heightmap grid, physics rate, robot
joint indices and IK parameters, and the camera configurations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# --- Workspace and pixel grid (docs/benchmark.md §1) ------------------------------------

#: Task/oracle-side bounds [[x0, x1], [y0, y1], [z0, z1]] (z-max 0.30).
TASK_BOUNDS = np.array([[0.25, 0.75], [-0.5, 0.5], [0.0, 0.30]])
#: Agent/dataset-side bounds (z-max 0.28, which removes the robot).
AGENT_BOUNDS = np.array([[0.25, 0.75], [-0.5, 0.5], [0.0, 0.28]])
#: Heightmap cell size in metres.
PIXEL_SIZE = 0.003125
#: Heightmap shape (rows along world y, columns along world x).
HEIGHTMAP_SHAPE = (320, 160)

# --- Physics (docs/benchmark.md §2.1) ----------------------------------------------------

#: Simulation time step for collection and evaluation.
TIME_STEP = 1.0 / 480.0
GRAVITY = (0.0, 0.0, -9.8)

# --- Robot (docs/benchmark.md §2.3, 2.4, 2.5) -------------------------------------------

#: PyBullet joint indices of the six revolute joints.
ARM_JOINTS = (2, 3, 4, 5, 6, 7)
#: Link index of tool0 (the flange) where end effectors are attached.
TOOL0_LINK = 9
#: Link index of the IK target (tool tip, 0.12 m beyond the flange).
TOOL_TIP_LINK = 10
#: Home configuration of joints 2-7.
HOME_JOINTS = np.array([-1.0, -0.5, 0.5, -0.5, -0.5, 0.0]) * np.pi
IK_LOWER = (-1.5 * np.pi, -2.3562, -17.0, -17.0, -17.0, -17.0)
IK_UPPER = (-0.5 * np.pi, 0.0, 17.0, 17.0, 17.0, 17.0)
IK_RANGES = (np.pi, 2.3562, 34.0, 34.0, 34.0, 34.0)
IK_MAX_ITERATIONS = 100
IK_RESIDUAL = 1e-5
#: movej: per-step joint-space increment (rad) and convergence tolerance.
DEFAULT_SPEED = 0.01
JOINT_TOLERANCE = 0.01
#: movej step budget, which replaces the original's 5 s wall-clock timeout
#: (docs/benchmark.md §2.5 and 17.1). The rule (`env.movej_step_budget`): a move of
#: joint-space length d at `speed` rad per step may take
#: max(MOVEJ_STEP_BUDGET, ceil(MOVEJ_BUDGET_MARGIN · d / speed)) physics steps, d measured
#: from the joints at the call. An unobstructed move takes about d / speed steps (one
#: `speed` step per physics step; measured, never more), so the margin covers moves
#: slowed by contact. The floor
#: (5 s of simulated time at 480 Hz) is the budget every move had before, so a move that
#: completed under it runs identically; the distance term lets slow long moves (a 180°
#: place rotation at manipulating-rope's 0.001 rad per step is over 3 rad) complete, as
#: they do within the original's 5 s (about 10 000 steps on a fast idle CPU). The budget
#: depends only on the simulation state, never on wall time.
MOVEJ_STEP_BUDGET = 2400
MOVEJ_BUDGET_MARGIN = 2.0
#: Safety cap on the post-primitive settling loop (the original has none;
#: docs/benchmark.md §2.6 step 3). 20 s of simulated time; never reached in normal runs.
SETTLE_STEP_CAP = 9600
#: Linear speed below which a rigid object counts as settled (m/s).
SETTLE_SPEED = 0.005

# --- Cameras (docs/benchmark.md §3) -----------------------------------------------------


@dataclass(frozen=True)
class CameraConfig:
    """A pinhole camera: intrinsics, extrinsics (camera-to-world) and clip range.

    Attributes:
        name: camera name.
        image_size: (height, width) in pixels.
        intrinsics: (fx, fy, cx, cy) in pixels.
        position: camera position in world coordinates.
        rotation: camera orientation quaternion (x, y, z, w); its matrix's
            columns are the camera x (right), y (down) and z (forward) axes.
        zrange: (near, far) clip distances in metres.
        shadow: whether the renderer draws shadows.
    """

    name: str
    image_size: tuple[int, int]
    intrinsics: tuple[float, float, float, float]
    position: tuple[float, float, float]
    rotation: tuple[float, float, float, float]
    zrange: tuple[float, float]
    shadow: bool = True


def _quat_from_rpy(roll: float, pitch: float, yaw: float) -> tuple[float, ...]:
    """PyBullet's Euler convention R = Rz(yaw)·Ry(pitch)·Rx(roll) as a quaternion."""
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return (
        float(sr * cp * cy - cr * sp * sy),
        float(cr * sp * cy + sr * cp * sy),
        float(cr * cp * sy - sr * sp * cy),
        float(cr * cp * cy + sr * sp * sy),
    )


_D415 = dict(image_size=(480, 640), intrinsics=(450.0, 450.0, 320.0, 240.0), zrange=(0.01, 10.0))

#: The three agent cameras in observation order (front, left, right), docs/benchmark.md §3.1.
AGENT_CAMERAS = (
    CameraConfig("front", position=(1.0, 0.0, 0.75),
                 rotation=_quat_from_rpy(np.pi / 4, np.pi, -np.pi / 2), **_D415),
    CameraConfig("left", position=(0.0, 0.5, 0.75),
                 rotation=_quat_from_rpy(np.pi / 4.5, np.pi, np.pi / 4), **_D415),
    CameraConfig("right", position=(0.0, -0.5, 0.75),
                 rotation=_quat_from_rpy(np.pi / 4.5, np.pi, 3 * np.pi / 4), **_D415),
)

#: The agent cameras' near clip distance (metres) when the EGL plugin renders them. PyBullet's
#: EGL context asks for a depth buffer of at least 8 bits and Mesa's llvmpipe gives it 16: at
#: the benchmark's near 0.01 m, depth about a metre away then comes in steps coarser than the
#: 1 mm between the workspace mat's top and the ground plane, so the plane shows through the
#: mat in stripes and the depth images are quantised. A near plane ten times farther makes the
#: steps ten times finer and still lies well inside the closest thing an agent camera sees.
#: TinyRenderer keeps the benchmark's 0.01 m: its depth is a float, and its shading changes
#: with the clip range. `scripts/egl_probe.py` measures all of this
#: (results/ravens/renderer/probe/egl.json, summarised in results/ravens/oracle/summary.md).
EGL_AGENT_NEAR = 0.1

#: The near-orthographic top-down oracle camera (docs/benchmark.md §3.3), as the original
#: defines it (480 x 640 pixels).
ORACLE_CAMERA = CameraConfig(
    "oracle", image_size=(480, 640), intrinsics=(63e4, 63e4, 320.0, 240.0),
    position=(0.5, 0.0, 1000.0), rotation=_quat_from_rpy(0.0, np.pi, -np.pi / 2),
    zrange=(999.7, 1001.0),
)

#: The oracle camera as actually rendered: only the central 320 of its 480
#: rows (rows run along world x), which still cover the task bounds' 0.5 m in
#: x (315 rows) on exactly the same pixel rays, and no shadows (the oracle
#: reads only depth and segmentation). See `env.py` for the rationale.
ORACLE_CAMERA_RENDERED = CameraConfig(
    "oracle", image_size=(320, 640), intrinsics=(63e4, 63e4, 320.0, 160.0),
    position=ORACLE_CAMERA.position, rotation=ORACLE_CAMERA.rotation,
    zrange=ORACLE_CAMERA.zrange, shadow=False,
)

# --- Colours (docs/benchmark.md §7.7) ---------------------------------------------------

#: The palette in its fixed order, RGB in [0, 1].
COLORS = {
    name: tuple(c / 255.0 for c in rgb)
    for name, rgb in [
        ("blue", (78, 121, 167)), ("red", (255, 87, 89)), ("green", (89, 169, 79)),
        ("orange", (242, 142, 43)), ("yellow", (237, 201, 72)), ("purple", (176, 122, 161)),
        ("pink", (255, 157, 167)), ("cyan", (118, 183, 178)), ("brown", (156, 117, 95)),
        ("gray", (186, 176, 172)),
    ]
}
