"""assembling-kits (docs/benchmark.md §8.7, 9.3): kit shapes, scene layout, symmetry-aware rewards, oracle."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest
from conftest import oracle_steps, teleport

from ravens_sim import assets, assets_kits
from ravens_sim.__main__ import run_episode
from ravens_sim.geometry import compose, yaw_of, yaw_quat
from ravens_sim.tasks import make_task, seeds
from ravens_sim.tasks.assembling_kits import SLOTS, AssemblingKits

TASK = "assembling-kits"

#: Outline bounding boxes (x extent, y extent) in units from docs/benchmark.md §9.3.
SPEC_BBOX = {0: (13.5, 18.92), 1: (16.6, 19.0), 2: (20, 20), 3: (20, 20), 4: (20, 20), 5: (20, 20),
             6: (25, 20), 8: (25, 15), 9: (20, 20), 11: (20, 20), 12: (15.1, 19.4),
             13: (15.65, 18.9), 14: (10.66, 18.92), 15: (20, 20), 16: (20, 20), 17: (17.32, 20),
             18: (19.2, 17.6), 19: (18.0, 18.9)}


def test_shape_catalogue_geometry():
    for index in range(20):
        polys = assets_kits.shape_outline(index)
        for poly in polys:  # every piece convex and counter-clockwise
            edges = np.roll(poly, -1, axis=0) - poly
            nxt = np.roll(edges, -1, axis=0)
            assert np.all(edges[:, 0] * nxt[:, 1] - edges[:, 1] * nxt[:, 0] > -1e-9), index
        pts = np.concatenate(polys)
        if index in SPEC_BBOX:
            ext = pts.max(axis=0) - pts.min(axis=0)
            assert ext == pytest.approx(SPEC_BBOX[index], abs=0.15), index
    pent = np.concatenate(assets_kits.shape_outline(7))
    assert pent[:, 1].min() == pytest.approx(-9.06, abs=0.01)
    assert pent[:, 1].max() == pytest.approx(9.06, abs=0.01)
    with pytest.raises(ValueError):
        assets_kits.shape_outline(20)
    assert assets_kits.SYMMETRY[2] == pytest.approx(2 * np.pi / 3)  # quirk 17.7
    assert assets_kits.SYMMETRY[11] == assets_kits.SYMMETRY[16] == 0.0


@pytest.fixture(scope="module")
def client():
    cid = p.connect(p.DIRECT)
    yield cid
    p.disconnect(physicsClientId=cid)


@pytest.mark.parametrize("index", [0, 10, 16])
def test_object_and_silhouette_collide_as_one_hull(client, assets_root, index):
    cache = assets.AssetCache(assets_root)
    for asset, height in ((assets_kits.kit_object(index, (1, 0, 0, 1)), 0.02),
                          (assets_kits.kit_silhouette(index), 0.002)):
        body = p.loadURDF(cache.path(asset), useFixedBase=True, physicsClientId=client)
        assert len(p.getCollisionShapeData(body, -1, physicsClientId=client)) == 1
        lo, hi = p.getAABB(body, physicsClientId=client)
        # The AABB carries PyBullet's collision margin on both sides.
        assert hi[2] - lo[2] == pytest.approx(height, abs=0.007)
        assert max(hi[0] - lo[0], hi[1] - lo[1]) == pytest.approx(0.06, abs=0.008)
    # A ball dropped into the ring's hole rests on its hull's top (docs/benchmark.md §9.1, 9.3).
    if index == 16:
        ring = p.loadURDF(cache.path(assets_kits.kit_object(16, (1, 0, 0, 1))), (1.0, 1.0, 0.0),
                          useFixedBase=True, physicsClientId=client)
        assert ring >= 0
        sphere = p.createCollisionShape(p.GEOM_SPHERE, radius=0.005, physicsClientId=client)
        ball = p.createMultiBody(0.01, sphere, basePosition=(1.0, 1.0, 0.05), physicsClientId=client)
        p.setGravity(0, 0, -9.8, physicsClientId=client)
        for _ in range(480):
            p.stepSimulation(physicsClientId=client)
        assert p.getBasePositionAndOrientation(ball, physicsClientId=client)[0][2] > 0.02


def test_mode_follows_the_seed_split():
    assert make_task(TASK, 4).mode == "train" and make_task(TASK, 5).mode == "test"
    assert AssemblingKits(5, mode="train").mode == "train"
    with pytest.raises(ValueError, match="train, test"):
        AssemblingKits(0, mode="val")


@pytest.mark.parametrize("seed", [2, 3])
def test_scene_layout(fast_env, seed):
    fast_env.reset(TASK, seed)
    task = fast_env.task
    allowed = assets_kits.TRAIN_SHAPES if seed % 2 == 0 else assets_kits.TEST_SHAPES
    assert len(task.shapes) == 5 and set(task.shapes) <= set(allowed)
    kit, *silhouettes = fast_env.objects["fixed"]
    assert len(silhouettes) == 5 and len(fast_env.objects["rigid"]) == 5
    kit_pose = fast_env.pose(kit)
    assert kit_pose[0][2] == pytest.approx(0.0025)
    assert fast_env.dimensions(kit) == pytest.approx([0.28, 0.20, 0.005])
    goal = task.goals[0]
    for slot, sil, target in zip(SLOTS, silhouettes, goal.targets, strict=True):
        expected = compose(kit_pose, (np.array(slot), yaw_quat(0.0)))[0]
        assert fast_env.pose(sil)[0] == pytest.approx(expected, abs=1e-6)
        assert target[0] == pytest.approx(expected, abs=1e-6)
        assert expected[2] == pytest.approx(0.0039)
    shapes = np.array(task.shapes)
    assert np.array_equal(goal.matches, (shapes[:, None] == shapes[None, :]).astype(int))
    for (body, symmetry), shape in zip(goal.objects, task.shapes, strict=True):
        assert symmetry == assets_kits.SYMMETRY[shape]
        # Spawned at sz/2 = 1 cm with its origin at the bottom face: it drops 1 cm once
        # physics runs (the reset's settle test sees zero speed and steps nothing).
        assert fast_env.pose(body)[0][2] == pytest.approx(0.01)
    assert goal.rotations and not goal.replace and goal.metric == "pose"


def _place(env, body, pose, dyaw=0.0, dx=0.0):
    position = (pose[0][0] + dx, pose[0][1], env.pose(body)[0][2])
    teleport(env, body, (position, yaw_quat(yaw_of(pose[1]) + dyaw)))


#: Seeds whose shape draws the tests rely on (checked in the tests).
SEED_R_SQUARES_CIRCLE = 0     # train: [R, square, circle, square, pentagon]
SEED_DUPLICATES = 3           # test: [hexagon, E, E, E, M]


def test_each_object_earns_a_fifth_and_undoing_is_penalised(fast_env):
    fast_env.reset(TASK, 3)
    task = fast_env.task
    goal = task.goals[0]
    body = goal.objects[0][0]
    home = fast_env.pose(body)
    _place(fast_env, body, goal.targets[0])
    assert task.reward(fast_env) == pytest.approx(0.2)
    teleport(fast_env, body, home)
    assert task.reward(fast_env) == pytest.approx(-0.2)
    assert task.total_reward == pytest.approx(0.0) and not task.done()


def test_tolerances_and_symmetry(fast_env):
    fast_env.reset(TASK, SEED_R_SQUARES_CIRCLE)
    task = fast_env.task
    goal = task.goals[0]
    assert {0, 3, 11} <= set(task.shapes)
    square, letter, circle = task.shapes.index(3), task.shapes.index(0), task.shapes.index(11)
    credit = goal.max_reward / 5
    for i, dyaw, dx, expected in [(square, np.pi / 2, 0.0, credit),     # 4-fold symmetric
                                  (square, np.deg2rad(10), 0.0, credit),
                                  (square, np.deg2rad(20), 0.0, 0.0),
                                  (letter, np.pi / 2, 0.0, 0.0),
                                  (letter, np.deg2rad(-14), 0.009, credit),
                                  (letter, 0.0, 0.011, 0.0),
                                  (circle, 1.234, 0.009, credit),      # rotation ignored
                                  (circle, 0.0, 0.011, 0.0)]:
        body, target = goal.objects[i][0], goal.targets[i]
        _place(fast_env, body, target, dyaw, dx)
        assert task.stage_credit(fast_env, goal) == pytest.approx(expected), (i, dyaw, dx)
        teleport(fast_env, body, ((0.3, 0.45 - 0.1 * i, 0.0), yaw_quat(0.0)))


def test_duplicate_shapes_may_swap_slots(fast_env):
    fast_env.reset(TASK, SEED_DUPLICATES)
    task = fast_env.task
    goal = task.goals[0]
    shape = next(x for x in task.shapes if task.shapes.count(x) > 1)
    i, j = [k for k, x in enumerate(task.shapes) if x == shape][:2]
    _place(fast_env, goal.objects[i][0], goal.targets[j])
    _place(fast_env, goal.objects[j][0], goal.targets[i])
    assert task.stage_credit(fast_env, goal) == pytest.approx(0.4)


@pytest.mark.slow
def test_oracle_over_train_and_test_seeds(fast_env):
    for seed in seeds("train", 8) + seeds("test", 8):
        ep = run_episode(fast_env, TASK, seed)
        assert ep["success"] and ep["steps"] == 5, (seed, ep["rewards"])
        assert ep["rewards"] == pytest.approx([0.2] * 5), seed


def test_first_oracle_steps_earn_a_fifth_each_deterministically(fast_env):
    """Short-horizon oracle check for the default run (full episodes are in the slow tests)."""
    a = oracle_steps(fast_env, TASK, 7, 2)
    b = oracle_steps(fast_env, TASK, 7, 2)
    assert a[0] == pytest.approx([0.2, 0.2])
    assert a[0] == b[0] and a[2] == b[2]
    for x, y in zip(a[1], b[1], strict=True):
        assert all(x[k][i].tobytes() == y[k][i].tobytes() for k in ("pose0", "pose1") for i in (0, 1))
