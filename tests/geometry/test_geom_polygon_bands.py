"""The crossing test over bands (whitted.geometry.polygon): the edges near the point only, the same answer.

* every edge that straddles v = py is listed in the band of py (the reason the
  banded count is the full count), on random concave polygons and on the
  values where it could go wrong: the vertices' own v, the bands' boundaries
  and the floats next to them, the polygon's lowest and highest v;
* the banded test on arrays (the numpy path), per point in Python and per
  point compiled (the engine's) all equal inside_crossing over all edges;
* a group's hit distances are the same with bands and without.
"""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from whitted import kernels
from whitted.geometry import polygon
from whitted.geometry.polygon import (PolygonGroup, band_of, crossing_bands, inside_crossing, inside_crossing_banded,
                                      inside_crossing_bands)

FAST = settings(max_examples=25, deadline=None, database=None)


def concave_polygon(rng, k, teeth):
    """A star-shaped polygon of k vertices: random radii (concave almost always), or gear teeth;
    vertices rounded to a coarse grid now and then, so that many share a v (level edges, equal v)."""
    angles = np.sort(rng.uniform(0, 2 * np.pi, k)) if not teeth else np.linspace(0, 2 * np.pi, k, endpoint=False)
    radii = np.where(np.arange(k) % 4 < 2, 1.0, 0.8) if teeth else rng.uniform(0.2, 1.0, k)
    poly = np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=-1) * rng.uniform(0.01, 100.0)
    if rng.random() < 0.5:
        poly = np.round(poly * 8) / 8
    return poly + rng.uniform(-50, 50, 2)


def awkward_points(rng, poly, bands_v, block, m):
    """The vertices, points on the values of v where a band could be wrong, and random points."""
    lo, hi, scale = bands_v
    edges = np.arange(block[0] + 1) / scale + lo  # the band boundaries, as near as floats get
    margin_u, margin_v = np.ptp(poly[:, 0]) * 0.1, (hi - lo) * 0.1
    v = np.concatenate([edges, np.nextafter(edges, -np.inf), np.nextafter(edges, np.inf),
                        [lo, hi, np.nextafter(lo, -np.inf), np.nextafter(hi, np.inf)],
                        rng.choice(poly[:, 1], m), rng.uniform(lo - margin_v, hi + margin_v, m)])
    u = rng.uniform(poly[:, 0].min() - margin_u, poly[:, 0].max() + margin_u, len(v))
    mid_u = (poly[:, 0] + np.roll(poly[:, 0], -1)) / 2  # each edge's middle, at the v of either end
    ends = np.concatenate([np.stack([mid_u, poly[:, 1]], axis=-1), np.stack([mid_u, np.roll(poly[:, 1], -1)], -1)])
    return np.concatenate([poly, ends, np.stack([u, v], axis=-1)])


@FAST
@given(st.integers(0, 2**32 - 1), st.integers(3, 200), st.booleans())
def test_bands_list_every_straddling_edge_and_the_count_is_the_same(seed, k, teeth):
    rng = np.random.default_rng(seed)
    poly = concave_polygon(rng, k, teeth)
    made = crossing_bands(poly)
    assert made is not None
    bands_v, block = made
    points = awkward_points(rng, poly, bands_v, block, 400)
    nxt = np.roll(poly, -1, axis=0)
    lo, hi, scale = bands_v
    for py in points[:, 1]:  # the reason: an edge that can count is listed in the point's band
        straddling = np.flatnonzero((poly[:, 1] > py) != (nxt[:, 1] > py))
        if not (lo <= py < hi):
            assert len(straddling) == 0
            continue
        b = int(band_of(py, lo, scale, float(block[0])))
        assert set(straddling) <= set(block[block[1 + b]: block[2 + b]].tolist())
    expected = inside_crossing(points, np.broadcast_to(poly, (len(points), k, 2)))
    assume(0 < expected.sum() < len(points))  # a polygon the grid rounded flat has no inside to compare
    got = inside_crossing_bands(points, np.zeros(len(points), dtype=np.int64), poly[None], np.array([k]),
                                np.array([0]), np.array([bands_v]), block)
    np.testing.assert_array_equal(got, expected)
    one_by_one = [inside_crossing_banded(px, py, poly, np.array(bands_v), block) for px, py in points[:60]]
    np.testing.assert_array_equal(one_by_one, expected[:60])


@pytest.mark.skipif(not kernels.AVAILABLE, reason=kernels.REASON)
def test_the_compiled_banded_test_is_inside_crossing():
    from numba import njit

    @njit
    def banded_each(points, poly, bands_v, block):
        out = np.empty(points.shape[0], dtype=np.bool_)
        for r in range(points.shape[0]):
            out[r] = inside_crossing_banded(points[r, 0], points[r, 1], poly, bands_v, block)
        return out

    rng = np.random.default_rng(11)
    for k, teeth in ((16, False), (57, False), (144, True), (200, False)):
        poly = concave_polygon(rng, k, teeth)
        bands_v, block = crossing_bands(poly)
        points = awkward_points(rng, poly, bands_v, block, 5000)
        points[-3:] = [[np.nan, 0.0], [0.0, np.nan], [np.inf, -np.inf]]
        with np.errstate(invalid="ignore"):  # 0 * inf: the reference's zeros
            expected = inside_crossing(points, np.broadcast_to(poly, (len(points), k, 2)))
        np.testing.assert_array_equal(banded_each(points, poly, np.array(bands_v), block), expected)


def test_a_group_hits_the_same_with_bands_and_without(monkeypatch):
    rng = np.random.default_rng(5)
    shapes = []
    for k in (4, 12, 16, 40, 144, 3, 100):  # small ones (no bands) between the banded ones
        poly = concave_polygon(rng, k, k == 144) / 50
        tilt = rng.normal(size=3)
        shapes.append(np.column_stack([poly, poly @ tilt[:2] * 0.3 + tilt[2]]))  # a tilted plane
    banded = PolygonGroup(shapes, np.arange(len(shapes)))
    assert (banded.band_start >= 0).tolist() == [k >= polygon.BAND_MIN_VERTICES for k in banded.counts]
    monkeypatch.setattr(polygon, "BAND_MIN_VERTICES", 10**9)
    plain = PolygonGroup(shapes, np.arange(len(shapes)))
    assert (plain.band_start < 0).all()
    n = 40000
    prims = rng.integers(0, len(shapes), n)
    lo, hi = banded.bounds()
    targets = rng.uniform(lo[prims] - 0.1, hi[prims] + 0.1)
    origins = targets + rng.normal(size=(n, 3)) * 3
    directions = targets - origins
    t_banded = banded.hit_distance(origins, directions, prims)
    assert np.isfinite(t_banded[banded.counts[prims] >= 16]).sum() > 1000
    np.testing.assert_array_equal(t_banded, plain.hit_distance(origins, directions, prims))
