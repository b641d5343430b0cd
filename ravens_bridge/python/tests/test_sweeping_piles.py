"""sweeping-piles (docs/benchmark.md §8.10, 6.2, 17.11, 18): scene, zone reward edge cases, one-push runs."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest
from conftest import teleport

from ravens_sim.__main__ import run_episode
from ravens_sim.geometry import IDENTITY_QUAT, compose, quat_multiply, yaw_of, yaw_quat
from ravens_sim.tasks import TASKS
from ravens_sim.tasks.sweeping_piles import N_PARTICLES, PARTICLE_SIDE, SweepingPiles

TASK = "sweeping-piles"
#: The original's zone test point of a 1 cm cube: its (−x, −y, −z) corner (docs/benchmark.md §8.10).
CORNER = np.full(3, -PARTICLE_SIDE / 2)


def _particles(env):
    return [body for body, _ in env.task.goals[0].objects]


def _zone(env):
    return env.task.goals[0].zones[0][0]


def _put_local(env, body, x, y, z=0.005, yaw=0.0):
    """Teleport a particle's centre to (x, y) in the zone frame, at world height z, turned by
    `yaw` from the zone's axes."""
    zone = _zone(env)
    world = compose(zone, (np.array([x, y, 0.0]), IDENTITY_QUAT))[0]
    teleport(env, body, ((world[0], world[1], z), quat_multiply(zone[1], yaw_quat(yaw))))


def _put_point_local(env, body, x, y, z):
    """Teleport a particle, square to the zone, so that its zone test point is at zone-frame
    (x, y) and world height z."""
    _put_local(env, body, x - CORNER[0], y - CORNER[1], z - CORNER[2])


def _is_particle_fraction(reward):
    return abs(reward * N_PARTICLES - round(reward * N_PARTICLES)) < 1e-9


def test_constants():
    cls = TASKS[TASK]
    assert cls.max_steps == 20
    assert cls.end_effector == "spatula" and cls.primitive == "push"
    # handed to the push as its approach height and stroke speed (docs/benchmark.md §6.2)
    assert cls.lift_height == 0.31 and cls.speed == 0.003


def test_scene_and_draw_order(fast_env):
    task = SweepingPiles(3)
    states = []
    sampler = task.random_pose

    def recording_sampler(env, size):
        pose = sampler(env, size)
        states.append(task.rng.get_state())
        return pose

    task.random_pose = recording_sampler
    loaded = []
    add_object = fast_env.add_object

    def recording_add(asset, pose, category="rigid"):
        loaded.append((pose, category))
        return add_object(asset, pose, category)

    fast_env.add_object = recording_add
    try:
        fast_env.reset(task)
    finally:
        del fast_env.add_object
    goal = task.goals[0]
    particles = _particles(fast_env)
    # Zone first (body 4: the spatula is one body), then the 50 particles.
    assert fast_env.objects["fixed"] == [4] and particles == list(range(5, 5 + N_PARTICLES))
    assert [c for _, c in loaded] == ["fixed"] + ["rigid"] * N_PARTICLES
    assert len(states) == 1 and loaded[0][0][0][2] == 0.0
    # Per particle: x ~ U[0.40, 0.60), y ~ U[-0.10, 0.10), yaw ~ U[0, 2π), z = 0.01.
    rng = np.random.RandomState()
    rng.set_state(states[0])
    for pose, _ in loaded[1:]:
        x, y, theta = 0.40 + 0.2 * rng.rand(), -0.10 + 0.2 * rng.rand(), 2 * np.pi * rng.rand()
        assert pose[0] == pytest.approx([x, y, 0.01], abs=1e-12)
        assert yaw_of(pose[1]) % (2 * np.pi) == pytest.approx(theta, abs=1e-9)
    assert goal.metric == "zone" and goal.replace and not goal.rotations and goal.max_reward == 1.0
    assert np.array_equal(goal.matches, np.ones((N_PARTICLES, 1)))
    assert goal.zones[0][1] == (0.12, 0.12, 0.0)
    assert np.array_equal(goal.targets[0][0], goal.zones[0][0][0])
    cid = fast_env.client
    for body in particles:
        assert np.array_equal(goal.points[body], [CORNER])  # one point, a corner (§7.3, 8.10)
        assert p.getDynamicsInfo(body, -1, physicsClientId=cid)[:2] == pytest.approx((0.001, 0.5))
        assert fast_env.dimensions(body) == pytest.approx((0.01, 0.01, 0.01))
    zone_shapes = p.getVisualShapeData(4, physicsClientId=cid)
    assert len(zone_shapes) == 4 and p.getCollisionShapeData(4, -1, physicsClientId=cid) == ()
    assert max(s[3][0] for s in zone_shapes) == pytest.approx(0.12)


def _scene_with_every_cube_outside(env):
    """Seed 3's scene with every cube moved out of the zone; returns (task, goal, cubes)."""
    env.reset(TASK, 3)
    particles = _particles(env)
    for body in particles:
        _put_local(env, body, 0.1, 0.1)
    return env.task, env.task.goals[0], particles


def test_zone_credit_boundaries_partial_credit_and_undo(fast_env):
    task, goal, particles = _scene_with_every_cube_outside(fast_env)
    assert task.reward(fast_env) == 0.0
    # Strict |x|, |y| < 0.06 in the (rotated) zone frame and z < 0.30 (docs/benchmark.md §7.3),
    # tested on the cube's one point.
    for (x, y, z), inside in [((0.059, 0.0, 0.005), True), ((0.061, 0.0, 0.005), False),
                              ((-0.059, 0.059, 0.005), True), ((0.0, -0.0605, 0.005), False),
                              ((0.0, 0.0, 0.29), True), ((0.0, 0.0, 0.31), False)]:
        _put_point_local(fast_env, particles[0], x, y, z)
        assert task.stage_credit(fast_env, goal) == pytest.approx(0.02 if inside else 0.0), (x, y, z)
    _put_local(fast_env, particles[0], 0.1, 0.1)
    assert task.reward(fast_env) == 0.0
    for k, body in enumerate(particles[:-1]):
        _put_local(fast_env, body, -0.05 + 0.002 * k, 0.03)
        assert task.reward(fast_env) == pytest.approx(0.02)
    _put_local(fast_env, particles[0], 0.1, 0.1)  # pushed back out: penalised
    assert task.reward(fast_env) == pytest.approx(-0.02)
    _put_local(fast_env, particles[0], 0.0, 0.0)
    assert task.reward(fast_env) == pytest.approx(0.02)
    assert task.total_reward == pytest.approx(0.98) and not task.done()  # 49/50: not complete
    _put_local(fast_env, particles[-1], 0.0, -0.02)
    assert task.reward(fast_env) == pytest.approx(0.02)
    assert task.total_reward == pytest.approx(1.0) and task.done() and not task.goals


def test_zone_tests_the_cube_corner_not_its_centre(fast_env):
    task, goal, particles = _scene_with_every_cube_outside(fast_env)
    cube = particles[0]
    # Centre 3 mm inside the −x edge: square to the zone the corner is 2 mm outside; turned by
    # π the same corner points inward and counts. The point turns with the cube (§8.10).
    for x, yaw, inside in [(-0.057, 0.0, False), (-0.057, np.pi, True),
                           (0.063, 0.0, True), (0.063, np.pi, False),  # centre outside the +x edge
                           (0.0, 0.0, True), (0.0, 0.7, True)]:
        _put_local(fast_env, cube, x, 0.0, yaw=yaw)
        assert task.stage_credit(fast_env, goal) == pytest.approx(0.02 if inside else 0.0), (x, yaw)


def _one_push(env, seed, record=None):
    env.reset(TASK, seed)
    zone = _zone(env)
    positions = np.array([env.pose(b)[0] for b in _particles(env)])
    action = env.task.oracle(env)
    result = env.step(action)
    poses = {k: (v[0].tobytes(), v[1].tobytes()) for k, v in result["info"].items()}
    return action, result, poses, zone, positions


def test_one_oracle_push_is_deterministic_and_well_formed(fast_env):
    moves = []
    movep = fast_env.movep

    def recording_movep(pose, speed=fast_env.default_speed):
        moves.append((np.array(pose[0]), speed))
        return movep(pose, speed)

    fast_env.movep = recording_movep
    try:
        action, result, poses, zone, positions = _one_push(fast_env, 1)
    finally:
        del fast_env.movep
    again = _one_push(fast_env, 1)
    assert result["reward"] == again[1]["reward"] and poses == again[2]
    for key in ("pose0", "pose1"):
        assert action[key][0].tobytes() == again[0][key][0].tobytes()
    assert not result["timed_out"] and _is_particle_fraction(result["reward"])
    # Oracle: from the particle farthest from the zone centre toward the zone centre.
    farthest = positions[np.argmax(np.linalg.norm(positions - zone[0], axis=1))]
    assert np.linalg.norm(action["pose0"][0][:2] - farthest[:2]) < 0.012
    assert np.linalg.norm(action["pose1"][0][:2] - zone[0][:2]) < 0.012
    # Push (docs/benchmark.md §6.2): approach at 0.31, stroke at z 0.005 and speed 0.003, 2 cm behind the
    # start, ending 5 cm short of the end point.
    start, end = action["pose0"][0][:2], action["pose1"][0][:2]
    e = (end - start) / np.linalg.norm(end - start)
    assert moves[0][0] == pytest.approx([*(start - 0.02 * e), 0.31]) and moves[0][1] == 0.01
    assert moves[1][0] == pytest.approx([*(start - 0.02 * e), 0.005])
    assert {s for _, s in moves[2:-1]} == {0.003}
    assert moves[-2][0] == pytest.approx([*(end - 0.05 * e), 0.005])
    assert moves[-1][0] == pytest.approx([*(end - 0.05 * e), 0.31]) and moves[-1][1] == 0.01


@pytest.mark.slow
def test_oracle_episodes_reward_whole_particles(fast_env):
    for seed in (1, 3):
        ep = run_episode(fast_env, TASK, seed)
        assert ep["success"] and not ep["timed_out"] and ep["steps"] <= 20, ep
        assert all(_is_particle_fraction(r) for r in ep["rewards"])
        assert sum(ep["rewards"]) == pytest.approx(1.0)
