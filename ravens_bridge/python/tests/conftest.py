"""Shared fixtures: one asset cache per test session, environments per module."""

from __future__ import annotations

import pybullet as p
import pytest

from ravens_sim import Environment
from ravens_sim.tasks.base import EmptyTask


@pytest.fixture(scope="session")
def assets_root(tmp_path_factory):
    """A fresh asset cache directory for the session."""
    return str(tmp_path_factory.mktemp("ravens_assets"))


@pytest.fixture(scope="module")
def env(assets_root):
    """An environment with agent observations."""
    with Environment(assets_root=assets_root) as environment:
        yield environment


@pytest.fixture(scope="module")
def fast_env(assets_root):
    """An environment that skips the agent cameras (oracle-only runs)."""
    with Environment(assets_root=assets_root, render_observations=False) as environment:
        yield environment


def teleport(env, body, pose):
    """Move a body to a pose and zero its velocity."""
    p.resetBasePositionAndOrientation(body, tuple(map(float, pose[0])), tuple(map(float, pose[1])),
                                      physicsClientId=env.client)
    p.resetBaseVelocity(body, (0, 0, 0), (0, 0, 0), physicsClientId=env.client)


def oracle_steps(env, task: str, seed: int, n: int):
    """Rewards, actions and final rigid-body positions (as bytes) of the first n oracle steps.

    Args:
        env: the environment.
        task: task name.
        seed: episode seed.
        n: number of oracle steps.

    Returns:
        (rewards, actions, {body: position bytes}).
    """
    env.reset(task, seed)
    rewards, actions = [], []
    for _ in range(n):
        action = env.task.oracle(env)
        rewards.append(env.step(action)["reward"])
        actions.append(action)
    return rewards, actions, {b: env.pose(b)[0].tobytes() for b in env.objects["rigid"]}


def assert_same_step(run_a, run_b):
    """Two (action, step result) pairs are identical bit for bit: poses and object positions."""
    (a, ra), (b, rb) = run_a, run_b
    for key in ("pose0", "pose1"):
        assert a[key][0].tobytes() == b[key][0].tobytes()
        assert a[key][1].tobytes() == b[key][1].tobytes()
    assert {k: v[0].tobytes() for k, v in ra["info"].items()} == \
        {k: v[0].tobytes() for k, v in rb["info"].items()}


def empty_task(seed: int = 0) -> EmptyTask:
    """An `EmptyTask` instance."""
    return EmptyTask(seed)

