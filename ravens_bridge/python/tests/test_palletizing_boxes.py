"""palletizing-boxes (spec 8.6, 17.9, 18): stack layout, depalletising, spawning, rewards."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import teleport

from ravens_sim.__main__ import run_episode
from ravens_sim.geometry import compose
from ravens_sim.tasks.base import seeds
from ravens_sim.tasks.palletizing_boxes import PALLET_POSE, SPAWN_POSITION, SPAWN_STEPS, stack_slots

TASK = "palletizing-boxes"
PALLET_TOP = 0.02 + 0.0375 / 2


def test_stack_layout():
    slots = stack_slots()
    assert len(slots) == 18
    small, big = (0.19 - 0.02) / 3, 0.09
    layers = [slots[0:6], slots[6:12], slots[12:18]]
    for k, layer in enumerate(layers):
        size = (small, big, small) if k != 1 else (big, small, small)
        assert all(s == pytest.approx(size) for s, _ in layer)
        world_z = compose(PALLET_POSE, (np.array(layer[0][1]), PALLET_POSE[1]))[0][2]
        assert world_z == pytest.approx((0.0783, 0.1450, 0.2117)[k], abs=1e-3)
        xs = sorted({round(pos[0], 4) for _, pos in layer})
        ys = sorted({round(pos[1], 4) for _, pos in layer})
        assert (len(xs), len(ys)) == ((3, 2) if k != 1 else (2, 3))
    # Layers 0 and 2 share their xy layout (what makes the pairing quirk work).
    assert [pos[:2] for _, pos in layers[0]] == [pos[:2] for _, pos in layers[2]]


def test_reset_spawning_rewards_and_last_box_rule(fast_env):
    result = fast_env.reset(TASK, 3)
    assert result["reward"] == 0.0 and not result["done"]
    task = fast_env.task
    goal = task.goals[0]
    boxes = task.boxes
    assert len(task.goals) == 1 and goal.metric == "zone" and len(boxes) == 18
    assert np.array_equal(goal.matches, np.eye(18))
    assert all(len(goal.points[b]) == 45 for b in boxes)
    # Targets in removal order: the top layer is removed first, the bottom one last.
    target_z = [round(t[0][2], 3) for t in goal.targets]
    assert target_z == sorted(target_z, reverse=True)
    slot_world = sorted(tuple(np.round(compose(PALLET_POSE, (np.array(pos), PALLET_POSE[1]))[0], 4))
                        for _, pos in stack_slots())
    assert sorted(tuple(np.round(t[0], 4)) for t in goal.targets) == slot_world
    # Pairing (spec 17.9): object k, in creation order, fits the k-th removed slot's footprint.
    sizes = {tuple(np.round(compose(PALLET_POSE, (np.array(pos), PALLET_POSE[1]))[0][:2], 4)): s
             for s, pos in stack_slots()}
    for k, body in enumerate(boxes):
        slot_size = sizes[tuple(np.round(goal.targets[k][0][:2], 4))]
        assert fast_env.dimensions(body)[:2] == pytest.approx(slot_size[:2], abs=1e-6)
    # One box spawned near (0.5, -0.25), the 17 others parked 10 m away.
    assert len(task.spawn_order) == 17
    near = [b for b in boxes if fast_env.pose(b)[0][1] > -1]
    assert len(near) == 1
    spawned = near[0]
    assert fast_env.pose(spawned)[0][:2] == pytest.approx(SPAWN_POSITION[:2], abs=0.01)
    assert all(fast_env.pose(b)[0][1] < -9 for b in boxes if b != spawned)
    assert task.reward(fast_env) == 0.0 and len(task.spawn_order) == 17  # occupied: no spawn

    # One oracle step puts the spawned box on the pallet: +1/18, and the next box appears.
    steps = fast_env.physics_steps
    result = fast_env.step(task.oracle(fast_env))
    assert result["reward"] == pytest.approx(1 / 18) and not result["done"]
    assert fast_env.physics_steps - steps > SPAWN_STEPS
    assert len(task.spawn_order) == 16
    second = [b for b in boxes if -0.5 <= fast_env.pose(b)[0][1] <= 0]
    assert len(second) == 1 and second[0] != spawned
    assert fast_env.pose(spawned)[0][2] == pytest.approx(PALLET_TOP + 0.0567 / 2, abs=0.005)

    # Undoing the placement is penalised; the near half is then occupied, so nothing spawns.
    teleport(fast_env, spawned, ((0.68, -0.42, 0.03), (0, 0, 0, 1)))
    steps = fast_env.physics_steps
    assert task.reward(fast_env) == pytest.approx(-1 / 18)
    assert fast_env.physics_steps - steps == SPAWN_STEPS and len(task.spawn_order) == 16
    assert task.total_reward == pytest.approx(0.0)

    # Last-box rule: once the spawn order is exhausted, the next reward ends the episode.
    task.spawn_order.clear()
    assert task.reward(fast_env) == pytest.approx(0.0)
    assert task.done() and task.goals == [] and task.total_reward < 0.99


@pytest.mark.slow
def test_oracle_rewards_one_eighteenth_per_box(fast_env):
    for seed in seeds("test", 2):
        ep = run_episode(fast_env, TASK, seed)
        assert ep["steps"] <= 30, ep
        if ep["success"]:
            assert ep["rewards"][:18] == pytest.approx([1 / 18] * 18, abs=2e-3) or ep["steps"] > 18
