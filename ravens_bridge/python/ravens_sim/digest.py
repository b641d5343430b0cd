"""Digests of oracle episodes, to show that a change of the simulator changed no episode.

An episode's digest is one SHA-256 per part per step: the action the oracle chose, the
reward, done and timeout flags, every task object's pose and dimensions (`Environment.info`)
and the agent cameras' colour and depth images, each hashed from its exact bytes. Two runs
agree when every part of every step does; the first part that differs says where they part
(an action: the oracle or IK; an info: physics; an observation only: rendering).

`python -m ravens_sim digest --tasks T,... --seeds 1,3 --json OUT` records them;
`tests/test_digest.py` replays the recorded seeds and compares (a slow test: every task).
"""

from __future__ import annotations

import hashlib
from typing import Any

import numpy as np

#: The parts of a step, in the order they are compared.
PARTS = ("action", "outcome", "info", "observation")


def _sha(*arrays: Any) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def action_digest(action: dict | None) -> str:
    """The action's poses as float64 bytes (`None`: the reset or a give-up)."""
    if action is None:
        return _sha(np.zeros(0))
    return _sha(*(np.asarray(action[k][i], dtype=np.float64) for k in ("pose0", "pose1") for i in (0, 1)))


def step_digest(result: dict, action: dict | None) -> dict[str, str]:
    """Each part of one step result (`Environment.step`) with the action that led to it."""
    info = result["info"]
    poses = [np.asarray(v, dtype=np.float64) for body in sorted(info) for v in info[body]]
    obs = result["obs"]
    observation = _sha(obs["color"], obs["depth"]) if obs is not None else _sha(np.zeros(0))
    outcome = np.array([result["reward"], result["done"], result["timed_out"]], dtype=np.float64)
    return {
        "action": action_digest(action),
        "outcome": _sha(outcome),
        "info": _sha(np.array(sorted(info), dtype=np.int64), *poses),
        "observation": observation,
    }


def first_difference(recorded: list[dict], replayed: list[dict]) -> str | None:
    """Where two episodes' step digests part first, in words; `None` when they agree."""
    for index, (a, b) in enumerate(zip(recorded, replayed, strict=False)):
        for part in PARTS:
            if a[part] != b[part]:
                return f"step {index}: {part} differs first"
    if len(recorded) != len(replayed):
        return f"{len(recorded)} steps recorded, {len(replayed)} replayed"
    return None


def episode_digests(env, task: str, seed: int) -> list[dict[str, str]]:
    """The step digests of the oracle's episode of `task` at `seed` in `env` (the reset's
    step first), through the data-collection loop (`python -m ravens_sim oracle`)."""
    from .__main__ import run_episode  # the loop lives with the command line that runs it

    steps: list[dict[str, str]] = []
    run_episode(
        env, task, seed, on_step=lambda _index, result, action: steps.append(step_digest(result, action))
    )
    return steps
