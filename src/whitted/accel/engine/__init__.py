"""The compiled engine (``--accel compiled``, and ``auto`` where numba is installed).

A flat BVH built with the binned SAH (:mod:`.build`) and walked per ray in
compiled code, the rays of a bundle in parallel (:mod:`.walk`).  At the
leaves it calls the intersection routines of :mod:`whitted.geometry`
themselves, compiled per pair by numba: there is no second copy of any
primitive's formula.  It answers the two questions of every intersector
(first hit, any hit before t_max) in the same format, with the same image as
brute force.

It stands in for the numpy path only where that changes nothing but speed:

* numba is importable (else :data:`whitted.kernels.AVAILABLE` is False);
* every primitive group is of a kind the walk knows (spheres, triangles,
  planes, polygons, boxes, cones), with the routine the scene asks for;
* each routine it would compile is the project's own, marked ``@jitable``
  (a student's version of a routine, unmarked, is called by the numpy path);
* the kernels compile (else a one-line notice, and the numpy path).

:func:`compiled_engine` returns None where any of these fails, and the
caller builds the numpy structure instead.
"""

from __future__ import annotations

import time

import numpy as np

from whitted import kernels
from whitted.accel.core import PrimitiveTable
from whitted.accel.interface import Hits, Query
from whitted.accel.engine import kinds
from whitted.accel.engine.kinds import BOX_TESTS, DATA, KINDS, NO_HIT, NODES_VISITED, PARALLEL_RAYS, RAYS_PER_TASK


def _kind_codes(group):
    """The walk's kind code of a group, or None where the walk cannot take it."""
    from whitted.geometry.box import BoxGroup
    from whitted.geometry.cone import ConeGroup
    from whitted.geometry.plane import PlaneGroup
    from whitted.geometry.polygon import PolygonGroup
    from whitted.geometry.sphere import SphereGroup
    from whitted.geometry.triangle import TriangleGroup

    codes = {  # exact classes: a subclass (an instance, a transform) has its own routine
        SphereGroup: lambda g: {"quadratic": kinds.SPHERE_QUADRATIC, "geometric": kinds.SPHERE_GEOMETRIC}.get(g.method),
        PolygonGroup: lambda g: {"crossing": kinds.POLYGON_CROSSING, "angle_sum": kinds.POLYGON_ANGLE_SUM}.get(
            g.inside_test),
        TriangleGroup: lambda g: kinds.TRIANGLE, PlaneGroup: lambda g: kinds.PLANE,
        BoxGroup: lambda g: kinds.BOX,
        ConeGroup: lambda g: None if g.any_closed else kinds.CONE,  # the walk has no end caps
    }
    code = codes.get(type(group))
    return None if code is None else code(group)


def unsupported(groups) -> str:
    """Why the compiled engine cannot trace these groups ("" when it can)."""
    if kernels.wanted():
        return kernels.wanted()
    from whitted.accel.engine import walk
    from whitted.geometry import box, cone, plane, polygon, sphere, triangle

    modules = {"hit_distance_quadratic": sphere, "hit_distance_geometric": sphere, "hit_distance_triangles": triangle,
               "hit_distance_plane": plane, "inside_crossing": polygon, "inside_angle_sum": polygon,
               "edge_crosses": polygon, "band_of": polygon, "inside_crossing_banded": polygon,
               "hit_distance_box": box, "hit_distance_cone": cone}
    names = [group.kind for group in groups]
    if len(set(names)) < len(names):
        return "two primitive groups of one kind"  # the walk reads one set of arrays per kind
    for group in groups:
        code = _kind_codes(group)
        if code is None:
            return f"no compiled walk for {type(group).__name__}"
        for routine in walk.ROUTINES[code]:
            current = getattr(modules[routine.__name__], routine.__name__, None)
            if current is not routine or not getattr(routine, "__jitable__", False):
                return f"{routine.__module__}.{routine.__name__} is not the project's own"
    return ""


# arrays of DATA whose entries index another of them (-1: none): shifted when levels are concatenated
POINTERS = {("polygon", "band_start"): ("polygon", "band_table")}


def walk_in_parallel(kernel, n: int, arguments: tuple) -> None:
    """``kernel(*arguments)`` for a bundle of ``n`` rays, on numba's threads; a
    small bundle (the deep levels of the recursion) on this thread alone, since
    waking the others would cost more than it saves."""
    if n >= PARALLEL_RAYS:
        kernel(*arguments)
    elif n:
        import numba

        threads = numba.get_num_threads()
        numba.set_num_threads(1)
        try:
            kernel(*arguments)
        finally:
            numba.set_num_threads(threads)


class CompiledBVH:
    """Intersector: a flat binned-SAH BVH walked in compiled code."""

    name = "compiled"

    @property
    def concurrent(self) -> bool:
        """May bundles query it from several threads at once?  Its queries change nothing it
        holds; the walk releases the GIL, and starts from several threads where numba's
        threading layer allows it."""
        return kernels.threadsafe_layer()

    def __init__(self, groups):
        from whitted.accel.engine.build import build_flat_bvh

        build_flat_bvh(np.zeros((1, 3)), np.ones((1, 3)))  # compiled (or loaded) first: not part of the build time
        start = time.perf_counter()
        self.groups = groups
        self.table = table = PrimitiveTable(groups)
        # every gid's kind code and its index in the kind's arrays
        self.kind = np.zeros(table.count, dtype=np.int64)
        self.local = np.zeros(table.count, dtype=np.int64)
        self.kind_names = {_kind_codes(group): group.kind for group in groups}  # the counters' names, for --stats
        for g, group in enumerate(groups):
            a, b = table.offsets[g], table.offsets[g + 1]
            self.kind[a:b] = _kind_codes(group)
            self.local[a:b] = np.arange(b - a)
        by_kind = {group.kind: group for group in groups}
        self.data = tuple(np.ascontiguousarray(getattr(by_kind[k], name), dtype=dtype) if k in by_kind
                          else np.zeros(shape, dtype=dtype) for k, name, shape, dtype in DATA)
        f = np.ascontiguousarray
        self.unbounded = f(table.unbounded, dtype=np.int64)
        bounded = table.bounded
        lo, hi, first, count, order, depth = build_flat_bvh(f(table.lo[bounded]), f(table.hi[bounded]))
        self.tree = (lo, hi, first, count, f(bounded[order], dtype=np.int64))
        self.depth = int(depth)
        self.stack_size = self.depth + 2
        self.node_count = len(count)
        self.build_seconds = time.perf_counter() - start

    # -- what --stats and describe() report ------------------------------
    @property
    def memory_bytes(self) -> int:
        return int(self.table.nbytes + sum(a.nbytes for a in self.tree) + self.kind.nbytes + self.local.nbytes)

    def describe(self) -> str:
        leaves = int(np.count_nonzero(self.tree[3]))
        return (f"compiled BVH (binned SAH): {self.node_count} nodes, {leaves} leaves, depth {self.depth}, "
                f"{len(self.tree[4]) / max(leaves, 1):.1f} primitives per leaf")

    # -- the walk ---------------------------------------------------------
    def _arguments(self, query: Query, bounds: np.ndarray, any_hit: bool) -> tuple:
        """The arguments of walk.walk_bundle, with empty outputs and counters."""
        n = len(query)
        return (np.ascontiguousarray(query.origins, dtype=np.float64),
                np.ascontiguousarray(query.directions, dtype=np.float64), float(query.t_min), bounds, any_hit,
                self.tree, self.stack_size, self.unbounded, self.kind, self.local, self.data,
                np.empty(n), np.empty(n, dtype=np.int64),
                np.zeros((-(-n // RAYS_PER_TASK), KINDS + 2), dtype=np.int64), np.empty(n, dtype=np.int64))

    def _run(self, query: Query, bounds: np.ndarray, any_hit: bool):
        from whitted.accel.engine import walk

        n = len(query)
        arguments = self._arguments(query, bounds, any_hit)
        out_t, out_g, counts, ray_tests = arguments[-4:]
        walk_in_parallel(walk.walk_bundle, n, arguments)
        stats = query.stats
        if stats is not None:
            stats.note_structure(self.name, self.build_seconds, self.memory_bytes)
            total = counts.sum(axis=0)
            for code, kind in self.kind_names.items():
                if total[code]:
                    stats.tests[kind] += int(total[code])
            stats.traversal["nodes visited"] += int(total[NODES_VISITED])
            stats.traversal["bounding volume tests"] += int(total[BOX_TESTS])
            if stats.tests_per_ray is not None and n:
                np.add.at(stats.tests_per_ray, query.index, ray_tests)
        return out_t, out_g

    def first_hit(self, query: Query) -> Hits:
        """Lecture: "q = first point of intersection"; brute force's answer, to the bit."""
        t, gid = self._run(query, np.full(len(query), np.inf), False)
        hit = gid != NO_HIT
        g = np.where(hit, gid, 0)
        table = self.table
        group = np.where(hit, table.group_of[g] if table.count else 0, -1)
        prim = np.where(hit, g - table.offsets[np.maximum(group, 0)], -1)
        obj = np.where(hit, table.object_index[g] if table.count else 0, -1)
        return Hits(np.where(hit, t, np.inf), group, prim, obj)

    def any_hit(self, query: Query) -> np.ndarray:
        """Lecture: the shadow feeler; the object blocking each ray before t_max (-1: none)."""
        t_max = np.array(np.broadcast_to(np.asarray(query.t_max, dtype=np.float64), (len(query),)))
        _, gid = self._run(query, t_max, True)
        out = np.full(len(query), -1, dtype=np.int64)
        found = gid != NO_HIT
        out[found] = self.table.object_index[gid[found]]
        return out


def compiled_engine(groups):
    """The compiled engine for these groups, or None (with a one-line notice when numba is missing)."""
    why = unsupported(groups)
    if why:
        if not kernels.AVAILABLE and why.startswith("numba"):  # not when asked for (WHITTED_ENGINE=numpy)
            kernels.notice(f"{why}: tracing with numpy (same images, slower)")
        return None
    try:
        engine = CompiledBVH(groups)
        engine.any_hit(Query(np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]]), t_max=np.ones(1)))  # compile now, not mid-render
    except Exception as exc:  # noqa: BLE001 -- a routine numba cannot compile
        kernels.notice(f"the compiled engine failed ({type(exc).__name__}: {str(exc).splitlines()[0][:200]}); "
                       "tracing with numpy")
        return None
    return engine


def load_kernels() -> None:
    """Load (or compile) the kernels without running them: a worker process
    does so when it starts (trace/render.py), before its first bundle."""
    if kernels.wanted():
        return
    import numba

    from whitted.accel.engine import walk
    from whitted.geometry.sphere import SphereGroup

    engine = CompiledBVH([SphereGroup([[0.0, 0.0, 0.0]], [1.0], [0])])  # the build runs: serial, no threads
    query = Query(np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]]))
    walk.walk_bundle.compile(tuple(numba.typeof(a) for a in engine._arguments(query, np.ones(1), True)))
