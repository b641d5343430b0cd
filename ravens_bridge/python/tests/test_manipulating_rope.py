"""manipulating-rope: scene, slots, reward edge cases, short oracle runs.

See docs/benchmark.md §8.9, 17.10, 18.
"""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest
from conftest import teleport

from ravens_sim.__main__ import run_episode
from ravens_sim.geometry import IDENTITY_QUAT, compose, invert, yaw_quat
from ravens_sim.tasks import TASKS
from ravens_sim.tasks.manipulating_rope import LINK_FORCE, N_BEADS, SQUARE_SIDE

TASK = "manipulating-rope"
SPACING = SQUARE_SIDE / N_BEADS


def _beads(env):
    return [body for body, _ in env.task.goals[0].objects]


def _square(env):
    return env.pose(env.objects["fixed"][0])


def _put(env, body, xy, z=0.005, quat=IDENTITY_QUAT):
    teleport(env, body, ((float(xy[0]), float(xy[1]), z), quat))


def _clear_slots(env):
    """Move every bead inside the U, > 10 cm from the slots on its open side."""
    square = _square(env)
    for i, body in enumerate(_beads(env)):
        local = np.array([-0.1 + i * 0.01, -0.05, 0.0])
        _put(env, body, compose(square, (local, IDENTITY_QUAT))[0])


def _is_bead_fraction(reward):
    return abs(reward * N_BEADS - round(reward * N_BEADS)) < 1e-9


def test_constants():
    cls = TASKS[TASK]
    assert cls.max_steps == 20 and cls.pos_eps == 0.02
    assert cls.lift_height == 0.02 and cls.speed == 0.001
    assert cls.end_effector == "suction" and cls.primitive == "pick_place"
    assert SQUARE_SIDE == pytest.approx(0.28284, abs=1e-5)


def test_scene_slots_colours_and_chain(fast_env):
    fast_env.reset(TASK, 3)
    goal = fast_env.task.goals[0]
    beads = _beads(fast_env)
    assert fast_env.objects["fixed"] == [5] and fast_env.objects["rigid"] == beads
    assert beads == list(range(6, 6 + N_BEADS))
    assert goal.metric == "pose" and not goal.replace and not goal.rotations
    assert goal.max_reward == 1.0 and all(s == 0.0 for _, s in goal.objects)
    expected = np.eye(N_BEADS, dtype=int) + np.fliplr(np.eye(N_BEADS, dtype=int))
    assert np.array_equal(goal.matches, expected)
    # Slots: the missing fourth side (square frame y = +L/2), from c0 = (+L/2, +L/2) toward c1.
    inv = invert(_square(fast_env))
    for k, target in enumerate(goal.targets):
        local = compose(inv, target)[0]
        assert local == pytest.approx([SQUARE_SIDE / 2 - (k + 0.5) * SPACING, SQUARE_SIDE / 2, 0.001],
                                      abs=1e-9)
        assert np.array_equal(target[1], IDENTITY_QUAT)
    cid = fast_env.client
    for i, body in enumerate(beads):
        rgba = p.getVisualShapeData(body, physicsClientId=cid)[0][7]
        white = i in (0, N_BEADS - 1)
        assert rgba == pytest.approx((1, 1, 1, 1) if white else (1, 87 / 255, 89 / 255, 1), abs=1e-3)
        assert p.getDynamicsInfo(body, -1, physicsClientId=cid)[:2] == pytest.approx((0.1, 0.5))
    links = [p.getConstraintInfo(p.getConstraintUniqueId(k, physicsClientId=cid), physicsClientId=cid)
             for k in range(p.getNumConstraints(physicsClientId=cid))]
    links = [c for c in links if c[4] == p.JOINT_POINT2POINT]
    assert [(c[0], c[2]) for c in links] == list(zip(beads[:-1], beads[1:], strict=True))
    for c in links:
        assert c[6] == pytest.approx((0, 0, SPACING)) and c[7] == pytest.approx((0, 0, 0))
        assert c[10] == pytest.approx(LINK_FORCE)
    # The column has collapsed onto the table and the chain holds together.
    positions = np.array([fast_env.pose(b)[0] for b in beads])
    assert positions[:, 2].max() < 0.05
    assert np.linalg.norm(np.diff(positions, axis=0), axis=1) == pytest.approx(SPACING, abs=0.004)


def test_either_direction_per_bead_scores_full_credit(fast_env):
    fast_env.reset(TASK, 3)
    task, goal = fast_env.task, fast_env.task.goals[0]
    beads = _beads(fast_env)
    # Each bead may use either direction on its own (docs/benchmark.md §17.10, copied): even a rope folded
    # in half over the first ten slots scores full credit.
    for layout in ("forward", "reverse", "mixed", "folded"):
        for i, body in enumerate(beads):
            k = {"forward": i, "reverse": N_BEADS - 1 - i,
                 "mixed": i if i % 2 else N_BEADS - 1 - i, "folded": min(i, N_BEADS - 1 - i)}[layout]
            _put(fast_env, body, goal.targets[k][0])
        assert task.stage_credit(fast_env, goal) == pytest.approx(1.0), layout
    assert task.reward(fast_env) == pytest.approx(1.0) and task.done()


def test_per_bead_credit_tolerance_and_undo(fast_env):
    fast_env.reset(TASK, 3)
    task, goal = fast_env.task, fast_env.task.goals[0]
    beads, slots = _beads(fast_env), [t[0] for t in goal.targets]
    _clear_slots(fast_env)
    assert task.reward(fast_env) == 0.0
    _put(fast_env, beads[0], slots[0])
    assert task.reward(fast_env) == pytest.approx(0.05)
    _put(fast_env, beads[3], slots[N_BEADS - 1 - 3], z=0.2, quat=yaw_quat(1.0))  # z, yaw ignored
    assert task.reward(fast_env) == pytest.approx(0.05)
    _put(fast_env, beads[5], slots[8])  # not one of bead 5's two slots
    assert task.reward(fast_env) == 0.0
    square_y = compose(_square(fast_env), (np.array([0, 1.0, 0]), IDENTITY_QUAT))[0] - _square(fast_env)[0]
    _put(fast_env, beads[0], slots[0] + 0.019 * square_y)
    assert task.reward(fast_env) == 0.0  # still within 2 cm
    _put(fast_env, beads[0], slots[0] + 0.021 * square_y)
    assert task.reward(fast_env) == pytest.approx(-0.05)  # undone: penalised
    assert task.total_reward == pytest.approx(0.05) and not task.done()


def _short_run(env, seed, steps):
    env.reset(TASK, seed)
    actions, rewards = [], []
    for _ in range(steps):
        action = env.task.oracle(env)
        result = env.step(action)
        assert not result["timed_out"]
        actions.append(action)
        rewards.append(result["reward"])
    poses = {k: (v[0].tobytes(), v[1].tobytes()) for k, v in result["info"].items()}
    return actions, rewards, poses


def test_oracle_short_horizon_is_deterministic(fast_env):
    a = _short_run(fast_env, 7, 2)
    slots = np.array([t[0] for t in fast_env.task.goals[0].targets])
    b = _short_run(fast_env, 7, 2)
    assert a[1] == b[1] and a[2] == b[2]
    for x, y in zip(a[0], b[0], strict=True):
        for key in ("pose0", "pose1"):
            assert x[key][0].tobytes() == y[key][0].tobytes()
            assert x[key][1].tobytes() == y[key][1].tobytes()
    for action in a[0]:
        assert np.array_equal(action["pose0"][1], IDENTITY_QUAT)
        assert np.array_equal(action["pose1"][1], IDENTITY_QUAT)  # rotations off
        # place = slot shifted by the pick point's offset from the bead (< 1.2 cm)
        assert np.min(np.linalg.norm(slots[:, :2] - action["pose1"][0][:2], axis=1)) < 0.012
    assert all(_is_bead_fraction(r) for r in a[1])


@pytest.mark.slow
def test_oracle_episodes_reward_whole_beads(fast_env):
    for seed in (1, 3, 5):
        ep = run_episode(fast_env, TASK, seed)
        assert ep["success"] and not ep["timed_out"] and ep["steps"] <= 20, ep
        assert all(_is_bead_fraction(r) for r in ep["rewards"])
        assert sum(ep["rewards"]) == pytest.approx(1.0)
