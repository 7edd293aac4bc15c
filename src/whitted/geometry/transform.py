"""Transformed primitives (lecture: the modelview transformation, used for intersections).

An object placed with a 4x4 matrix ``M`` (object space to world space) is
intersected in its *own* space, with the routine of its kind unchanged:

1. **the ray goes to object space by the inverse**: ``o' = M^-1 o`` (a point:
   the translation applies) and ``d' = M^-1 d`` (a vector: it does not);
   ``d'`` is *not* renormalised;
2. **t is the world t**: the map is affine, so ``M^-1 (o + t d) = o' + t d'``
   for every t; the object-space routine finds the t where ``o' + t d'``
   meets the shape, and ``o + t d`` is the same point in the world.  (Had d'
   been normalised, t would be measured in object-space units and would
   have to be converted back; it stays comparable with every other
   primitive's t only this way.)
3. **normals by the inverse transpose**: a tangent vector v at the hit maps
   to ``M v``; the world normal must stay perpendicular to every such
   vector, ``n_w . (M v) = 0`` whenever ``n . v = 0``, which holds for
   ``n_w = M^-T n`` (``(M^-T n) . (M v) = n . (M^-1 M v) = n . v``).  ``M n``
   itself is wrong as soon as M scales unevenly or shears.  It is the
   gradient of the object's implicit function ``f(M^-1 x)``, so "outward"
   stays outward even when M mirrors.

:class:`TransformedGroup` wraps any :class:`~whitted.geometry.base.PrimitiveGroup`
(whose primitives are given in object space) with one matrix per primitive;
step 1 is :func:`ray_to_object_space`, step 3 :func:`normal_to_world`.  The
matrices themselves are built by :mod:`whitted.scene.matrices`.
"""

from __future__ import annotations

import numpy as np

from whitted.geometry.base import PrimitiveGroup
from whitted.kernels import jitable
from whitted.vector import dot, normalize

# --------------------------------------------------------------------------
# The intersection step
# --------------------------------------------------------------------------


def times(lin: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Row-wise matrix times vector, lin (M, 3, 3) and v (M, 3), written out
    term by term (as vector.dot) so that a ray gets the same bits alone or in
    a bundle."""
    return lin[:, :, 0] * v[:, 0:1] + lin[:, :, 1] * v[:, 1:2] + lin[:, :, 2] * v[:, 2:3]


@jitable
def transform_ray(r0, r1, r2, s0, s1, s2, origins, directions):
    """Step 1 for rays given by their components: r0, r1, r2 are the rows of
    the inverse's linear part (3-vectors: (M, 3) arrays, or one 3-tuple each
    in a compiled kernel) and (s0, s1, s2) its translation.  Returns the
    object-space origin (``M^-1 o``, a point) and direction (``M^-1 d``, a
    vector, not renormalised) as three components each.  The one source of
    the step: the numpy path (:func:`ray_to_object_space`) and the compiled
    two-level walk (:mod:`whitted.accel.engine.two_level`) both call it, and
    each component is summed term by term in the same order (the same bits)."""
    o = (dot(r0, origins) + s0, dot(r1, origins) + s1, dot(r2, origins) + s2)
    d = (dot(r0, directions), dot(r1, directions), dot(r2, directions))
    return o, d


def ray_to_object_space(inverse: np.ndarray, origins: np.ndarray, directions: np.ndarray):
    """Rays (M, 3) into object space by per-ray inverse matrices (M, 4, 4):
    origins as points, directions as vectors, *not* renormalised, so the
    object-space t of a point is its world t."""
    rows, shift = inverse[:, :3, :3], inverse[:, :3, 3]
    o, d = transform_ray(rows[:, 0], rows[:, 1], rows[:, 2], shift[:, 0], shift[:, 1], shift[:, 2], origins,
                         directions)
    return np.stack(o, axis=1), np.stack(d, axis=1)


def point_to_object_space(inverse: np.ndarray, points: np.ndarray) -> np.ndarray:
    return times(inverse[:, :3, :3], points) + inverse[:, :3, 3]


def normal_to_world(inverse: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Object-space normals (M, 3) to world space by the inverse transpose
    ``(M^-1)^T n``, renormalised."""
    return normalize(times(inverse[:, :3, :3].transpose(0, 2, 1), normals))


def box_to_world(matrix: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World box (lo, hi) around object boxes (P, 3) under matrices (P, 4, 4):
    the box of the eight transformed corners (a box containing the object).
    Unbounded boxes stay unbounded."""
    finite = np.all(np.isfinite(lo) & np.isfinite(hi), axis=1)
    out_lo = np.full(lo.shape, -np.inf)
    out_hi = np.full(hi.shape, np.inf)
    if np.any(finite):
        f = np.flatnonzero(finite)
        # centre and half extent: |M| applied to the half extent bounds every corner
        centre = 0.5 * (lo[f] + hi[f])
        half = 0.5 * (hi[f] - lo[f])
        c = np.einsum("mij,mj->mi", matrix[f, :3, :3], centre) + matrix[f, :3, 3]
        h = np.einsum("mij,mj->mi", np.abs(matrix[f, :3, :3]), half)
        out_lo[f], out_hi[f] = c - h, c + h
    return out_lo, out_hi


class TransformedGroup(PrimitiveGroup):
    """Primitives of ``inner`` (given in object space), each placed in the world
    by one of ``matrices`` (K, 4, 4): primitive p by ``matrices[which[p]]``.

    Every query goes through the transform step: rays to object space
    (:func:`ray_to_object_space`), the inner group's own routine, normals
    back by the inverse transpose (:func:`normal_to_world`)."""

    def __init__(self, inner: PrimitiveGroup, matrices: np.ndarray, which: np.ndarray, object_index: np.ndarray):
        self.inner = inner
        self.kind = f"transformed {inner.kind}"  # its own kind: the inner arrays are in object space
        self.matrices = np.asarray(matrices, dtype=np.float64).reshape(-1, 4, 4)
        self.inverses = np.linalg.inv(self.matrices)
        self.which = np.asarray(which, dtype=np.int64).reshape(-1)
        self.object_index = np.asarray(object_index, dtype=np.int64).reshape(-1)

    def hit_distance(self, origins, directions, prims, t_min=0.0):
        # Transform step 1: the ray into object space; t there is t in the world.
        o, d = ray_to_object_space(self.inverses[self.which[prims]], origins, directions)
        return self.inner.hit_distance(o, d, prims, t_min)

    def normals(self, points, prims):
        # Transform step 3: the object's normals, to the world by the inverse transpose.
        inv = self.inverses[self.which[prims]]
        geometric, shading = self.inner.normals(point_to_object_space(inv, points), prims)
        return normal_to_world(inv, geometric), normal_to_world(inv, shading)

    def surface_uv(self, points, prims):
        """Texture coordinates: the inner shape's own, at the object-space point."""
        inv = self.inverses[self.which[prims]]
        return self.inner.surface_uv(point_to_object_space(inv, points), prims)

    def planar_uv(self, prims):
        return self.inner.planar_uv(prims)

    def object_points(self, points, prims):
        """Hit points in object space (for textures with their own transform)."""
        return point_to_object_space(self.inverses[self.which[prims]], points)

    def edge_distance(self, points, directions, prims):
        # the inner shape's distance, measured in object space, times the
        # transform's mean scale (exact for rotations and uniform scales)
        m = self.which[prims]
        inv = self.inverses[m]
        o, d = ray_to_object_space(inv, points, directions)
        local = self.inner.edge_distance(o, normalize(d), prims)
        mean_scale = np.cbrt(np.abs(np.linalg.det(self.matrices[m, :3, :3])))
        return local * mean_scale

    def bounds(self):
        lo, hi = self.inner.bounds()
        return box_to_world(self.matrices[self.which], lo, hi)
