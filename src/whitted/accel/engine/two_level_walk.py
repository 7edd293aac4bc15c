"""The two-level walk, compiled (numba): see :mod:`whitted.accel.engine.two_level`.

Each level is walked by the one-level engine's own per-ray walk
(:func:`whitted.accel.engine.walk._walk`, which calls the geometry routines
at its leaves); this module adds the top level over the instances and, at
each instance, the transform step (:func:`whitted.geometry.transform.transform_ray`).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from whitted.accel.engine.kinds import BOX_TESTS, INSTANCE_TESTS, KINDS, NO_HIT, NODES_VISITED, RAYS_PER_TASK
from whitted.accel.engine.walk import _walk, enter_box, push_children
from whitted.geometry.transform import transform_ray
from whitted.kernels import compiled



@njit(inline="always")
def _level(ranges, nodes, unbounded, level):
    """Level ``level``'s tree and plane list: slices of the concatenated arrays."""
    node_lo, node_hi, node_first, node_count, order = nodes
    a, b, c, d, e, f = (ranges[level, 0], ranges[level, 1], ranges[level, 2], ranges[level, 3], ranges[level, 4],
                        ranges[level, 5])
    return (node_lo[a:b], node_hi[a:b], node_first[a:b], node_count[a:b], order[c:d]), unbounded[e:f]


@njit(inline="always")
def _into_instance(row, e, o, d, t_min, bound, any_hit, entry_level, entry_inverse, ranges, nodes, unbounded, kind,
                   local, data, stack_node, stack_t, scratch, counts):
    """The ray in entry e's group space (the transform step), walked through
    the group's level up to ``bound``: (t, member gid in the level; NO_HIT: none)."""
    m = entry_inverse
    o2, d2 = transform_ray((m[e, 0, 0], m[e, 0, 1], m[e, 0, 2]), (m[e, 1, 0], m[e, 1, 1], m[e, 1, 2]),
                           (m[e, 2, 0], m[e, 2, 1], m[e, 2, 2]), m[e, 0, 3], m[e, 1, 3], m[e, 2, 3], o, d)
    counts[row, INSTANCE_TESTS] += 1
    level = entry_level[e]
    tree, planes = _level(ranges, nodes, unbounded, level)
    node_lo, node_hi, node_first, node_count, order = tree
    t, g = _walk(row, o2, d2, t_min, bound, any_hit, node_lo, node_hi, node_first, node_count, order, planes, kind,
                 local, data, stack_node, stack_t, scratch, counts)
    if g == NO_HIT:
        return t, g
    return t, g - ranges[level, 6]


@njit(inline="always")
def _test_instances(row, entries, start, stop, o, d, t_min, any_hit, best_t, best_g, best_m, entry_gid, entry_level,
                    entry_inverse, ranges, nodes, unbounded, kind, local, data, stack_node, stack_t, scratch, counts):
    """The instances entries[start:stop], each searched up to the nearest hit
    so far: the best (t, scene gid, member gid) and whether a feeler is done.
    A hit at the same t goes to the lower scene gid, as in brute force."""
    for j in range(start, stop):
        e = entries[j]
        t, m = _into_instance(row, e, o, d, t_min, best_t, any_hit, entry_level, entry_inverse, ranges, nodes,
                              unbounded, kind, local, data, stack_node, stack_t, scratch, counts)
        if m != NO_HIT and (t < best_t or (t == best_t and entry_gid[e] < best_g)):
            best_t, best_g, best_m = t, entry_gid[e], m
            if any_hit:
                return best_t, best_g, best_m, True
    return best_t, best_g, best_m, False


@njit(inline="always")
def _walk_two_level(row, o, d, t_min, bound, any_hit, top, top_unbounded, entry_gid, entry_level, entry_inverse,
                    ranges, nodes, unbounded, kind, local, data, top_node, top_t, stack_node, stack_t, scratch,
                    counts):
    """One ray: (t, scene gid, member gid or -1) of its nearest hit before
    ``bound``, or for a feeler of the first blocker found."""
    (lo0, hi0, first0, count0, order0), planes = _level(ranges, nodes, unbounded, 0)  # level 0: the scene's own
    best_t, best_g = _walk(row, o, d, t_min, bound, any_hit, lo0, hi0, first0, count0, order0, planes, kind, local,
                           data, stack_node, stack_t, scratch, counts)
    best_m = -1
    if any_hit and best_g != NO_HIT:
        return best_t, best_g, best_m
    # instances without a box (a plane in the group): every ray
    best_t, best_g, best_m, done = _test_instances(row, top_unbounded, 0, top_unbounded.shape[0], o, d, t_min, any_hit,
                                                   best_t, best_g, best_m, entry_gid, entry_level, entry_inverse,
                                                   ranges, nodes, unbounded, kind, local, data, stack_node, stack_t,
                                                   scratch, counts)
    if done:
        return best_t, best_g, best_m
    node_lo, node_hi, node_first, node_count, order = top
    if order.shape[0] == 0:
        return best_t, best_g, best_m
    inv = (1.0 / d[0], 1.0 / d[1], 1.0 / d[2])
    t_near, t_far = enter_box(o, inv, node_lo, node_hi, 0)
    counts[row, BOX_TESTS] += 1
    if not (t_near <= t_far and t_far >= 0.0 and t_near <= best_t):
        return best_t, best_g, best_m
    top_node[0], top_t[0] = 0, max(t_near, 0.0)
    sp = 1
    while sp > 0:  # the top level front to back, as walk._walk walks a level
        sp -= 1
        node = top_node[sp]
        if top_t[sp] > best_t:
            continue
        counts[row, NODES_VISITED] += 1
        count = node_count[node]
        if count > 0:  # a leaf: its instances, each walked in its own space up to the nearest hit so far
            start = node_first[node]
            best_t, best_g, best_m, done = _test_instances(row, order, start, start + count, o, d, t_min, any_hit,
                                                           best_t, best_g, best_m, entry_gid, entry_level,
                                                           entry_inverse, ranges, nodes, unbounded, kind, local, data,
                                                           stack_node, stack_t, scratch, counts)
            if done:
                return best_t, best_g, best_m
            continue
        sp = push_children(row, o, inv, node_lo, node_hi, node_first[node], best_t, top_node, top_t, sp, counts)
    return best_t, best_g, best_m


@compiled(parallel=True, error_model="numpy", nogil=True)
def walk_two_level_bundle(origins, directions, t_min, bounds, any_hit, top, top_unbounded, top_stack, entry_gid,
                          entry_level, entry_inverse, ranges, nodes, unbounded, kind, local, data, stack_size,
                          out_t, out_g, out_member, counts, ray_tests):
    """Every ray of a bundle, RAYS_PER_TASK per task in parallel; counters as walk.walk_bundle's,
    with the instance tests in column INSTANCE_TESTS."""
    n = origins.shape[0]
    tasks = (n + RAYS_PER_TASK - 1) // RAYS_PER_TASK
    for task in prange(tasks):
        top_node = np.empty(top_stack, dtype=np.int64)
        top_t = np.empty(top_stack)
        stack_node = np.empty(stack_size, dtype=np.int64)
        stack_t = np.empty(stack_size)
        scratch = np.empty((3, 3))
        for i in range(task * RAYS_PER_TASK, min(n, (task + 1) * RAYS_PER_TASK)):
            o = (origins[i, 0], origins[i, 1], origins[i, 2])
            d = (directions[i, 0], directions[i, 1], directions[i, 2])
            before = counts[task, INSTANCE_TESTS]
            for k in range(KINDS):
                before += counts[task, k]
            t, g, m = _walk_two_level(task, o, d, t_min, bounds[i], any_hit, top, top_unbounded, entry_gid,
                                      entry_level, entry_inverse, ranges, nodes, unbounded, kind, local, data,
                                      top_node, top_t, stack_node, stack_t, scratch, counts)
            out_t[i], out_g[i], out_member[i] = t, g, m
            after = counts[task, INSTANCE_TESTS]
            for k in range(KINDS):
                after += counts[task, k]
            ray_tests[i] = after - before
