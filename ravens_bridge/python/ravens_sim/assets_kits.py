"""Procedural assets of assembling-kits: the kit board and the 20 kit shapes.

See docs/benchmark.md §8.7, 9.2, 9.3.

Every kit shape is described in "units" (about ±10 per side; 1 unit = 0.003 m
in x/y) as a *union of convex polygons*. The polygons are extruded from z = 0
up to 20 units (times 0.001 m for objects = 2 cm, times 0.0001 m for the
silhouettes = 2 mm) and written as **one** OBJ group, so that:

* visually the agent sees the true (possibly concave, holed) outline: the
  overlapping convex prisms render as their union;
* physically PyBullet builds one convex hull for the single group, which is
  exactly the original's effective collision shape (docs/benchmark.md §9.1: kit objects and
  silhouettes collide as the convex hull of their outline).

The letter glyphs (R, A, G, V, E, M) and the heart are our own bold
sans-serif designs fitted to the bounding boxes and stroke widths of docs/benchmark.md §9.3
(the original's CAD glyphs are not determinable, docs/benchmark.md §19); physically only
their hulls matter.

The shape's origin is the unit-box origin, at the bottom face; the same
origin is used by objects and silhouettes, so an object lies exactly in its
silhouette when their poses coincide.
"""

from __future__ import annotations

import numpy as np

from . import assets
from .assets import Asset, Mesh, Shape

#: Footprint scale of objects and silhouettes (m per unit).
XY_SCALE = 0.003
#: Height scale of the movable objects: 20 units -> 2 cm.
OBJECT_Z_SCALE = 0.001
#: Height scale of the silhouettes: 20 units -> 2 mm.
SILHOUETTE_Z_SCALE = 0.0001
#: Extrusion height in units.
HEIGHT_UNITS = 20.0

KIT_SIZE = (0.28, 0.20, 0.005)
KIT_BROWN = (156 / 255, 117 / 255, 95 / 255, 1.0)
SILHOUETTE_GREY = (0.2, 0.2, 0.2, 1.0)

SHAPE_NAMES = ("letter_R", "letter_A", "triangle", "square", "plus", "letter_T", "diamond",
               "pentagon", "rectangle", "flower", "star", "circle", "letter_G", "letter_V",
               "letter_E", "letter_L", "ring", "hexagon", "heart", "letter_M")
TRAIN_SHAPES = tuple(range(14))
TEST_SHAPES = tuple(range(14, 20))

#: Declared rotational symmetry of each shape (docs/benchmark.md §8.7; the triangle's 2π/3 is
#: the original's quirk 17.7: it is isosceles).
SYMMETRY = (2 * np.pi, 2 * np.pi, 2 * np.pi / 3, np.pi / 2, np.pi / 2, 2 * np.pi, np.pi,
            2 * np.pi / 5, np.pi, np.pi / 2, 2 * np.pi / 5, 0.0, 2 * np.pi, 2 * np.pi,
            2 * np.pi, 2 * np.pi, 0.0, 2 * np.pi / 6, 2 * np.pi, 2 * np.pi)


# --- Outline primitives (units) ---------------------------------------------


def _rect(x0: float, x1: float, y0: float, y1: float) -> np.ndarray:
    """Axis-aligned rectangle, counter-clockwise."""
    return np.array([(x0, y0), (x1, y0), (x1, y1), (x0, y1)], np.float64)


def _regular(n: int, radius: float, start_deg: float, centre=(0.0, 0.0)) -> np.ndarray:
    """Regular n-gon, counter-clockwise, first vertex at `start_deg`."""
    a = np.deg2rad(start_deg) + 2 * np.pi * np.arange(n) / n
    return np.stack([centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a)], axis=1)


def _arc_band(outer: tuple[float, float], inner: tuple[float, float], a0_deg: float,
              a1_deg: float, segments: int, centre=(0.0, 0.0)) -> list[np.ndarray]:
    """An (elliptical) annular band between two angles as convex quads.

    Args:
        outer: outer semi-axes (rx, ry).
        inner: inner semi-axes (rx, ry).
        a0_deg: start angle (degrees, counter-clockwise from +x).
        a1_deg: end angle (> a0_deg).
        segments: number of quads.
        centre: band centre.

    Returns:
        Quads, each counter-clockwise.
    """
    angles = np.deg2rad(np.linspace(a0_deg, a1_deg, segments + 1))
    cx, cy = centre
    quads = []
    for t0, t1 in zip(angles[:-1], angles[1:], strict=True):
        quads.append(np.array([
            (cx + inner[0] * np.cos(t0), cy + inner[1] * np.sin(t0)),
            (cx + outer[0] * np.cos(t0), cy + outer[1] * np.sin(t0)),
            (cx + outer[0] * np.cos(t1), cy + outer[1] * np.sin(t1)),
            (cx + inner[0] * np.cos(t1), cy + inner[1] * np.sin(t1))]))
    return quads


def _mirror_x(poly: np.ndarray) -> np.ndarray:
    """Mirror a polygon about the y axis, keeping counter-clockwise order."""
    out = poly.copy()
    out[:, 0] *= -1
    return out[::-1]


def _star(outer: float, inner: float, centre: tuple[float, float]) -> list[np.ndarray]:
    """Five-point star (a point toward +x) as an inner pentagon plus five tip triangles."""
    tips = _regular(5, outer, 0.0, centre)
    valleys = _regular(5, inner, 36.0, centre)
    pieces = [valleys]
    for k in range(5):
        pieces.append(np.array([valleys[k - 1], tips[k], valleys[k]]))
    return pieces


def _letter_r() -> list[np.ndarray]:
    """Bold R: bbox x ±6.75, y ±9.46, stroke 3.7; closed bowl on top, diagonal leg."""
    s, top, bot = 3.7, 9.46, -9.46
    bowl_low = -1.3                      # bottom of the bowl's lower bar
    radius = (top - bowl_low) / 2        # 5.38
    cx, cy = 6.75 - radius, (top + bowl_low) / 2
    pieces = [_rect(-6.75, -6.75 + s, bot, top),              # stem
              _rect(-6.75, cx, top - s, top),                 # upper bar
              _rect(-6.75, cx, bowl_low, bowl_low + s)]       # lower bar of the bowl
    pieces += _arc_band((radius, radius), (radius - s, radius - s), -90.0, 90.0, 12, (cx, cy))
    pieces.append(np.array([(2.9, bot), (6.75, bot), (2.6, bowl_low), (-1.2, bowl_low)]))  # leg
    return pieces


def _letter_a() -> list[np.ndarray]:
    """Bold A: bbox 16.6 x 19.0, apex at +y, triangular counter (apex (0, 3)), crossbar."""
    half_w, top, bot = 8.3, 9.5, -9.5
    slope = (half_w - 2.2) / (top - bot)             # outer edge dx/dy
    inner_bot = -slope * (3.0 - bot)                 # inner edge through (0, 3)
    left = np.array([(-half_w, bot), (inner_bot, bot), (0.0, 3.0), (0.0, top), (-2.2, top)])
    return [left, _mirror_x(left), _rect(-2.5, 2.5, -4.2, -0.66)]


def _letter_g() -> list[np.ndarray]:
    """Bold G: bbox 15.1 x 19.4, stroke 3.5, opening on the right with an inward bar."""
    outer, s = (7.55, 9.7), 3.5
    inner = (outer[0] - s, outer[1] - s)
    pieces = _arc_band(outer, inner, 35.0, 360.0, 28)
    pieces.append(_rect(0.6, 7.55, -1.75, 1.75))          # inward bar
    return pieces


def _letter_v() -> list[np.ndarray]:
    """Bold V: bbox 15.65 x 18.9, arms 3.9 wide on top, 3.45 flat bottom, notch apex (0, -2.75)."""
    hw, top, bot = 7.825, 9.45, -9.45
    left = np.array([(-1.725, bot), (0.0, bot), (0.0, -2.75), (-hw + 3.9, top), (-hw, top)])
    return [left, _mirror_x(left)]


def _letter_m() -> list[np.ndarray]:
    """Bold M: bbox 18.0 x 18.9, vertical legs 3.9 wide, middle V reaching the baseline."""
    hw, top, bot, leg = 9.0, 9.45, -9.45, 3.9
    diag = np.array([(-1.95, bot), (1.95, bot), (-hw + leg + 0.3, top), (-hw, top)])
    return [_rect(-hw, -hw + leg, bot, top), _rect(hw - leg, hw, bot, top), diag, _mirror_x(diag)]


def _heart() -> list[np.ndarray]:
    """Heart: two lobes toward +y, point toward -y, bbox 19.2 x 17.6."""
    r, cx, cy = 5.0, 4.6, 3.8
    body = np.array([(0.0, -8.8), (9.0, 1.8), (cx, cy), (-cx, cy), (-9.0, 1.8)])
    return [_regular(40, r, 0.0, (-cx, cy)), _regular(40, r, 0.0, (cx, cy)), body]


def shape_outline(index: int) -> list[np.ndarray]:
    """The outline of kit shape `index` (docs/benchmark.md §9.3) as a union of convex polygons in units.

    Args:
        index: shape index 0-19.

    Returns:
        Counter-clockwise convex polygons, each (N, 2).

    Raises:
        ValueError: for an index outside 0-19.
    """
    if not 0 <= index < 20:
        raise ValueError(f"kit shape index {index} out of range 0-19")
    if index == 0:
        return _letter_r()
    if index == 1:
        return _letter_a()
    if index == 2:
        return [np.array([(0.0, -10.0), (10.0, 10.0), (-10.0, 10.0)])]
    if index == 3:
        return [_rect(-10, 10, -10, 10)]
    if index == 4:
        return [_rect(-10, 10, -5, 5), _rect(-5, 5, -10, 10)]
    if index == 5:
        return [_rect(4, 10, -10, 10), _rect(-10, 4, -3, 3)]
    if index == 6:
        return [np.array([(12.5, 0.0), (0.0, 10.0), (-12.5, 0.0), (0.0, -10.0)])]
    if index == 7:
        return [_regular(5, 10.02, -90.0, (0.0, 0.956))]
    if index == 8:
        return [_rect(-12.5, 12.5, -7.5, 7.5)]
    if index == 9:
        discs = [_regular(32, 5.0, 0.0, c) for c in ((5, 0), (-5, 0), (0, 5), (0, -5))]
        return discs + [_rect(-3, 3, -3, 3)]
    if index == 10:
        return _star(10.60, 5.30, (-1.01, 0.0))
    if index == 11:
        return [_regular(64, 10.0, 0.0)]
    if index == 12:
        return _letter_g()
    if index == 13:
        return _letter_v()
    if index == 14:
        return [_rect(-5.33, -1.41, -9.46, 9.46), _rect(-5.33, 5.33, 5.79, 9.46),
                _rect(-5.33, 5.33, -9.46, -5.80), _rect(-5.33, 4.88, -1.46, 2.22)]
    if index == 15:
        return [_rect(-10, -4, -10, 10), _rect(-10, 10, -10, -4)]
    if index == 16:
        return _arc_band((10.0, 10.0), (4.23, 4.23), 0.0, 360.0, 64)
    if index == 17:
        return [_regular(6, 10.0, 90.0)]
    if index == 18:
        return _heart()
    return _letter_m()


# --- Meshes and assets ---------------------------------------------------------


def extrude(polygons: list[np.ndarray], xy_scale: float, height: float,
            ) -> tuple[np.ndarray, np.ndarray]:
    """Extrude convex polygons into prisms from z = 0 to `height` (one triangle soup).

    Args:
        polygons: counter-clockwise convex polygons in units.
        xy_scale: metres per unit.
        height: prism height in metres.

    Returns:
        (vertices (N, 3), faces (M, 3)), outward-facing (counter-clockwise
        seen from outside).
    """
    verts, faces = [], []
    for poly in polygons:
        n, base = len(poly), len(verts)
        xy = np.asarray(poly, np.float64) * xy_scale
        verts += [(x, y, 0.0) for x, y in xy] + [(x, y, height) for x, y in xy]
        for k in range(1, n - 1):
            faces.append((base, base + k + 1, base + k))              # bottom, facing -z
            faces.append((base + n, base + n + k, base + n + k + 1))  # top, facing +z
        for k in range(n):
            a, b = base + k, base + (k + 1) % n
            faces.append((a, b, b + n))
            faces.append((a, b + n, a + n))
    return np.asarray(verts, np.float64), np.asarray(faces, np.int64)


def shape_mesh(index: int, z_scale: float) -> Mesh:
    """OBJ mesh of kit shape `index`, scale baked in, a single group (one collision hull).

    Args:
        index: shape index 0-19.
        z_scale: metres per height unit (objects 0.001, silhouettes 0.0001).

    Returns:
        The mesh.
    """
    verts, faces = extrude(shape_outline(index), XY_SCALE, HEIGHT_UNITS * z_scale)
    name = f"kit_{index:02d}_{SHAPE_NAMES[index]}"
    return Mesh(name, assets.obj_text(verts, faces, group=name))


def kit_object(index: int, rgba: tuple[float, float, float, float]) -> Asset:
    """Movable kit object: 2 cm tall extrusion, origin at its bottom face (mass 0.1, friction 1.0).

    Args:
        index: shape index 0-19.
        rgba: colour.

    Returns:
        The asset.
    """
    mesh = Shape("mesh", mesh=shape_mesh(index, OBJECT_Z_SCALE), rgba=rgba)
    return assets.single_link_asset(f"kit_object_{index:02d}", [mesh], mass=0.1, friction=1.0)


def kit_silhouette(index: int) -> Asset:
    """Fixed dark-grey silhouette: a 2 mm tall extrusion of the shape (friction 1.0).

    Args:
        index: shape index 0-19.

    Returns:
        The asset.
    """
    mesh = Shape("mesh", mesh=shape_mesh(index, SILHOUETTE_Z_SCALE), rgba=SILHOUETTE_GREY)
    return assets.single_link_asset(f"kit_silhouette_{index:02d}", [mesh], mass=0.0, friction=1.0)


def kit_board() -> Asset:
    """The brown 0.28 x 0.20 x 0.005 kit board, centred on its origin (friction 1.0)."""
    return assets.box(KIT_SIZE, mass=0.0, friction=1.0, rgba=KIT_BROWN)
