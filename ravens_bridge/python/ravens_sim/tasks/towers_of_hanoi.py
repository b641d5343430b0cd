"""towers-of-hanoi (docs/benchmark.md §8.3): move a three-disk tower from rod 0 to rod 2 in 7 moves.

Assets (docs/benchmark.md §9.2) are generated here:

* `hanoi_stand`: three 0.12 x 0.12 x 0.01 plates on three links (brown root
  with the three rods, light brown at y = -0.12, dark brown at y = +0.12),
  friction 0.5 on every link.
* `hanoi_disk`: an annulus (inner radius 0.015, thickness 0.01, centred),
  collision made of `DISK_SECTORS` (8) convex sector prisms, all in one OBJ with
  one group per sector, so PyBullet builds one convex hull per sector and the
  disk is a concave compound whose hole slides over a rod (docs/benchmark.md §9.1). The
  visual is the same prisms in a single group.

Each of the 7 moves is its own pose stage (1/7 each, s = 0, 1 cm); the
inherited oracle executes the next move.
"""

from __future__ import annotations

import numpy as np

from .. import assets
from ..constants import COLORS
from ..geometry import IDENTITY_QUAT, compose
from .base import Task

STAND_SIZE = (0.12, 0.36, 0.01)
PLATE = (0.12, 0.12, 0.01)
ROD_RADIUS, ROD_LENGTH = 0.005, 0.05
#: Rod positions in the stand frame (rod 0, 1, 2).
RODS = ((0.0, -0.12, 0.03), (0.0, 0.0, 0.03), (0.0, 0.12, 0.03))
BROWN = (*COLORS["brown"], 1.0)
LIGHT_BROWN = (0.918, 0.688, 0.559, 1.0)
DARK_BROWN = (0.306, 0.229, 0.186, 1.0)

DISK_INNER, DISK_THICKNESS = 0.015, 0.010
#: (outer radius, rgba, start offset above rod 0) of disks 0-2 (docs/benchmark.md §8.3).
DISKS = ((0.030, (*COLORS["red"], 1.0), 0.015),
         (0.035, (*COLORS["yellow"], 1.0), 0.0),
         (0.040, (*COLORS["green"], 1.0), -0.015))
#: Convex collision pieces per disk: 8 x 45 degrees, as in the original (docs/benchmark.md §9.2). With
#: 16 the extra internal radial faces produced sideways contact normals when a disk
#: was pressed onto the one below (descent overshoot, docs/benchmark.md §17.2), tilting both.
DISK_SECTORS = 8
#: Outer-arc vertices per sector (the inner side of a sector is its chord).
ARC_POINTS = 3


def hanoi_moves(n: int, src: int = 0, aux: int = 1, dst: int = 2) -> list[tuple[int, int, int]]:
    """Optimal Towers-of-Hanoi solution by the usual recursion.

    Args:
        n: number of disks (disk 0 is the smallest).
        src: source rod.
        aux: auxiliary rod.
        dst: destination rod.

    Returns:
        (disk, from rod, to rod) per move, 2^n - 1 moves.
    """
    if n == 0:
        return []
    return (hanoi_moves(n - 1, src, dst, aux) + [(n - 1, src, dst)]
            + hanoi_moves(n - 1, aux, src, dst))


def convex_prism(polygon: np.ndarray, z0: float, z1: float) -> tuple[np.ndarray, np.ndarray]:
    """Closed prism over a convex counter-clockwise polygon, outward-facing triangles.

    Args:
        polygon: (n, 2) vertices, counter-clockwise seen from +z.
        z0: bottom height.
        z1: top height.

    Returns:
        (vertices (2n, 3), faces (4n - 4, 3)).
    """
    poly = np.asarray(polygon, np.float64)
    n = len(poly)
    verts = np.concatenate([np.column_stack([poly, np.full(n, z0)]),
                            np.column_stack([poly, np.full(n, z1)])])
    faces = []
    for i in range(1, n - 1):
        faces.append((n, n + i, n + i + 1))     # top, normal +z
        faces.append((0, i + 1, i))             # bottom, normal -z
    for i in range(n):
        j = (i + 1) % n
        faces += [(i, j, n + j), (i, n + j, n + i)]
    return verts, np.asarray(faces, np.int64)


def multi_group_obj(parts: list[tuple[np.ndarray, np.ndarray]], prefix: str) -> bytes:
    """OBJ text with one `o` group per part (PyBullet: one convex hull per group).

    Args:
        parts: (vertices, faces) per group, faces 0-based into that part's vertices.
        prefix: group name prefix.

    Returns:
        The OBJ file content.
    """
    lines, offset, normal_index = [], 0, 0
    for k, (verts, faces) in enumerate(parts):
        tri = verts[faces]
        normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
        lines.append(f"o {prefix}{k}")
        lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in verts]
        lines += [f"vn {x:.6f} {y:.6f} {z:.6f}" for x, y, z in normals]
        for m, (a, b, c) in enumerate(faces + offset + 1):
            nk = normal_index + m + 1
            lines.append(f"f {a}//{nk} {b}//{nk} {c}//{nk}")
        offset += len(verts)
        normal_index += len(faces)
    return ("\n".join(lines) + "\n").encode()


def annulus_sectors(inner: float, outer: float, thickness: float, sectors: int = DISK_SECTORS,
                    arc_points: int = ARC_POINTS) -> list[tuple[np.ndarray, np.ndarray]]:
    """Convex sector prisms that together make a centred annulus.

    Args:
        inner: inner radius.
        outer: outer radius.
        thickness: height, centred on z = 0.
        sectors: number of sectors.
        arc_points: outer-arc vertices per sector (>= 2).

    Returns:
        (vertices, faces) per sector.
    """
    parts = []
    for k in range(sectors):
        a0, a1 = 2 * np.pi * k / sectors, 2 * np.pi * (k + 1) / sectors
        arc = np.linspace(a0, a1, arc_points)
        poly = [(outer * np.cos(a), outer * np.sin(a)) for a in arc]
        poly += [(inner * np.cos(a1), inner * np.sin(a1)), (inner * np.cos(a0), inner * np.sin(a0))]
        parts.append(convex_prism(np.array(poly), -thickness / 2, thickness / 2))
    return parts


def hanoi_disk(outer: float, rgba: tuple[float, float, float, float]) -> assets.Asset:
    """One hanoi disk: annulus with a concave compound collision (docs/benchmark.md §8.3, 9.2).

    Args:
        outer: outer radius.
        rgba: colour.

    Returns:
        The asset (mass 0.1, friction 1.0).
    """
    parts = annulus_sectors(DISK_INNER, outer, DISK_THICKNESS)
    collision = assets.Mesh(f"hanoi_disk_collision_{int(round(outer * 1000))}",
                            multi_group_obj(parts, "sector"))
    verts = np.concatenate([v for v, _ in parts])
    offsets = np.cumsum([0] + [len(v) for v, _ in parts[:-1]])
    faces = np.concatenate([f + o for (_, f), o in zip(parts, offsets, strict=True)])
    visual = assets.Mesh(f"hanoi_disk_visual_{int(round(outer * 1000))}",
                         assets.obj_text(verts, faces, group="disk"))
    return assets.single_link_asset("hanoi_disk", [assets.Shape("mesh", mesh=collision)],
                                    [assets.Shape("mesh", mesh=visual, rgba=rgba)],
                                    mass=0.1, friction=1.0)


def hanoi_stand() -> assets.Asset:
    """The three-plate stand with its rods (docs/benchmark.md §8.3); friction 0.5 on all links."""
    rods = [assets.Shape("cylinder", (ROD_RADIUS, ROD_LENGTH), rod, rgba=BROWN) for rod in RODS]
    centre = assets.Shape("box", PLATE, rgba=BROWN)
    near = assets.Shape("box", PLATE, rgba=LIGHT_BROWN)
    far = assets.Shape("box", PLATE, rgba=DARK_BROWN)
    links = [assets.Link("base_link", 0.0, (centre, *rods), (centre, *rods), friction=0.5),
             assets.Link("plate_near", 0.0, (near,), (near,), friction=0.5),
             assets.Link("plate_far", 0.0, (far,), (far,), friction=0.5)]
    joints = [assets.Joint("near_joint", "base_link", "plate_near", xyz=(0.0, -0.12, 0.0)),
              assets.Joint("far_joint", "base_link", "plate_far", xyz=(0.0, 0.12, 0.0))]
    return assets.make_urdf("hanoi_stand", links, joints)


class TowersOfHanoi(Task):
    """Stand, three disks on rod 0, one stage per move of the optimal 7-move solution."""

    name = "towers-of-hanoi"
    max_steps = 14

    def reset(self, env) -> None:
        """Sample the stand, stack the disks on rod 0, declare the 7 move stages.

        Args:
            env: the environment.
        """
        stand_pose = self.random_pose(env, STAND_SIZE)
        env.add_object(hanoi_stand(), stand_pose, category="fixed")
        disks = []
        for outer, rgba, offset in DISKS:
            rod0 = np.array(RODS[0]) + (0.0, 0.0, offset)
            disks.append(env.add_object(hanoi_disk(outer, rgba),
                                        compose(stand_pose, (rod0, IDENTITY_QUAT))))
        self.disks = disks
        self.rod_positions = [compose(stand_pose, (np.array(rod), IDENTITY_QUAT))[0] for rod in RODS]
        moves = hanoi_moves(len(DISKS))
        self.moves = moves
        for disk, _, to in moves:
            target = (self.rod_positions[to].copy(), IDENTITY_QUAT.copy())
            self.add_goal(objects=[(disks[disk], 0.0)], matches=np.ones((1, 1)), targets=[target],
                          replace=False, rotations=True, metric="pose",
                          max_reward=1.0 / len(moves))
