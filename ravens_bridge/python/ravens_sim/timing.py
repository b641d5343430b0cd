"""Cheap accumulating timers for the per-episode time breakdown (docs/benchmark.md §18).

Timers only observe `time.perf_counter`; nothing in the control flow reads
them, so they cannot affect determinism.
"""

from __future__ import annotations

import time
from collections import defaultdict
from contextlib import contextmanager
from typing import Iterator


class Timers:
    """Named wall-time accumulators.

    Attributes:
        seconds: total seconds per name.
        counts: number of timed sections per name.
    """

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)
        self.counts: dict[str, int] = defaultdict(int)

    @contextmanager
    def section(self, name: str) -> Iterator[None]:
        """Time the enclosed block under `name`.

        Args:
            name: accumulator name.

        Yields:
            Nothing.
        """
        start = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[name] += time.perf_counter() - start
            self.counts[name] += 1

    def reset(self) -> None:
        """Zero every accumulator."""
        self.seconds.clear()
        self.counts.clear()

    def snapshot(self) -> dict[str, float]:
        """Copy of the accumulated seconds.

        Returns:
            Mapping name -> seconds.
        """
        return dict(self.seconds)
