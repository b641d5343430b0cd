"""A minimal PNG encoder in pure NumPy + zlib (no imaging dependency).

Used for the CLI's image dumps and for the ground plane's checker texture.
"""

from __future__ import annotations

import os
import struct
import zlib

import numpy as np

from .provenance import write_atomic


def _chunk(tag: bytes, data: bytes) -> bytes:
    """One PNG chunk: length, tag, data, CRC."""
    return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))


def encode_png(image: np.ndarray) -> bytes:
    """Encode an 8-bit image as PNG bytes.

    Args:
        image: uint8 array of shape (H, W) (grey), (H, W, 3) (RGB) or (H, W, 4) (RGBA).

    Returns:
        The PNG file content.

    Raises:
        ValueError: for a wrong dtype or shape.
    """
    image = np.asarray(image)
    if image.dtype != np.uint8:
        raise ValueError(f"encode_png needs uint8 data, got {image.dtype}")
    if image.ndim == 2:
        image = image[:, :, None]
    if image.ndim != 3 or image.shape[2] not in (1, 3, 4):
        raise ValueError(f"encode_png needs (H, W), (H, W, 3) or (H, W, 4), got {image.shape}")
    height, width, channels = image.shape
    color_type = {1: 0, 3: 2, 4: 6}[channels]
    # Filter type 0 (None) on every scanline.
    raw = np.concatenate([np.zeros((height, 1), np.uint8), image.reshape(height, -1)], axis=1)
    header = struct.pack(">IIBBBBB", width, height, 8, color_type, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", header)
            + _chunk(b"IDAT", zlib.compress(raw.tobytes(), 6)) + _chunk(b"IEND", b""))


def write_png(path: str | os.PathLike, image: np.ndarray) -> None:
    """Write an 8-bit image to a PNG file, atomically (`write_atomic`).

    Args:
        path: destination file; missing parent directories are created.
        image: see `encode_png`.
    """
    write_atomic(path, encode_png(image))


def depth_to_uint8(values: np.ndarray, vmax: float | None = None) -> np.ndarray:
    """Scale a float image (depth or height) to uint8 for viewing.

    Args:
        values: float array.
        vmax: value mapped to 255; defaults to the array maximum.

    Returns:
        uint8 array of the same shape.
    """
    vmax = float(np.max(values)) if vmax is None else vmax
    scaled = np.clip(np.asarray(values, np.float64) / max(vmax, 1e-9), 0.0, 1.0)
    return np.round(scaled * 255.0).astype(np.uint8)
