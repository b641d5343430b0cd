"""ravens_sim: a re-implementation of the Ravens-10 benchmark on PyBullet 3.2.7.

Benchmark facts: docs/benchmark.md (repository root). Entry points:
`ravens_sim.env.Environment` (reset/step), `ravens_sim.tasks.TASKS`,
`ravens_sim.heightmap` and the CLI `python -m ravens_sim`.
"""

from .env import Environment
from .tasks import TASKS, make_task, seeds

__all__ = ["Environment", "TASKS", "make_task", "seeds"]
