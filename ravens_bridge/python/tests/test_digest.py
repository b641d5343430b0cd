"""Oracle episodes replayed against their recorded digests (`ravens_sim.digest`): a change of
the simulator that is meant to change no episode (a faster renderer path, a cache, fewer
copies) must leave every part of every step as `tests/fixtures/oracle-digests.json` records.
Re-record with `python -m ravens_sim digest --tasks all --seeds 1,3 --json
ravens_bridge/python/tests/fixtures/oracle-digests.json` only for a change that is meant to
change episodes, and say so in its commit."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest

from ravens_sim import Environment
from ravens_sim.digest import episode_digests, first_difference, step_digest

FIXTURE = Path(__file__).parent / "fixtures" / "oracle-digests.json"
RECORDED = json.loads(FIXTURE.read_text())["episodes"]


def _replay(assets_root, task, seed):
    with Environment(assets_root=assets_root) as env:
        return episode_digests(env, task, seed)


def _case(task, seed):
    (recorded,) = [e for e in RECORDED if e["task"] == task and e["seed"] == seed]
    return recorded


def test_the_fixture_holds_two_seeds_of_every_task():
    from ravens_sim.tasks import TASKS

    assert sorted({e["task"] for e in RECORDED}) == sorted(TASKS)
    assert all(sorted(e["seed"] for e in RECORDED if e["task"] == t) == [1, 3] for t in TASKS)


def test_a_changed_pixel_reward_or_pose_is_told_apart_by_part():
    rng = np.random.default_rng(0)
    obs = {
        "color": rng.integers(0, 255, (3, 4, 5, 3), dtype=np.uint8),
        "depth": rng.random((3, 4, 5), dtype=np.float32),
    }
    result = {
        "obs": obs,
        "reward": 0.5,
        "done": False,
        "timed_out": False,
        "info": {5: (np.zeros(3), np.array([0, 0, 0, 1.0]), np.ones(3))},
    }
    action = {
        "pose0": (np.zeros(3), np.array([0, 0, 0, 1.0])),
        "pose1": (np.ones(3), np.array([0, 0, 0, 1.0])),
    }
    base = [step_digest(result, None), step_digest(result, action)]
    assert first_difference(base, [step_digest(result, None), step_digest(result, action)]) is None
    pixel = copy.deepcopy(result)
    pixel["obs"]["color"][1, 2, 3, 0] ^= 1
    assert (
        first_difference(base, [base[0], step_digest(pixel, action)]) == "step 1: observation differs first"
    )
    reward = dict(result, reward=0.5 + 1e-12)
    assert first_difference(base, [base[0], step_digest(reward, action)]) == "step 1: outcome differs first"
    moved = dict(result, info={5: (np.array([0, 0, 1e-9]), *result["info"][5][1:])})
    assert first_difference(base, [step_digest(moved, None), base[1]]) == "step 0: info differs first"
    assert first_difference(base, base[:1]) == "2 steps recorded, 1 replayed"


def test_a_block_insertion_episode_is_bit_identical_to_its_recording(assets_root):
    recorded = _case("block-insertion", 1)
    assert first_difference(recorded["digests"], _replay(assets_root, "block-insertion", 1)) is None


@pytest.mark.slow
@pytest.mark.parametrize("episode", RECORDED, ids=lambda e: f"{e['task']}-{e['seed']}")
def test_every_recorded_oracle_episode_is_bit_identical(assets_root, episode):
    replayed = _replay(assets_root, episode["task"], episode["seed"])
    where = first_difference(episode["digests"], replayed)
    assert where is None, f"{episode['task']} seed {episode['seed']}: {where}"
