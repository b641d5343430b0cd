"""Task registry (docs/benchmark.md §8): `TASKS` maps the benchmark's task names to classes.

Add a task by writing a `Task` subclass in its own module and listing it here.
"""

from __future__ import annotations

from .align_box_corner import AlignBoxCorner
from .assembling_kits import AssemblingKits
from .base import Goal, Task, seeds
from .block_insertion import BlockInsertion
from .manipulating_rope import ManipulatingRope
from .packing_boxes import PackingBoxes
from .palletizing_boxes import PalletizingBoxes
from .place_red_in_green import PlaceRedInGreen
from .stack_block_pyramid import StackBlockPyramid
from .sweeping_piles import SweepingPiles
from .towers_of_hanoi import TowersOfHanoi

TASKS: dict[str, type[Task]] = {
    cls.name: cls
    for cls in (BlockInsertion, PlaceRedInGreen, AlignBoxCorner, AssemblingKits, PackingBoxes,
                ManipulatingRope, SweepingPiles, TowersOfHanoi, StackBlockPyramid, PalletizingBoxes)
}


def make_task(name: str, seed: int) -> Task:
    """Instantiate a registered task with its episode seed.

    Args:
        name: task name, e.g. "block-insertion".
        seed: episode seed.

    Returns:
        The task.

    Raises:
        KeyError: for an unknown name; the message lists the valid names.
    """
    if name not in TASKS:
        raise KeyError(f"unknown task {name!r}; valid tasks: {', '.join(sorted(TASKS))}")
    return TASKS[name](seed)


__all__ = ["TASKS", "Goal", "Task", "make_task", "seeds"]
