"""Cameras, suction and the free-space sampler (acceptance checks 20.2, 20.3, 20.5)."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest
from conftest import empty_task, teleport

from ravens_sim import assets
from ravens_sim.constants import (
    AGENT_CAMERAS,
    DEFAULT_SPEED,
    MOVEJ_STEP_BUDGET,
    ORACLE_CAMERA,
    ORACLE_CAMERA_RENDERED,
    PIXEL_SIZE,
    TASK_BOUNDS,
    TOOL_TIP_LINK,
)
from ravens_sim.env import Environment, movej_step_budget
from ravens_sim.geometry import IDENTITY_QUAT, rotate, yaw_quat
from ravens_sim.heightmap import camera_points, fuse, heightmap_from_points
from ravens_sim.tasks import TASKS
from ravens_sim.tasks.base import EmptyTask, erode
from ravens_sim.tasks.place_red_in_green import red_block

#: The distinct motion settings of the ten tasks: (end effector, primitive, lift height, speed).
MOTION_SETTINGS = sorted({(c.end_effector, c.primitive, c.lift_height, c.speed) for c in TASKS.values()})


def test_empty_scene_coverage_and_floor(env):
    obs = env.reset(empty_task(), None)["obs"]
    assert obs["color"].shape == (3, 480, 640, 3) and obs["color"].dtype == np.uint8
    assert obs["depth"].shape == (3, 480, 640) and obs["depth"].dtype == np.float32
    cmap, hmap = fuse(obs["color"], obs["depth"])
    covered = np.mean(cmap.sum(-1) > 0)
    assert covered > 0.999
    floor = np.median(hmap[cmap.sum(-1) > 0])
    assert 0.0005 < floor < 0.0025, floor
    assert np.all(hmap < 0.005)  # the robot is above the 0.28 m crop


def test_cube_appears_as_13px_square(env):
    env.reset(empty_task(), None)
    env.add_object(red_block(), ((0.5, 0.0, 0.02), IDENTITY_QUAT))
    obs = env.observation()
    _, hmap = fuse(obs["color"], obs["depth"])
    top = hmap > 0.02
    rows, cols = np.nonzero(top)
    assert abs(rows.mean() - 160) < 1.5 and abs(cols.mean() - 80) < 1.5
    assert 12 <= rows.max() - rows.min() + 1 <= 14 and 12 <= cols.max() - cols.min() + 1 <= 14
    assert abs(np.median(hmap[top]) - 0.04) < 0.003


def test_cropped_oracle_render_matches_full_render(env):
    env.reset(empty_task(), None)
    cube = env.add_object(red_block(), ((0.41, 0.2, 0.02), IDENTITY_QUAT))
    _, depth_full, mask_full = env.render(ORACLE_CAMERA, segmentation=True)
    _, depth_crop, mask_crop = env.render(ORACLE_CAMERA_RENDERED, segmentation=True)
    # Task objects rasterise identically; only single pixels on the edges of
    # the (non-task) mat/plane may flip between them.
    assert np.array_equal(mask_full[80:400] == cube, mask_crop == cube)
    on_cube = mask_crop == cube
    assert np.allclose(depth_full[80:400][on_cube], depth_crop[on_cube], atol=1e-3)
    assert np.mean(mask_full[80:400] != mask_crop) < 0.01
    # The oracle view (plane hidden) gives the same in-bounds maps as a full render.
    color_before = env.render(AGENT_CAMERAS[0])[0]
    _, height, mask = env.oracle_view()
    ref_h, ref_c = heightmap_from_points(camera_points(depth_full, ORACLE_CAMERA),
                                         mask_full[..., None], TASK_BOUNDS)
    assert np.array_equal(mask == cube, ref_c[..., 0] == cube)
    assert np.allclose(height[mask == cube], ref_h[mask == cube], atol=1e-3)
    assert np.array_equal(color_before, env.render(AGENT_CAMERAS[0])[0])  # plane restored


def test_suction_tip_attach_and_lift(env):
    env.reset(empty_task(), None)
    head = env.ee.body
    for _ in range(240):  # let the soft 50 N mount settle at home
        p.stepSimulation(physicsClientId=env.client)
    tip_z = p.getLinkState(env.robot, TOOL_TIP_LINK, physicsClientId=env.client)[0][2]
    lowest = p.getLinkState(head, 0, physicsClientId=env.client)[0][2] - 0.014  # half of 28 mm
    assert 0.002 < tip_z - lowest < 0.004  # docs/benchmark.md §5.1: about 3 mm below the IK point
    cube = env.add_object(red_block(), ((0.5, 0.0, 0.02), IDENTITY_QUAT))
    env.task.goals = []
    target = (np.array([0.5, 0.0, 0.10]), IDENTITY_QUAT)
    assert not env.movep(target)
    while not env.ee.detect_contact():
        target = (target[0] - [0, 0, 0.001], IDENTITY_QUAT)
        assert not env.movep(target)
        assert target[0][2] > 0.0
    env.ee.activate()
    assert env.ee.check_grasp()
    def relative():
        tip = p.getLinkState(head, 0, physicsClientId=env.client)
        pos, quat = env.pose(cube)
        return rotate(np.array([-tip[1][0], -tip[1][1], -tip[1][2], tip[1][3]]),
                      pos - np.array(tip[0]))
    before = relative()
    assert not env.movep((target[0] + [0, 0, 0.32], IDENTITY_QUAT))
    assert env.pose(cube)[0][2] > 0.3
    assert np.allclose(relative(), before, atol=2e-3)
    env.ee.release()
    assert not env.ee.check_grasp()


def _sampler_run(env, n_calls, seed):
    """Sample boxes of random sizes; check the non-overlap and edge-distance guarantees."""
    task = empty_task(seed)
    env.reset(task, None)
    placed = 0
    for _ in range(n_calls):
        size = task.random_size((0.03, 0.03, 0.02), (0.12, 0.12, 0.05))
        _, _, mask_before = env.oracle_view()
        pose = task.random_pose(env, size)
        if pose is None:
            env.reset(task, None)
            continue
        x, y = pose[0][:2]
        half_diag = np.hypot(size[0], size[1]) / 2
        assert 0.25 + half_diag - 2 * PIXEL_SIZE <= x <= 0.75 - half_diag + 2 * PIXEL_SIZE
        assert -0.5 + half_diag - 2 * PIXEL_SIZE <= y <= 0.5 - half_diag + 2 * PIXEL_SIZE
        # Every already-occupied cell centre lies outside the new box footprint.
        rows, cols = np.nonzero(mask_before > 0)
        pts = np.stack([0.25 + (cols + 0.5) * PIXEL_SIZE, -0.5 + (rows + 0.5) * PIXEL_SIZE,
                        np.zeros_like(rows, float)], axis=1) - pose[0]
        q_inv = np.array([0, 0, -pose[1][2], pose[1][3]])
        local = rotate(q_inv, pts) if len(pts) else np.zeros((0, 3))
        inside = (np.abs(local[:, 0]) < size[0] / 2) & (np.abs(local[:, 1]) < size[1] / 2)
        assert not inside.any()
        env.add_object(assets.box(tuple(size)), (pose[0], pose[1]), category="fixed")
        placed += 1
    return placed


def test_free_space_sampler_no_overlap(fast_env):
    assert _sampler_run(fast_env, 25, seed=3) >= 20


@pytest.mark.slow
def test_free_space_sampler_no_overlap_many(fast_env):
    assert _sampler_run(fast_env, 400, seed=4) >= 300


def test_movej_step_budget_is_twice_the_nominal_steps_never_below_2400():
    assert MOVEJ_STEP_BUDGET == 2400
    # Short moves keep the old fixed budget, so they run exactly as before.
    assert movej_step_budget(0.0, DEFAULT_SPEED) == 2400
    assert movej_step_budget(3.0, DEFAULT_SPEED) == 2400
    assert movej_step_budget(1.2, 0.001) == 2400
    # Long slow moves get 2 x distance / speed.
    assert movej_step_budget(np.pi, 0.001) == 6284
    assert movej_step_budget(4.0, 0.003) == 2667
    assert movej_step_budget(30.0, DEFAULT_SPEED) == 6000
    assert movej_step_budget(np.pi, 0.001, floor=10) == 6284
    assert movej_step_budget(float("nan"), 0.001) == 2400  # a NaN IK target: the old budget
    for bad in (0.0, -0.01, float("inf")):
        with pytest.raises(ValueError, match="speed"):
            movej_step_budget(1.0, bad)


def _longest_motions(setting):
    """Actions for the longest legitimate moves: a 180° place rotation at the workspace
    centre, and transfers between opposite corners (inset 5 cm) with a 180° rotation."""
    (x0, x1), (y0, y1) = TASK_BOUNDS[0, :2] + (0.05, -0.05), TASK_BOUNDS[1, :2] + (0.05, -0.05)
    centre = (np.mean(TASK_BOUNDS[0, :2]), np.mean(TASK_BOUNDS[1, :2]))
    moves = [(centre, centre), ((x0, y0), (x1, y1)), ((x1, y0), (x0, y1))]
    if setting[1] == "push":  # the push only uses xy; also push back the other way
        moves += [(b, a) for a, b in moves[1:]]
    return moves


@pytest.mark.parametrize("setting", MOTION_SETTINGS, ids=lambda s: f"{s[1]}-h{s[2]}-speed{s[3]}")
def test_longest_legitimate_motions_complete_at_every_task_speed(fast_env, setting):
    end_effector, primitive, lift_height, speed = setting

    class MotionTask(EmptyTask):
        pass

    MotionTask.end_effector, MotionTask.primitive = end_effector, primitive
    MotionTask.lift_height, MotionTask.speed = lift_height, speed
    longest = []
    movej = fast_env.movej

    def recording_movej(target, speed=DEFAULT_SPEED):
        start = fast_env.physics_steps
        timed_out = movej(target, speed)
        longest.append(fast_env.physics_steps - start)
        return timed_out

    fast_env.movej = recording_movej
    try:
        for (ax, ay), (bx, by) in _longest_motions(setting):
            fast_env.reset(MotionTask(0), None)
            if primitive == "pick_place":
                fast_env.add_object(red_block(), ((ax, ay, 0.02), IDENTITY_QUAT))
            action = {"pose0": ((ax, ay, 0.04), IDENTITY_QUAT),
                      "pose1": ((bx, by, 0.04), yaw_quat(np.pi))}
            result = fast_env.step(action)
            assert not result["timed_out"], (setting, (ax, ay), (bx, by))
    finally:
        del fast_env.movej
    if speed == TASKS["manipulating-rope"].speed:
        # The slowest speed: some move takes more steps than the old fixed budget allowed.
        assert max(longest) > MOVEJ_STEP_BUDGET


def test_bad_inputs_have_clear_errors(fast_env, assets_root):
    with pytest.raises(KeyError, match="block-insertion"):
        fast_env.reset("no-such-task", 0)
    with pytest.raises(ValueError, match="renderer"):
        Environment(assets_root=assets_root, renderer="vulkan")
    fast_env.reset("block-insertion", 0)
    with pytest.raises(ValueError, match="pose0"):
        fast_env.step({"pick": 1})
    with pytest.raises(ValueError, match="non-finite"):
        fast_env.step({"pose0": ([np.nan, 0, 0], [0, 0, 0, 1]), "pose1": ([0, 0, 0], [0, 0, 0, 1])})


def test_teleport_helper_moves_body(fast_env):
    fast_env.reset(empty_task(), None)
    cube = fast_env.add_object(red_block(), ((0.5, 0.0, 0.02), IDENTITY_QUAT))
    teleport(fast_env, cube, ((0.6, 0.1, 0.02), IDENTITY_QUAT))
    assert np.allclose(fast_env.pose(cube)[0], (0.6, 0.1, 0.02))


def test_inertia_scaling_and_contact_block(fast_env):
    fast_env.reset(empty_task(), None)
    cube = fast_env.add_object(red_block(), ((0.5, 0.0, 0.02), IDENTITY_QUAT))
    info = p.getDynamicsInfo(cube, -1, physicsClientId=fast_env.client)
    assert info[0] == pytest.approx(0.01) and info[1] == pytest.approx(1.0)
    assert np.allclose(info[2], 8.0e-6)  # docs/benchmark.md §9.1: 3 x m (a^2 + b^2) / 12
    assert info[6] == pytest.approx(1e-4)


def test_spatula_push_moves_a_particle(fast_env):
    class PushTask(EmptyTask):
        end_effector = "spatula"
        primitive = "push"

    fast_env.reset(PushTask(0), None)
    assert fast_env.ee.body == 3
    cube = fast_env.add_object(assets.box((0.01, 0.01, 0.01), mass=0.001, friction=0.5),
                               ((0.45, 0.0, 0.005), IDENTITY_QUAT))
    action = {"pose0": ((0.43, 0.0, 0.0), IDENTITY_QUAT), "pose1": ((0.62, 0.0, 0.0), IDENTITY_QUAT)}
    result = fast_env.step(action)
    assert not result["timed_out"]
    assert fast_env.pose(cube)[0][0] > 0.52
    assert abs(fast_env.pose(cube)[0][1]) < 0.03


@pytest.fixture(scope="module")
def egl_env(assets_root):
    """An EGL environment, or a skip naming why EGL does not load here."""
    try:
        environment = Environment(assets_root=assets_root, renderer="egl")
    except RuntimeError as err:
        assert "renderer='tiny'" in str(err) or "eglRenderer" in str(err)
        pytest.skip(f"EGL unavailable here: {err}")
    with environment:
        yield environment


def test_egl_renderer_works_or_fails_clearly(egl_env):
    obs = egl_env.reset(empty_task(), None)["obs"]
    assert obs["color"].shape == (3, 480, 640, 3) and obs["color"].mean() > 10
    assert obs["depth"].min() > 0.01


def test_egl_agent_cameras_see_the_mat_not_the_plane_beneath_it(env, egl_env):
    """EGL's 16-bit depth buffer at the benchmark's 0.01 m near plane lets the ground plane,
    1 mm below the mat, win part of the front camera's mat (white stripes) and quantises depth
    in steps over a millimetre (scripts/egl_probe.py measures both); with `EGL_AGENT_NEAR` the
    mat wins and EGL's depth on it is TinyRenderer's within the pixel by which the two
    rasterisers' edges differ."""
    env.reset(empty_task(), None)
    egl_env.reset(empty_task(), None)
    for camera in AGENT_CAMERAS:
        _, tiny_depth, tiny_mask = env.render(camera, segmentation=True)
        _, egl_depth, egl_mask = egl_env.render(camera, segmentation=True)
        mat = erode(tiny_mask == 1, 5)  # body 1, the workspace mat, 2 pixels in from its edges
        assert mat.sum() > 50_000, camera.name
        plane_through = np.mean(egl_mask[mat] != 1)
        assert plane_through < 0.002, (camera.name, plane_through)
        assert np.abs(egl_depth - tiny_depth)[mat].max() < 0.004, camera.name
        steps = np.diff(np.unique(egl_depth[mat]))
        assert np.median(steps) < 0.0005, (camera.name, np.median(steps))
