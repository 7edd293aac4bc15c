"""The compiled BVH walk: one ray at a time, the rays of a bundle in parallel (numba ``prange``).

What a graphics engineer writes in C: a per-ray stack of (node, entry t),
nearest child first, a node dropped when it starts beyond the nearest hit so
far (for a feeler: beyond the light), and at a leaf the primitives' own
intersection routines -- the very functions of :mod:`whitted.geometry` that
the numpy tracer calls on arrays, here compiled for one pair (see
:mod:`whitted.kernels`).  Ties go to the lowest ``gid`` (group, then
primitive), as in brute force, so the image is brute force's.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from whitted.accel.engine.kinds import (BOX, BOX_HI, BOX_LO, BOX_TESTS, CONE, CONE_AXES, CONE_BASE_RADII, CONE_BASES,
                                        CONE_HEIGHTS, CONE_SLOPES, KINDS, NO_HIT, NODES_VISITED, PLANE, PLANE_NORMALS,
                                        PLANE_OFFSETS, POLYGON_ANGLE_SUM, POLYGON_AXES, POLYGON_BAND_START,
                                        POLYGON_BAND_TABLE, POLYGON_BAND_V, POLYGON_COUNTS, POLYGON_CROSSING,
                                        POLYGON_NORMALS, POLYGON_OFFSETS, POLYGON_VERTICES, RAYS_PER_TASK,
                                        SPHERE_CENTERS, SPHERE_GEOMETRIC, SPHERE_QUADRATIC, SPHERE_RADII, TRIANGLE,
                                        TRIANGLE_V0, TRIANGLE_V1, TRIANGLE_V2)
from whitted.geometry.box import hit_distance_box
from whitted.geometry.cone import hit_distance_cone
from whitted.geometry.plane import hit_distance_plane
from whitted.geometry.polygon import edge_crosses, inside_angle_sum, inside_crossing, inside_crossing_banded
from whitted.geometry.sphere import hit_distance_geometric, hit_distance_quadratic
from whitted.geometry.triangle import hit_distance_triangles
from whitted.kernels import compiled

# the routine each kind calls, for the engine's "is it the project's own?" check
ROUTINES = {
    SPHERE_QUADRATIC: (hit_distance_quadratic,),
    SPHERE_GEOMETRIC: (hit_distance_geometric,),
    TRIANGLE: (hit_distance_triangles,),
    PLANE: (hit_distance_plane,),
    POLYGON_CROSSING: (hit_distance_plane, inside_crossing, inside_crossing_banded, edge_crosses),
    POLYGON_ANGLE_SUM: (hit_distance_plane, inside_angle_sum),
    BOX: (hit_distance_box,),
    CONE: (hit_distance_cone,),
}


@njit(inline="always")
def _row(a, k):
    return (a[k, 0], a[k, 1], a[k, 2])


@njit(inline="always")
def hit_one(kind, k, o, d, t_min, data, scratch):
    """t of ray (o, d) with primitive k of its kind, by the geometry routine (inf: no hit).

    ``data``: the kinds' arrays (kinds.DATA), each picked where it is used,
    ``data[SPHERE_RADII][k]``, rather than unpacked: numba counts a
    reference for each array a variable holds, and those counts, taken and
    dropped at every test, cost a quarter to two fifths of the walk's time.  ``scratch``
    (3, 3): room for the routines that index their vectors (``v[..., axis]``)
    and so take small arrays rather than tuples."""
    if kind == SPHERE_QUADRATIC:
        return hit_distance_quadratic(o, d, _row(data[SPHERE_CENTERS], k), data[SPHERE_RADII][k], t_min)
    if kind == SPHERE_GEOMETRIC:
        return hit_distance_geometric(o, d, _row(data[SPHERE_CENTERS], k), data[SPHERE_RADII][k], t_min)
    if kind == TRIANGLE:
        return hit_distance_triangles(o, d, _row(data[TRIANGLE_V0], k), _row(data[TRIANGLE_V1], k),
                                      _row(data[TRIANGLE_V2], k), t_min)
    if kind == PLANE:
        return hit_distance_plane(o, d, _row(data[PLANE_NORMALS], k), data[PLANE_OFFSETS][k], t_min)
    if kind == CONE:
        return hit_distance_cone(o, d, _row(data[CONE_BASES], k), _row(data[CONE_AXES], k), data[CONE_HEIGHTS][k],
                                 data[CONE_BASE_RADII][k], data[CONE_SLOPES][k], t_min)
    if kind == BOX:
        oa, da = scratch[0], scratch[1]
        oa[0], oa[1], oa[2] = o
        da[0], da[1], da[2] = d
        return hit_distance_box(oa, da, data[BOX_LO][k], data[BOX_HI][k], t_min)
    # a polygon, as PolygonGroup.hit_distance: the plane first, then (if it is hit)
    # the inside test in 2D, on the two axes of the projection, with the polygon's own vertex count
    t = hit_distance_plane(o, d, _row(data[POLYGON_NORMALS], k), data[POLYGON_OFFSETS][k], t_min)
    if not np.isfinite(t):
        return t
    a0, a1 = data[POLYGON_AXES][k, 0], data[POLYGON_AXES][k, 1]
    p2 = scratch[2, :2]  # the hit point o + t d on the projection's two axes
    p2[0] = o[a0] + t * d[a0]
    p2[1] = o[a1] + t * d[a1]
    polygon = data[POLYGON_VERTICES][k, : data[POLYGON_COUNTS][k]]
    start = data[POLYGON_BAND_START][k]
    if kind == POLYGON_CROSSING and start >= 0:  # a polygon of many vertices: the edges of the point's band
        inside = inside_crossing_banded(p2[0], p2[1], polygon, data[POLYGON_BAND_V][k],
                                        data[POLYGON_BAND_TABLE][start:])
    elif kind == POLYGON_CROSSING:
        inside = inside_crossing(p2, polygon)
    else:
        inside = inside_angle_sum(p2, polygon)
    return t if inside else np.inf


@njit(inline="always")
def _better(t, g, best_t, best_g, any_hit):
    """Does the hit (t, g) beat the best so far?  Nearest: the smaller t, then
    the lower gid; a feeler: any t before the bound (the light)."""
    if any_hit:
        return t < best_t
    return t < best_t or (t == best_t and t < np.inf and g < best_g)


@njit(inline="always")
def _test_list(row, gids, start, stop, o, d, t_min, any_hit, best_t, best_g, kind, local, data, scratch, counts):
    """Test the ray against primitives gids[start:stop] (counted in
    ``counts[row]``): the best (t, gid) so far, and whether the walk is done
    (a feeler found a blocker)."""
    for j in range(start, stop):
        g = gids[j]
        t = hit_one(kind[g], local[g], o, d, t_min, data, scratch)
        counts[row, kind[g]] += 1
        if _better(t, g, best_t, best_g, any_hit):
            best_t, best_g = t, g
            if any_hit:
                return best_t, best_g, True
    return best_t, best_g, False


@njit(inline="always")
def enter_box(o, inv, lo, hi, node):
    """Slab test of the ray against a node's box, conservative as the numpy
    structures' (a ray lying in a slab's plane counts as inside that slab):
    (t_near, t_far)."""
    t_near, t_far = -np.inf, np.inf
    for a in range(3):
        t0 = (lo[node, a] - o[a]) * inv[a]
        t1 = (hi[node, a] - o[a]) * inv[a]
        if t0 == t0 and t1 == t1:  # NaN (0 * inf): this slab does not constrain the ray
            t_near = max(t_near, min(t0, t1))
            t_far = min(t_far, max(t0, t1))
    return t_near, t_far


@njit(inline="always")
def _walk(row, o, d, t_min, bound, any_hit, node_lo, node_hi, node_first, node_count, order, unbounded, kind, local,
          data, stack_node, stack_t, scratch, counts):
    """Walk one ray: (t, gid) of its nearest hit before ``bound``, or, for a
    feeler (``any_hit``), of the first primitive found before ``bound``;
    tests and nodes counted in ``counts[row]``.  The tree's arrays come one by
    one (unpacked by the caller once for many rays: see hit_one on counted references)."""
    inv = (1.0 / d[0], 1.0 / d[1], 1.0 / d[2])
    best_t, best_g = bound, NO_HIT
    # planes: every ray tests them
    best_t, best_g, done = _test_list(row, unbounded, 0, unbounded.shape[0], o, d, t_min, any_hit, best_t, best_g,
                                      kind, local, data, scratch, counts)
    if done:
        return best_t, best_g
    if order.shape[0] == 0:
        return best_t, best_g
    t_near, t_far = enter_box(o, inv, node_lo, node_hi, 0)
    counts[row, BOX_TESTS] += 1
    if not (t_near <= t_far and t_far >= 0.0 and t_near <= best_t):
        return best_t, best_g
    stack_node[0], stack_t[0] = 0, max(t_near, 0.0)
    sp = 1
    while sp > 0:
        sp -= 1
        node = stack_node[sp]
        if stack_t[sp] > best_t:  # starts beyond the nearest hit (or the light): prune
            continue
        counts[row, NODES_VISITED] += 1
        count = node_count[node]
        if count > 0:  # a leaf: its primitives, by their own routines
            start = node_first[node]
            best_t, best_g, done = _test_list(row, order, start, start + count, o, d, t_min, any_hit, best_t, best_g,
                                              kind, local, data, scratch, counts)
            if done:
                return best_t, best_g
            continue
        sp = push_children(row, o, inv, node_lo, node_hi, node_first[node], best_t, stack_node, stack_t, sp, counts)
    return best_t, best_g


@njit(inline="always")
def push_children(row, o, inv, node_lo, node_hi, left, best_t, stack_node, stack_t, sp, counts):
    """An inner node (children ``left``, ``left + 1``): both children's boxes
    tested, those the ray meets before ``best_t`` pushed, the nearer on top
    (walked first); returns the new stack size."""
    n0, f0 = enter_box(o, inv, node_lo, node_hi, left)
    n1, f1 = enter_box(o, inv, node_lo, node_hi, left + 1)
    counts[row, BOX_TESTS] += 2
    ok0 = n0 <= f0 and f0 >= 0.0 and n0 <= best_t
    ok1 = n1 <= f1 and f1 >= 0.0 and n1 <= best_t
    if ok0 and ok1:
        near, far, tn, tf = (left, left + 1, n0, n1) if n0 <= n1 else (left + 1, left, n1, n0)
        stack_node[sp], stack_t[sp] = far, max(tf, 0.0)
        stack_node[sp + 1], stack_t[sp + 1] = near, max(tn, 0.0)
        sp += 2
    elif ok0:
        stack_node[sp], stack_t[sp] = left, max(n0, 0.0)
        sp += 1
    elif ok1:
        stack_node[sp], stack_t[sp] = left + 1, max(n1, 0.0)
        sp += 1
    return sp


@compiled(parallel=True, error_model="numpy", nogil=True)
def walk_bundle(origins, directions, t_min, bounds, any_hit, tree, stack_size, unbounded, kind, local, data,
                out_t, out_g, counts, ray_tests):
    """Walk every ray of a bundle (in parallel, RAYS_PER_TASK rays per task; without Python's lock,
    so that bundles in several threads walk side by side).
    ``counts`` (tasks, KINDS + 2): tests by kind, nodes and box tests of each
    task; ``ray_tests`` (N,): the primitive tests of each ray."""
    n = origins.shape[0]
    tasks = (n + RAYS_PER_TASK - 1) // RAYS_PER_TASK
    node_lo, node_hi, node_first, node_count, order = tree
    for task in prange(tasks):
        stack_node = np.empty(stack_size, dtype=np.int64)
        stack_t = np.empty(stack_size)
        scratch = np.empty((3, 3))
        for i in range(task * RAYS_PER_TASK, min(n, (task + 1) * RAYS_PER_TASK)):
            o = (origins[i, 0], origins[i, 1], origins[i, 2])
            d = (directions[i, 0], directions[i, 1], directions[i, 2])
            before = 0
            for k in range(KINDS):
                before += counts[task, k]
            t, g = _walk(task, o, d, t_min, bounds[i], any_hit, node_lo, node_hi, node_first, node_count, order,
                         unbounded, kind, local, data, stack_node, stack_t, scratch, counts)
            out_t[i], out_g[i] = t, g
            for k in range(KINDS):
                before -= counts[task, k]
            ray_tests[i] = -before
