"""The compiled engine for scenes with instances: a two-level walk
(lecture: hierarchical bounding volumes; see :mod:`whitted.geometry.instance`).

The scene is split in *levels*, each a :class:`~whitted.accel.engine.CompiledBVH`
of its own: level 0 holds the scene's own primitives (in world space), level
1 + j the primitives of the j-th instanced group (in the group's space, built
once however often the group is placed).  Above them a *top level*: a flat
BVH over the instances' world boxes.  A ray (:mod:`.two_level_walk`)

1. walks level 0 as the one-level engine does, which gives its nearest hit so far;
2. walks the top level front to back; at each instance whose box it meets,
   it goes into the group's space by the transform step of
   :mod:`whitted.geometry.transform` (the same ``@jitable`` routine the
   numpy path calls, the direction not renormalised, so t there is the
   world t) and walks the group's level with the nearest hit so far as its
   bound: a nearer member hit is the new nearest.

Ties go, as in brute force, to the lowest scene gid (the scene's own
primitives first, then the instances in group and placement order), and
within an instance to the lowest member gid, so the image is brute force's.
A hit says which member it is: there is nothing to resolve afterwards, and
a feeler blocked by an instance names the member that blocks it.

The levels' arrays are concatenated (every level's gids, kind arrays and
tree nodes one after the other) so that one kernel reads them all; a level
is a slice of them.
"""

from __future__ import annotations

import time

import numpy as np

from whitted import kernels
from whitted.accel.core import PrimitiveTable
from whitted.accel.engine import POINTERS, CompiledBVH, unsupported, walk_in_parallel
from whitted.accel.engine.kinds import BOX_TESTS, DATA, INSTANCE_TESTS, KINDS, NO_HIT, NODES_VISITED, RAYS_PER_TASK
from whitted.accel.interface import Hits, Query
from whitted.geometry.instance import InstanceGroup



def has_instances(groups) -> bool:
    return any(isinstance(g, InstanceGroup) for g in groups)


def unsupported_two_level(groups) -> str:
    """Why the two-level walk cannot trace these groups ("" when it can)."""
    if kernels.wanted():
        return kernels.wanted()
    first = next(i for i, g in enumerate(groups) if isinstance(g, InstanceGroup))
    if not all(isinstance(g, InstanceGroup) for g in groups[first:]):
        return "instance groups before other groups"  # the tie order the walk assumes
    why = unsupported(groups[:first])
    if why:
        return why
    for group in groups[first:]:
        why = unsupported(group.inner_groups)
        if why:
            return f"group '{group.name}': {why}"
    return ""


def _concatenated(levels: list[CompiledBVH]):
    """The levels' arrays one after the other: (kind, local, data, nodes,
    unbounded, ranges); ``ranges[L]`` = node start, node end, order start,
    order end, unbounded start, unbounded end, gid offset of level L."""
    counts = [lv.table.count for lv in levels]
    gid_offset = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    names = [k for k, *_ in DATA]
    first_of = {k: names.index(k) for k in names}  # a kind's first array: its length is the kind's count
    kind_offset = {k: 0 for k in names}
    locals_ = []
    for lv in levels:
        local = lv.local.copy()
        for g, group in enumerate(lv.groups):
            a, b = lv.table.offsets[g], lv.table.offsets[g + 1]
            local[a:b] += kind_offset[group.kind]
        locals_.append(local)
        for k in first_of:
            kind_offset[k] += len(lv.data[first_of[k]])
    data = []
    keys = [(k, name) for k, name, *_ in DATA]
    for i, (_, _, shape, dtype) in enumerate(DATA):
        parts = [lv.data[i] for lv in levels]
        if keys[i] in POINTERS:  # indices into another array: past the earlier levels' part of it
            target = keys.index(POINTERS[keys[i]])
            shift = np.cumsum([0] + [len(lv.data[target]) for lv in levels[:-1]])
            parts = [np.where(p >= 0, p + off, p) for p, off in zip(parts, shift)]
        if len(shape) == 3:  # polygons' 2D vertices: padded to the longest polygon (its count says how many count)
            width = max(p.shape[1] for p in parts)
            parts = [np.pad(p, ((0, 0), (0, width - p.shape[1]), (0, 0))) for p in parts]
        data.append(np.ascontiguousarray(np.concatenate(parts), dtype=dtype))
    nodes = tuple(np.ascontiguousarray(np.concatenate([lv.tree[i] for lv in levels])) for i in range(4))
    order = np.concatenate([lv.tree[4] + off for lv, off in zip(levels, gid_offset)]).astype(np.int64)
    unbounded = np.concatenate([lv.unbounded + off for lv, off in zip(levels, gid_offset)]).astype(np.int64)
    ranges = np.zeros((len(levels), 7), dtype=np.int64)
    n = o = u = 0
    for L, lv in enumerate(levels):
        ranges[L] = n, n + len(lv.tree[3]), o, o + len(lv.tree[4]), u, u + len(lv.unbounded), gid_offset[L]
        n, o, u = ranges[L, 1], ranges[L, 3], ranges[L, 5]
    kind = np.concatenate([lv.kind for lv in levels]).astype(np.int64)
    return kind, np.concatenate(locals_).astype(np.int64), tuple(data), nodes + (order,), unbounded, ranges


class TwoLevelBVH:
    """Intersector: the compiled two-level walk (see the module docstring)."""

    name = "compiled"
    resolves_instances = True  # its hits name the member: whitted.accel.instances adds nothing
    concurrent = CompiledBVH.concurrent  # as the one-level engine: its queries change nothing it holds

    def __init__(self, groups):
        from whitted.accel.engine.build import build_flat_bvh

        start = time.perf_counter()
        self.groups = groups
        self.table = table = PrimitiveTable(groups)
        first = next(i for i, g in enumerate(groups) if isinstance(g, InstanceGroup))
        self.instance_groups = list(range(first, len(groups)))
        self.levels = [CompiledBVH(groups[:first])] + [CompiledBVH(groups[g].inner_groups)
                                                       for g in self.instance_groups]
        self.kind, self.local, self.data, self.nodes, self.unbounded, self.ranges = _concatenated(self.levels)
        # the top level: every instance of every group, numbered e
        f = np.ascontiguousarray
        self.entry_gid = np.concatenate([table.offsets[g] + np.arange(groups[g].count)
                                         for g in self.instance_groups]).astype(np.int64)
        self.entry_level = np.concatenate([np.full(groups[g].count, 1 + j)
                                           for j, g in enumerate(self.instance_groups)]).astype(np.int64)
        self.entry_inverse = f(np.concatenate([groups[g].inverses[:, :3, :] for g in self.instance_groups]))
        lo, hi = table.lo[self.entry_gid], table.hi[self.entry_gid]
        finite = np.all(np.isfinite(lo) & np.isfinite(hi), axis=1)
        bounded, self.top_unbounded = np.flatnonzero(finite), f(np.flatnonzero(~finite), dtype=np.int64)
        t_lo, t_hi, t_first, t_count, t_order, depth = build_flat_bvh(f(lo[bounded]), f(hi[bounded]))
        self.top = (t_lo, t_hi, t_first, t_count, f(bounded[t_order], dtype=np.int64))
        self.top_stack = int(depth) + 2
        self.stack_size = max(lv.stack_size for lv in self.levels)
        # the scene object of member k of entry e's group, for hits and blockers
        self.member_objects = [groups[g].member_objects for g in self.instance_groups]
        self.inner_object = [lv.table.object_index for lv in self.levels[1:]]
        self.build_seconds = time.perf_counter() - start

    @property
    def memory_bytes(self) -> int:
        arrays = [*self.nodes, *self.top, self.kind, self.local, self.entry_inverse, *self.data]
        return int(self.table.nbytes + sum(a.nbytes for a in arrays))

    def describe(self) -> str:
        sizes = ", ".join(f"'{self.groups[g].name}' {self.levels[1 + j].table.count} primitives"
                          for j, g in enumerate(self.instance_groups))
        return (f"compiled two-level BVH: {len(self.entry_gid)} instances over {len(self.top[3])} top nodes; "
                f"groups {sizes}; {self.levels[0].table.count} primitives of the scene's own")

    def _run(self, query: Query, bounds: np.ndarray, any_hit: bool):
        from whitted.accel.engine import two_level_walk

        n = len(query)
        out_t, out_g, out_inner = np.empty(n), np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64)
        counts = np.zeros((-(-n // RAYS_PER_TASK), KINDS + 3), dtype=np.int64)
        ray_tests = np.empty(n, dtype=np.int64)
        walk_in_parallel(two_level_walk.walk_two_level_bundle, n, (
            np.ascontiguousarray(query.origins, dtype=np.float64),
            np.ascontiguousarray(query.directions, dtype=np.float64), float(query.t_min), bounds, any_hit,
            self.top, self.top_unbounded, self.top_stack, self.entry_gid, self.entry_level, self.entry_inverse,
            self.ranges, self.nodes, self.unbounded, self.kind, self.local, self.data, self.stack_size,
            out_t, out_g, out_inner, counts, ray_tests))
        stats = query.stats
        if stats is not None:
            stats.note_structure(self.name, self.build_seconds, self.memory_bytes)
            total = counts.sum(axis=0)
            for code, kind in {c: k for lv in self.levels for c, k in lv.kind_names.items()}.items():
                if total[code]:
                    stats.tests[kind] += int(total[code])
            if total[INSTANCE_TESTS]:
                stats.tests["instance"] += int(total[INSTANCE_TESTS])
            stats.traversal["nodes visited"] += int(total[NODES_VISITED])
            stats.traversal["bounding volume tests"] += int(total[BOX_TESTS])
            if stats.tests_per_ray is not None and n:
                np.add.at(stats.tests_per_ray, query.index, ray_tests)
        return out_t, out_g, out_inner

    def _members(self, gid, inner):
        """(group, prim, obj) of hits ``rows`` with scene gid ``gid`` and member gid ``inner`` (-1: not an instance)."""
        table = self.table
        group = table.group_of[gid]
        prim = gid - table.offsets[group]
        obj = table.object_index[gid].copy()
        for j, g in enumerate(self.instance_groups):
            sel = np.flatnonzero(group == g)
            if len(sel):
                instances, member_gid = prim[sel], inner[sel]
                obj[sel] = self.member_objects[j][instances, self.inner_object[j][member_gid]]
                prim[sel] = instances * self.groups[g].stride + member_gid  # as InstanceGroup numbers it
        return group, prim, obj

    def first_hit(self, query: Query) -> Hits:
        t, gid, inner = self._run(query, np.full(len(query), np.inf), False)
        hit = np.flatnonzero(gid != NO_HIT)
        out = Hits(np.full(len(query), np.inf), np.full(len(query), -1), np.full(len(query), -1),
                   np.full(len(query), -1))
        out.t[hit] = t[hit]
        out.group[hit], out.prim[hit], out.obj[hit] = self._members(gid[hit], inner[hit])
        return out

    def any_hit(self, query: Query) -> np.ndarray:
        """The shadow feeler: the object blocking each ray before t_max (a member, for an instance; -1: none)."""
        t_max = np.array(np.broadcast_to(np.asarray(query.t_max, dtype=np.float64), (len(query),)))
        _, gid, inner = self._run(query, t_max, True)
        out = np.full(len(query), -1, dtype=np.int64)
        found = np.flatnonzero(gid != NO_HIT)
        out[found] = self._members(gid[found], inner[found])[2]
        return out


def two_level_engine(groups):
    """The two-level walk for these groups, or None (the caller builds the numpy structure)."""
    why = unsupported_two_level(groups)
    if why:
        if not kernels.AVAILABLE and why.startswith("numba"):
            kernels.notice(f"{why}: tracing with numpy (same images, slower)")
        return None
    try:
        engine = TwoLevelBVH(groups)
        engine.any_hit(Query(np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]]), t_max=np.ones(1)))  # compile now
    except Exception as exc:  # noqa: BLE001 -- a routine numba cannot compile
        kernels.notice(f"the compiled two-level walk failed ({type(exc).__name__}: "
                       f"{str(exc).splitlines()[0][:200]}); tracing with numpy")
        return None
    return engine
