"""Rasterization (lecture pipeline: "Rasterization"): triangles in window
coordinates to fragments, with colour attributes and depth evaluated at
pixel centres.

For each triangle, every pixel of its bounding box (clamped to the region,
normally the viewport) is a candidate; the three *edge functions*
``E(p) = (b - a) x (p - a)`` at the pixel centre say whether it is inside.
The candidates of many triangles are tested at once: triangles go in
batches whose bounding boxes hold about ``budget`` pixels together, and
within a batch every (triangle, pixel) pair is one array element.

* Fill rule: a centre exactly on an edge belongs to the triangle on one
  side only, as if it were moved by an infinitesimal (e, e^2) -- OpenGL's
  and Direct3D's "top-left" kind of rule.  Each edge's function is computed
  from its end points in a fixed (lexicographic) order, so two triangles
  sharing an edge get exactly opposite values: a mesh is drawn without gaps
  and without any pixel drawn twice.
* Both windings are rasterized (culling happens before, in the pipeline).
* Depth is interpolated linearly in window coordinates (z/w is affine on
  the screen); attributes perspective-correctly: barycentrics ``l_i`` on the
  screen become ``(l_i / w_i) / sum_j (l_j / w_j)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DEFAULT_BUDGET = 1 << 19  # candidate (triangle, pixel) pairs per batch


@dataclass
class Fragments:
    """Fragments in the order they were generated (triangle by triangle):
    the triangle, window pixel (x, y), window depth z, and the
    perspective-correct barycentrics of the pixel centre in the triangle."""

    tri: np.ndarray  # (n,) int
    x: np.ndarray  # (n,) int
    y: np.ndarray  # (n,) int
    z: np.ndarray  # (n,) float
    bary: np.ndarray  # (n, 3)

    def __len__(self) -> int:
        return len(self.tri)

    def take(self, index) -> "Fragments":
        return Fragments(self.tri[index], self.x[index], self.y[index], self.z[index], self.bary[index])

    @classmethod
    def empty(cls) -> "Fragments":
        i = np.zeros(0, dtype=np.int64)
        return cls(i, i.copy(), i.copy(), np.zeros(0), np.zeros((0, 3)))


def signed_area2(window: np.ndarray) -> np.ndarray:
    """Twice the signed area of triangles (T, 3, >=2) in window coordinates:
    > 0 counter-clockwise (with y up)."""
    x, y = window[..., 0], window[..., 1]
    return (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (x[:, 2] - x[:, 0]) * (y[:, 1] - y[:, 0])


def _edge_setup(window: np.ndarray, area2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per triangle and edge k (the edge opposite vertex k, from vertex k+1 to
    k+2): the coefficients of its edge function turned so that inside is
    positive, ``F_k(x, y) = A_k x + B_k y + C_k`` as (T, 9) = (A, B, C), and
    the tie rule (T, 3) for centres exactly on the edge.

    The function is set up from the edge's end points in lexicographic order
    and then multiplied by +-1, so the two triangles sharing an edge get
    exactly opposite functions."""
    x, y = window[..., 0], window[..., 1]
    a = np.array([1, 2, 0])
    b = np.array([2, 0, 1])
    ax, ay, bx, by = x[:, a], y[:, a], x[:, b], y[:, b]
    swap = (ax > bx) | ((ax == bx) & (ay > by))
    px, py = np.where(swap, bx, ax), np.where(swap, by, ay)
    dx, dy = np.where(swap, ax, bx) - px, np.where(swap, ay, by) - py
    # E = dx (y - py) - dy (x - px) from the canonical start, turned to the
    # edge's own direction and then to the counter-clockwise triangle's
    orient = np.sign(area2)[:, None]
    sign = np.where(swap, -1.0, 1.0) * orient
    coef = np.concatenate([-dy * sign, dx * sign, (dy * px - dx * py) * sign], axis=1)
    ex, ey = orient * (bx - ax), orient * (by - ay)
    tie = (ey < 0.0) | ((ey == 0.0) & (ex > 0.0))  # where (e, e^2) moves an edge point inside
    return coef, tie


def bounding_boxes(window: np.ndarray, region: tuple[int, int, int, int]):
    """Inclusive pixel ranges [x0, x1] x [y0, y1] of the pixels whose centres
    may lie in each triangle, clamped to the region (x, y, w, h)."""
    rx, ry, rw, rh = region
    x, y = window[..., 0], window[..., 1]
    # pixel i has its centre at i + 0.5
    x0 = np.maximum(np.ceil(x.min(axis=1) - 0.5), rx).astype(np.int64)
    x1 = np.minimum(np.floor(x.max(axis=1) - 0.5), rx + rw - 1).astype(np.int64)
    y0 = np.maximum(np.ceil(y.min(axis=1) - 0.5), ry).astype(np.int64)
    y1 = np.minimum(np.floor(y.max(axis=1) - 0.5), ry + rh - 1).astype(np.int64)
    return x0, x1, y0, y1


def row_spans(tris, coef, x0, x1, y0, y1):
    """For every pixel row of every triangle's bounding box: the triangle,
    the row y and a span [xs, xe] of pixels that holds all the row's pixels
    whose centres are inside (solved from the three edge functions at the
    row's centre line, one pixel wider on each side against rounding)."""
    heights = y1[tris] - y0[tris] + 1
    t = np.repeat(tris, heights)
    y = y0[t] + np.arange(len(t)) - np.repeat(np.cumsum(heights) - heights, heights)
    cy = y + 0.5
    lo = x0[t].astype(np.float64)
    hi = x1[t].astype(np.float64)
    c = coef[t]
    for k in range(3):  # each edge bounds the span on one side: A x + (B cy + C) >= 0
        a, rest = c[:, k], c[:, 3 + k] * cy + c[:, 6 + k]
        with np.errstate(divide="ignore", invalid="ignore"):
            bound = -rest / a - 0.5  # the pixel whose centre is on the edge
        lo = np.where(a > 0.0, np.maximum(lo, np.floor(bound) - 1.0), lo)
        hi = np.where(a < 0.0, np.minimum(hi, np.ceil(bound) + 1.0), hi)
        hi = np.where((a == 0.0) & (rest < 0.0), lo - 1.0, hi)  # an edge parallel to the row, row outside
    return t, y, lo.astype(np.int64), hi.astype(np.int64)


def rasterize_triangles(window: np.ndarray, inv_w: np.ndarray | None, region: tuple[int, int, int, int],
                        budget: int = DEFAULT_BUDGET) -> Fragments:
    """Fragments of triangles ``window`` (T, 3, 3: x, y in pixels, z depth)
    inside ``region`` (x, y, w, h), in triangle order.  ``inv_w`` (T, 3) is
    1/w of each vertex for perspective-correct barycentrics (None: affine,
    as for an orthographic view).  Zero-area triangles give no fragments.

    Candidates are the pixels of each bounding-box row between bounds
    solved from the edge functions (scan-line spans), so a large triangle
    tests little more than its own pixels; the exact edge test then decides."""
    window = np.asarray(window, dtype=np.float64).reshape(-1, 3, 3)
    n_tri = len(window)
    if inv_w is None:
        inv_w = np.ones((n_tri, 3))
    area2 = signed_area2(window)
    x0, x1, y0, y1 = bounding_boxes(window, region)
    live = np.flatnonzero((area2 != 0.0) & (x1 >= x0) & (y1 >= y0) & np.isfinite(area2))
    if len(live) == 0:
        return Fragments.empty()
    coef, tie = _edge_setup(window, area2)
    t_row, y_row, xs, xe = row_spans(live, coef, x0, x1, y0, y1)
    sizes = np.maximum(xe - xs + 1, 0)
    cum = np.cumsum(sizes)
    out = []
    start = 0
    while start < len(sizes):  # batches of rows, not pixels
        before = cum[start - 1] if start else 0
        end = max(int(np.searchsorted(cum, before + budget, side="right")), start + 1)
        rows = slice(start, end)
        out.append(_rasterize_batch(t_row[rows], y_row[rows], xs[rows], sizes[rows], coef, tie,
                                    window[..., 2], inv_w))
        start = end
    return Fragments(*(np.concatenate([f[k] for f in out]) for k in range(5)))


def _rasterize_batch(t_row, y_row, xs, sizes, coef, tie, z, inv_w):
    total = int(sizes.sum())
    t = np.repeat(t_row, sizes)
    x = np.repeat(xs, sizes) + (np.arange(total) - np.repeat(np.cumsum(sizes) - sizes, sizes))
    y = np.repeat(y_row, sizes)
    cx, cy = x + 0.5, y + 0.5
    c = coef[t]  # (n, 9)
    # the three edge functions at the pixel centres, positive inside
    e = c[:, 0:3] * cx[:, None] + c[:, 3:6] * cy[:, None] + c[:, 6:9]
    inside = np.all((e > 0.0) | ((e == 0.0) & tie[t]), axis=1)
    keep = np.flatnonzero(inside)
    t, x, y, e = t[keep], x[keep], y[keep], e[keep]
    screen = e / e.sum(axis=1, keepdims=True)  # screen-space barycentrics
    depth = (screen * z[t]).sum(axis=1)
    persp = screen * inv_w[t]
    bary = persp / persp.sum(axis=1, keepdims=True)
    return t, x, y, depth, bary
