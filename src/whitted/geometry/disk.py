"""Ray/disk and ray/rectangle intersection (lecture: "Ray / Polygon Intersections":
the plane first, then an inside test that is one comparison).

Both shapes are defined once, in their own space, as Mitsuba defines them:
the **unit disk** ``x^2 + y^2 <= 1`` and the **unit rectangle**
``|x| <= 1, |y| <= 1``, both in the plane z = 0 with the normal +z.  Every
disk or rectangle of a scene is one of these placed by its transform
(:mod:`whitted.geometry.transform`): centre, orientation and radius or size
are all in the matrix.  In object space the plane test is just
``t = -o_z / d_z``.

Texture coordinates follow Mitsuba: on the disk ``(r, phi / 2 pi)`` (polar,
phi in [0, 2 pi)), on the rectangle ``((x + 1) / 2, (y + 1) / 2)``.
"""

from __future__ import annotations

import numpy as np

from whitted.geometry.base import PrimitiveGroup
from whitted.geometry.plane import PARALLEL_EPS
from whitted.vector import norm


def hit_distance_unit_plane(origins: np.ndarray, directions: np.ndarray, t_min: float):
    """(t, x, y) where object-space rays meet z = 0 (t = inf when parallel or behind)."""
    dz = directions[:, 2]
    crosses = np.abs(dz) > PARALLEL_EPS * norm(directions)
    t = -origins[:, 2] / np.where(crosses, dz, 1.0)
    t = np.where(crosses & (t > t_min), t, np.inf)
    finite = np.where(np.isfinite(t), t, 0.0)
    x = origins[:, 0] + finite * directions[:, 0]
    y = origins[:, 1] + finite * directions[:, 1]
    return t, x, y


def hit_distance_disk(origins: np.ndarray, directions: np.ndarray, t_min: float = 0.0) -> np.ndarray:
    """Smallest t > t_min on the unit disk (object space), else inf."""
    t, x, y = hit_distance_unit_plane(origins, directions, t_min)
    # inside test: within radius 1 of the centre
    return np.where(x * x + y * y <= 1.0, t, np.inf)


def hit_distance_rectangle(origins: np.ndarray, directions: np.ndarray, t_min: float = 0.0) -> np.ndarray:
    """Smallest t > t_min on the unit rectangle [-1, 1]^2 (object space), else inf."""
    t, x, y = hit_distance_unit_plane(origins, directions, t_min)
    return np.where((np.abs(x) <= 1.0) & (np.abs(y) <= 1.0), t, np.inf)


class _UnitFlatGroup(PrimitiveGroup):
    """Unit disks or rectangles in object space (always inside a TransformedGroup)."""

    def __init__(self, object_index):
        self.object_index = np.asarray(object_index, dtype=np.int64).reshape(-1)

    def normals(self, points, prims):
        n = np.zeros((len(points), 3))
        n[:, 2] = 1.0
        return n, n

    def bounds(self):
        # the square [-1, 1]^2 in the plane z = 0
        return np.tile([-1.0, -1.0, 0.0], (self.count, 1)), np.tile([1.0, 1.0, 0.0], (self.count, 1))


class DiskGroup(_UnitFlatGroup):
    kind = "disk"

    def hit_distance(self, origins, directions, prims, t_min=0.0):
        return hit_distance_disk(origins, directions, t_min)

    def surface_uv(self, points, prims):
        r = np.hypot(points[:, 0], points[:, 1])
        v = np.arctan2(points[:, 1], points[:, 0]) / (2.0 * np.pi)
        return np.stack([r, np.where(v < 0.0, v + 1.0, v)], axis=1)

    def edge_distance(self, points, directions, prims):
        return np.maximum(0.0, 1.0 - np.hypot(points[:, 0], points[:, 1]))


class RectangleGroup(_UnitFlatGroup):
    kind = "rectangle"

    def hit_distance(self, origins, directions, prims, t_min=0.0):
        return hit_distance_rectangle(origins, directions, t_min)

    def surface_uv(self, points, prims):
        return np.stack([0.5 * points[:, 0] + 0.5, 0.5 * points[:, 1] + 0.5], axis=1)

    def edge_distance(self, points, directions, prims):
        return np.maximum(0.0, np.minimum(1.0 - np.abs(points[:, 0]), 1.0 - np.abs(points[:, 1])))
