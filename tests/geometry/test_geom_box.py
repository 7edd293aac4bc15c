"""Ray/box by slabs: largest entry t against smallest exit t."""

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from whitted.geometry.box import BoxGroup, hit_distance_box
from whitted.geometry.polygon import PolygonGroup

FAST = settings(max_examples=30, deadline=None, database=None)


def unit_box():
    return BoxGroup([[0, 0, 0]], [[1, 1, 1]], [2])


def t_of(g, o, d, t_min=0.0):
    d = np.asarray(d, float) / np.linalg.norm(d)
    return g.hit_distance(np.array([o], float), d[None], np.array([0]), t_min)[0]


def normal_at(g, o, d):
    d = np.asarray(d, float) / np.linalg.norm(d)
    p = np.array([o], float) + t_of(g, o, d) * d
    return g.normals(p, np.array([0]))[0][0]


def test_hit_from_outside_and_face_normals():
    g = unit_box()
    assert t_of(g, (0.5, 0.5, -1), (0, 0, 1)) == pytest.approx(1.0)
    np.testing.assert_array_equal(normal_at(g, (0.5, 0.5, -1), (0, 0, 1)), [0, 0, -1])
    np.testing.assert_array_equal(normal_at(g, (0.3, 3, 0.6), (0, -1, 0)), [0, 1, 0])
    np.testing.assert_array_equal(normal_at(g, (-2, 0.3, 0.6), (1, 0, 0)), [-1, 0, 0])
    assert t_of(g, (-1, -1, -1), (1, 1, 1)) == pytest.approx(np.sqrt(3))
    lo, hi = g.bounds()
    np.testing.assert_array_equal(lo, [[0, 0, 0]])
    np.testing.assert_array_equal(hi, [[1, 1, 1]])


def test_from_inside_returns_exit():
    g = unit_box()
    assert t_of(g, (0.5, 0.5, 0.5), (1, 0, 0)) == pytest.approx(0.5)
    np.testing.assert_array_equal(normal_at(g, (0.5, 0.5, 0.5), (1, 0, 0)), [1, 0, 0])
    assert t_of(g, (0.5, 0.25, 0.5), (0, -1, 0)) == pytest.approx(0.25)
    np.testing.assert_array_equal(normal_at(g, (0.5, 0.25, 0.5), (0, -1, 0)), [0, -1, 0])
    # Leaving the entry face with t_min: the exit face.
    assert t_of(g, (0.5, 0.5, 0), (0, 0, 1), t_min=1e-9) == pytest.approx(1.0)


def test_axis_parallel_rays_without_warnings():
    g = unit_box()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert t_of(g, (2, 0.5, -1), (0, 0, 1)) == np.inf  # outside the x slab, parallel to it
        assert t_of(g, (0.5, 2, -1), (0, 0, 1)) == np.inf
        assert t_of(g, (0, 0.5, -1), (0, 0, 1)) == pytest.approx(1.0)  # along the face x = 0
        assert t_of(g, (1, 1, -1), (0, 0, 1)) == pytest.approx(1.0)  # along an edge
        assert t_of(g, (0.5, 0.5, -1), (0, 0, -1)) == np.inf  # pointing away
        assert t_of(g, (0.5, 0.5, -1), (1e-310, 0, 1)) == pytest.approx(1.0)  # 1/d overflows


def test_flat_box():
    g = BoxGroup([[0, 0, 0]], [[1, 0, 1]], [0])  # a unit square in y = 0
    assert t_of(g, (0.5, 2, 0.5), (0, -1, 0)) == pytest.approx(2.0)


def box_faces(lo, hi):
    """The 6 faces of a box as quads."""
    corners = np.array([[(hi if (i >> k) & 1 else lo)[k] for k in range(3)] for i in range(8)])
    quads = [[0, 2, 6, 4], [1, 5, 7, 3], [0, 4, 5, 1], [2, 3, 7, 6], [0, 1, 3, 2], [4, 6, 7, 5]]
    return [corners[q] for q in quads]


@FAST
@given(st.integers(0, 2**32 - 1))
def test_agrees_with_six_face_polygons(seed):
    rng = np.random.default_rng(seed)
    a, b = rng.uniform(-5, 5, (2, 3))
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    m = 2000
    o = rng.uniform(-10, 10, (m, 3))
    o[::4] = rng.uniform(lo, hi, (len(o[::4]), 3))  # some from inside
    target = rng.uniform(lo - 1, hi + 1, (m, 3))
    d = (target - o) / np.linalg.norm(target - o, axis=1, keepdims=True)
    d[::7, rng.integers(0, 3)] = 0.0  # axis-parallel components
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    t = hit_distance_box(o, d, np.tile(lo, (m, 1)), np.tile(hi, (m, 1)))
    faces = PolygonGroup(box_faces(lo, hi), np.zeros(6, int))
    t_faces = np.min([faces.hit_distance(o, d, np.full(m, f)) for f in range(6)], axis=0)
    hit = np.isfinite(t)
    p = o + np.where(hit, t, 0)[:, None] * d
    # Leave out hits near an edge of the box (two faces nearly touched).
    gaps = np.sort(np.abs(np.concatenate([p - lo, hi - p], axis=1)), axis=1)
    clear = ~hit | (gaps[:, 1] > 1e-6)
    np.testing.assert_array_equal(hit[clear], np.isfinite(t_faces[clear]))
    np.testing.assert_allclose(t[hit & clear], t_faces[hit & clear], rtol=1e-9)
    assert hit.sum() > m // 5
    # Hit points are on the surface, and the normal is the face they are on.
    n = BoxGroup(lo[None], hi[None], [0]).normals(p[hit], np.zeros(hit.sum(), int))[0]
    assert np.all(gaps[hit, 0] < 1e-9 * 10)
    face = np.where(n.sum(axis=1)[:, None] < 0, lo, hi)[np.arange(hit.sum()), np.abs(n).argmax(axis=1)]
    np.testing.assert_allclose(face, p[hit][np.arange(hit.sum()), np.abs(n).argmax(axis=1)], atol=1e-8)
