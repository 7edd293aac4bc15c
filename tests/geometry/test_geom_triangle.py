"""Ray/triangle (Möller–Trumbore), interpolated vertex normals, and agreement with the polygon routine."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from whitted.geometry.polygon import PolygonGroup
from whitted.geometry.triangle import TriangleGroup, barycentrics, hit_distance_triangles

FAST = settings(max_examples=30, deadline=None, database=None)
V0, V1, V2 = np.array([0, 0, 0.0]), np.array([1, 0, 0.0]), np.array([0, 1, 0.0])


def flat():
    return TriangleGroup([V0], [V1], [V2], [4])


def t_of(g, o, d, t_min=0.0):
    d = np.asarray(d, float) / np.linalg.norm(d)
    return g.hit_distance(np.array([o], float), d[None], np.array([0]), t_min)[0]


def test_hit_both_sides_and_normal():
    g = flat()
    assert t_of(g, (0.25, 0.25, 1), (0, 0, -1)) == pytest.approx(1.0)
    assert t_of(g, (0.25, 0.25, -2), (0, 0, 1)) == pytest.approx(2.0)
    assert t_of(g, (0, 0, 1), (0.25, 0.25, -1)) == pytest.approx(np.sqrt(1 + 2 * 0.25**2))
    geo, shade = g.normals(np.array([[0.25, 0.25, 0]]), np.array([0]))
    np.testing.assert_allclose(geo, [[0, 0, 1]])
    np.testing.assert_array_equal(shade, geo)
    lo, hi = g.bounds()
    np.testing.assert_array_equal(lo, [[0, 0, 0]])
    np.testing.assert_array_equal(hi, [[1, 1, 0]])


def test_misses():
    g = flat()
    assert t_of(g, (0.6, 0.6, 1), (0, 0, -1)) == np.inf  # beyond the hypotenuse
    assert t_of(g, (-0.1, 0.5, 1), (0, 0, -1)) == np.inf
    assert t_of(g, (0.25, 0.25, 1), (0, 0, 1)) == np.inf  # behind
    assert t_of(g, (0.25, 0.25, 1), (1, 0, 0)) == np.inf  # parallel
    assert t_of(g, (-1, 0.25, 0), (1, 0, 0)) == np.inf  # in the plane, across it
    assert t_of(g, (0.25, 0.25, 1), (0, 0, -1), t_min=1.5) == np.inf


def test_interpolated_vertex_normals():
    n = np.array([[[0, 0, 1], [1, 0, 1], [0, 1, 1]]], float)  # normalised by the group
    g = TriangleGroup([V0], [V1], [V2], [0], vertex_normals=n)
    pts = np.array([[0, 0, 0], [1, 0, 0], [1 / 3, 1 / 3, 0]], float)
    geo, shade = g.normals(pts, np.zeros(3, int))
    np.testing.assert_allclose(geo, [[0, 0, 1]] * 3)
    expected = [[0, 0, 1], [1 / np.sqrt(2), 0, 1 / np.sqrt(2)]]
    np.testing.assert_allclose(shade[:2], expected, atol=1e-15)
    mean = n[0] / np.linalg.norm(n[0], axis=1, keepdims=True)
    mean = mean.sum(0) / np.linalg.norm(mean.sum(0))
    np.testing.assert_allclose(shade[2], mean)
    # Vertex normals that cancel fall back to the face normal, never NaN.
    g = TriangleGroup([V0], [V1], [V2], [0], vertex_normals=[[[0, 0, 1], [0, 0, -1], [0, 0, 1]]])
    _, shade = g.normals(np.array([[0.5, 0, 0]]), np.array([0]))
    np.testing.assert_allclose(shade, [[0, 0, 1]])


def test_barycentrics():
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.2, 0.3, 0]], float)
    w = barycentrics(pts, *(np.tile(v, (4, 1)) for v in (V0, V1, V2)))
    np.testing.assert_allclose(w, [[1, 0, 0], [0, 1, 0], [0, 0, 1], [0.5, 0.2, 0.3]], atol=1e-15)


@FAST
@given(st.integers(0, 2**32 - 1), st.floats(0.01, 100))
def test_agrees_with_polygon_routine(seed, scale):
    rng = np.random.default_rng(seed)
    m = 3000
    v = rng.uniform(-scale, scale, (m, 3, 3))
    # Rays through random points near each triangle (barycentrics in [-0.3, 1.3]).
    w = rng.uniform(-0.3, 1.3, (m, 2))
    target = v[:, 0] + w[:, :1] * (v[:, 1] - v[:, 0]) + w[:, 1:] * (v[:, 2] - v[:, 0])
    o = target + rng.normal(size=(m, 3)) * scale
    d = (target - o) / np.linalg.norm(target - o, axis=1, keepdims=True)
    prims = np.arange(m)
    tt = hit_distance_triangles(o, d, v[:, 0], v[:, 1], v[:, 2])
    polygons = PolygonGroup(list(v), prims)
    tp = polygons.hit_distance(o, d, prims)
    # Leave out targets near an edge (in barycentric terms) and near-grazing rays.
    bary = np.stack([1 - w.sum(1), w[:, 0], w[:, 1]], axis=1)
    clear = (np.abs(bary).min(axis=1) > 1e-6) & (
        np.abs(np.einsum("ij,ij->i", d, polygons.plane_normals)) > 1e-6
    )
    np.testing.assert_array_equal(np.isinf(tt[clear]), np.isinf(tp[clear]))
    hit = clear & np.isfinite(tt)
    assert hit.sum() > m // 10
    np.testing.assert_allclose(tt[hit], tp[hit], rtol=1e-7)
    np.testing.assert_array_equal(np.isfinite(tt[clear]), (bary[clear] > 0).all(axis=1))
    # Normals agree too (both from the vertex order).
    g = TriangleGroup(v[:, 0], v[:, 1], v[:, 2], prims)
    p = o[hit] + tt[hit, None] * d[hit]
    np.testing.assert_allclose(g.normals(p, prims[hit])[0], polygons.normals(p, prims[hit])[0], atol=1e-9)
