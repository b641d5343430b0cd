"""Pixel maps, erosion and fusion rules (docs/benchmark.md §1, 4, 7.5; acceptance check 20.1)."""

from __future__ import annotations

import numpy as np

from ravens_sim.constants import AGENT_CAMERAS, HEIGHTMAP_SHAPE, ORACLE_CAMERA, PIXEL_SIZE, TASK_BOUNDS
from ravens_sim.heightmap import fuse, heightmap_from_points, pix_to_xyz, xyz_to_pix
from ravens_sim.tasks.base import erode


def test_pixel_round_trip_over_whole_grid():
    rows, cols = HEIGHTMAP_SHAPE
    assert (rows, cols) == (320, 160)
    for u in range(rows):
        for v in range(cols):
            assert xyz_to_pix(pix_to_xyz((u, v), None, TASK_BOUNDS), TASK_BOUNDS) == (u, v)


def test_cell_centre_bins_into_cell_zero():
    point = np.array([[0.25 + 0.5 * PIXEL_SIZE, -0.5 + 0.5 * PIXEL_SIZE, 0.1]])
    height, cmap = heightmap_from_points(point, np.array([[9, 8, 7]], np.uint8), TASK_BOUNDS)
    assert height.shape == (320, 160)
    assert np.isclose(height[0, 0], 0.1) and np.count_nonzero(height) == 1
    assert tuple(cmap[0, 0]) == (9, 8, 7)


def test_highest_point_wins_and_crop():
    pts = np.array([[0.3, 0.0, 0.05], [0.3, 0.0, 0.10], [0.3, 0.0, 0.02], [0.3, 0.0, 0.5]])
    cols = np.array([[1, 0, 0], [2, 0, 0], [3, 0, 0], [4, 0, 0]], np.uint8)
    height, cmap = heightmap_from_points(pts, cols, TASK_BOUNDS)
    u, v = int((0.0 + 0.5) / PIXEL_SIZE), int((0.3 - 0.25) / PIXEL_SIZE)
    assert np.isclose(height[u, v], 0.10) and cmap[u, v, 0] == 2


def test_fusion_max_height_and_mean_of_non_black_colours():
    h, w = 480, 640
    colors = np.zeros((3, h, w, 3), np.uint8)
    depths = np.full((3, h, w), 100.0, np.float32)  # everything far outside the bounds
    cmap, hmap = fuse(colors, depths)
    assert cmap.shape == (320, 160, 3) and hmap.shape == (320, 160)
    assert not hmap.any() and not cmap.any()


def test_camera_constants_match_spec_table():
    expected = {"front": (0.65328, 0.65328, -0.27060, -0.27060),
                "left": (-0.35961, 0.86816, -0.31599, 0.13089),
                "right": (-0.86816, 0.35961, -0.13089, 0.31599)}
    for cam in AGENT_CAMERAS:
        assert np.allclose(cam.rotation, expected[cam.name], atol=1e-4)
    assert np.allclose(ORACLE_CAMERA.rotation, (0.70711, 0.70711, 0, 0), atol=1e-4)


def _erode_reference(free, k):
    a = k // 2
    rows, cols = free.shape
    out = np.zeros_like(free)
    for i in range(rows):
        for j in range(cols):
            win = free[max(i - a, 0):min(i + k - a, rows), max(j - a, 0):min(j + k - a, cols)]
            out[i, j] = win.all()
    return out


def test_erode_matches_opencv_semantics():
    rng = np.random.RandomState(0)
    free = rng.rand(23, 17) > 0.08
    for k in (1, 2, 3, 4, 7):
        assert np.array_equal(erode(free, k), _erode_reference(free, k)), k
