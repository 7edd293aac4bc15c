"""Compile a scene's shapes into primitive groups (lecture: "Intersection calculations", one routine per kind).

:func:`compile_shapes` sorts the objects of a scene by shape kind and packs
each kind into one :class:`~whitted.geometry.base.PrimitiveGroup` of numpy
arrays, so that one vectorised routine intersects all of them.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from whitted.errors import InputError
from whitted.geometry.base import PrimitiveGroup
from whitted.geometry.box import BoxGroup
from whitted.geometry.cone import ConeGroup
from whitted.geometry.disk import DiskGroup, RectangleGroup
from whitted.geometry.instance import InstanceGroup
from whitted.geometry.plane import PlaneGroup
from whitted.geometry.polygon import INSIDE_TESTS, PolygonGroup
from whitted.geometry.sphere import SphereGroup
from whitted.geometry.transform import TransformedGroup
from whitted.geometry.triangle import TriangleGroup
from whitted.scene.matrices import singular
from whitted.scene.model import (
    Box, Cone, Disk, Mesh, Patch, Plane, Polygon, Rectangle, SceneObject, Sphere, Triangle,
)
from whitted.tessellation import fan, newell_normal
from whitted.vector import cross, dot, norm, normalize

# Relative size below which a primitive counts as degenerate: area below
# DEGENERATE_EPS * (its size)^2, length below DEGENERATE_EPS * (its size).
DEGENERATE_EPS = 1e-12


def _error(obj: SceneObject, message: str) -> InputError:
    """An InputError pointing at the object's "file:line", if it has one."""
    file, _, line = obj.where.rpartition(":")
    if file and line.isdigit():
        return InputError(message, file, int(line))
    return InputError(message, obj.where or None)


def _points(obj: SceneObject, values, what: str, columns: int = 3) -> np.ndarray:
    """values as a float64 (N, columns) array, finite, or a clear error."""
    a = np.asarray(values, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != columns:
        raise _error(obj, f"{what} of {obj.name or 'object'} must be an (N, {columns}) array, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise _error(obj, f"{what} of {obj.name or 'object'} must be finite")
    return a


def _radius(obj: SceneObject, r: float, what: str) -> float:
    r = float(r)
    if not np.isfinite(r) or r < 0.0:
        raise _error(obj, f"{what} of {obj.name or 'object'} must be a finite number >= 0, got {r}")
    return r


def _flat_enough(area2: np.ndarray, size2: np.ndarray) -> np.ndarray:
    """Which primitives have (twice) an area that is not negligible for their size."""
    return area2 > DEGENERATE_EPS * size2


def nondegenerate_triangles(v0: np.ndarray, v1: np.ndarray, v2: np.ndarray) -> np.ndarray:
    """Which triangles (corners (n, 3) each) the tracer keeps: (twice) the area not negligible
    against the longest edge squared."""
    e01, e12, e20 = v1 - v0, v2 - v1, v0 - v2
    area2 = norm(cross(e01, v2 - v0))
    longest2 = np.maximum(np.maximum(dot(e01, e01), dot(e12, e12)), dot(e20, e20))
    return _flat_enough(area2, longest2)


class _Collector:
    """Per-kind lists of primitive data, with the object each primitive belongs to."""

    def __init__(self):
        self.spheres, self.planes, self.polygons, self.boxes, self.cones = [], [], [], [], []
        self.disks, self.rectangles = [], []
        # Triangles: (object index, v0, v1, v2 (n, 3) each, vertex normals (n, 3, 3), smooth?, uvs (n, 3, 2)).
        self.triangles = []

    def add_triangles(self, i, v0, v1, v2, normals=None, uvs=None) -> None:
        smooth = normals is not None
        normals = np.zeros((len(v0), 3, 3)) if normals is None else normals
        uvs = np.zeros((len(v0), 3, 2)) if uvs is None else uvs
        self.triangles.append((i, v0, v1, v2, normals, smooth, uvs))

    def add(self, i: int, obj: SceneObject) -> None:
        s = obj.shape
        if isinstance(s, Sphere):
            r = _radius(obj, s.radius, "sphere radius")
            if r > 0.0:
                self.spheres.append((i, s.center, r))
        elif isinstance(s, Plane):
            n = normalize(np.asarray(s.normal, dtype=np.float64))
            if np.any(n != 0.0):
                self.planes.append((i, s.point, n))
        elif isinstance(s, Polygon):
            v = _points(obj, s.vertices, "polygon vertices")
            self.polygons.append((i, v))
        elif isinstance(s, Triangle):
            v = _points(obj, [s.v0, s.v1, s.v2], "triangle vertices")
            self.add_triangles(i, v[None, 0], v[None, 1], v[None, 2])
        elif isinstance(s, Patch):
            v = _points(obj, s.vertices, "patch vertices")
            n = _points(obj, s.normals, "patch normals")
            if len(n) != len(v):
                raise _error(obj, f"patch has {len(v)} vertices but {len(n)} normals")
            f = fan(len(v))  # triangles (0, j, j + 1)
            self.add_triangles(i, v[f[:, 0]], v[f[:, 1]], v[f[:, 2]], n[f])
        elif isinstance(s, Mesh):
            v = _points(obj, s.vertices, "mesh vertices")
            f = np.asarray(s.faces)
            if f.size and (f.ndim != 2 or f.shape[1] != 3 or f.min() < 0 or f.max() >= len(v)):
                raise _error(obj, f"mesh faces must be (F, 3) indices into {len(v)} vertices")
            f = f.reshape(-1, 3).astype(np.int64)
            n = None
            if s.normals is not None:
                n = _points(obj, s.normals, "mesh normals")
                if len(n) != len(v):
                    raise _error(obj, f"mesh has {len(v)} vertices but {len(n)} normals")
                n = n[f]  # (F, 3, 3)
            uvs = None
            if s.uvs is not None:
                uvs = np.asarray(s.uvs, dtype=np.float64)
                if uvs.shape != (len(f), 3, 2):
                    raise _error(obj, f"mesh texture coordinates must be (F, 3, 2), got shape {uvs.shape}")
            self.add_triangles(i, v[f[:, 0]], v[f[:, 1]], v[f[:, 2]], n, uvs)
        elif isinstance(s, Box):
            lo, hi = np.minimum(s.lo, s.hi), np.maximum(s.lo, s.hi)
            if np.count_nonzero(hi > lo) >= 2:  # a box flat in two axes has no area
                self.boxes.append((i, lo, hi))
        elif isinstance(s, Cone):
            r0 = _radius(obj, s.base_radius, "cone base radius")
            r1 = _radius(obj, s.apex_radius, "cone apex radius")
            h = float(norm(np.asarray(s.apex, dtype=np.float64) - s.base))
            if h > DEGENERATE_EPS * max(r0, r1) and h > 0.0 and max(r0, r1) > 0.0:
                self.cones.append((i, s.base, r0, s.apex, r1, bool(s.closed)))
        elif isinstance(s, Disk):
            self.disks.append(i)
        elif isinstance(s, Rectangle):
            self.rectangles.append(i)
        else:
            raise _error(obj, f"unknown shape type {type(s).__name__}")

    def triangle_group(self) -> TriangleGroup | None:
        if not self.triangles:
            return None
        index = np.concatenate([np.full(len(t[1]), t[0]) for t in self.triangles])
        # one mesh: its own (freshly gathered) corner arrays; several: joined
        v0, v1, v2, normals = (self.triangles[0][k] if len(self.triangles) == 1 else
                               np.concatenate([t[k] for t in self.triangles]) for k in (1, 2, 3, 4))
        smooth = np.concatenate([np.full(len(t[1]), t[5]) for t in self.triangles])
        uvs = np.concatenate([t[6] for t in self.triangles])
        given = dot(normals, normals) > 0.0  # (P, 3): a zero vertex normal makes its triangle shade flat
        smooth &= given[:, 0] & given[:, 1] & given[:, 2]
        keep = nondegenerate_triangles(v0, v1, v2)  # zero-area triangles dropped
        if keep.all():  # the usual mesh: no copies
            return TriangleGroup(v0, v1, v2, index, normals, smooth, uvs)
        return TriangleGroup(v0[keep], v1[keep], v2[keep], index[keep], normals[keep], smooth[keep], uvs[keep])

    def polygon_group(self, inside_test: str) -> PolygonGroup | None:
        kept = []
        for i, v in self.polygons:
            if len(v) < 3:
                continue
            area2 = norm(newell_normal(v[None]))[0]
            size = np.max(v.max(axis=0) - v.min(axis=0))
            if _flat_enough(area2, size * size):
                kept.append((i, v))
        if not kept:
            return None
        return PolygonGroup([v for _, v in kept], [i for i, _ in kept], inside_test)


def _groups_of(c: _Collector, sphere_test: str, polygon_test: str) -> list[PrimitiveGroup]:
    """The collector's primitives as one group per kind (kinds with none left out)."""
    groups: list[PrimitiveGroup | None] = []
    if c.spheres:
        i, centers, radii = zip(*c.spheres)
        groups.append(SphereGroup(np.array(centers), np.array(radii), np.array(i), sphere_test))
    if c.planes:
        i, points, normals = zip(*c.planes)
        groups.append(PlaneGroup.from_point_normal(np.array(points), np.array(normals), np.array(i)))
    groups.append(c.polygon_group(polygon_test))
    groups.append(c.triangle_group())
    if c.boxes:
        i, lo, hi = zip(*c.boxes)
        groups.append(BoxGroup(np.array(lo), np.array(hi), np.array(i)))
    if c.cones:
        i, bases, r0, apexes, r1, closed = zip(*c.cones)
        groups.append(ConeGroup(np.array(bases), np.array(r0), np.array(apexes), np.array(r1), np.array(i),
                                np.array(closed)))
    if c.disks:
        groups.append(DiskGroup(np.array(c.disks)))
    if c.rectangles:
        groups.append(RectangleGroup(np.array(c.rectangles)))
    return [g for g in groups if g is not None and g.count > 0]


def object_matrix(obj: SceneObject) -> np.ndarray:
    """The object's 4x4 object-to-world matrix (identity when it has none),
    or an InputError at its file and line when the matrix cannot be inverted."""
    if obj.transform is None:
        return np.eye(4)
    m = np.asarray(obj.transform, dtype=np.float64)
    if singular(m):
        raise _error(obj, f"the transform of {obj.name or 'object'} is degenerate (a zero scale or a singular "
                          f"matrix): it has no inverse, so the object cannot be intersected")
    return m


def _transformed(objects: list[SceneObject], indices: list[int], sphere_test, polygon_test) -> list[PrimitiveGroup]:
    """Groups for objects placed by a transform: each kind compiled in object
    space, then wrapped in the transform step (one matrix per object)."""
    c = _Collector()
    slot = {}
    matrices = []
    for i in indices:
        slot[i] = len(matrices)
        matrices.append(object_matrix(objects[i]))
        c.add(i, objects[i])
    out = []
    for inner in _groups_of(c, sphere_test, polygon_test):
        which = np.array([slot[int(i)] for i in inner.object_index], dtype=np.int64)
        out.append(TransformedGroup(inner, np.array(matrices), which, inner.object_index))
    return out


def _shared_transform(members: list[SceneObject]):
    """(members, matrix): where every member of a group has the same
    transform (the group's own, say), the members without it and that
    matrix, to be folded into each placement (the group then holds
    untransformed shapes, which the compiled walk takes); else the members
    as they are and None."""
    first = members[0].transform
    if first is None or any(m.transform is None or not np.array_equal(m.transform, first) for m in members):
        return members, None
    object_matrix(members[0])  # a singular one is an error at its line
    return [replace(m, transform=None) for m in members], np.asarray(first, dtype=np.float64)


def compile_shapes(
    objects: list[SceneObject], sphere_test: str = "quadratic", polygon_test: str = "crossing",
    groups: dict | None = None,
) -> list[PrimitiveGroup]:
    """One primitive group per kind of shape present in ``objects``, in the
    order spheres, planes, polygons, triangles, boxes, cones, disks,
    rectangles; kinds with no primitives are left out.  Then the same kinds
    for the objects with a transform (each wrapped in
    :class:`~whitted.geometry.transform.TransformedGroup`: intersected in
    object space), then one :class:`~whitted.geometry.instance.InstanceGroup`
    per group of ``groups`` (the scene's named groups) that objects are
    instances of.  ``group.object_index[p]`` is the index in ``objects`` of
    primitive p's object.

    * Triangles, NFF patches (fanned into triangles (0, j, j+1)) and mesh
      faces all go into the one triangle group; only patches and meshes with
      normals interpolate vertex normals.
    * ``sphere_test`` ("quadratic" | "geometric") and ``polygon_test``
      ("crossing" | "angle_sum") choose the lecture's variants.
    * Degenerate primitives are dropped silently, so that no NaN can appear
      while tracing: spheres of radius 0; triangles and polygons of (near)
      zero area, i.e. twice the area <= 1e-12 * size^2 (polygons with fewer
      than 3 vertices too); cones of zero length or with both radii 0;
      boxes flat in two axes or more; planes with a zero normal.  Patch or
      mesh triangles with a zero vertex normal are shaded flat.
    * Box corners may come in either order.  Negative radii, non-finite
      coordinates, mesh faces pointing outside the vertex list and
      transforms without an inverse raise :class:`~whitted.errors.InputError`.
    * Instanced objects (``obj.instance`` set) without ``groups`` are
      compiled like any transformed object (one level).
    """
    if sphere_test not in SphereGroup.METHODS:
        raise ValueError(f"sphere test must be one of {sorted(SphereGroup.METHODS)}, got {sphere_test!r}")
    if polygon_test not in INSIDE_TESTS:
        raise ValueError(f"polygon test must be one of {sorted(INSIDE_TESTS)}, got {polygon_test!r}")
    plain = _Collector()
    moved: list[int] = []
    instanced: dict[str, dict[int, dict[int, int]]] = {}  # group -> instance -> member -> object
    for i, obj in enumerate(objects):
        if obj.instance is not None and groups and obj.instance[0] in groups:
            name, number, member = obj.instance
            instanced.setdefault(name, {}).setdefault(number, {})[member] = i
        elif obj.transform is not None or isinstance(obj.shape, (Disk, Rectangle)):
            moved.append(i)
        else:
            plain.add(i, obj)
    out = _groups_of(plain, sphere_test, polygon_test)
    out += _transformed(objects, moved, sphere_test, polygon_test)
    for name, placed in instanced.items():
        members, shared = _shared_transform(groups[name])
        inner = compile_shapes(members, sphere_test, polygon_test)
        if not inner:
            continue
        numbers = sorted(placed)
        table = np.array([[placed[n][k] for k in range(len(members))] for n in numbers])
        placements = []
        for n in numbers:
            first = objects[placed[n][0]]
            placement = np.eye(4) if first.placement is None else np.asarray(first.placement, dtype=np.float64)
            if singular(placement):
                raise _error(first, f"the placement of instance {n + 1} of group '{name}' is degenerate "
                                    "(a zero scale or a singular matrix)")
            placements.append(placement if shared is None else placement @ shared)
        out.append(InstanceGroup(name, inner, np.array(placements), table))
    return out
