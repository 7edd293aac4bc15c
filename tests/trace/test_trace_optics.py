"""Reflection, Snell refraction and exact Fresnel against closed forms."""

import numpy as np
from hypothesis import given, settings, strategies as st

from whitted.trace.optics import fresnel_dielectric, reflect, refract
from whitted.vector import dot, normalize


def test_fresnel_known_values():
    cos = np.array([1.0, np.cos(np.arctan(1.5)), np.cos(np.radians(60))])
    F = fresnel_dielectric(cos, np.full(3, 1 / 1.5))
    assert abs(F[0] - 0.04) < 1e-15  # normal incidence ((n - 1) / (n + 1))^2
    # Brewster's angle: the p-polarised part vanishes, F = r_s^2 / 2
    cos_t = np.sqrt(1 - (np.sin(np.arctan(1.5)) / 1.5) ** 2)
    r_s = (cos[1] / 1.5 - cos_t) / (cos[1] / 1.5 + cos_t)
    assert abs(F[1] - r_s**2 / 2) < 1e-15
    # inside glass beyond the critical angle (41.8 degrees): total internal reflection
    assert fresnel_dielectric(np.array([np.cos(np.radians(45))]), np.array([1.5]))[0] == 1.0


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_snell_and_mirror_laws_on_random_rays(seed):
    rng = np.random.default_rng(seed)
    n = normalize(rng.normal(size=(500, 3)))
    d = normalize(rng.normal(size=(500, 3)))
    d = np.where((dot(d, n) < 0)[:, None], d, d - 2 * dot(d, n)[:, None] * n)  # incoming: d.n < 0
    eta = rng.uniform(0.4, 2.5, size=500)
    r = reflect(d, n)
    np.testing.assert_allclose(dot(r, n), -dot(d, n), atol=1e-12)
    t, tir = refract(d, n, eta)
    sin_i = np.sqrt(np.maximum(0, 1 - dot(d, n) ** 2))
    sin_t = np.sqrt(np.maximum(0, 1 - dot(t, n) ** 2))
    ok = ~tir
    np.testing.assert_allclose(sin_t[ok], eta[ok] * sin_i[ok], atol=1e-9)
    assert np.all(dot(t[ok], n[ok]) <= 1e-12)  # goes through the surface
    assert np.all(eta[tir] * sin_i[tir] > 1)
    # the three vectors are coplanar
    np.testing.assert_allclose(dot(np.cross(d[ok], n[ok]), t[ok]), 0, atol=1e-9)
