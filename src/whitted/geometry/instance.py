"""Instances of a group (lecture: hierarchical bounding volumes, and the
modelview transformation): one group of objects, intersected in its own
space, placed in the world many times.

A *group* is compiled once into its own primitive groups (in group space)
with its own acceleration structure (the bottom level).  An
:class:`InstanceGroup` is a primitive group whose primitives are the
*instances*: each has one box in the world (the group's box under its
placement), so the scene's structure (the top level) treats an instance as a
single primitive.  Intersecting a ray with an instance is the transform step
of :mod:`whitted.geometry.transform` (the ray into group space by the
inverse placement, the direction not renormalised, so t is the world t)
followed by the bottom-level first hit, whose t bounds the search of every
instance after it.

A hit on an instance says which instance, not which primitive inside it:
:meth:`InstanceGroup.resolve` re-intersects just the winning instance to find
the member primitive and object, and the intersector does that for every hit
it reports (:mod:`whitted.accel.instances`, which also builds each group's
bottom level), so the tracer sees, as for any other primitive, a group, a
primitive (here ``instance * stride + inner gid``) and the scene object (the
placed member) it belongs to.
"""

from __future__ import annotations

import numpy as np

from whitted.geometry.base import PrimitiveGroup
from whitted.geometry.transform import normal_to_world, point_to_object_space, ray_to_object_space
from whitted.vector import normalize


class InstanceGroup(PrimitiveGroup):
    """All placements of one group.

    ``inner_groups`` are the group's compiled primitive groups (in group
    space, object_index = member number); the acceleration layer attaches
    the bottom level's two questions over them: ``inner(origins,
    directions, t_min) -> Hits`` (the first hit) and ``inner_blockers(origins,
    directions, t_min, t_max) -> member`` (a member blocking each feeler, -1: none);
    ``placements`` (I, 4, 4) are the group-to-world matrices;
    ``member_objects`` (I, K) the scene object of member k of instance i."""

    kind = "instance"

    def __init__(self, name: str, inner_groups: list[PrimitiveGroup], placements, member_objects, inner=None,
                 inner_blockers=None):
        self.name = name
        self.inner_groups = inner_groups
        self.inner = inner
        self.inner_blockers = inner_blockers
        self.matrices = np.asarray(placements, dtype=np.float64).reshape(-1, 4, 4)
        self.inverses = np.linalg.inv(self.matrices)
        self.member_objects = np.asarray(member_objects, dtype=np.int64).reshape(len(self.matrices), -1)
        self.object_index = self.member_objects[:, 0].copy()  # an instance's first member stands for it
        counts = [g.count for g in inner_groups]
        self.offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        self.stride = int(self.offsets[-1])  # composite primitive = instance * stride + inner gid
        lo = np.stack([g.bounds()[0].min(axis=0) for g in inner_groups]).min(axis=0)
        hi = np.stack([g.bounds()[1].max(axis=0) for g in inner_groups]).max(axis=0)
        self.group_lo, self.group_hi = lo, hi
        self.hull = _hull_points(inner_groups, lo, hi)

    def _local_first_hit(self, origins, directions, instances, t_min):
        """The bottom level's first hit of the rays in group space: the
        transform step of :mod:`whitted.geometry.transform` (the direction
        not renormalised), so its t is the world t and ``t_min`` means the
        same in both spaces."""
        o, d = ray_to_object_space(self.inverses[instances], origins, directions)
        return self.inner(o, d, t_min)

    def hit_distance(self, origins, directions, prims, t_min=0.0):
        # the ray into the group's space, then the group's own first hit (t is world t)
        h = self._local_first_hit(origins, directions, prims, t_min)
        if self.remember is not None:  # keep which member each (ray, instance) hit, for resolve
            for key, gid, member in zip(self._keys(origins, directions, prims), *self._member_hits(h, prims)):
                self.remember[key] = (gid, member)
        return h.t

    def _member_hits(self, h, instances):
        hit = h.mask
        gid = np.where(hit, self.offsets[np.maximum(h.group, 0)] + h.prim, 0)
        member = np.where(hit, h.obj, 0)
        return instances * self.stride + gid, self.member_objects[instances, member]

    @staticmethod
    def _keys(origins, directions, instances):
        rows = np.concatenate([origins, directions, instances[:, None].astype(np.float64)], axis=1)
        return [r.tobytes() for r in np.ascontiguousarray(rows)]

    remember: dict | None = None  # (ray, instance) -> (composite primitive, object), while a first hit is sought

    def resolve(self, origins, directions, instances, t_min=0.0):
        """(composite primitive, scene object) of each ray's hit on its instance:
        what hit_distance found for that ray and instance during the search
        (the same computation, so the same answer), or found again."""
        prim = np.empty(len(instances), dtype=np.int64)
        obj = np.empty(len(instances), dtype=np.int64)
        missing = []
        known = self.remember or {}
        for k, key in enumerate(self._keys(origins, directions, instances)):
            found = known.get(key)
            if found is None:
                missing.append(k)
            else:
                prim[k], obj[k] = found
        if missing:
            m = np.array(missing)
            h = self._local_first_hit(origins[m], directions[m], instances[m], t_min)
            prim[m], obj[m] = self._member_hits(h, instances[m])
        return prim, obj

    def blockers(self, origins, directions, instances, t_max, t_min=0.0):
        """The scene object of a member of instance ``instances[k]`` that
        blocks feeler k before ``t_max[k]`` (what a shadow reports as the
        blocker), -1 where none does: the bottom level's own any-hit
        question, the ray in group space (t is world t there)."""
        o, d = ray_to_object_space(self.inverses[instances], origins, directions)
        member = self.inner_blockers(o, d, t_min, t_max)
        return np.where(member >= 0, self.member_objects[instances, np.maximum(member, 0)], -1)

    def _split(self, prims):
        instance, gid = np.divmod(np.asarray(prims, dtype=np.int64), max(self.stride, 1))
        group = np.searchsorted(self.offsets, gid, side="right") - 1
        return instance, group, gid - self.offsets[group]

    def _per_inner_group(self, points, prims, method, columns=3, pair=False):
        instance, group, prim = self._split(prims)
        inv = self.inverses[instance]
        local = point_to_object_space(inv, points)
        outs = [np.zeros((len(points), columns)) for _ in range(2 if pair else 1)]
        for g in np.unique(group):
            sel = np.flatnonzero(group == g)
            value = getattr(self.inner_groups[g], method)(local[sel], prim[sel])
            for out, v in zip(outs, value if pair else (value,)):
                out[sel] = v
        return inv, outs

    def normals(self, points, prims):
        # the member's normals in group space, to the world by the inverse transpose
        inv, (geometric, shading) = self._per_inner_group(points, prims, "normals", pair=True)
        return normal_to_world(inv, geometric), normal_to_world(inv, shading)

    def surface_uv(self, points, prims):
        return self._per_inner_group(points, prims, "surface_uv", columns=2)[1][0]

    def planar_uv(self, prims):
        _, group, prim = self._split(prims)
        out = np.zeros(len(prims), bool)
        for g in np.unique(group):
            sel = np.flatnonzero(group == g)
            out[sel] = self.inner_groups[g].planar_uv(prim[sel])
        return out

    def edge_distance(self, points, directions, prims):
        instance, group, prim = self._split(prims)
        inv = self.inverses[instance]
        o, d = ray_to_object_space(inv, points, directions)
        out = np.zeros(len(points))
        for g in np.unique(group):
            sel = np.flatnonzero(group == g)
            out[sel] = self.inner_groups[g].edge_distance(o[sel], normalize(d[sel]), prim[sel])
        return out * np.cbrt(np.abs(np.linalg.det(self.matrices[instance, :3, :3])))

    def bounds(self):
        # each instance: the box of the group's hull points under its placement (tight for meshes,
        # where the box of the group's own box, turned, would be far larger), in chunks of instances
        n = len(self.matrices)
        lo, hi = np.empty((n, 3)), np.empty((n, 3))
        step = max(1, (1 << 21) // max(len(self.hull), 1))
        for start in range(0, n, step):
            m = self.matrices[start:start + step]
            with np.errstate(invalid="ignore"):  # an unbounded group (a plane): NaN, so the instance is unbounded
                p = self.hull[None] @ m[:, :3, :3].transpose(0, 2, 1) + m[:, None, :3, 3]
            lo[start:start + step], hi[start:start + step] = p.min(axis=1), p.max(axis=1)
        return lo, hi


def _hull_points(groups: list[PrimitiveGroup], lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Points whose convex hull contains the group: the triangles' vertices,
    and the corners of every other primitive's box (at most a few thousand
    points: beyond that, the corners of the group's box)."""
    points = []
    for g in groups:
        if hasattr(g, "v0") and hasattr(g, "v2"):  # triangles: the vertices themselves
            points.append(np.unique(np.concatenate([g.v0, g.v1, g.v2]), axis=0))
        else:
            b_lo, b_hi = g.bounds()
            corners = [np.where(np.array(c, bool), b_hi, b_lo) for c in np.ndindex(2, 2, 2)]
            points.append(np.concatenate(corners))
    hull = np.concatenate(points)
    if len(hull) > 4096 or not np.all(np.isfinite(hull)):
        hull = np.array([np.where(np.array(c, bool), hi, lo) for c in np.ndindex(2, 2, 2)])
    return hull
