"""packing-boxes (docs/benchmark.md §8.8): k-d split statistics, container, zone rewards, oracle."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest
from conftest import oracle_steps, teleport

from ravens_sim.__main__ import run_episode
from ravens_sim.constants import COLORS
from ravens_sim.geometry import IDENTITY_QUAT, compose, invert
from ravens_sim.tasks import seeds
from ravens_sim.tasks.packing_boxes import split_boxes

TASK = "packing-boxes"


def _root(rng):
    size = 0.05 + rng.rand(3) * 0.25
    return np.array([0.01, 0.01, 0.0]), np.array([size[0] - 0.01, size[1] - 0.01, 0.05])


def test_split_statistics_match_the_spec():
    rng = np.random.RandomState(0)
    counts = []
    for _ in range(2000):
        lo, hi = _root(rng)
        leaves = split_boxes(rng, lo, hi)
        counts.append(len(leaves))
        root_small = np.any(hi[:2] - lo[:2] < 0.045)
        for a, b in leaves:
            dims = b - a
            assert np.all(a >= lo - 1e-12) and np.all(b <= hi + 1e-12)
            assert dims[2] == pytest.approx(0.05)
            assert np.all(dims[:2] <= 0.10 + 1e-12)
            assert root_small or np.all(dims[:2] >= 0.045 - 1e-12)
        for i, (a, b) in enumerate(leaves):  # pairwise disjoint, 1 cm gaps
            for c, d in leaves[i + 1:]:
                gap = np.max(np.maximum(c[:2] - b[:2], a[:2] - d[:2]))
                assert gap == pytest.approx(0.01) or gap > 0.01
    counts = np.array(counts)
    assert counts.min() == 1 and counts.max() <= 19
    assert np.median(counts) == 4
    assert 4.6 < counts.mean() < 5.6
    assert 0.05 < np.mean(counts == 1) < 0.11


def test_scene_layout(fast_env):
    fast_env.reset(TASK, 3)
    task = fast_env.task
    goal = task.goals[0]
    (container,) = fast_env.objects["fixed"]
    boxes = [b for b, _ in goal.objects]
    assert boxes == fast_env.objects["rigid"] and task.unplaced == 0
    zone_pose, (sx, sy, sz) = goal.zones[0]
    assert 0.05 <= sx <= 0.30 and 0.05 <= sy <= 0.30 and sz == 0.05
    cpose = fast_env.pose(container)
    assert cpose[0] == pytest.approx(zone_pose[0]) and cpose[0][2] == pytest.approx(0.025)
    assert len(p.getCollisionShapeData(container, -1, physicsClientId=fast_env.client)) == 5
    assert np.array_equal(goal.matches, np.eye(len(boxes)))
    assert goal.metric == "zone" and not goal.replace and goal.max_reward == 1.0
    palette = {tuple(np.round(c, 4)) for name, c in COLORS.items() if name != "brown"}
    inv = invert(zone_pose)
    for body, target in zip(boxes, goal.targets, strict=True):
        rgba = p.getVisualShapeData(body, physicsClientId=fast_env.client)[0][7]
        assert tuple(np.round(rgba[:3], 4)) in palette
        local = compose(inv, target)
        dims = fast_env.dimensions(body)
        # Targets lie inside the container's interior margin, same yaw as the container.
        assert abs(local[0][0]) + dims[0] / 2 <= sx / 2 - 0.01 + 1e-9
        assert abs(local[0][1]) + dims[1] / 2 <= sy / 2 - 0.01 + 1e-9
        assert local[1] == pytest.approx(IDENTITY_QUAT, abs=1e-9) or \
            local[1] == pytest.approx(-IDENTITY_QUAT, abs=1e-9)
        # The scattered box is dropped at half its height, outside the container.
        pose = fast_env.pose(body)
        assert pose[0][2] == pytest.approx(dims[2] / 2)


def _counts(task, goal):
    return np.array([len(goal.points[b]) for b, _ in goal.objects], float)


def test_per_box_credit_is_its_point_share_and_undoing_is_penalised(fast_env):
    fast_env.reset(TASK, 1)
    task = fast_env.task
    goal = task.goals[0]
    assert len(goal.objects) >= 2
    share = _counts(task, goal) / _counts(task, goal).sum()
    body = goal.objects[0][0]
    home = fast_env.pose(body)
    teleport(fast_env, body, goal.targets[0])
    assert task.reward(fast_env) == pytest.approx(share[0])
    teleport(fast_env, body, home)
    assert task.reward(fast_env) == pytest.approx(-share[0])
    assert task.total_reward == pytest.approx(0.0) and not task.done()
    # Any box anywhere inside the zone counts (the zone ignores targets and yaw).
    second = goal.objects[1][0]
    teleport(fast_env, body, goal.targets[1])
    teleport(fast_env, second, goal.targets[0])
    assert task.stage_credit(fast_env, goal) == pytest.approx(share[0] + share[1])


def test_partly_inside_box_earns_partial_credit(fast_env):
    fast_env.reset(TASK, 1)
    task = fast_env.task
    goal = task.goals[0]
    body = goal.objects[0][0]
    zone_pose, (sx, _, _) = goal.zones[0]
    pts = goal.points[body]
    # Put the box across the container's +x wall, its centre 1 mm beyond it.
    edge = compose(zone_pose, (np.array([sx / 2 + 0.001, 0.0, 0.025]), IDENTITY_QUAT))
    teleport(fast_env, body, edge)
    inside = np.sum(pts[:, 0] < -0.001)
    expected = inside / _counts(task, goal).sum()
    assert 0 < expected and task.stage_credit(fast_env, goal) == pytest.approx(expected)


@pytest.mark.slow
def test_oracle_rewards_are_point_shares(fast_env):
    for seed in seeds("test", 8):
        ep = run_episode(fast_env, TASK, seed)
        fast_env.reset(TASK, seed)
        goal = fast_env.task.goals[0]
        n = len(goal.objects)
        assert ep["success"] and ep["steps"] == n, (seed, ep["rewards"])
        shares = sorted(_counts(fast_env.task, goal) / _counts(fast_env.task, goal).sum())
        assert sorted(ep["rewards"]) == pytest.approx(shares, abs=0.011), seed


def test_first_oracle_steps_earn_box_shares_deterministically(fast_env):
    """Short-horizon oracle check for the default run (full episodes are in the slow tests)."""
    fast_env.reset(TASK, 7)
    goal = fast_env.task.goals[0]
    shares = _counts(fast_env.task, goal) / _counts(fast_env.task, goal).sum()
    a = oracle_steps(fast_env, TASK, 7, 2)
    b = oracle_steps(fast_env, TASK, 7, 2)
    assert all(min(abs(r - shares)) < 1e-9 for r in a[0]), (a[0], shares)
    assert a[0] == b[0] and a[2] == b[2]
    for x, y in zip(a[1], b[1], strict=True):
        assert all(x[k][i].tobytes() == y[k][i].tobytes() for k in ("pose0", "pose1") for i in (0, 1))
