"""Ray/plane intersection (lecture: "Ray / Polygon Intersections", first half: the plane equation).

A plane is ``n . p + d = 0`` (the lecture's ``a x + b y + c z + d = 0`` with
``n = (a, b, c)`` unit).  Substituting the ray gives
``t = -(n . o + d) / (n . dir)``.  When ``n . dir = 0`` the ray is parallel to
the plane: it misses, and so does a ray lying in the plane (the lecture's
"infinite number" of intersections is no useful hit).
"""

from __future__ import annotations

import numpy as np

from whitted.geometry.base import PrimitiveGroup
from whitted.kernels import jitable
from whitted.vector import cross, dot, normalize

# |n . dir| at or below this (the cosine of the ray's angle to the normal)
# counts as parallel: such a ray would hit, if at all, unimaginably far away.
PARALLEL_EPS = 1e-12


@jitable
def hit_distance_plane(
    origins: np.ndarray, directions: np.ndarray, normals: np.ndarray, offsets: np.ndarray, t_min: float = 0.0
) -> np.ndarray:
    """t = -(n . o + d) / (n . dir) for (M, 3) rays, (M, 3) unit normals, (M,) offsets d."""
    # Lecture: a (x0 + i t) + b (y0 + j t) + c (z0 + k t) + d = 0, solved for t.
    denom = dot(normals, directions)  # a i + b j + c k
    # Lecture: a i + b j + c k = 0 means parallel: no (well defined) intersection.
    crosses = np.abs(denom) > PARALLEL_EPS
    t = -(dot(normals, origins) + offsets) / np.where(crosses, denom, 1.0)
    return np.where(crosses & (t > t_min), t, np.inf)


def plane_axes(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit axes (u, v) spanning planes with unit normals (M, 3), with
    (u, v, n) right-handed: u = e x n normalised, where e is the world axis
    along which n is smallest, and v = n x u.  Planar texture coordinates
    are measured along them."""
    helper = np.eye(3)[np.argmin(np.abs(normals), axis=-1)]
    u = normalize(cross(helper, normals))
    return u, cross(normals, u)


class PlaneGroup(PrimitiveGroup):
    """Infinite planes n . p + d = 0: unit normals (P, 3) and offsets d (P,)."""

    kind = "plane"

    def __init__(self, normals, offsets, object_index):
        self.plane_normals = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
        self.offsets = np.asarray(offsets, dtype=np.float64).reshape(-1)
        self.object_index = np.asarray(object_index, dtype=np.int64).reshape(-1)

    @classmethod
    def from_point_normal(cls, points, normals, object_index):
        """Planes through ``points`` (P, 3) with normals (P, 3), normalised here."""
        n = normalize(np.asarray(normals, dtype=np.float64).reshape(-1, 3))
        d = -dot(n, np.asarray(points, dtype=np.float64).reshape(-1, 3))
        return cls(n, d, object_index)

    def hit_distance(self, origins, directions, prims, t_min=0.0):
        # Lecture: the plane equation solved for t.
        return hit_distance_plane(origins, directions, self.plane_normals[prims], self.offsets[prims], t_min)

    def normals(self, points, prims):
        # The plane's normal (a, b, c) as given, the same everywhere.
        n = self.plane_normals[prims]
        return n, n

    def surface_uv(self, points, prims):
        # planar coordinates: along the plane's own axes, from its point nearest the origin
        n = self.plane_normals[prims]
        u, v = plane_axes(n)
        w = points + self.offsets[prims][:, None] * n
        return np.stack([dot(w, u), dot(w, v)], axis=1)

    def planar_uv(self, prims):
        return np.ones(len(prims), bool)

    def bounds(self):
        # An infinite plane is unbounded.
        shape = self.plane_normals.shape
        return np.full(shape, -np.inf), np.full(shape, np.inf)
