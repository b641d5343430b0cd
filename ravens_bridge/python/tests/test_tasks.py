"""Task registry, oracle success, determinism and reward edge cases (docs/benchmark.md §7, 8, 14, 20.4)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from conftest import teleport

from ravens_sim.__main__ import run_episode
from ravens_sim.assets import BOWL_INERTIAL_OFFSET, BOWL_MESH_OFFSET
from ravens_sim.constants import PIXEL_SIZE, TASK_BOUNDS
from ravens_sim.geometry import IDENTITY_QUAT, compose, invert, rotate
from ravens_sim.tasks import TASKS, make_task, seeds
from ravens_sim.tasks.base import grid_points

IMPLEMENTED = ["block-insertion", "place-red-in-green", "align-box-corner", "assembling-kits",
               "packing-boxes", "towers-of-hanoi", "stack-block-pyramid", "palletizing-boxes",
               "manipulating-rope", "sweeping-piles"]
#: Tasks whose full oracle episodes are too long for the default run: their
#: full-episode tests are marked slow (their task test files cover short horizons).
LONG_EPISODES = {"towers-of-hanoi", "stack-block-pyramid", "palletizing-boxes",
                 "manipulating-rope", "sweeping-piles", "assembling-kits", "packing-boxes"}
FULL_EPISODE_PARAMS = [pytest.param(t, marks=pytest.mark.slow) if t in LONG_EPISODES else t
                       for t in IMPLEMENTED]
#: The tasks scored by the zone metric (docs/benchmark.md §7.3), and the point count each of
#: their objects has: 1 for sweeping-piles' 1 cm cubes (a corner, §8.10), 45 for the
#: palletizing boxes, and per axis ceil(d / 0.02) for packing-boxes' random boxes.
ZONE_TASKS = ["packing-boxes", "palletizing-boxes", "sweeping-piles"]
EXPECTED_POINTS = {"sweeping-piles": lambda dims: 1, "palletizing-boxes": lambda dims: 45,
                   "packing-boxes": lambda dims: int(np.prod(np.ceil(np.asarray(dims) / 0.02)))}


def test_registry_and_unknown_name():
    assert set(IMPLEMENTED) <= set(TASKS)
    with pytest.raises(KeyError) as err:
        make_task("block-insertoin", 0)
    for name in TASKS:
        assert name in str(err.value)


def test_seed_split_convention():
    assert seeds("train", 3) == [0, 2, 4]
    assert seeds("test", 3) == [1, 3, 5]
    assert seeds("test", 2, start=5) == [11, 13]
    with pytest.raises(ValueError, match="train, test"):
        seeds("val", 1)


@pytest.mark.parametrize("task", FULL_EPISODE_PARAMS)
def test_oracle_succeeds_on_fixed_seeds(fast_env, task):
    for seed in (1, 2):
        ep = run_episode(fast_env, task, seed)
        assert ep["success"], (task, seed, ep)
        assert ep["steps"] <= TASKS[task].max_steps and not ep["timed_out"]


@pytest.mark.slow
@pytest.mark.parametrize("task", IMPLEMENTED)
def test_oracle_succeeds_over_many_seeds(fast_env, task):
    eps = [run_episode(fast_env, task, seed) for seed in seeds("test", 20)]
    assert np.mean([e["success"] for e in eps]) >= 0.95


def _trajectory(env, task, seed):
    """Actions, rewards and final object poses of an oracle episode."""
    actions, rewards = [], []
    result = env.reset(task, seed)
    first_obs = result["obs"]
    for _ in range(TASKS[task].max_steps):
        if result["done"]:
            break
        action = env.task.oracle(env)
        result = env.step(action)
        actions.append(action)
        rewards.append(result["reward"])
    final = {k: (v[0].tobytes(), v[1].tobytes()) for k, v in result["info"].items()}
    return actions, rewards, final, first_obs


@pytest.mark.parametrize("task", FULL_EPISODE_PARAMS)
def test_same_seed_same_trajectory_bit_for_bit(fast_env, task):
    a = _trajectory(fast_env, task, 7)
    b = _trajectory(fast_env, task, 7)
    assert a[1] == b[1] and a[2] == b[2]
    for x, y in zip(a[0], b[0], strict=True):
        for key in ("pose0", "pose1"):
            assert x[key][0].tobytes() == y[key][0].tobytes()
            assert x[key][1].tobytes() == y[key][1].tobytes()


def test_same_seed_same_images(env):
    obs_a = env.reset("block-insertion", 3)["obs"]
    obs_b = env.reset("block-insertion", 3)["obs"]
    assert np.array_equal(obs_a["color"], obs_b["color"])
    assert np.array_equal(obs_a["depth"], obs_b["depth"])


@pytest.mark.parametrize("task", IMPLEMENTED)
def test_untouched_scene_scores_zero(fast_env, task):
    fast_env.reset(task, 5)
    assert fast_env.task.reward(fast_env) == 0.0
    assert not fast_env.task.done()
    # Point sets belong to zone stages only.
    assert all((g.points is None) == (g.metric == "pose") for g in fast_env.task.goals)
    assert any(g.metric == "zone" for g in fast_env.task.goals) == (task in ZONE_TASKS)


def test_grid_points_follow_the_originals_arange_rule():
    # Per axis arange(-d/2, d/2, 0.02): a 1 cm cube has one point, its (-x, -y, -z) corner.
    assert np.array_equal(grid_points((0.01, 0.01, 0.01)), [[-0.005, -0.005, -0.005]])
    block = grid_points((0.04, 0.04, 0.04))  # [-0.02, 0.0] per axis: 8 points, not centred
    assert block.shape == (8, 3)
    assert {tuple(np.round(pt, 12) + 0.0) for pt in block} == set(itertools.product((-0.02, 0.0),
                                                                                   repeat=3))
    box = grid_points((0.05, 0.03, 0.02))  # 3 x 2 x 1
    assert box.shape == (6, 3) and np.allclose(box[0], (-0.025, -0.015, -0.01))
    assert np.allclose(box[-1], (0.015, 0.005, -0.01))
    with pytest.raises(ValueError, match="three positive extents"):
        grid_points((0.04, 0.0, 0.04))


@pytest.mark.parametrize("task", ZONE_TASKS)
def test_point_set_sizes_per_zone_task(fast_env, task):
    fast_env.reset(task, 5)
    goal = next(g for g in fast_env.task.goals if g.metric == "zone")
    assert set(goal.points) == {body for body, _ in goal.objects}
    for body, _ in goal.objects:
        dims = fast_env.dimensions(body)
        pts = goal.points[body]
        assert pts.shape == (EXPECTED_POINTS[task](dims), 3), (task, body, dims)
        assert np.allclose(pts[0], -dims / 2)  # anchored at a corner (docs/benchmark.md §7.3)
        assert np.all(pts < dims / 2)


def _place(env, body, target):
    teleport(env, body, ((target[0][0], target[0][1], env.pose(body)[0][2]), target[1]))


@pytest.mark.parametrize("task", IMPLEMENTED)
def test_goal_state_scores_full_credit(fast_env, task):
    fast_env.reset(task, 9)
    total = 0.0
    for _ in range(len(fast_env.task.goals)):  # one pass per stage (multi-stage tasks)
        goal = fast_env.task.goals[0]
        for i, (body, _) in enumerate(goal.objects):
            allowed = np.flatnonzero(goal.matches[i])
            _place(fast_env, body, goal.targets[int(allowed[i % goal.matches[i].sum()])])
        total += fast_env.task.reward(fast_env)
        if fast_env.task.done():
            break
    assert total == pytest.approx(1.0)
    assert fast_env.task.done()


def test_align_box_corner_accepts_each_target(fast_env):
    fast_env.reset("align-box-corner", 11)
    goal = fast_env.task.goals[0]
    box = goal.objects[0][0]
    for target in goal.targets:
        _place(fast_env, box, target)
        assert fast_env.task.stage_credit(fast_env, goal) == 1.0
    _place(fast_env, box, (goal.targets[0][0] + [0.015, 0, 0], goal.targets[0][1]))
    assert fast_env.task.stage_credit(fast_env, goal) == 0.0


def _seed_with_blocks(n_blocks):
    for seed in range(1, 200, 2):
        rng = np.random.RandomState(seed)
        n_bowls = rng.randint(1, 4)
        if rng.randint(1, n_bowls + 1) == n_blocks:
            return seed
    raise AssertionError("no seed found")


def test_undoing_a_placement_is_penalised(fast_env):
    fast_env.reset("place-red-in-green", _seed_with_blocks(2))
    task = fast_env.task
    goal = task.goals[0]
    block, home = goal.objects[0][0], fast_env.pose(goal.objects[0][0])
    _place(fast_env, block, goal.targets[0])
    assert task.reward(fast_env) == pytest.approx(0.5)
    teleport(fast_env, block, home)
    assert task.reward(fast_env) == pytest.approx(-0.5)
    assert task.total_reward == pytest.approx(0.0)


def test_completed_stage_is_not_rechecked(fast_env):
    fast_env.reset("block-insertion", 13)
    task = fast_env.task
    block = task.goals[0].objects[0][0]
    home = fast_env.pose(block)
    _place(fast_env, block, task.goals[0].targets[0])
    assert task.reward(fast_env) == pytest.approx(1.0) and task.done()
    teleport(fast_env, block, home)
    assert task.reward(fast_env) == 0.0 and task.done()


def test_place_red_in_green_tolerance_and_symmetry(fast_env):
    fast_env.reset("place-red-in-green", _seed_with_blocks(1))
    goal = fast_env.task.goals[0]
    block, bowl = goal.objects[0][0], goal.targets[0]
    teleport(fast_env, block, ((bowl[0][0] + 0.045, bowl[0][1], 0.02), (0, 0, 0.38268, 0.92388)))
    assert fast_env.task.stage_credit(fast_env, goal) == 1.0  # within 5 cm, any yaw
    teleport(fast_env, block, ((bowl[0][0] + 0.055, bowl[0][1], 0.02), IDENTITY_QUAT))
    assert fast_env.task.stage_credit(fast_env, goal) == 0.0


def _bowl_centre(env, body):
    """Centre of a body's pixels in the oracle view: the visible bowl's axis (cell centres)."""
    _, _, mask = env.oracle_view()
    rows, cols = np.nonzero(mask == body % 256)
    assert rows.size > 500  # a whole bowl, not occluded
    return np.array([TASK_BOUNDS[0, 0] + (cols.mean() + 0.5) * PIXEL_SIZE,
                     TASK_BOUNDS[1, 0] + (rows.mean() + 0.5) * PIXEL_SIZE])


def test_bowl_goal_point_is_off_its_visible_centre_as_in_the_original(fast_env):
    seed = _seed_with_blocks(1)
    fast_env.reset("place-red-in-green", seed)
    task = fast_env.task
    goal = task.goals[0]
    bowls = fast_env.objects["fixed"]
    assert len(bowls) == len(goal.targets)
    for bowl, target in zip(bowls, goal.targets, strict=True):
        # The goal point is the body origin (the sampled pose); the visible bowl is centred
        # (-0.0254, +0.0089) from it in the bowl's frame, 2.7 cm away (docs/benchmark.md §9.2).
        seen = _bowl_centre(fast_env, bowl)
        expected = target[0][:2] + rotate(target[1], BOWL_MESH_OFFSET)[:2]
        assert np.linalg.norm(seen - expected) < 0.003
        assert 0.024 < np.linalg.norm(seen - target[0][:2]) < 0.030
        # PyBullet's base pose is the inertial frame, (-0.01, 0, 0.02) from the origin.
        assert np.allclose(fast_env.pose(bowl)[0], target[0] + rotate(target[1], BOWL_INERTIAL_OFFSET),
                           atol=1e-6)
    # The oracle drops the block's centre on the goal point, not on the visible centre, and
    # that still scores (5 cm tolerance).
    block = goal.objects[0][0]
    action = task.oracle(fast_env)
    landing = compose(compose(action["pose1"], invert(action["pose0"])), fast_env.pose(block))[0]
    assert min(np.linalg.norm(landing[:2] - t[0][:2]) for t in goal.targets) < 1e-6
    result = fast_env.step(action)
    assert result["reward"] == pytest.approx(1.0) and result["done"] and not result["timed_out"]


def test_zone_metric_counts_points_inside(fast_env):
    from conftest import empty_task

    from ravens_sim import assets

    task = empty_task()
    fast_env.reset(task, None)
    body = fast_env.add_object(assets.box((0.04, 0.04, 0.04)), ((0.5, 0.0, 0.02), IDENTITY_QUAT))
    points = task.object_points(fast_env, body)
    assert points.shape == (8, 3)
    zone = ((np.array([0.5, 0.0, 0.0]), IDENTITY_QUAT), (0.12, 0.12, 0.0))
    goal = task.add_goal([(body, 0.0)], np.ones((1, 1)), [zone[0]], True, False, "zone", 1.0,
                         zones=[zone], points={body: points})
    assert task.stage_credit(fast_env, goal) == 1.0
    teleport(fast_env, body, ((0.5, 0.06, 0.02), IDENTITY_QUAT))  # half the points outside
    assert task.stage_credit(fast_env, goal) == 0.5
