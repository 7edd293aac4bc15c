"""Front-to-back traversal of a tree, for a whole bundle of rays at once.

Used by the bounding volume hierarchy, the octree and the kd-tree.  Every ray
has its own stack of pending entries (node, t_enter, t_exit).  One step of
the loop pops one entry for *every* ray still going, so the Python loop runs
over steps of the descent, never over rays:

* an entry that starts beyond the ray's nearest hit so far is dropped
  (for a feeler: beyond the light) -- the pruning that makes a tree pay;
* a leaf turns into (ray, primitive) pairs, tested by the groups' own
  routine; the nearest hit is kept (a feeler stops at its first blocker);
* an inner node asks the structure for the children the ray enters, nearest
  first, and pushes them so that the nearest is popped next.

The structure supplies ``expand`` (children of inner nodes) and the leaves'
primitive lists; this module does the rest.
"""

from __future__ import annotations

import numpy as np

from whitted.accel.core import NO_HIT, Accelerated, Bundle, Nearest, expand_ranges, ray_box


class TreeTraversal(Accelerated):
    """An intersector over a tree whose nodes are numbered 0 (root) .. N-1.

    Subclasses set, in ``build()``: ``is_leaf`` (N,) bool, ``leaf_start``
    and ``leaf_count`` (N,) into ``leaf_prims`` (gids), ``root_lo`` /
    ``root_hi`` (the box of the whole tree), ``stack_size`` (entries a
    ray can have pending at once), and implement ``expand``.
    """

    def expand(self, bundle: Bundle, rays: np.ndarray, nodes: np.ndarray, t0: np.ndarray, t1: np.ndarray,
               bound: np.ndarray, stats):
        """Children of inner ``nodes`` that rays ``rays`` enter between t0 and
        min(t1, bound): arrays (k, C) of child node, entry t and exit t, sorted
        nearest first, with child -1 in the unused slots (which come last)."""
        raise NotImplementedError

    def _tree_arrays(self):
        return [self.is_leaf, self.leaf_start, self.leaf_count, self.leaf_prims]

    @property
    def memory_bytes(self) -> int:
        return self.table.nbytes + sum(a.nbytes for a in self._tree_arrays())

    # -- the walk -------------------------------------------------------
    def _walk(self, bundle: Bundle, rays: np.ndarray, bound: np.ndarray, best: Nearest | None, stats):
        """Traverse for rays ``rays``.  With ``best`` (first hit), ``bound`` is
        best.t and shrinks as hits are found; without (feelers), ``bound`` is
        t_max and the gid of the first blocker found is returned per ray."""
        m = len(rays)
        blocker = np.full(m, NO_HIT, dtype=np.int64)
        if m == 0:
            return blocker
        o, inv = bundle.origins[rays], bundle.inv[rays]
        t_near, t_far = ray_box(o, inv, self.root_lo, self.root_hi)
        enter = (t_near <= t_far) & (t_far >= 0.0) & (t_near <= bound[rays])
        if stats is not None:
            stats.traversal["bounding volume tests"] += m
        size = self.stack_size
        stack_node = np.empty((m, size), dtype=np.int64)
        stack_t0 = np.empty((m, size))
        stack_t1 = np.empty((m, size))
        stack_node[:, 0] = 0
        stack_t0[:, 0] = np.maximum(t_near, 0.0)
        stack_t1[:, 0] = t_far
        sp = enter.astype(np.int64)  # entries pending per ray
        live = np.flatnonzero(enter)  # positions in `rays`
        visited = 0
        while len(live):  # steps of the descent, all rays at once
            sp[live] -= 1
            top = sp[live]
            node, t0, t1 = stack_node[live, top], stack_t0[live, top], stack_t1[live, top]
            r = rays[live]
            # prune: the entry starts beyond the nearest hit (or the light)
            keep = t0 <= bound[r]
            if not keep.all():
                live, node, t0, t1, r = live[keep], node[keep], t0[keep], t1[keep], r[keep]
            visited += len(live)
            leaf = self.is_leaf[node]
            if leaf.any():
                self._leaves(bundle, live[leaf], r[leaf], node[leaf], bound, best, blocker, sp, stats)
            inner = ~leaf
            if inner.any():
                li, ri = live[inner], r[inner]
                child, c0, c1 = self.expand(bundle, ri, node[inner], t0[inner], t1[inner], bound[ri], stats)
                self._push(li, child, c0, c1, sp, stack_node, stack_t0, stack_t1)
            live = live[sp[live] > 0]
        if stats is not None:
            stats.traversal["nodes visited"] += visited
        return blocker

    def _leaves(self, bundle, live, r, node, bound, best, blocker, sp, stats):
        """Test the primitives of the leaves popped by rays r."""
        owner, pos = expand_ranges(self.leaf_start[node], self.leaf_count[node])
        rr = r[owner]
        gids = self.leaf_prims[pos]
        t = self.table.hit_distance(bundle.origins, bundle.directions, rr, gids, bundle.t_min, stats)
        if best is not None:
            best.offer(rr, t, gids)
        else:
            hit = t < bound[rr]
            who = live[owner[hit]]
            blocker[who] = gids[hit]
            sp[who] = 0  # a feeler stops at its first blocker

    @staticmethod
    def _push(live, child, c0, c1, sp, stack_node, stack_t0, stack_t1):
        """Push each ray's children, farthest first, so the nearest is popped next."""
        h = np.count_nonzero(child >= 0, axis=1)
        base = sp[live]
        for j in range(child.shape[1]):  # child slots (2 or 8), not rays
            sel = np.flatnonzero(j < h)
            if len(sel) == 0:
                break
            rows, at = live[sel], base[sel] + h[sel] - 1 - j
            stack_node[rows, at] = child[sel, j]
            stack_t0[rows, at] = c0[sel, j]
            stack_t1[rows, at] = c1[sel, j]
        sp[live] = base + h

    # -- the two questions ----------------------------------------------
    def nearest(self, bundle, rays, best, stats):
        self._walk(bundle, rays, best.t, best, stats)

    def blocked(self, bundle, rays, t_max, stats):
        return self._walk(bundle, rays, t_max, None, stats)


class BoxTree(TreeTraversal):
    """A tree whose inner nodes hold the boxes of up to C children (BVH: 2,
    octree: 8): ``child`` (N, C) (-1: none), ``child_lo`` / ``child_hi``
    (N, C, 3)."""

    def _tree_arrays(self):
        return super()._tree_arrays() + [self.child, self.child_lo, self.child_hi]

    def expand(self, bundle, rays, nodes, t0, t1, bound, stats):
        child = self.child[nodes]
        o = bundle.origins[rays][:, None, :]
        inv = bundle.inv[rays][:, None, :]
        t_near, t_far = ray_box(o, inv, self.child_lo[nodes], self.child_hi[nodes])
        ok = (child >= 0) & (t_near <= t_far) & (t_far >= 0.0) & (t_near <= bound[:, None])
        if stats is not None:
            stats.traversal["bounding volume tests"] += int(np.count_nonzero(child >= 0))
        # nearest first; NaN sorts last, so the children not entered go to the end
        key = np.where(ok, t_near, np.nan)
        order = np.argsort(key, axis=1)
        ok = np.take_along_axis(ok, order, axis=1)
        child = np.where(ok, np.take_along_axis(child, order, axis=1), -1)
        c0 = np.maximum(np.take_along_axis(t_near, order, axis=1), 0.0)
        c1 = np.take_along_axis(t_far, order, axis=1)
        return child, c0, c1
