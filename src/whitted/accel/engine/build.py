"""A flat BVH built with the binned surface area heuristic, compiled (numba).

The lecture's BVH (:mod:`whitted.accel.bvh`) prices every split position
along the sorted primitives; here, as in production renderers, the centres
of a node's primitives are dropped into :data:`BINS` bins per axis and only
the bin boundaries are priced -- the same heuristic,

    cost(split) = C_TRAVERSAL + (area(L) n_L + area(R) n_R) / area(node),

against ``n`` for a leaf, in time linear in the node's size.  A million
triangles build in a second or two.

The tree is stored flat, in arrays a compiled walk reads directly:

* ``node_lo``, ``node_hi`` (N, 3): the node's box;
* ``node_first`` (N,): for an inner node the index of its first child (the
  second follows it); for a leaf the start of its primitives in ``order``;
* ``node_count`` (N,): 0 for an inner node, else the number of primitives;
* ``order`` (P,): primitive indices, leaf by leaf.
"""

from __future__ import annotations

import numpy as np

from whitted.kernels import compiled

BINS = 16  # bins per axis
C_TRAVERSAL = 1.0  # a node visit, in primitive tests (as in the lecture's BVH)
MAX_LEAF = 8  # a leaf never holds more primitives (unless they cannot be told apart)


@compiled()
def _area(lo0, lo1, lo2, hi0, hi1, hi2):
    e0, e1, e2 = max(hi0 - lo0, 0.0), max(hi1 - lo1, 0.0), max(hi2 - lo2, 0.0)
    return 2.0 * (e0 * e1 + e1 * e2 + e2 * e0)


@compiled()
def build_flat_bvh(lo, hi):
    """Binned-SAH BVH over boxes lo/hi (P, 3); returns the flat arrays and the depth.

    Nodes are made depth first, left before right.  The primitives' boxes are
    kept in ``order``'s order (``plo``, ``phi``), so each node reads its range
    front to back; a node's box and the box of its primitives' centres are
    gathered while its parent partitions (for the root, by one pass), and one
    pass over a node's primitives fills the bins of all three axes."""
    p = lo.shape[0]
    order = np.arange(p)
    max_nodes = max(2 * p - 1, 1)
    node_lo = np.empty((max_nodes, 3))
    node_hi = np.empty((max_nodes, 3))
    node_first = np.zeros(max_nodes, dtype=np.int64)
    node_count = np.zeros(max_nodes, dtype=np.int64)
    if p == 0:
        node_lo[0] = 0.0
        node_hi[0] = 0.0
        return node_lo[:1], node_hi[:1], node_first[:1], node_count[:1], order, 0
    plo = lo.copy()
    phi = hi.copy()
    # work stack: node, start, end, depth; and the node's box and centres' box (lo 3, hi 3, centre lo 3, hi 3)
    stack = np.empty((128, 4), dtype=np.int64)
    boxes = np.empty((128, 12))
    stack[0, 0], stack[0, 1], stack[0, 2], stack[0, 3] = 0, 0, p, 0
    _bounds(plo, phi, 0, p, boxes[0])
    sp = 1
    n_nodes = 1
    depth_max = 0
    bin_lo = np.empty((3, BINS, 3))
    bin_hi = np.empty((3, BINS, 3))
    bin_n = np.empty((3, BINS), dtype=np.int64)
    right_area = np.empty(BINS)
    right_n = np.empty(BINS, dtype=np.int64)
    scale = np.empty(3)
    box = np.empty(12)  # this node's
    left_box = np.empty(12)
    right_box = np.empty(12)
    while sp > 0:
        sp -= 1
        node, start, end, depth = stack[sp, 0], stack[sp, 1], stack[sp, 2], stack[sp, 3]
        box[:] = boxes[sp]
        depth_max = max(depth_max, depth)
        n = end - start
        blo0, blo1, blo2, bhi0, bhi1, bhi2 = box[0], box[1], box[2], box[3], box[4], box[5]
        node_lo[node, 0], node_lo[node, 1], node_lo[node, 2] = blo0, blo1, blo2
        node_hi[node, 0], node_hi[node, 1], node_hi[node, 2] = bhi0, bhi1, bhi2
        best_cost, best_axis, best_bin = np.inf, -1, -1
        if n > 1:
            parent_area = max(_area(blo0, blo1, blo2, bhi0, bhi1, bhi2), 1e-300)
            for a in range(3):  # the axes along which the centres spread, and their bins' scale
                extent = box[9 + a] - box[6 + a]
                scale[a] = BINS / extent if extent > 0.0 else 0.0
            bin_lo[:] = np.inf
            bin_hi[:] = -np.inf
            bin_n[:] = 0
            for i in range(start, end):  # one pass fills the bins of every axis
                l0, l1, l2, h0, h1, h2 = plo[i, 0], plo[i, 1], plo[i, 2], phi[i, 0], phi[i, 1], phi[i, 2]
                for a in range(3):
                    if scale[a] == 0.0:
                        continue
                    b = _bin_of(plo, phi, i, a, box, scale)
                    bin_n[a, b] += 1
                    bin_lo[a, b, 0] = min(bin_lo[a, b, 0], l0)
                    bin_lo[a, b, 1] = min(bin_lo[a, b, 1], l1)
                    bin_lo[a, b, 2] = min(bin_lo[a, b, 2], l2)
                    bin_hi[a, b, 0] = max(bin_hi[a, b, 0], h0)
                    bin_hi[a, b, 1] = max(bin_hi[a, b, 1], h1)
                    bin_hi[a, b, 2] = max(bin_hi[a, b, 2], h2)
            for a in range(3):
                if scale[a] == 0.0:
                    continue
                # sweep from the right: area and count of bins b.. BINS-1
                rlo0, rlo1, rlo2 = np.inf, np.inf, np.inf
                rhi0, rhi1, rhi2 = -np.inf, -np.inf, -np.inf
                cnt = 0
                for b in range(BINS - 1, 0, -1):
                    cnt += bin_n[a, b]
                    rlo0, rlo1, rlo2 = min(rlo0, bin_lo[a, b, 0]), min(rlo1, bin_lo[a, b, 1]), min(rlo2, bin_lo[a, b, 2])
                    rhi0, rhi1, rhi2 = max(rhi0, bin_hi[a, b, 0]), max(rhi1, bin_hi[a, b, 1]), max(rhi2, bin_hi[a, b, 2])
                    right_n[b] = cnt
                    right_area[b] = _area(rlo0, rlo1, rlo2, rhi0, rhi1, rhi2) if cnt else 0.0
                # sweep from the left; split between bin b-1 and bin b
                llo0, llo1, llo2 = np.inf, np.inf, np.inf
                lhi0, lhi1, lhi2 = -np.inf, -np.inf, -np.inf
                cnt = 0
                for b in range(1, BINS):
                    cnt += bin_n[a, b - 1]
                    llo0, llo1, llo2 = (min(llo0, bin_lo[a, b - 1, 0]), min(llo1, bin_lo[a, b - 1, 1]),
                                        min(llo2, bin_lo[a, b - 1, 2]))
                    lhi0, lhi1, lhi2 = (max(lhi0, bin_hi[a, b - 1, 0]), max(lhi1, bin_hi[a, b - 1, 1]),
                                        max(lhi2, bin_hi[a, b - 1, 2]))
                    if cnt == 0 or right_n[b] == 0:
                        continue
                    left_area = _area(llo0, llo1, llo2, lhi0, lhi1, lhi2)
                    cost = C_TRAVERSAL + (left_area * cnt + right_area[b] * right_n[b]) / parent_area
                    if cost < best_cost:
                        best_cost, best_axis, best_bin = cost, a, b
        split = best_axis >= 0 and not (n <= MAX_LEAF and n <= best_cost)
        if not split and n > MAX_LEAF:
            split = True  # too many for a leaf: halve the list (centres coincide)
            best_axis = -1
        if not split:
            node_first[node] = start
            node_count[node] = n
            continue
        if best_axis >= 0:
            # partition order[start:end] by bin (the boxes with it), gathering each side's boxes
            a = best_axis
            _empty_box(left_box)
            _empty_box(right_box)
            i, j = start, end - 1
            while i <= j:
                if _bin_of(plo, phi, i, a, box, scale) < best_bin:
                    _grow(left_box, plo, phi, i)
                    i += 1
                else:
                    order[i], order[j] = order[j], order[i]
                    for c in range(3):
                        plo[i, c], plo[j, c] = plo[j, c], plo[i, c]
                        phi[i, c], phi[j, c] = phi[j, c], phi[i, c]
                    _grow(right_box, plo, phi, j)
                    j -= 1
            mid = i
        else:
            mid = start + n // 2
            _bounds(plo, phi, start, mid, left_box)
            _bounds(plo, phi, mid, end, right_box)
        left = n_nodes
        n_nodes += 2
        node_first[node] = left
        node_count[node] = 0
        if sp + 2 > stack.shape[0]:
            bigger = np.empty((2 * stack.shape[0], 4), dtype=np.int64)
            bigger[:sp] = stack[:sp]
            stack = bigger
            bigger_boxes = np.empty((2 * boxes.shape[0], 12))
            bigger_boxes[:sp] = boxes[:sp]
            boxes = bigger_boxes
        stack[sp, 0], stack[sp, 1], stack[sp, 2], stack[sp, 3] = left + 1, mid, end, depth + 1
        boxes[sp] = right_box
        stack[sp + 1, 0], stack[sp + 1, 1], stack[sp + 1, 2], stack[sp + 1, 3] = left, start, mid, depth + 1
        boxes[sp + 1] = left_box
        sp += 2
    return (node_lo[:n_nodes].copy(), node_hi[:n_nodes].copy(), node_first[:n_nodes].copy(),
            node_count[:n_nodes].copy(), order, depth_max)


@compiled()
def _centre(plo, phi, i, a):
    return 0.5 * (plo[i, a] + phi[i, a])


@compiled()
def _bin_of(plo, phi, i, a, box, scale):
    """The bin along axis ``a`` of primitive ``i``'s centre, in the node whose centres' box is
    ``box[6:12]`` (``scale``: bins per unit along each axis)."""
    return min(int((_centre(plo, phi, i, a) - box[6 + a]) * scale[a]), BINS - 1)


@compiled()
def _empty_box(box):
    box[0:3] = np.inf
    box[3:6] = -np.inf
    box[6:9] = np.inf
    box[9:12] = -np.inf


@compiled()
def _grow(box, plo, phi, i):
    """Grow ``box`` (lo, hi, centre lo, centre hi) by primitive ``i``'s box and centre."""
    for c in range(3):
        box[c] = min(box[c], plo[i, c])
        box[3 + c] = max(box[3 + c], phi[i, c])
        centre = _centre(plo, phi, i, c)
        box[6 + c] = min(box[6 + c], centre)
        box[9 + c] = max(box[9 + c], centre)


@compiled()
def _bounds(plo, phi, start, end, box):
    """``box`` = the boxes and centres of primitives start..end-1."""
    _empty_box(box)
    for i in range(start, end):
        _grow(box, plo, phi, i)
