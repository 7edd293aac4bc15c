"""An octree, traversed front to back (``--accel octree``).

Lecture: "Space Subdivision ... kD-Trees, Oct-Trees, BSP Trees.  Basically
we know where in space the ray is ... check it for an intersection.  If it
fails ... jump to the next piece of space along the path of the ray."
(Glassner's octree, 1984.)

A cubic cell holding more than :data:`MAX_LEAF` primitives is cut at its
centre into eight octants, down to :data:`MAX_DEPTH` levels; a primitive goes
into every octant its (padded) box overlaps.

Front to back: the three planes through a cell's centre cut the ray's
interval in the cell at three parameters, and the octants it passes through
come in the order of those crossings (the parametric traversal of Revelles,
Urena and Lastra, 2000).  That is the kd-tree's split-plane step applied
three times -- x, then y, then z -- so the octree is stored as a kd-tree
whose planes are always the centres (three levels per octree level) and
walked by :class:`whitted.accel.kdtree.KdTree`'s traversal.  Empty octants
are leaves the ray passes without testing anything ("empty cells").
"""

from __future__ import annotations

import numpy as np

from whitted.accel.kdtree import KdTree

MAX_LEAF = 8
MAX_DEPTH = 8


def build_octree(lo: np.ndarray, hi: np.ndarray, gids: np.ndarray, root_lo: np.ndarray, root_hi: np.ndarray):
    """Octree over primitives with boxes lo/hi, as kd-tree arrays (axis, split,
    child, leaf ranges, leaf primitives, depth in planes)."""
    axis, split, child, leaf_start, leaf_count, leaf_prims = [], [], [], [], [], []
    n_leaf = 0
    cells = 0
    depth_max = 0

    def node(a=-1, s=0.0):
        axis.append(a); split.append(s); child.append([-1, -1]); leaf_start.append(0); leaf_count.append(0)
        return len(axis) - 1

    def fill_leaf(i, idx):
        nonlocal n_leaf
        axis[i], leaf_start[i], leaf_count[i] = -1, n_leaf, len(idx)
        leaf_prims.append(gids[idx])
        n_leaf += len(idx)

    def leaf(idx):
        i = node()
        fill_leaf(i, idx)
        return i

    root = node()
    pending = [(root, np.arange(len(gids)), root_lo, root_hi, 0)]
    while pending:  # cells of the octree, not rays
        slot, idx, clo, chi, depth = pending.pop()
        cells += 1
        depth_max = max(depth_max, depth)
        if len(idx) <= MAX_LEAF or depth >= MAX_DEPTH:
            fill_leaf(slot, idx)
            continue
        mid = 0.5 * (clo + chi)
        plo, phi = lo[idx], hi[idx]
        # the cell's three centre planes: x at the slot, y below it, z below those
        axis[slot], split[slot] = 0, float(mid[0])
        for bx in (0, 1):
            in_x = (plo[:, 0] < mid[0]) if bx == 0 else (phi[:, 0] > mid[0])
            y_node = node(1, float(mid[1]))
            child[slot][bx] = y_node
            for by in (0, 1):
                in_y = in_x & ((plo[:, 1] < mid[1]) if by == 0 else (phi[:, 1] > mid[1]))
                z_node = node(2, float(mid[2]))
                child[y_node][by] = z_node
                for bz in (0, 1):
                    inside = in_y & ((plo[:, 2] < mid[2]) if bz == 0 else (phi[:, 2] > mid[2]))
                    upper = np.array([bx, by, bz], dtype=bool)
                    olo, ohi = np.where(upper, mid, clo), np.where(upper, chi, mid)
                    if not inside.any():
                        child[z_node][bz] = leaf(idx[:0])  # an empty octant
                        continue
                    octant = node()
                    child[z_node][bz] = octant
                    pending.append((octant, idx[inside], olo, ohi, depth + 1))
    return (np.array(axis, dtype=np.int64), np.array(split), np.array(child, dtype=np.int64),
            np.array(leaf_start, dtype=np.int64), np.array(leaf_count, dtype=np.int64),
            np.concatenate(leaf_prims) if leaf_prims else np.zeros(0, dtype=np.int64), 3 * depth_max), cells


class Octree(KdTree):
    """Octree over the bounded primitives (walked as centre planes, front to back)."""

    name = "octree"

    def build(self):
        t = self.table
        gids = t.bounded
        lo, hi = t.scene_box(gids)
        # cubic cells: the root is the cube around the scene's box
        half = 0.5 * float(np.max(hi - lo))
        centre = 0.5 * (lo + hi)
        self.root_lo, self.root_hi = centre - half, centre + half
        arrays, self.cells = build_octree(t.lo[gids], t.hi[gids], gids, self.root_lo, self.root_hi)
        self._set_tree(*arrays)

    def describe(self):
        leaves = int(self.is_leaf.sum())
        return (f"{self.cells} cells, {leaves} leaves ({int(self.empty.sum())} empty), depth {self.depth // 3}, "
                f"{len(self.leaf_prims) / max(len(self.table.bounded), 1):.1f} leaves per primitive")
