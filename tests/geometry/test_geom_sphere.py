"""Ray/sphere: the lecture's quadratic test and Haines' geometric rules."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from whitted.geometry.sphere import SphereGroup, hit_distance_geometric, hit_distance_quadratic

TESTS = [hit_distance_quadratic, hit_distance_geometric]
FAST = settings(max_examples=30, deadline=None, database=None)


def one(test, o, d, c=(0.0, 0.0, 0.0), r=1.0, t_min=0.0):
    d = np.asarray(d, float) / np.linalg.norm(d)
    return test(np.array([o], float), d[None], np.array([c], float), np.array([r]), t_min)[0]


@pytest.mark.parametrize("test", TESTS)
def test_head_on_hit(test):
    assert one(test, (0, 0, -5), (0, 0, 1)) == pytest.approx(4.0)
    assert one(test, (1, 2, -5), (0, 0, 1), c=(1, 2, 3), r=2) == pytest.approx(6.0)


@pytest.mark.parametrize("test", TESTS)
def test_miss_and_pointing_away(test):
    assert one(test, (0, 0, -5), (0, 0, -1)) == np.inf  # pointing away
    assert one(test, (0, 2, -5), (0, 0, 1)) == np.inf  # passes beside


@pytest.mark.parametrize("test", TESTS)
def test_inside_returns_far_root(test):
    assert one(test, (0, 0, 0), (1, 0, 0), r=2) == pytest.approx(2.0)
    assert one(test, (0, 0, 0.5), (0, 0, -1)) == pytest.approx(1.5)


@pytest.mark.parametrize("test", TESTS)
def test_tangent_ray_returns_tangent_point(test):
    assert one(test, (0, 1, -5), (0, 0, 1)) == pytest.approx(5.0)


@pytest.mark.parametrize("test", TESTS)
def test_t_min_skips_the_surface_the_ray_leaves(test):
    # Leaving the surface outward: nothing; inward: the far side, 2r away.
    assert one(test, (0, 0, -1), (0, 0, -1), t_min=1e-9) == np.inf
    assert one(test, (0, 0, -1), (0, 0, 1), t_min=1e-9) == pytest.approx(2.0)
    # A hit before t_min is not taken; the far one is.
    assert one(test, (0, 0, -5), (0, 0, 1), t_min=4.5) == pytest.approx(6.0)


@pytest.mark.parametrize("method", ["quadratic", "geometric"])
def test_group_normals_and_bounds(method):
    g = SphereGroup([[0, 0, 0], [5, 0, 0]], [1.0, 2.0], [0, 1], method=method)
    o = np.array([[0, 0, -5.0], [5, 0, -5.0]])
    d = np.array([[0, 0, 1.0], [0, 0, 1.0]])
    t = g.hit_distance(o, d, np.array([0, 1]))
    np.testing.assert_allclose(t, [4.0, 3.0])
    geo, shade = g.normals(o + t[:, None] * d, np.array([0, 1]))
    np.testing.assert_allclose(geo, [[0, 0, -1], [0, 0, -1]], atol=1e-15)
    np.testing.assert_array_equal(geo, shade)
    lo, hi = g.bounds()
    np.testing.assert_allclose(lo, [[-1, -1, -1], [3, -2, -2]])
    np.testing.assert_allclose(hi, [[1, 1, 1], [7, 2, 2]])
    with pytest.raises(ValueError):
        SphereGroup([[0, 0, 0]], [1.0], [0], method="cubic")


def random_rays(rng, center, radius, m):
    """m rays around a sphere: origins within 6 r, half aimed near the sphere."""
    origins = center + rng.uniform(-6, 6, (m, 3)) * radius
    targets = center + rng.uniform(-1.5, 1.5, (m, 3)) * radius
    d = np.where(np.arange(m)[:, None] % 2 == 0, targets - origins, rng.normal(size=(m, 3)))
    return origins, d / np.linalg.norm(d, axis=1, keepdims=True)


spheres = st.tuples(
    st.tuples(*[st.floats(-100, 100)] * 3), st.floats(0.01, 50), st.integers(0, 2**32 - 1)
)


@FAST
@given(spheres)
def test_quadratic_and_geometric_agree(case):
    center, radius, seed = np.array(case[0]), case[1], case[2]
    rng = np.random.default_rng(seed)
    m = 2000
    o, d = random_rays(rng, center, radius, m)
    c, r = np.tile(center, (m, 1)), np.full(m, radius)
    tq = hit_distance_quadratic(o, d, c, r)
    tg = hit_distance_geometric(o, d, c, r)
    # Leave out near-tangent rays and origins near the surface (a margin of 1e-4 r).
    closest = np.linalg.norm(np.cross(c - o, d), axis=1)
    dist = np.linalg.norm(o - c, axis=1)
    clear = (np.abs(closest - r) > 1e-4 * r) & (np.abs(dist - r) > 1e-4 * r)
    assert clear.sum() > m // 2
    np.testing.assert_array_equal(np.isinf(tq[clear]), np.isinf(tg[clear]))
    hit = clear & np.isfinite(tq)
    assert hit.sum() > m // 10
    np.testing.assert_allclose(tg[hit], tq[hit], rtol=1e-9, atol=1e-9 * radius)
    # Hit points lie on the surface: |p - c| = r.
    for t in (tq, tg):
        p = o[hit] + t[hit, None] * d[hit]
        np.testing.assert_allclose(np.linalg.norm(p - c[hit], axis=1), radius, rtol=1e-9)
    # Inside origins always hit, and on the far side (t >= r - |o - c|).
    inside = clear & (dist < r)
    assert np.all(np.isfinite(tq[inside]))
    assert np.all(tq[inside] >= radius - dist[inside] - 1e-9 * radius)
