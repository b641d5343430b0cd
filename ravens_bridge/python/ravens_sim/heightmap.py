"""Orthographic heightmaps from perspective depth images (docs/benchmark.md sections 1, 3.2, 4).

NumPy reference implementation of:

* depth linearisation of the renderer's z-buffer (3.2);
* per-camera back-projection, crop, floor-binning and highest-point-wins
  reconstruction (4.1);
* fusion of the three agent cameras: height = max, colour = mean over
  non-black cameras (4.2);
* pixel <-> world maps with their deliberate asymmetry: binning uses floor,
  xyz->pix uses round, pix->xyz returns the cell corner (4.3, 17.13).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from .constants import AGENT_BOUNDS, AGENT_CAMERAS, PIXEL_SIZE, CameraConfig
from .geometry import quat_to_matrix


def linearize_depth(zbuffer: np.ndarray, zrange: tuple[float, float]) -> np.ndarray:
    """Metric depth along the optical axis from the nonlinear z-buffer (docs/benchmark.md §3.2).

    Computed in float32, as PyBullet hands out a float32 buffer.

    Args:
        zbuffer: z-buffer values in [0, 1], float32.
        zrange: (near, far) clip distances.

    Returns:
        float32 depth in metres, same shape.
    """
    near, far = np.float32(zrange[0]), np.float32(zrange[1])
    zbuffer = np.asarray(zbuffer, np.float32)
    return (np.float32(2.0) * near * far) / (far + near - (np.float32(2.0) * zbuffer - 1) * (far - near))


@lru_cache(maxsize=16)
def _camera_rays(config: CameraConfig) -> tuple[np.ndarray, np.ndarray]:
    """World-frame ray directions per pixel (scaled so that depth multiplies them), cached."""
    height, width = config.image_size
    fx, fy, cx, cy = config.intrinsics
    cols, rows = np.meshgrid(np.arange(width, dtype=np.float64), np.arange(height, dtype=np.float64))
    cam = np.stack([(cols - cx) / fx, (rows - cy) / fy, np.ones_like(cols)], axis=-1)
    rays = cam @ quat_to_matrix(config.rotation).T
    return rays, np.asarray(config.position, np.float64)


def camera_points(depth: np.ndarray, config: CameraConfig) -> np.ndarray:
    """Back-project a depth image to world points (docs/benchmark.md §4.1 steps 1-2).

    Args:
        depth: (H, W) metric depth.
        config: the camera that took it.

    Returns:
        (H, W, 3) float64 world coordinates.
    """
    rays, origin = _camera_rays(config)
    return rays * np.asarray(depth, np.float64)[..., None] + origin


def heightmap_from_points(points: np.ndarray, colors: np.ndarray, bounds: np.ndarray = AGENT_BOUNDS,
                          pixel_size: float = PIXEL_SIZE) -> tuple[np.ndarray, np.ndarray]:
    """Top-down heightmap and colour map of a point cloud (docs/benchmark.md §4.1 steps 3-6).

    Args:
        points: (..., 3) world points.
        colors: (..., C) per-point channels (RGB, or RGB + mask), uint8.
        bounds: [[x0, x1], [y0, y1], [z0, z1]].
        pixel_size: cell size in metres.

    Returns:
        (height float32 (rows, cols), colormap uint8 (rows, cols, C)); the
        highest point of each cell sets both, empty cells are 0.
    """
    rows = int(np.round((bounds[1, 1] - bounds[1, 0]) / pixel_size))
    cols = int(np.round((bounds[0, 1] - bounds[0, 0]) / pixel_size))
    pts = points.reshape(-1, 3)
    chans = colors.reshape(pts.shape[0], -1)
    x, y, z = pts[:, 0], pts[:, 1], pts[:, 2]
    keep = ((x >= bounds[0, 0]) & (x < bounds[0, 1]) & (y >= bounds[1, 0]) & (y < bounds[1, 1])
            & (z >= bounds[2, 0]) & (z < bounds[2, 1]))
    x, y, z, chans = x[keep], y[keep], z[keep], chans[keep]
    v = np.clip(np.floor((x - bounds[0, 0]) / pixel_size).astype(np.int64), 0, cols - 1)
    u = np.clip(np.floor((y - bounds[1, 0]) / pixel_size).astype(np.int64), 0, rows - 1)
    cell = u * cols + v
    # Sort by cell, then by z: the last entry of each cell is its highest point.
    order = np.lexsort((z, cell))
    cell_sorted = cell[order]
    last = order[np.r_[cell_sorted[1:] != cell_sorted[:-1], True]] if order.size else order
    height = np.zeros(rows * cols, np.float32)
    colormap = np.zeros((rows * cols, chans.shape[1]), np.uint8)
    height[cell[last]] = z[last] - bounds[2, 0]
    colormap[cell[last]] = chans[last]
    return height.reshape(rows, cols), colormap.reshape(rows, cols, -1)


def reconstruct(colors: list[np.ndarray], depths: list[np.ndarray], configs: tuple[CameraConfig, ...],
                bounds: np.ndarray, pixel_size: float = PIXEL_SIZE,
                ) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Per-camera heightmaps and colour maps (docs/benchmark.md §4.1).

    Args:
        colors: per-camera (H, W, C) uint8 images.
        depths: per-camera (H, W) metric depth.
        configs: the cameras.
        bounds: crop bounds.
        pixel_size: cell size.

    Returns:
        (heightmaps, colormaps), one entry per camera.
    """
    heights, cmaps = [], []
    for color, depth, config in zip(colors, depths, configs, strict=True):
        height, cmap = heightmap_from_points(camera_points(depth, config), color, bounds, pixel_size)
        heights.append(height)
        cmaps.append(cmap)
    return heights, cmaps


def fuse(colors: list[np.ndarray] | np.ndarray, depths: list[np.ndarray] | np.ndarray,
         configs: tuple[CameraConfig, ...] = AGENT_CAMERAS, bounds: np.ndarray = AGENT_BOUNDS,
         pixel_size: float = PIXEL_SIZE) -> tuple[np.ndarray, np.ndarray]:
    """Fused agent input from the three cameras (docs/benchmark.md §4.2).

    Args:
        colors: (3, H, W, 3) uint8 images in camera order (front, left, right).
        depths: (3, H, W) metric depth.
        configs: the cameras.
        bounds: crop bounds (agent side by default, z-max 0.28).
        pixel_size: cell size.

    Returns:
        (colormap uint8 (320, 160, 3), heightmap float32 (320, 160)).
    """
    heights, cmaps = reconstruct(list(colors), list(depths), configs, bounds, pixel_size)
    height = np.max(np.stack(heights), axis=0)
    stack = np.stack(cmaps).astype(np.float64)
    valid = (np.sum(stack, axis=-1, keepdims=True) > 0)
    count = np.sum(valid, axis=0)
    mean = np.sum(stack * valid, axis=0) / np.maximum(count, 1)
    colormap = np.where(count > 0, np.round(mean), 0).astype(np.uint8)
    return colormap, height


def pix_to_xyz(pixel: tuple[int, int], height: np.ndarray | None, bounds: np.ndarray,
               pixel_size: float = PIXEL_SIZE) -> np.ndarray:
    """World position of a heightmap cell's corner (docs/benchmark.md §4.3).

    Args:
        pixel: (row u, column v).
        height: heightmap for the z lookup, or None for z = z0.
        bounds: the heightmap's bounds.
        pixel_size: cell size.

    Returns:
        (x, y, z).
    """
    u, v = pixel
    z = bounds[2, 0] + (0.0 if height is None else float(height[u, v]))
    return np.array([bounds[0, 0] + v * pixel_size, bounds[1, 0] + u * pixel_size, z])


def xyz_to_pix(position: np.ndarray, bounds: np.ndarray, pixel_size: float = PIXEL_SIZE,
               ) -> tuple[int, int]:
    """Heightmap cell (row u, column v) nearest to a world position, by rounding (docs/benchmark.md §4.3).

    Args:
        position: (x, y[, z]).
        bounds: the heightmap's bounds.
        pixel_size: cell size.

    Returns:
        (u, v); not clipped to the grid.
    """
    u = int(np.round((position[1] - bounds[1, 0]) / pixel_size))
    v = int(np.round((position[0] - bounds[0, 0]) / pixel_size))
    return u, v
