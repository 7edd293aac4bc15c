"""Ray/polygon intersection (lecture: "Ray / Polygon Intersections": plane equation, then the inside test).

The ray meets the polygon's plane (:func:`whitted.geometry.plane.hit_distance_plane`);
the hit point is then tested against the polygon in 2D, in the polygon's
projection onto the coordinate plane that drops the dominant axis of its
normal (the projection keeps the shape, just squashed, so inside stays
inside).  Two inside tests are offered:

* :func:`inside_angle_sum`, the lecture's "summing all angles formed by taking
  lines from the intersection point to the vertices": the signed angles add
  up to +-2 pi inside and to 0 outside;
* :func:`inside_crossing`, the crossing-number (even-odd) test: a half-line
  from the point crosses the boundary an odd number of times when inside.

Both work for convex and concave polygons.  The plane comes from Newell's
method, which averages over all edges and so stays robust for concave and
nearly degenerate polygons.

Polygons of a group have different vertex counts; they are padded to the
largest count K by repeating their last vertex, so the padded edges have zero
length and change neither test (nor Newell's normal).  The inside test runs
once per vertex count present, on the polygons of that count, so a quad does
not pay for a 144-gon in the same group.

A polygon of many vertices (the SPD gears' 144-sided faces) does not pay for
all its edges either: the crossing test counts only edges that straddle the
line through the point, so the group cuts such a polygon into horizontal
bands and lists in each the edges that reach into it; a point is tested
against its band's edges only (:func:`inside_crossing_banded` per point in
the compiled engine, :func:`inside_crossing_bands` on arrays), by the same
per-edge formula :func:`edge_crosses` -- so with the same answer, bit for bit.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from whitted.geometry.base import PrimitiveGroup
from whitted.geometry.plane import hit_distance_plane
from whitted.kernels import jitable
from whitted.tessellation import newell_normal
from whitted.vector import dot, normalize, point_segment_distance


@jitable
def inside_angle_sum(points: np.ndarray, polygons: np.ndarray) -> np.ndarray:
    """Lecture's angle sum: points (M, 2) inside 2D polygons (M, K, 2)?"""
    # Lecture: sum the angles subtended at the point by consecutive vertices.
    px, py = points[..., 0], points[..., 1]
    total = 0.0 * px  # zeros, one per point
    k = polygons.shape[-2]
    for i in range(k):
        # a and b: from the point to vertex i and to the next one
        ax, ay = polygons[..., i, 0] - px, polygons[..., i, 1] - py
        bx, by = polygons[..., (i + 1) % k, 0] - px, polygons[..., (i + 1) % k, 1] - py
        cross = ax * by - ay * bx
        dotp = ax * bx + ay * by
        total += np.arctan2(cross, dotp)  # signed angle from a to b, in (-pi, pi]
    # +-2 pi (once round) inside, 0 outside: pi is the half-way mark.
    return np.abs(total) > np.pi


@jitable
def edge_crosses(px, py, ax, ay, bx, by):
    """Does the edge from (ax, ay) to (bx, by) cross the half-line from (px, py) towards +u?"""
    # The edge straddles the line v = py (half-open, so a vertex counts once).
    straddles = (ay > py) != (by > py)
    # u where the edge meets that line (by != ay wherever it straddles).
    u = ax + (py - ay) * (bx - ax) / np.where(straddles, by - ay, 1.0)
    return straddles & (px < u)


@jitable
def inside_crossing(points: np.ndarray, polygons: np.ndarray) -> np.ndarray:
    """Crossing number: points (M, 2) inside 2D polygons (M, K, 2)?"""
    # Crossing test: count edges crossed by the half-line from the point towards +u.
    px, py = points[..., 0], points[..., 1]
    crossings = 0.0 * px  # zeros, one per point
    k = polygons.shape[-2]
    for i in range(k):
        j = (i + 1) % k  # edge i: from vertex i to the next
        crossings += edge_crosses(px, py, polygons[..., i, 0], polygons[..., i, 1], polygons[..., j, 0],
                                  polygons[..., j, 1])
    # An odd number of crossings: inside.
    return crossings % 2.0 == 1.0


# -- bands: the crossing test over the edges near the point only ---------------
# Only an edge that straddles the line v = py can count.  A polygon of many
# vertices is cut, at build time, into horizontal bands of equal height; each
# band lists the edges whose v-range [min v, max v] meets it.  The band of a
# value v is ``band_of(v)``, a monotone function of v (a subtraction, a product
# by a positive number and a floor, each monotone in IEEE arithmetic), and an
# edge is listed in the bands from band_of(min v) to band_of(max v).  An edge
# that straddles v = py has min v <= py < max v, so band_of(min v) <= band_of(py)
# <= band_of(max v): it is listed in the point's band.  The crossing count over
# the band's edges is therefore the count over all edges, edge by edge the same
# formula (edge_crosses).  A point with py outside [min v, max v) of the whole
# polygon is straddled by no edge: outside, with no edge tested.  (numba
# compiles band_of without fast-math: the same IEEE operations, so the engine's
# band of a value is the build's.)
BAND_MIN_VERTICES = 16  # fewer vertices: all edges are as fast (measured: numpy breaks even near 14, compiled near 8)
BANDS_PER_EDGE = 1.0  # bands per edge of a banded polygon


@jitable
def band_of(v, lo, scale, bands):
    """The band (as a float) of the value v >= lo: floor((v - lo) * scale), at most bands - 1."""
    return np.minimum(np.floor((v - lo) * scale), bands - 1.0)


def crossing_bands(polygon: np.ndarray):
    """The bands of one 2D polygon (k, 2): ((lo, hi, scale), block), or None
    where its v-range is too thin to cut.  ``block`` (int64): the band count
    B, then B + 1 offsets (from the block's start) of the bands' edge lists,
    then the lists (edge i runs from vertex i to vertex i + 1, mod k)."""
    k = len(polygon)
    a_v, b_v = polygon[:, 1], np.roll(polygon[:, 1], -1)
    lo, hi = float(a_v.min()), float(a_v.max())
    bands = max(1, int(round(k * BANDS_PER_EDGE)))
    with np.errstate(divide="ignore", over="ignore"):
        scale = bands / (hi - lo) if hi > lo else np.inf
    if not np.isfinite(scale):
        return None
    edges = np.flatnonzero(a_v != b_v)  # a level edge never straddles
    first = band_of(np.minimum(a_v, b_v)[edges], lo, scale, bands).astype(np.int64)
    last = band_of(np.maximum(a_v, b_v)[edges], lo, scale, bands).astype(np.int64)
    n = last - first + 1
    start = np.cumsum(n) - n
    band = np.repeat(first - start, n) + np.arange(int(n.sum()))  # each listing's band
    listed = np.repeat(edges, n)[np.argsort(band, kind="stable")]
    offsets = 2 + bands + np.concatenate([[0], np.cumsum(np.bincount(band, minlength=bands))])
    return (lo, hi, scale), np.concatenate([[bands], offsets, listed]).astype(np.int64)


def polygon_bands(vertices_2d: np.ndarray, counts: np.ndarray, minimum: int = BAND_MIN_VERTICES):
    """Bands of the polygons with at least ``minimum`` vertices: per polygon
    the start of its block in one table (-1: no bands) and (lo, hi, scale); the table."""
    start = np.full(len(counts), -1, dtype=np.int64)
    v = np.zeros((len(counts), 3))
    blocks, size = [], 0
    for i in np.flatnonzero(counts >= minimum):  # building the group, not tracing
        made = crossing_bands(vertices_2d[i, : counts[i]])
        if made is not None:
            v[i], block = made
            start[i], size = size, size + len(block)
            blocks.append(block)
    table = np.concatenate(blocks) if blocks else np.zeros(0, dtype=np.int64)
    return start, v, table


@jitable
def inside_crossing_banded(px, py, polygon, band_v, block):
    """The crossing test of one point (px, py) in one banded 2D polygon (k, 2)
    (``band_v``, ``block``: its bands, from :func:`crossing_bands`), over the
    edges of the point's band only; :func:`inside_crossing`'s answer."""
    if not (py >= band_v[0] and py < band_v[1]):  # no edge straddles v = py (nor a NaN)
        return False
    b = int(band_of(py, band_v[0], band_v[2], block[0] * 1.0))
    k = polygon.shape[0]
    crossings = 0
    for j in range(block[1 + b], block[2 + b]):
        i = block[j]
        n = i + 1 if i + 1 < k else 0
        crossings += edge_crosses(px, py, polygon[i, 0], polygon[i, 1], polygon[n, 0], polygon[n, 1])
    return crossings % 2 == 1


def inside_crossing_bands(points, prims, vertices_2d, counts, band_start, band_v, table):
    """The crossing test of points (M, 2) in banded polygons ``prims`` (M,) of a
    group, on arrays: each point paired with the edges of its band, the pairs
    through :func:`edge_crosses`, the crossings counted per point."""
    px, py = points[:, 0], points[:, 1]
    lo, hi, scale = band_v[prims, 0], band_v[prims, 1], band_v[prims, 2]
    near = np.flatnonzero((py >= lo) & (py < hi))  # elsewhere no edge straddles v = py
    q, s = prims[near], band_start[prims[near]]
    b = band_of(py[near], lo[near], scale[near], table[s] * 1.0).astype(np.int64)
    first, stop = s + table[s + 1 + b], s + table[s + 2 + b]
    n = stop - first
    pair = np.repeat(np.arange(len(near)), n)  # the point of each (point, edge) pair
    edge = table[np.repeat(first - (np.cumsum(n) - n), n) + np.arange(int(n.sum()))]
    poly = q[pair]
    following = np.where(edge + 1 < counts[poly], edge + 1, 0)
    a, b2 = vertices_2d[poly, edge], vertices_2d[poly, following]
    crosses = edge_crosses(px[near][pair], py[near][pair], a[:, 0], a[:, 1], b2[:, 0], b2[:, 1])
    inside = np.zeros(len(points), dtype=bool)
    inside[near] = np.bincount(pair, weights=crosses, minlength=len(near)) % 2.0 == 1.0
    return inside


INSIDE_TESTS = {"crossing": inside_crossing, "angle_sum": inside_angle_sum}
_OWN_CROSSING = inside_crossing  # the bands stand in for it, not for a replacement (a student's)


def pad_vertices(polygons: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Pad polygons (k_i, 3) to one (P, K, 3) array by repeating each last vertex; also the counts."""
    counts = np.array([len(p) for p in polygons], dtype=np.int64)
    k = int(counts.max()) if len(polygons) else 3
    padded = np.empty((len(polygons), k, 3))
    for i, p in enumerate(polygons):  # building the group, not tracing
        padded[i, : len(p)] = p
        padded[i, len(p) :] = p[-1]
    return padded, counts


class PolygonGroup(PrimitiveGroup):
    """Planar polygons, convex or concave, of any vertex count (at least 3, non-zero area)."""

    kind = "polygon"

    def __init__(self, polygons: Sequence[np.ndarray], object_index, inside_test: str = "crossing"):
        if inside_test not in INSIDE_TESTS:
            raise ValueError(f"polygon test must be one of {sorted(INSIDE_TESTS)}, got {inside_test!r}")
        self.inside_test = inside_test
        polygons = [np.asarray(p, dtype=np.float64).reshape(-1, 3) for p in polygons]
        self.vertices, self.counts = pad_vertices(polygons)  # (P, K, 3), (P,)
        self.object_index = np.asarray(object_index, dtype=np.int64).reshape(-1)
        # Newell's plane: normal from the vertex order (right-hand rule), through the centroid.
        self.plane_normals = normalize(newell_normal(self.vertices))
        centroids = np.array([p.mean(axis=0) for p in polygons]).reshape(-1, 3)
        self.offsets = -dot(self.plane_normals, centroids)
        # The 2D projection: keep the two axes other than the dominant normal axis.
        dominant = np.argmax(np.abs(self.plane_normals), axis=1)
        self.axes = np.stack([(dominant + 1) % 3, (dominant + 2) % 3], axis=1)  # (P, 2)
        self.vertices_2d = np.take_along_axis(self.vertices, self.axes[:, None, :], axis=2)
        # the crossing test's bands, for the polygons of many vertices (band_start -1: none)
        self.band_start, self.band_v, self.band_table = polygon_bands(
            self.vertices_2d, self.counts, BAND_MIN_VERTICES if inside_test == "crossing" else np.inf)

    def hit_distance(self, origins, directions, prims, t_min=0.0):
        # Lecture: first the plane equation ...
        t = hit_distance_plane(origins, directions, self.plane_normals[prims], self.offsets[prims], t_min)
        # ... then, only where the plane is hit, the inside test in 2D.
        cand = np.flatnonzero(np.isfinite(t))
        p = prims[cand]
        points = origins[cand] + t[cand, None] * directions[cand]
        points_2d = np.take_along_axis(points, self.axes[p], axis=1)
        test, counts = INSIDE_TESTS[self.inside_test], self.counts[p]
        inside = np.empty(len(cand), dtype=bool)
        banded = self.band_start[p] >= 0
        if test is _OWN_CROSSING and banded.any():  # the project's own test: over the edges near each point
            sel = np.flatnonzero(banded)
            inside[sel] = inside_crossing_bands(points_2d[sel], p[sel], self.vertices_2d, self.counts,
                                                self.band_start, self.band_v, self.band_table)
            counts = np.where(banded, 0, counts)
        for k in np.unique(counts[counts > 0]):  # one pass per vertex count: no polygon pays for the largest
            sel = np.flatnonzero(counts == k)
            inside[sel] = test(points_2d[sel], self.vertices_2d[:, :k][p[sel]])
        t[cand[~inside]] = np.inf
        return t

    def normals(self, points, prims):
        # Newell's normal: from the vertex order by the right-hand rule.
        n = self.plane_normals[prims]
        return n, n

    def edge_distance(self, points, directions, prims):
        # distance in the polygon's plane from the hit point to the nearest edge
        v = self.vertices[prims]  # (M, K, 3), padded edges have zero length
        nxt = np.roll(v, -1, axis=1)
        return np.min(point_segment_distance(points[:, None, :], v, nxt), axis=1)

    def bounds(self):
        # The box around the vertices.
        return self.vertices.min(axis=1), self.vertices.max(axis=1)
