"""Shared fixtures: one asset cache per test session, environments per module."""

from __future__ import annotations

import pybullet as p
import pytest

from ravens_sim import Environment
from ravens_sim.tasks.base import Task


class EmptyTask(Task):
    """A task with no objects and no goals, for camera and gripper checks."""

    name = "empty"

    def reset(self, env) -> None:
        """Add nothing.

        Args:
            env: the environment.
        """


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


def empty_task(seed: int = 0) -> EmptyTask:
    """An `EmptyTask` instance."""
    return EmptyTask(seed)

