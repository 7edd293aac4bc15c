"""Clipping (lecture pipeline: between projection and the viewport mapping).

Triangles are clipped in homogeneous clip coordinates against planes
``c . (x, y, z, w) >= 0`` -- the view volume's six, -w <= x, y, z <= w --
by the Sutherland-Hodgman rule, one plane at a time and every triangle of a
pass at once: a triangle with all three vertices inside is kept, one with
none is dropped, one with one vertex inside becomes a triangle, one with two
becomes a quad, split in two.  Winding is kept, so front and back faces
stay what they were.

New vertices are interpolated linearly in clip coordinates, which is what
keeps attributes perspective-correct.  Instead of carrying every attribute
through, a clipped triangle carries the barycentric coordinates of its
corners in the triangle it came from (``source_bary``) and that triangle's
index (``parent``).  Points on an edge shared by two triangles are computed
from the edge's end points in a fixed order, so both triangles get the same
bits and no crack opens.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# The view volume's planes, c . (x, y, z, w) >= 0.
NEAR = np.array([0.0, 0.0, 1.0, 1.0])
FAR = np.array([0.0, 0.0, -1.0, 1.0])
LEFT = np.array([1.0, 0.0, 0.0, 1.0])
RIGHT = np.array([-1.0, 0.0, 0.0, 1.0])
BOTTOM = np.array([0.0, 1.0, 0.0, 1.0])
TOP = np.array([0.0, -1.0, 0.0, 1.0])
VIEW_VOLUME = (NEAR, FAR, LEFT, RIGHT, BOTTOM, TOP)


@dataclass
class ClippedTriangles:
    clip: np.ndarray  # (T, 3, 4) clip coordinates
    source_bary: np.ndarray  # (T, 3, 3) each corner's barycentrics in its parent triangle
    parent: np.ndarray  # (T,) the input triangle each came from, in input order

    def __len__(self) -> int:
        return len(self.parent)


def _edge_points(p, q, bp, bq, dp, dq):
    """The points where edges p-q (clip coordinates (n, 4), barycentrics
    (n, 3), plane distances (n,)) cross the plane, computed from the end
    point that comes first lexicographically so that both triangles sharing
    an edge get identical bits."""
    diff = p - q
    nonzero = diff != 0.0
    first = np.argmax(nonzero, axis=1)
    swap = diff[np.arange(len(p)), first] > 0.0  # p > q: start from q
    a = np.where(swap[:, None], q, p)
    b = np.where(swap[:, None], p, q)
    ba = np.where(swap[:, None], bq, bp)
    bb = np.where(swap[:, None], bp, bq)
    da = np.where(swap, dq, dp)
    db = np.where(swap, dp, dq)
    t = (da / (da - db))[:, None]
    return a + t * (b - a), ba + t * (bb - ba)


def clip_against_plane(tri: ClippedTriangles, plane: np.ndarray) -> ClippedTriangles:
    """One Sutherland-Hodgman pass: the parts of the triangles with
    ``plane . v >= 0``."""
    v, b, parent = tri.clip, tri.source_bary, tri.parent
    d = v @ plane  # (T, 3)
    inside = d >= 0.0
    n_in = inside.sum(axis=1)
    out_v, out_b, out_p = [v[n_in == 3]], [b[n_in == 3]], [parent[n_in == 3]]

    # one vertex inside: rotate it to corner 0 -> (v0, v0-v1 point, v0-v2 point)
    one = np.flatnonzero(n_in == 1)
    if len(one):
        k = np.argmax(inside[one], axis=1)
        order = (k[:, None] + np.arange(3)[None, :]) % 3
        vv, bb, dd = v[one[:, None], order], b[one[:, None], order], d[one[:, None], order]
        p01, b01 = _edge_points(vv[:, 0], vv[:, 1], bb[:, 0], bb[:, 1], dd[:, 0], dd[:, 1])
        p02, b02 = _edge_points(vv[:, 0], vv[:, 2], bb[:, 0], bb[:, 2], dd[:, 0], dd[:, 2])
        out_v.append(np.stack([vv[:, 0], p01, p02], axis=1))
        out_b.append(np.stack([bb[:, 0], b01, b02], axis=1))
        out_p.append(parent[one])
    # two vertices inside: rotate the outside one to corner 0 -> quad (p01, v1, v2, p20)
    two = np.flatnonzero(n_in == 2)
    if len(two):
        k = np.argmin(inside[two], axis=1)
        order = (k[:, None] + np.arange(3)[None, :]) % 3
        vv, bb, dd = v[two[:, None], order], b[two[:, None], order], d[two[:, None], order]
        p01, b01 = _edge_points(vv[:, 0], vv[:, 1], bb[:, 0], bb[:, 1], dd[:, 0], dd[:, 1])
        p20, b20 = _edge_points(vv[:, 2], vv[:, 0], bb[:, 2], bb[:, 0], dd[:, 2], dd[:, 0])
        out_v += [np.stack([p01, vv[:, 1], vv[:, 2]], axis=1), np.stack([p01, vv[:, 2], p20], axis=1)]
        out_b += [np.stack([b01, bb[:, 1], bb[:, 2]], axis=1), np.stack([b01, bb[:, 2], b20], axis=1)]
        out_p += [parent[two], parent[two]]
    return ClippedTriangles(np.concatenate(out_v), np.concatenate(out_b), np.concatenate(out_p))


def clip_triangles(clip: np.ndarray, planes=VIEW_VOLUME) -> ClippedTriangles:
    """Clip triangles (T, 3, 4) in clip coordinates against ``planes``
    (the whole view volume by default; at least the near plane is needed
    so that every vertex has w > 0).  The result is sorted by parent, so
    the triangles keep the order they were submitted in."""
    clip = np.asarray(clip, dtype=np.float64).reshape(-1, 3, 4)
    n = len(clip)
    tri = ClippedTriangles(clip, np.broadcast_to(np.eye(3), (n, 3, 3)).copy(), np.arange(n))
    for plane in planes:
        if len(tri) == 0:
            break
        tri = clip_against_plane(tri, np.asarray(plane, dtype=np.float64))
    order = np.argsort(tri.parent, kind="stable")
    return ClippedTriangles(tri.clip[order], tri.source_bary[order], tri.parent[order])
