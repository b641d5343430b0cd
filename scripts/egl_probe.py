#!/usr/bin/env python3
"""Measures how PyBullet's EGL plugin renders the benchmark's cameras differently from
TinyRenderer, and writes results/ravens/renderer/probe/egl.json (provenance included).

The figures behind `constants.EGL_AGENT_NEAR` and the renderer notes of `ravens_sim/env.py`:

* `mat`: on an empty scene (the workspace mat on the ground plane), per agent camera, with
  EGL's near plane at the benchmark's 0.01 m and at `EGL_AGENT_NEAR`: the share of the mat's
  interior where the ground plane (1 mm below the mat's top) wins the depth test, the median
  step between distinct depth values on the mat, the largest depth difference from
  TinyRenderer's, and the mean absolute colour difference from TinyRenderer's. TinyRenderer's
  own colour change between the two near planes is beside them.
* `edges`: the mat mask's centroid shift (rows, columns; pixels) from TinyRenderer to EGL, per
  camera, the oracle camera included (once loaded, the plugin serves it too).
* `closest`: the nearest depth any agent camera sees over the oracle episode of each task's
  first test seed, under TinyRenderer: what a farther near plane must not clip.
* `resets`: per task and seed, how far each rigid body starts under EGL from where it starts
  under TinyRenderer (the oracle view chooses free space at reset).

    python scripts/egl_probe.py [--out results/ravens/renderer/probe/egl.json]

Exits non-zero, writing nothing, where the EGL plugin does not load.
"""

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

from ravens_sim import env as env_module
from ravens_sim.__main__ import run_episode
from ravens_sim.constants import AGENT_CAMERAS, EGL_AGENT_NEAR, ORACLE_CAMERA_RENDERED
from ravens_sim.env import Environment
from ravens_sim.provenance import provenance, write_json_atomic
from ravens_sim.tasks import TASKS, seeds
from ravens_sim.tasks.base import EmptyTask, erode

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "results" / "ravens" / "renderer" / "probe" / "egl.json"
MAT = 1  # body id of the workspace mat (the plane is 0)
BENCHMARK_NEAR = AGENT_CAMERAS[0].zrange[0]  # the agent cameras' near plane (0.01 m)
RESET_SEEDS = (1, 7)  # test seeds whose resets are compared across renderers


def _render_with_near(env: Environment, camera, near: float):
    """Render `camera` under EGL with its near plane at `near`.

    `Environment.render` moves an agent camera's near plane out to the module's
    `EGL_AGENT_NEAR`; setting that threshold to `near` renders at `near` (at the camera's own
    0.01 m for `BENCHMARK_NEAR`, as the environment does for `EGL_AGENT_NEAR`).
    """
    saved = env_module.EGL_AGENT_NEAR
    env_module.EGL_AGENT_NEAR = near
    try:
        return env.render(camera, segmentation=True)
    finally:
        env_module.EGL_AGENT_NEAR = saved


def _tiny_with_near(env: Environment, camera, near: float):
    """Render `camera` under TinyRenderer with its near clip distance set to `near`."""
    return env.render(dataclasses.replace(camera, zrange=(near, camera.zrange[1])))


def _centroid(mask: np.ndarray) -> np.ndarray:
    """The (row, column) centroid of a mask's pixels."""
    rows, cols = np.nonzero(mask)
    return np.array([rows.mean(), cols.mean()])


def mat_figures(tiny: Environment, egl: Environment) -> tuple[list[dict], list[dict]]:
    """The `mat` and `edges` sections (see the module doc)."""
    tiny.reset(EmptyTask(0), None)
    egl.reset(EmptyTask(0), None)
    mat_rows, edge_rows = [], []
    for camera in AGENT_CAMERAS:
        tiny_color, tiny_depth, tiny_mask = tiny.render(camera, segmentation=True)
        tiny_far_color, _, _ = _tiny_with_near(tiny, camera, EGL_AGENT_NEAR)
        interior = erode(tiny_mask == MAT, 5)  # 2 pixels in from the mat's edges
        by_near = []
        for near in (BENCHMARK_NEAR, EGL_AGENT_NEAR):
            color, depth, mask = _render_with_near(egl, camera, near)
            egl_mask = mask  # the last, at EGL_AGENT_NEAR: what the environment renders
            by_near.append({
                "egl_near_m": near,
                "plane_through_fraction": float(np.mean(mask[interior] != MAT)),
                "median_depth_step_m": float(np.median(np.diff(np.unique(depth[interior])))),
                "max_depth_difference_from_tiny_m": float(
                    np.abs(depth - tiny_depth)[interior].max()),
                "mean_abs_colour_difference_from_tiny": float(
                    np.abs(color.astype(np.int16) - tiny_color).mean()),
            })
        mat_rows.append({
            "camera": camera.name,
            "mat_pixels": int(interior.sum()),
            "median_mat_depth_m": float(np.median(tiny_depth[interior])),
            "egl": by_near,
            "tiny_mean_abs_colour_change_at_egl_near": float(
                np.abs(tiny_far_color.astype(np.int16) - tiny_color).mean()),
        })
        shift = _centroid(egl_mask == MAT) - _centroid(tiny_mask == MAT)
        edge_rows.append({"camera": camera.name, "centroid_shift_px": shift.tolist()})
    _, _, tiny_oracle = tiny.render(ORACLE_CAMERA_RENDERED, segmentation=True)
    _, _, egl_oracle = egl.render(ORACLE_CAMERA_RENDERED, segmentation=True)
    shift = _centroid(egl_oracle == MAT) - _centroid(tiny_oracle == MAT)
    edge_rows.append({"camera": ORACLE_CAMERA_RENDERED.name, "centroid_shift_px": shift.tolist()})
    return mat_rows, edge_rows


def closest_figures(tiny: Environment) -> list[dict]:
    """The `closest` section: per task, the nearest agent-camera depth over an oracle episode."""
    rows, seed = [], seeds("test", 1)[0]
    for task in TASKS:
        nearest = {camera.name: np.inf for camera in AGENT_CAMERAS}

        def on_step(_index, result, _action, nearest=nearest):
            for camera, depth in zip(AGENT_CAMERAS, result["obs"]["depth"], strict=True):
                nearest[camera.name] = min(nearest[camera.name], float(depth.min()))

        episode = run_episode(tiny, task, seed, on_step)
        rows.append({"task": task, "seed": seed, "steps": episode["steps"],
                     "nearest_depth_m": nearest})
        print(f"closest: {task} seed {seed}: {min(nearest.values()):.3f} m", file=sys.stderr)
    return rows


def reset_figures(tiny: Environment, egl: Environment) -> list[dict]:
    """The `resets` section: each body's start distance across renderers, per task and seed."""
    rows = []
    for task in TASKS:
        for seed in RESET_SEEDS:
            tiny.reset(task, seed)
            egl.reset(task, seed)
            a, b = tiny.objects["rigid"], egl.objects["rigid"]
            gaps = [float(np.linalg.norm(tiny.pose(x)[0] - egl.pose(y)[0]))
                    for x, y in zip(a, b, strict=False)]
            rows.append({"task": task, "seed": seed, "rigid_bodies": [len(a), len(b)],
                         "start_distances_m": gaps})
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUT)
    parser.add_argument("--assets", default=None, help="asset cache directory")
    args = parser.parse_args()
    origin = provenance()
    try:
        egl = Environment(assets_root=args.assets, renderer="egl")
    except RuntimeError as err:
        print(f"egl_probe: {err}", file=sys.stderr)
        return 1
    with egl, Environment(assets_root=args.assets) as tiny:
        mat, edges = mat_figures(tiny, egl)
        resets = reset_figures(tiny, egl)
        closest = closest_figures(tiny)
    nearest = min(min(r["nearest_depth_m"].values()) for r in closest)
    report = {
        "provenance": origin,
        "scale": {"benchmark_near_m": BENCHMARK_NEAR, "egl_agent_near_m": EGL_AGENT_NEAR,
                  "closest_seed_split": "test", "reset_seeds": list(RESET_SEEDS)},
        "mat": mat,
        "edges": edges,
        "closest": closest,
        "nearest_agent_depth_m": nearest,
        "resets": resets,
    }
    write_json_atomic(args.out, report)
    print(f"egl_probe: wrote {args.out} (nearest agent-camera depth {nearest:.3f} m)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
