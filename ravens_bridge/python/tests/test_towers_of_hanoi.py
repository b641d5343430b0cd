"""towers-of-hanoi (docs/benchmark.md §8.3, 18): assets, the 7-move goal sequence and per-move rewards."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest
from conftest import assert_same_step, teleport

from ravens_sim.__main__ import run_episode
from ravens_sim.tasks.base import seeds
from ravens_sim.tasks.towers_of_hanoi import DISKS, hanoi_moves

TASK = "towers-of-hanoi"


def _to_rod(env, disk, rod):
    """Teleport a disk over a rod's xy, keeping its height."""
    pos = env.task.rod_positions[rod]
    teleport(env, disk, ((pos[0], pos[1], env.pose(disk)[0][2]), (0, 0, 0, 1)))


def test_moves_are_the_optimal_seven():
    assert hanoi_moves(3) == [(0, 0, 2), (1, 0, 1), (0, 2, 1), (2, 0, 2), (0, 1, 0), (1, 1, 2),
                              (0, 0, 2)]
    assert len(hanoi_moves(4)) == 15


def test_scene_and_stages(fast_env):
    fast_env.reset(TASK, 3)
    task = fast_env.task
    assert len(task.goals) == 7
    assert all(g.max_reward == pytest.approx(1 / 7) and g.objects[0][1] == 0.0 for g in task.goals)
    assert [g.objects[0][0] for g in task.goals] == [task.disks[d] for d, _, _ in hanoi_moves(3)]
    stand = fast_env.objects["fixed"][0]
    assert fast_env.pose(stand)[0][2] == pytest.approx(0.005)
    assert p.getNumJoints(stand, physicsClientId=fast_env.client) == 2
    for link in (-1, 0, 1):
        assert p.getDynamicsInfo(stand, link, physicsClientId=fast_env.client)[1] == 0.5
    rod0 = task.rod_positions[0]
    assert rod0[2] == pytest.approx(0.035)
    heights = []
    for disk, _ in zip(task.disks, DISKS, strict=True):
        pos = fast_env.pose(disk)[0]
        assert np.linalg.norm(pos[:2] - rod0[:2]) < 0.002  # stacked on rod 0
        heights.append(pos[2])
        info = p.getDynamicsInfo(disk, -1, physicsClientId=fast_env.client)
        assert info[0] == pytest.approx(0.1) and info[1] == 1.0
    # Start heights stand ∘ rod0 + (0.015, 0, -0.015): nothing moves at reset (zero speed).
    assert heights == pytest.approx([0.050, 0.035, 0.020], abs=1e-4)


def test_each_move_scores_one_seventh_in_order(fast_env):
    fast_env.reset(TASK, 3)
    task = fast_env.task
    disks = task.disks
    # Move 2 done before move 1: nothing (stages are sequential).
    home = fast_env.pose(disks[1])
    _to_rod(fast_env, disks[1], 1)
    assert task.reward(fast_env) == 0.0
    teleport(fast_env, disks[1], home)
    rewards = []
    for disk, _, to in hanoi_moves(3):
        _to_rod(fast_env, disks[disk], to)
        rewards.append(task.reward(fast_env))
    assert rewards == pytest.approx([1 / 7] * 7)
    assert task.done() and task.total_reward == pytest.approx(1.0)


def test_tolerance_and_completed_move_not_rechecked(fast_env):
    fast_env.reset(TASK, 5)
    task = fast_env.task
    disk0, rod2 = task.disks[0], task.rod_positions[2]
    home = fast_env.pose(disk0)
    teleport(fast_env, disk0, ((rod2[0] + 0.011, rod2[1], 0.05), (0, 0, 0, 1)))
    assert task.reward(fast_env) == 0.0  # 1.1 cm off: not on the rod
    teleport(fast_env, disk0, ((rod2[0] + 0.009, rod2[1], 0.05), (0, 0, 0.7071, 0.7071)))
    assert task.reward(fast_env) == pytest.approx(1 / 7)  # within 1 cm, yaw ignored
    # Undoing a completed move is not penalised: completed stages are never re-checked.
    teleport(fast_env, disk0, home)
    assert task.reward(fast_env) == 0.0
    assert task.total_reward == pytest.approx(1 / 7) and len(task.goals) == 6


def test_oracle_first_move_is_physical_and_deterministic(fast_env):
    runs = []
    for _ in range(2):
        fast_env.reset(TASK, 1)
        action = fast_env.task.oracle(fast_env)
        result = fast_env.step(action)
        runs.append((action, result))
        assert result["reward"] == pytest.approx(1 / 7) and not result["timed_out"]
        disk0, rod2 = fast_env.task.disks[0], fast_env.task.rod_positions[2]
        pos = fast_env.pose(disk0)[0]
        # The disk slid down the rod onto the plate (concave compound collision).
        assert np.linalg.norm(pos[:2] - rod2[:2]) < 0.01 and pos[2] < 0.02
    assert_same_step(*runs)


@pytest.mark.slow
def test_oracle_rewards_one_seventh_per_move(fast_env):
    for seed in seeds("test", 4):
        ep = run_episode(fast_env, TASK, seed)
        assert ep["success"] and ep["steps"] <= 14, ep
        positive = [r for r in ep["rewards"] if abs(r) > 1e-6]
        assert positive == pytest.approx([1 / 7] * 7, abs=1e-3)
