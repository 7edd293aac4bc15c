"""Ray/triangle intersection (lecture: "Ray / Polygon Intersections", for triangles: Möller–Trumbore).

A triangle is the commonest polygon, and for it plane hit and inside test fold
into one small linear solve: write the hit point as ``v0 + u e1 + v e2``
(``e1 = v1 - v0``, ``e2 = v2 - v0``) and solve ``o + t dir = v0 + u e1 + v e2``
for (t, u, v) by Cramer's rule (Möller and Trumbore, 1997).  The point is
inside when u >= 0, v >= 0 and u + v <= 1.  No side is culled: triangles are
hit from both sides.

(1 - u - v, u, v) are the barycentric coordinates of the hit point; the
shading normal interpolates per-vertex normals with them (NFF ``pp`` patches,
meshes with normals).
"""

from __future__ import annotations

import numpy as np

from whitted.geometry.base import PrimitiveGroup
from whitted.kernels import jitable
from whitted.geometry.plane import PARALLEL_EPS
from whitted.vector import cross, dot, norm, normalize, point_segment_distance


@jitable
def hit_distance_triangles(
    origins: np.ndarray,
    directions: np.ndarray,
    v0: np.ndarray,
    v1: np.ndarray,
    v2: np.ndarray,
    t_min: float = 0.0,
) -> np.ndarray:
    """Möller–Trumbore on (M, 3) rays and (M, 3) vertices; smallest t > t_min or inf."""
    e1 = v1 - v0
    e2 = v2 - v0
    # Möller–Trumbore: det = e1 . (dir x e2) = -dir . (e1 x e2); 0 means parallel.
    pvec = cross(directions, e2)
    det = dot(e1, pvec)
    crosses = np.abs(det) > PARALLEL_EPS * norm(cross(e1, e2))
    inv_det = 1.0 / np.where(crosses, det, 1.0)
    # Möller–Trumbore: barycentric u, then v, then the distance t, by Cramer's rule.
    tvec = origins - v0
    u = dot(tvec, pvec) * inv_det
    qvec = cross(tvec, e1)
    v = dot(directions, qvec) * inv_det
    t = dot(e2, qvec) * inv_det
    # Inside test: u >= 0, v >= 0, u + v <= 1.
    hit = crosses & (u >= 0.0) & (v >= 0.0) & (u + v <= 1.0) & (t > t_min)
    return np.where(hit, t, np.inf)


def barycentrics(points: np.ndarray, v0: np.ndarray, v1: np.ndarray, v2: np.ndarray) -> np.ndarray:
    """Barycentric coordinates (M, 3) of points (M, 3) in their triangles' planes."""
    # Solve p - v0 = u e1 + v e2 in least squares (exact for points on the triangle).
    e1, e2, w = v1 - v0, v2 - v0, points - v0
    d11, d12, d22 = dot(e1, e1), dot(e1, e2), dot(e2, e2)
    dw1, dw2 = dot(w, e1), dot(w, e2)
    det = d11 * d22 - d12 * d12  # > 0 for a triangle of non-zero area
    u = (d22 * dw1 - d12 * dw2) / det
    v = (d11 * dw2 - d12 * dw1) / det
    return np.stack([1.0 - u - v, u, v], axis=-1)


class TriangleGroup(PrimitiveGroup):
    """Triangles (P, 3) x3 of non-zero area, optionally with per-vertex normals.

    ``vertex_normals`` is (P, 3, 3) (triangle, vertex, xyz), unit; ``smooth``
    (P,) says which triangles interpolate them.  Flat triangles (smooth False)
    store their face normal at all three vertices, and their shading normal is
    the geometric one.
    """

    kind = "triangle"

    def __init__(self, v0, v1, v2, object_index, vertex_normals=None, smooth=None, uvs=None):
        self.v0 = np.asarray(v0, dtype=np.float64).reshape(-1, 3)
        self.v1 = np.asarray(v1, dtype=np.float64).reshape(-1, 3)
        self.v2 = np.asarray(v2, dtype=np.float64).reshape(-1, 3)
        self.object_index = np.asarray(object_index, dtype=np.int64).reshape(-1)
        # Geometric normal from the vertex order, by the right-hand rule.
        self.face_normals = normalize(cross(self.v1 - self.v0, self.v2 - self.v0))
        flat = np.repeat(self.face_normals[:, None, :], 3, axis=1)
        if vertex_normals is None:
            self.vertex_normals = flat
            self.smooth = np.zeros(len(self.v0), dtype=bool)
        else:
            self.vertex_normals = normalize(np.asarray(vertex_normals, dtype=np.float64).reshape(-1, 3, 3))
            self.smooth = np.ones(len(self.v0), dtype=bool) if smooth is None else np.asarray(smooth, dtype=bool)
            self.vertex_normals = np.where(self.smooth[:, None, None], self.vertex_normals, flat)
        # texture coordinates of each corner (OBJ vt), (P, 3, 2); zeros without them
        self.uvs = np.zeros((len(self.v0), 3, 2)) if uvs is None else np.asarray(uvs, dtype=np.float64).reshape(-1, 3, 2)

    def hit_distance(self, origins, directions, prims, t_min=0.0):
        # Möller–Trumbore on the pairs.
        return hit_distance_triangles(origins, directions, self.v0[prims], self.v1[prims], self.v2[prims], t_min)

    def normals(self, points, prims):
        geometric = self.face_normals[prims]
        # Shading normal: the vertex normals weighted by the barycentrics.
        w = barycentrics(points, self.v0[prims], self.v1[prims], self.v2[prims])
        n = self.vertex_normals[prims]
        blended = normalize(w[:, 0, None] * n[:, 0] + w[:, 1, None] * n[:, 1] + w[:, 2, None] * n[:, 2])
        # Flat triangles, and normals that cancel out (opposed vertex normals), keep the face normal.
        usable = self.smooth[prims] & (dot(blended, blended) > 0.0)
        return geometric, np.where(usable[:, None], blended, geometric)

    def surface_uv(self, points, prims):
        # the corners' (u, v) interpolated with the barycentric coordinates, as for normals
        w = barycentrics(points, self.v0[prims], self.v1[prims], self.v2[prims])
        uv = self.uvs[prims]
        return w[:, 0:1] * uv[:, 0] + w[:, 1:2] * uv[:, 1] + w[:, 2:3] * uv[:, 2]

    def edge_distance(self, points, directions, prims):
        # distance in the triangle's plane from the hit point to the nearest edge
        a, b, c = self.v0[prims], self.v1[prims], self.v2[prims]
        return np.minimum(np.minimum(point_segment_distance(points, a, b), point_segment_distance(points, b, c)),
                          point_segment_distance(points, c, a))

    def bounds(self):
        # The box around the three vertices.
        lo = np.minimum(np.minimum(self.v0, self.v1), self.v2)
        hi = np.maximum(np.maximum(self.v0, self.v1), self.v2)
        return lo, hi
