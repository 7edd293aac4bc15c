"""Ray/plane: t = -(n . o + d) / (n . dir); parallel rays miss."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from whitted.geometry.plane import PlaneGroup, hit_distance_plane

FAST = settings(max_examples=30, deadline=None, database=None)


def ground():
    return PlaneGroup.from_point_normal([[0, 0, 0]], [[0, 2, 0]], [7])  # y = 0, normal normalised


def t_of(g, o, d, t_min=0.0):
    d = np.asarray(d, float) / np.linalg.norm(d)
    return g.hit_distance(np.array([o], float), d[None], np.array([0]), t_min)[0]


def test_hit_from_both_sides():
    g = ground()
    assert t_of(g, (0, 2, 0), (0, -1, 0)) == pytest.approx(2.0)
    assert t_of(g, (0, -3, 0), (0, 1, 0)) == pytest.approx(3.0)
    assert t_of(g, (0, 1, 0), (1, -1, 0)) == pytest.approx(np.sqrt(2))
    geo, shade = g.normals(np.zeros((1, 3)), np.array([0]))
    np.testing.assert_array_equal(geo, [[0, 1, 0]])
    np.testing.assert_array_equal(shade, geo)


def test_behind_parallel_and_in_plane_miss():
    g = ground()
    assert t_of(g, (0, 2, 0), (0, 1, 0)) == np.inf  # plane behind the ray
    assert t_of(g, (0, 1, 0), (1, 0, 0)) == np.inf  # parallel, above
    assert t_of(g, (0, 0, 0), (1, 0, 1)) == np.inf  # lying in the plane
    assert t_of(g, (0, 2, 0), (0, -1, 0), t_min=2.5) == np.inf


def test_offset_plane_and_bounds():
    g = PlaneGroup.from_point_normal([[0, 0, 5]], [[0, 0, -1]], [0])
    assert g.offsets[0] == pytest.approx(5.0)  # -z + 5 = 0
    assert t_of(g, (1, 1, 0), (0, 0, 1)) == pytest.approx(5.0)
    lo, hi = g.bounds()
    assert np.all(lo == -np.inf) and np.all(hi == np.inf)
    assert g.object_index.tolist() == [0]


@FAST
@given(st.integers(0, 2**32 - 1), st.floats(0.01, 100))
def test_hits_lie_on_the_plane(seed, scale):
    rng = np.random.default_rng(seed)
    m = 3000
    n = rng.normal(size=(m, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    d_off = rng.uniform(-scale, scale, m)
    o = rng.uniform(-scale, scale, (m, 3))
    d = rng.normal(size=(m, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    t = hit_distance_plane(o, d, n, d_off)
    hit = np.isfinite(t)
    assert 0.2 * m < hit.sum() < 0.8 * m
    p = o[hit] + t[hit, None] * d[hit]
    resid = np.einsum("ij,ij->i", n[hit], p) + d_off[hit]
    assert np.all(np.abs(resid) <= 1e-9 * (scale + np.linalg.norm(p, axis=1)))
    assert np.all(t[hit] > 0)
    # A miss means the plane is behind the ray: origin and direction on the same side.
    side = np.einsum("ij,ij->i", n, o) + d_off
    assert np.all(side[~hit] * np.einsum("ij,ij->i", n[~hit], d[~hit]) >= 0)
