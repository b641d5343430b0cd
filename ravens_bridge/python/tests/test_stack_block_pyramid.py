"""stack-block-pyramid: scene, stage rewards (1/6 per block), symmetry, oracle.

See docs/benchmark.md §8.5, 18.
"""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest
from conftest import assert_same_step, teleport

from ravens_sim.__main__ import run_episode
from ravens_sim.constants import COLORS
from ravens_sim.geometry import compose, yaw_of, yaw_quat
from ravens_sim.tasks.base import seeds
from ravens_sim.tasks.stack_block_pyramid import BLOCK_COLORS, SLOTS

TASK = "stack-block-pyramid"


def _put(env, body, target, dyaw=0.0, z=None):
    """Teleport a block over a target's xy with the target yaw + dyaw (height kept unless given)."""
    z = env.pose(body)[0][2] if z is None else z
    teleport(env, body, ((target[0][0], target[0][1], z), yaw_quat(yaw_of(target[1]) + dyaw)))


def test_scene_and_stages(fast_env):
    fast_env.reset(TASK, 3)
    task, cid = fast_env.task, fast_env.client
    base = fast_env.objects["fixed"][0]
    base_pose = fast_env.pose(base)
    assert base_pose[0][2] == pytest.approx(0.0025)
    assert [p.getDynamicsInfo(base, link, physicsClientId=cid)[1] for link in (-1, 0, 1)] == \
        [1.0, 0.5, 0.5]
    assert len(task.blocks) == 6
    for block, color in zip(task.blocks, BLOCK_COLORS, strict=True):
        rgba = p.getVisualShapeData(block, physicsClientId=cid)[0][7]
        assert rgba[:3] == pytest.approx(COLORS[color], abs=1e-3)
        assert p.getDynamicsInfo(block, -1, physicsClientId=cid)[0] == pytest.approx(0.01)
    assert [g.max_reward for g in task.goals] == pytest.approx([1 / 2, 1 / 3, 1 / 6])
    assert [[b for b, _ in g.objects] for g in task.goals] == \
        [task.blocks[:3], task.blocks[3:5], task.blocks[5:]]
    assert all(s == pytest.approx(np.pi / 2) for g in task.goals for _, s in g.objects)
    slots = [t for g in task.goals for t in g.targets]
    for target, local in zip(slots, SLOTS, strict=True):
        expected = compose(base_pose, (np.array(local), np.array([0, 0, 0, 1.0])))
        assert target[0] == pytest.approx(expected[0], abs=1e-6)
        assert target[1] == pytest.approx(base_pose[1], abs=1e-6)


def test_rewards_per_block_undo_and_order(fast_env):
    fast_env.reset(TASK, 5)
    task = fast_env.task
    blocks = task.blocks
    slots = [t for g in task.goals for t in g.targets]
    # Top block first: nothing, the bottom row is the current stage.
    home_red = fast_env.pose(blocks[5])
    _put(fast_env, blocks[5], slots[5])
    assert task.reward(fast_env) == 0.0
    teleport(fast_env, blocks[5], home_red)
    # One bottom-row block: 1/6; undoing it inside the stage is penalised.
    home = fast_env.pose(blocks[0])
    _put(fast_env, blocks[0], slots[2])
    assert task.reward(fast_env) == pytest.approx(1 / 6)
    teleport(fast_env, blocks[0], home)
    assert task.reward(fast_env) == pytest.approx(-1 / 6)
    assert task.total_reward == pytest.approx(0.0)
    # Any permutation of the bottom slots, any multiple of 90 degrees.
    rewards = []
    for block, slot, dyaw in ((0, 2, np.pi / 2), (1, 0, np.pi), (2, 1, 0.2)):
        _put(fast_env, blocks[block], slots[slot], dyaw)
        rewards.append(task.reward(fast_env))
    assert rewards == pytest.approx([1 / 6] * 3) and len(task.goals) == 2
    # The completed row is not re-checked.
    teleport(fast_env, blocks[0], home)
    assert task.reward(fast_env) == 0.0
    # Middle row: z ignored (on the table counts), 45 degrees off does not.
    _put(fast_env, blocks[3], slots[3], z=0.02)
    assert task.reward(fast_env) == pytest.approx(1 / 6)
    _put(fast_env, blocks[4], slots[4], np.pi / 4)
    assert task.reward(fast_env) == 0.0
    _put(fast_env, blocks[4], slots[4], -np.pi / 2 + 0.2)
    assert task.reward(fast_env) == pytest.approx(1 / 6)
    _put(fast_env, blocks[5], slots[5])
    assert task.reward(fast_env) == pytest.approx(1 / 6)
    assert task.done() and task.total_reward == pytest.approx(1.0)


def test_oracle_first_step_farthest_block_and_deterministic(fast_env):
    runs = []
    for _ in range(2):
        fast_env.reset(TASK, 1)
        task = fast_env.task
        goal = task.goals[0]
        dists = [min(np.linalg.norm(fast_env.pose(b)[0] - t[0]) for t in goal.targets)
                 for b, _ in goal.objects]
        action = task.oracle(fast_env)
        result = fast_env.step(action)
        runs.append((action, result))
        assert result["reward"] == pytest.approx(1 / 6) and not result["timed_out"]
        farthest = goal.objects[int(np.argmax(dists))][0]
        assert any(task.is_match(fast_env.pose(farthest), t, np.pi / 2) for t in goal.targets)
    assert_same_step(*runs)


@pytest.mark.slow
def test_oracle_rewards_one_sixth_per_block(fast_env):
    for seed in seeds("test", 4):
        ep = run_episode(fast_env, TASK, seed)
        assert ep["success"] and ep["steps"] <= 12, ep
        assert ep["rewards"][:6] == pytest.approx([1 / 6] * 6, abs=1e-3) or ep["steps"] > 6
