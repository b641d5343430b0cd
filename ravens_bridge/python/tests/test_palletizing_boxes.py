"""palletizing-boxes (docs/benchmark.md §8.6, 17.9, 18): stack layout, depalletising, spawning, rewards."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest
from conftest import empty_task, teleport

from ravens_sim import assets
from ravens_sim.__main__ import run_episode
from ravens_sim.constants import ARM_JOINTS, HOME_JOINTS, IK_LOWER, TOOL_TIP_LINK
from ravens_sim.geometry import IDENTITY_QUAT, compose, yaw_quat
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
    # Pairing (docs/benchmark.md §17.9): object k, in creation order, fits the k-th removed slot's footprint.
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


def _set_arm(env, joints):
    for index, value in zip(ARM_JOINTS, joints, strict=True):
        p.resetJointState(env.robot, index, float(value), physicsClientId=env.client)


def _tip(env):
    return np.array(p.getLinkState(env.robot, TOOL_TIP_LINK, computeForwardKinematics=True,
                                   physicsClientId=env.client)[4])


def test_top_layer_approach_ik_can_flip_the_arm(fast_env):
    """Oracle failures on test seeds 21 and 31 are spec behaviour, not a port bug.

    A bottom-layer box is paired with a top-layer slot (docs/benchmark.md §17.9), so its place
    approach Q + h is at z ~ 0.56, near the UR5's reach with the tool down. The
    spec's IK (2.4), started from the post-pick joint state (captured from seed 21,
    step 5), converges to a far-away configuration with the pan beyond its
    null-space limit; the transfer then drops the box off the pallet and the arm
    stays on that branch. From home the same target is reached within 2 cm.
    """
    fast_env.reset(empty_task(), None)
    target = (np.array([0.4457, 0.3448, 0.5589]), np.array([0.0, 0.0, -0.96058876, 0.27797346]))
    _set_arm(fast_env, [-3.8852, -1.4488, 1.2823, -1.4041, -1.5714, -0.7433])
    joints = fast_env.solve_ik(target)
    _set_arm(fast_env, joints)
    assert joints[0] < IK_LOWER[0] and np.linalg.norm(_tip(fast_env)[:2] - target[0][:2]) > 0.25
    _set_arm(fast_env, HOME_JOINTS)
    _set_arm(fast_env, fast_env.solve_ik(target))
    assert np.linalg.norm(_tip(fast_env) - target[0]) < 0.02


def test_pick_just_outside_a_box_edge_gets_no_tip_contact(fast_env):
    """Oracle failure on test seed 3 is spec behaviour, not a port bug.

    The oracle's pick point is a heightmap cell corner (docs/benchmark.md §17.13), here 3.6 mm
    outside the long edge of a spawned box (seed 3, step 12). The 1 mm tip misses
    the box while the 5 mm head body lands on its edge, so the tip never reports
    contact (5.1) and the descent, which has no lower limit (6.1), drives the IK
    point far below the box top against the 50 N head mount. In seed 3 the arm
    then jams against the head and box and that movej times out (2.5); how the
    jam resolves is chaotic (from a fresh scene the arm tips the head over and
    the tip touches the box late), so only the miss is asserted here.
    """
    fast_env.reset(empty_task(), None)
    size = (0.09, (0.19 - 0.02) / 3, (0.19 - 0.02) / 3)
    box = fast_env.add_object(assets.box(size, mass=0.1, friction=1.0),
                              ((0.5, -0.25, size[2] / 2), yaw_quat(2.276474745659271)))
    pick = np.array([0.46875, -0.2625, 0.0556])
    target = pick + (0.0, 0.0, 0.32)
    assert not fast_env.movep((target, IDENTITY_QUAT))
    while target[2] > 0.0:
        target = target - (0.0, 0.0, 0.001)
        assert not fast_env.movep((target, IDENTITY_QUAT))
        assert not fast_env.ee.detect_contact()
    head = fast_env.ee.body
    on_box = p.getContactPoints(bodyA=head, bodyB=box, physicsClientId=fast_env.client)
    assert on_box and all(c[3] == -1 for c in on_box)  # the head body, not the tip link
    assert p.getLinkState(head, 0, physicsClientId=fast_env.client)[0][2] > size[2] - 0.002
    assert _tip(fast_env)[2] < 0.01  # the IK point is ~5 cm below the box top
