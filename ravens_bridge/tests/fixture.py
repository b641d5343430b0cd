"""Heightmap-fusion fixture for the Rust tests and benchmark (docs/benchmark.md §4.1, 4.2).

Usage: fixture.py OUT_DIR TASK SEED

Resets the environment on TASK with SEED and writes raw little-endian arrays to OUT_DIR:

* color.u8 (3, 480, 640, 3) and depth.f32 (3, 480, 640): the observation;
* fused_color.u8 (320, 160, 3) and fused_height.f32 (320, 160): numpy `fuse`;
* cam0_color.u8 (320, 160, 3) and cam0_height.f32 (320, 160): numpy `reconstruct` of camera 0;
* numpy_fuse_seconds.txt: median wall time of numpy `fuse` over 5 runs, in seconds.
"""

from __future__ import annotations

import pathlib
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "python"))

import numpy as np  # noqa: E402 - after the sys.path entry, like the imports below

from ravens_sim.constants import AGENT_BOUNDS, AGENT_CAMERAS  # noqa: E402 - needs sys.path
from ravens_sim.env import Environment  # noqa: E402 - needs sys.path
from ravens_sim.heightmap import fuse, reconstruct  # noqa: E402 - needs sys.path
from ravens_sim.provenance import write_atomic  # noqa: E402 - needs sys.path


def _write(path: pathlib.Path, array: np.ndarray, dtype: str) -> None:
    """Write an array's raw little-endian bytes of `dtype`, C order, atomically."""
    write_atomic(path, np.ascontiguousarray(array, dtype=np.dtype(dtype).newbyteorder("<")).tobytes())


def main() -> None:
    """Parse OUT_DIR TASK SEED, render the scene and write the arrays and numpy's timing."""
    if len(sys.argv) != 4:
        sys.exit("usage: fixture.py OUT_DIR TASK SEED")
    out = pathlib.Path(sys.argv[1])
    task, seed = sys.argv[2], int(sys.argv[3])
    out.mkdir(parents=True, exist_ok=True)
    with Environment() as env:
        r = env.reset(task, seed)
    color = np.asarray(r["obs"]["color"], np.uint8)
    depth = np.asarray(r["obs"]["depth"], np.float32)
    assert color.shape == (3, 480, 640, 3), color.shape
    assert depth.shape == (3, 480, 640), depth.shape

    fused_color, fused_height = fuse(color, depth)
    heights, cmaps = reconstruct([color[0]], [depth[0]], AGENT_CAMERAS[:1], AGENT_BOUNDS)

    times = []
    for _ in range(5):
        start = time.perf_counter()
        fuse(color, depth)
        times.append(time.perf_counter() - start)

    _write(out / "color.u8", color, "u1")
    _write(out / "depth.f32", depth, "f4")
    _write(out / "fused_color.u8", fused_color, "u1")
    _write(out / "fused_height.f32", fused_height, "f4")
    _write(out / "cam0_color.u8", cmaps[0], "u1")
    _write(out / "cam0_height.f32", heights[0], "f4")
    # Written last: its presence marks a complete fixture (benches/fusion.rs).
    write_atomic(out / "numpy_fuse_seconds.txt", f"{float(np.median(times)):.9f}\n")


if __name__ == "__main__":
    main()
