"""Open cones and cylinders (NFF c): both roots against the axial extent, outward normals."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from whitted.geometry.cone import ConeGroup, solve_quadratic

FAST = settings(max_examples=30, deadline=None, database=None)


def cylinder():
    return ConeGroup([[0, 0, 0]], [1.0], [[0, 0, 2]], [1.0], [5])  # r = 1, z in [0, 2]


def t_of(g, o, d, t_min=0.0):
    d = np.asarray(d, float) / np.linalg.norm(d)
    return g.hit_distance(np.array([o], float), d[None], np.array([0]), t_min)[0]


def normal_at(g, o, d):
    d = np.asarray(d, float) / np.linalg.norm(d)
    p = np.array([o], float) + t_of(g, o, d) * d
    return g.normals(p, np.array([0]))[0][0]


def test_cylinder_from_the_side():
    g = cylinder()
    assert t_of(g, (-5, 0, 1), (1, 0, 0)) == pytest.approx(4.0)
    np.testing.assert_allclose(normal_at(g, (-5, 0, 1), (1, 0, 0)), [-1, 0, 0], atol=1e-15)
    assert t_of(g, (-5, 0, 3), (1, 0, 0)) == np.inf  # above the top
    assert t_of(g, (-5, 0, -0.1), (1, 0, 0)) == np.inf  # below the base
    assert t_of(g, (0, 0, 1), (0, 1, 0)) == pytest.approx(1.0)  # from inside
    np.testing.assert_allclose(normal_at(g, (0, 0, 1), (0, 1, 0)), [0, 1, 0], atol=1e-15)  # still outward
    assert t_of(g, (-5, 0, 1), (1, 0, 0), t_min=4.5) == pytest.approx(6.0)  # the far wall


def test_cylinder_through_its_open_end():
    g = cylinder()
    # In through the top, onto the inside of the wall: x = 1 at z = 1.5.
    assert t_of(g, (0, 0, 2.5), (1, 0, -1)) == pytest.approx(np.sqrt(2))
    np.testing.assert_allclose(normal_at(g, (0, 0, 2.5), (1, 0, -1)), [1, 0, 0], atol=1e-12)
    # Straight down the tube: no caps, no hit.
    assert t_of(g, (0, 0, 5), (0, 0, -1)) == np.inf
    assert t_of(g, (0.5, 0.3, 5), (0, 0, -1)) == np.inf


def test_cone_and_truncated_cone():
    g = ConeGroup([[0, 0, 0]], [1.0], [[0, 0, 1]], [0.0], [0])  # a sharp cone
    assert t_of(g, (-5, 0, 0.5), (1, 0, 0)) == pytest.approx(4.5)
    np.testing.assert_allclose(normal_at(g, (-5, 0, 0.5), (1, 0, 0)), [-1 / np.sqrt(2), 0, 1 / np.sqrt(2)])
    assert t_of(g, (-5, 0, 1.5), (1, 0, 0)) == np.inf  # the other nappe is not part of it
    # Parallel to a side (the quadratic degenerates to a linear equation).
    # Rays parallel to the left side x = z - 1 (y = 0) meet only the right side x = 1 - z.
    assert t_of(g, (-1, 0, -1), (1, 0, 1)) == pytest.approx(1.5 * np.sqrt(2))  # at (0.5, 0, 0.5)
    assert t_of(g, (-1.5, 0, -1), (1, 0, 1)) == pytest.approx(1.75 * np.sqrt(2))  # in through the base
    assert t_of(g, (-3, 0, -1), (1, 0, 1)) == np.inf  # would meet it at z = 1.5, beyond the apex
    # Truncated, apex end wider, axis along -x.
    g = ConeGroup([[0, 0, 0]], [0.5], [[-2, 0, 0]], [1.5], [0])
    assert t_of(g, (-1, 5, 0), (0, -1, 0)) == pytest.approx(4.0)  # radius 1 at x = -1
    lo, hi = g.bounds()
    np.testing.assert_allclose(lo, [[-2, -1.5, -1.5]])
    np.testing.assert_allclose(hi, [[0, 1.5, 1.5]])


def test_solve_quadratic():
    a, b, c = np.array([1.0, 0.0, 1.0, 0.0]), np.array([-3.0, 2.0, 0.0, 0.0]), np.array([2.0, -4.0, 1.0, 1.0])
    lo, hi = solve_quadratic(a, b, c)
    np.testing.assert_allclose(lo, [1.0, 2.0, np.inf, np.inf])
    np.testing.assert_allclose(hi, [2.0, np.inf, np.inf, np.inf])


def random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.diag(r))


@FAST
@given(st.integers(0, 2**32 - 1), st.floats(0.0, 2.0), st.floats(0.0, 2.0), st.booleans())
def test_hits_on_surface_and_rotation_invariance(seed, r0, r1, cylinder_case):
    if cylinder_case:
        r1 = r0
    r0, r1 = max(r0, 0.05), max(r1, 0.0)
    rng = np.random.default_rng(seed)
    h = rng.uniform(0.5, 3.0)
    m = 2000
    o = rng.uniform(-4, 4, (m, 3)) + [0, 0, h / 2]
    target = rng.uniform(-2, 2, (m, 3)) * [1, 1, h / 2] + [0, 0, h / 2]
    d = (target - o) / np.linalg.norm(target - o, axis=1, keepdims=True)
    prims = np.zeros(m, int)
    local = ConeGroup([[0, 0, 0]], [r0], [[0, 0, h]], [r1], [0])
    t = local.hit_distance(o, d, prims)
    hit = np.isfinite(t)
    assert hit.any()
    # On the surface: distance from the axis = radius at that height, height in [0, h].
    p = o[hit] + t[hit, None] * d[hit]
    rho = np.hypot(p[:, 0], p[:, 1])
    assert np.all((p[:, 2] >= -1e-9) & (p[:, 2] <= h + 1e-9))
    np.testing.assert_allclose(rho, r0 + (r1 - r0) * p[:, 2] / h, atol=1e-9)
    # Outward: stepping along the normal moves away from the axis-relative surface.
    n = local.normals(p, prims[hit])[0]
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0)
    q = p + 1e-6 * n
    assert np.all(np.hypot(q[:, 0], q[:, 1]) - (r0 + (r1 - r0) * q[:, 2] / h) > 0)
    # The same cone and rays, rotated and moved: the same t.
    rot, shift = random_rotation(rng), rng.uniform(-10, 10, 3)
    moved = ConeGroup([shift], [r0], [rot @ [0, 0, h] + shift], [r1], [0])
    t2 = moved.hit_distance(o @ rot.T + shift, d @ rot.T, prims)
    # Leave out rays grazing the surface or a rim, where a tiny change may flip hit/miss.
    s = np.where(hit, t, 0)
    pp = o + s[:, None] * d
    near_rim = hit & ((np.abs(pp[:, 2]) < 1e-6) | (np.abs(pp[:, 2] - h) < 1e-6))
    n_all = np.zeros_like(o)
    n_all[hit] = n
    grazing = hit & (np.abs(np.einsum("ij,ij->i", n_all, d)) < 1e-6)
    clear = ~(near_rim | grazing)
    np.testing.assert_array_equal(np.isinf(t[clear]), np.isinf(t2[clear]))
    both = clear & hit
    np.testing.assert_allclose(t2[both], t[both], rtol=1e-7, atol=1e-9)
