"""Ray/polygon: plane equation, then the angle-sum or crossing inside test."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from whitted.geometry.polygon import PolygonGroup, inside_angle_sum, inside_crossing, newell_normal

FAST = settings(max_examples=30, deadline=None, database=None)
TESTS = ["crossing", "angle_sum"]
SQUARE = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]
# An L: the square [0,2]^2 without its upper-right quarter.  Its first corner is convex,
# its fourth (1, 1) is reflex.
ELL = [[0, 0, 0], [2, 0, 0], [2, 1, 0], [1, 1, 0], [1, 2, 0], [0, 2, 0]]


def down(g, x, y, prim=0, z=1.0):
    return g.hit_distance(np.array([[x, y, z]]), np.array([[0, 0, -1.0]]), np.array([prim]))[0]


@pytest.mark.parametrize("test", TESTS)
def test_square_hit_normal_and_miss(test):
    g = PolygonGroup([SQUARE], [3], inside_test=test)
    assert down(g, 0.5, 0.5) == pytest.approx(1.0)
    assert down(g, 0.5, 0.5, z=-2) == np.inf  # polygon behind
    assert down(g, 1.5, 0.5) == np.inf
    # Both sides: from below.
    t = g.hit_distance(np.array([[0.2, 0.7, -3.0]]), np.array([[0, 0, 1.0]]), np.array([0]))
    assert t[0] == pytest.approx(3.0)
    geo, shade = g.normals(np.array([[0.5, 0.5, 0]]), np.array([0]))
    np.testing.assert_allclose(geo, [[0, 0, 1]])  # counter-clockwise seen from +z
    np.testing.assert_array_equal(shade, geo)
    flipped = PolygonGroup([SQUARE[::-1]], [0], inside_test=test)
    np.testing.assert_allclose(flipped.normals(np.zeros((1, 3)), np.array([0]))[0], [[0, 0, -1]])


@pytest.mark.parametrize("test", TESTS)
def test_parallel_and_in_plane_rays_miss(test):
    g = PolygonGroup([SQUARE], [0], inside_test=test)
    o = np.array([[0.5, 0.5, 1.0], [-1, 0.5, 0.0]])
    d = np.array([[1.0, 0, 0], [1.0, 0, 0]])  # parallel above; lying in the plane across it
    assert np.all(g.hit_distance(o, d, np.array([0, 0])) == np.inf)


@pytest.mark.parametrize("test", TESTS)
def test_concave_polygon_and_padding(test):
    # Mixed vertex counts in one group: a triangle, the L, a square (padded to 6).
    tri = [[0, 0, 5], [1, 0, 5], [0, 1, 5]]
    g = PolygonGroup([tri, ELL, SQUARE], [0, 1, 2], inside_test=test)
    assert g.vertices.shape == (3, 6, 3)
    assert g.counts.tolist() == [3, 6, 4]
    np.testing.assert_allclose(g.normals(np.zeros((3, 3)), np.arange(3))[0], [[0, 0, 1]] * 3)
    assert down(g, 0.5, 1.5, prim=1) == pytest.approx(1.0)  # upper arm
    assert down(g, 1.5, 0.5, prim=1) == pytest.approx(1.0)  # right arm
    assert down(g, 1.5, 1.5, prim=1) == np.inf  # the notch
    assert down(g, 0.2, 0.2, prim=0, z=6) == pytest.approx(1.0)
    assert down(g, 0.7, 0.7, prim=0, z=6) == np.inf
    # All of them in one bundle, mixed vertex counts.
    o = np.array([[0.2, 0.2, 6], [1.5, 1.5, 1], [0.5, 1.5, 1], [0.5, 0.5, 1], [0.7, 0.7, 6]], float)
    t = g.hit_distance(o, np.tile([0, 0, -1.0], (5, 1)), np.array([0, 1, 1, 2, 0]))
    np.testing.assert_allclose(t, [1, np.inf, 1, 1, np.inf])
    lo, hi = g.bounds()
    np.testing.assert_allclose(lo[1], [0, 0, 0])
    np.testing.assert_allclose(hi[1], [2, 2, 0])


def test_newell_normal_of_concave_and_tilted_polygons():
    # Starting the L at its reflex corner would fool a cross product of the first two edges.
    ell = np.array(ELL[3:] + ELL[:3], float)
    n = newell_normal(ell[None])[0]
    np.testing.assert_allclose(n, [0, 0, 2 * 3.0])  # twice the area (3), right-hand rule
    # A tilted, nearly degenerate sliver still gets its plane.
    sliver = np.array([[0, 0, 0], [1, 0, 1], [2, 1e-9, 2]], float)
    n = newell_normal(sliver[None])[0]
    np.testing.assert_allclose(n / np.linalg.norm(n), [-1 / np.sqrt(2), 0, 1 / np.sqrt(2)], atol=1e-6)


def test_inside_tests_on_2d_cases():
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    pts = np.array([[0.5, 0.5], [1.5, 0.5], [-0.1, 0.9], [0.999, 0.001]])
    expected = [True, False, False, True]
    polys = np.repeat(square[None], len(pts), axis=0)
    assert inside_crossing(pts, polys).tolist() == expected
    assert inside_angle_sum(pts, polys).tolist() == expected
    assert inside_angle_sum(pts, polys[:, ::-1]).tolist() == expected  # either orientation


def random_polygons(rng, m, k, convex):
    """m random simple polygons of k vertices around the origin: convex (on an ellipse)
    or star-shaped (random radii: concave almost always)."""
    angles = np.sort(rng.uniform(0, 2 * np.pi, (m, k)), axis=1)
    if convex:
        radii = np.ones((m, k))
        stretch = rng.uniform(0.3, 1.0, (m, 1))
    else:
        radii = rng.uniform(0.2, 1.0, (m, k))
        stretch = np.ones((m, 1))
    return np.stack([radii * np.cos(angles), stretch * radii * np.sin(angles)], axis=-1)


def distance_to_boundary(points, polys):
    """Distance from each point to its polygon's boundary (M,)."""
    a = polys
    b = np.roll(polys, -1, axis=1)
    ab = b - a
    ap = points[:, None, :] - a
    s = np.clip((ap * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-300), 0, 1)
    return np.linalg.norm(ap - s[..., None] * ab, axis=-1).min(axis=1)


@FAST
@given(st.integers(0, 2**32 - 1), st.integers(3, 12), st.booleans())
def test_angle_sum_and_crossing_agree(seed, k, convex):
    rng = np.random.default_rng(seed)
    m = 3000
    polys = random_polygons(rng, m, k, convex)
    pts = rng.uniform(-1.1, 1.1, (m, 2))
    far = distance_to_boundary(pts, polys) > 1e-6
    a = inside_angle_sum(pts, polys)
    c = inside_crossing(pts, polys)
    np.testing.assert_array_equal(a[far], c[far])
    assert 0 < c.sum() < m
    if convex:  # against the half-plane test: left of every (counter-clockwise) edge
        e = np.roll(polys, -1, axis=1) - polys
        w = pts[:, None, :] - polys
        left = (e[..., 0] * w[..., 1] - e[..., 1] * w[..., 0]) >= 0
        np.testing.assert_array_equal(c[far], left.all(axis=1)[far])


def embed(rng, polys2d):
    """Place 2D polygons (m, k, 2) in random planes in 3D: (m, k, 3) and the planes' (origin, u, v, n)."""
    m = len(polys2d)
    n = rng.normal(size=(m, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    u = np.cross(n, rng.normal(size=(m, 3)))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(n, u)
    origin = rng.uniform(-10, 10, (m, 3))
    verts = origin[:, None] + polys2d[..., :1] * u[:, None] + polys2d[..., 1:] * v[:, None]
    return verts, origin, u, v, n


@FAST
@given(st.integers(0, 2**32 - 1), st.integers(3, 9), st.booleans())
def test_both_tests_agree_in_3d_and_hits_lie_on_the_plane(seed, k, convex):
    rng = np.random.default_rng(seed)
    m = 1500
    polys2d = random_polygons(rng, m, k, convex)
    verts, origin, u, v, n = embed(rng, polys2d)
    # Rays from off the plane through random points of the polygon's bounding square.
    target2d = rng.uniform(-1.1, 1.1, (m, 2))
    target = origin + target2d[:, :1] * u + target2d[:, 1:] * v
    o = target + rng.normal(size=(m, 3)) * 5
    d = (target - o) / np.linalg.norm(target - o, axis=1, keepdims=True)
    far = distance_to_boundary(target2d, polys2d) > 1e-6
    prims = np.arange(m)
    tc = PolygonGroup(list(verts), prims, "crossing").hit_distance(o, d, prims)
    ta = PolygonGroup(list(verts), prims, "angle_sum").hit_distance(o, d, prims)
    np.testing.assert_array_equal(np.isinf(tc[far]), np.isinf(ta[far]))
    hit = np.isfinite(tc) & far
    assert hit.any()
    np.testing.assert_allclose(tc[hit], ta[hit])
    p = o[hit] + tc[hit, None] * d[hit]
    np.testing.assert_allclose(p, target[hit], atol=1e-9 * 20)
    # Newell's normal matches the embedding: n where the vertices run counter-clockwise in (u, v).
    x, y = polys2d[..., 0], polys2d[..., 1]
    ccw = np.sign((x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y).sum(axis=1))
    g = PolygonGroup(list(verts), prims)
    np.testing.assert_allclose(g.normals(p, prims[hit])[0], ccw[hit, None] * n[hit], atol=1e-9)
