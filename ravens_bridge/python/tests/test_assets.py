"""Procedural assets load in PyBullet; cache naming and atomic writes (docs/benchmark.md §9)."""

from __future__ import annotations

import os

import numpy as np
import pybullet as p
import pytest

from ravens_sim import assets
from ravens_sim.constants import TOOL0_LINK, TOOL_TIP_LINK
from ravens_sim.tasks.place_red_in_green import red_block

ALL_ASSETS = {
    "plane": assets.plane, "workspace": assets.workspace, "ur5": assets.ur5,
    "suction_base": assets.suction_base, "suction_head": assets.suction_head,
    "spatula": assets.spatula, "box": lambda: assets.box((0.1, 0.05, 0.03)),
    "red_block": red_block, "l_block": assets.l_block, "l_fixture": assets.l_fixture,
    "bowl": assets.bowl, "corner_marker": lambda: assets.corner_marker((0.1, 0.07)),
    "visual_boxes": lambda: assets.visual_boxes("zone", [((0.12, 0.006, 0.001), (0, 0.057, 0))]),
}


@pytest.fixture(scope="module")
def client():
    cid = p.connect(p.DIRECT)
    yield cid
    p.disconnect(physicsClientId=cid)


@pytest.mark.parametrize("name", sorted(ALL_ASSETS))
def test_asset_loads(name, client, assets_root):
    cache = assets.AssetCache(assets_root)
    path = cache.path(ALL_ASSETS[name]())
    body = p.loadURDF(path, physicsClientId=client)
    assert body >= 0
    assert p.getVisualShapeData(body, physicsClientId=client)


def test_cache_is_content_addressed_and_atomic(tmp_path, monkeypatch):
    monkeypatch.setenv("RAVENS_ASSETS", str(tmp_path / "env_cache"))
    cache = assets.AssetCache()
    assert cache.root == tmp_path / "env_cache"
    a = cache.path(assets.box((0.1, 0.1, 0.1)))
    assert a == cache.path(assets.box((0.1, 0.1, 0.1)))
    b = cache.path(assets.box((0.1, 0.1, 0.2)))
    assert a != b  # different geometry -> different file, never a stale one
    bowl_path = cache.path(assets.bowl())
    assert any(f.endswith(".obj") for f in os.listdir(cache.root))
    assert os.path.exists(bowl_path)
    assert not [f for f in os.listdir(cache.root) if f.startswith(".")]  # no temporary left
    explicit = assets.AssetCache(tmp_path / "explicit")
    assert explicit.root == tmp_path / "explicit"


def test_cache_writes_a_file_only_when_it_is_missing(tmp_path, monkeypatch):
    bowl = assets.bowl()
    first = assets.AssetCache(tmp_path).path(bowl)
    written = []
    monkeypatch.setattr(assets, "write_atomic", lambda path, data: written.append(path))
    # Another process (a fresh cache object) finds every file present and writes nothing.
    assert assets.AssetCache(tmp_path).path(bowl) == first
    assert written == []
    os.remove(first)
    assets.AssetCache(tmp_path).path(bowl)
    assert [p.name for p in written] == [os.path.basename(first)]


def test_ur5_kinematics_and_home_pose(env):
    from conftest import empty_task

    env.reset(empty_task(), None)
    robot = env.robot
    names = [p.getJointInfo(robot, j, physicsClientId=env.client)[12].decode()
             for j in range(p.getNumJoints(robot, physicsClientId=env.client))]
    assert names[TOOL0_LINK] == "tool0" and names[TOOL_TIP_LINK] == "tool_tip"
    types = [p.getJointInfo(robot, j, physicsClientId=env.client)[2] for j in range(12)]
    assert [j for j, t in enumerate(types) if t == p.JOINT_REVOLUTE] == [2, 3, 4, 5, 6, 7]
    tip = p.getLinkState(robot, TOOL_TIP_LINK, physicsClientId=env.client)
    assert np.allclose(tip[0], (0.487, 0.109, 0.312), atol=2e-3)
    assert abs(abs(tip[1][3]) - 1.0) < 1e-6  # identity = pointing down at home
    tool0 = p.getLinkState(robot, TOOL0_LINK, physicsClientId=env.client)
    assert np.allclose(tool0[0], (0.487, 0.109, 0.432), atol=2e-3)
    colliding = [j for j in range(-1, 12)
                 if p.getCollisionShapeData(robot, j, physicsClientId=env.client)]
    assert colliding == [7]
