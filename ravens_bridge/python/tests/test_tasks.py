"""Task registry, oracle success, determinism and reward edge cases (docs/benchmark.md §7, 8, 14, 20.4)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import teleport

from ravens_sim.__main__ import run_episode
from ravens_sim.geometry import IDENTITY_QUAT
from ravens_sim.tasks import TASKS, make_task, seeds

IMPLEMENTED = ["block-insertion", "place-red-in-green", "align-box-corner", "assembling-kits",
               "packing-boxes", "towers-of-hanoi", "stack-block-pyramid", "palletizing-boxes",
               "manipulating-rope", "sweeping-piles"]
#: Tasks whose full oracle episodes are too long for the default run: their
#: full-episode tests are marked slow (their task test files cover short horizons).
LONG_EPISODES = {"towers-of-hanoi", "stack-block-pyramid", "palletizing-boxes",
                 "manipulating-rope", "sweeping-piles", "assembling-kits", "packing-boxes"}
FULL_EPISODE_PARAMS = [pytest.param(t, marks=pytest.mark.slow) if t in LONG_EPISODES else t
                       for t in IMPLEMENTED]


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
