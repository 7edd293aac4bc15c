"""Reflection, refraction and Fresnel (lecture: "d1 = unit vector from q in the
direction of perfect reflection; d2 = unit vector from q in the direction of
transmission"), and where secondary rays start.
"""

from __future__ import annotations

import numpy as np

from whitted.vector import dot, max_component, normalize

# Secondary rays start a little off the surface, as in Mitsuba (spawn_ray):
# offset (1 + max|q|) * RAY_EPSILON along the normal; a feeler stops
# SHADOW_EPSILON (relative) short of the light.  Mitsuba's constants are 1500
# and 15000 machine epsilons of the precision it computes in: 2^-24 in its
# float32 variants (the ones the comparison runs, so the contract's default,
# the setting ``ray_epsilon = "float32"``), 2^-53 in double precision
# (``"float64"``: the arithmetic this tracer does, which the SPD rules use;
# then each hit point is first refined, :func:`refine_hit_points`, so that
# its error is below that offset).
RAY_EPSILON = 1500.0 * 2.0**-24
SHADOW_EPSILON = 10.0 * RAY_EPSILON
RAY_EPSILON_FLOAT64 = 1500.0 * 2.0**-53


def ray_epsilon(precision: str = "float32") -> float:
    """The relative spawn offset of the setting ``ray_epsilon`` (looked up
    when called, so that a test may change the module's constant)."""
    return RAY_EPSILON if precision == "float32" else RAY_EPSILON_FLOAT64


def shadow_epsilon(precision: str = "float32") -> float:
    """How far short of its light (relative) a feeler stops: ten spawn offsets."""
    return SHADOW_EPSILON if precision == "float32" else 10.0 * RAY_EPSILON_FLOAT64


def reflect(d: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Mirror direction of d about the unit normal n: d - 2 (d.n) n."""
    return d - 2.0 * dot(d, n)[:, None] * n


def refract(d: np.ndarray, n: np.ndarray, eta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Snell's law.  d unit, n the unit normal facing the incoming ray
    (d.n < 0), eta = eta_incident / eta_transmitted.  Returns the
    transmitted directions and a mask of total internal reflection (where the
    direction is meaningless)."""
    cos_i = -dot(d, n)
    sin2_t = eta**2 * (1.0 - cos_i**2)
    tir = sin2_t > 1.0
    cos_t = np.sqrt(np.maximum(0.0, 1.0 - sin2_t))
    t = eta[:, None] * d + (eta * cos_i - cos_t)[:, None] * n
    return normalize(t), tir


def fresnel_dielectric(cos_i: np.ndarray, eta: np.ndarray) -> np.ndarray:
    """Exact unpolarised Fresnel reflectance (mean of s and p), cos_i > 0 the
    cosine on the incident side, eta = eta_incident / eta_transmitted; 1 under
    total internal reflection."""
    sin2_t = eta**2 * (1.0 - cos_i**2)
    cos_t = np.sqrt(np.maximum(0.0, 1.0 - sin2_t))
    with np.errstate(invalid="ignore", divide="ignore"):
        r_s = (eta * cos_i - cos_t) / (eta * cos_i + cos_t)
        r_p = (cos_i - eta * cos_t) / (cos_i + eta * cos_t)
    f = 0.5 * (r_s**2 + r_p**2)
    return np.where(sin2_t >= 1.0, 1.0, f)


def offset_origin(q: np.ndarray, n: np.ndarray, precision: str = "float32") -> np.ndarray:
    """A point just off the surface at q on the side the unit vector n
    points to: (1 + max |q|) times the spawn offset of ``precision`` (the
    setting ``ray_epsilon``) along n."""
    scale = (1.0 + max_component(np.abs(q))) * ray_epsilon(precision)
    return q + scale[:, None] * n


REFINE_STEP = 2.0**-20  # relative: how far before a hit point its second solve starts


def refine_hit_points(groups, p: np.ndarray, d: np.ndarray, t: np.ndarray, group: np.ndarray, prim: np.ndarray,
                      q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hit points (and distances) solved again from just before them, for
    ``ray_epsilon = "float64"``: its offset of 1500 machine epsilons
    (relative) holds only if a hit point is that close to the surface.

    A quadric's t comes from a quadratic whose constant term, |o - c|^2 -
    r^2 for a sphere, cancels: its error is about 2^-53 |o - c|^2, and the
    point's distance from the surface about 2^-53 |o - c|^2 / r -- for the
    sphereflake's smallest balls seen from the eye, some 25,000 epsilons of
    the point's coordinates (measured median).  Solving the same primitive again from a point
    of the same ray REFINE_STEP (relative) before the hit (or halfway to it)
    leaves |o - c| about r: the refined point's error is a few epsilons.
    The second solve meets the same point (no root of that primitive lies
    between the ray's origin and its first hit), so only its rounding changes."""
    q, t = q.copy(), t.copy()
    back = np.minimum(0.5 * t, REFINE_STEP * (1.0 + max_component(np.abs(q))))
    start = p + (t - back)[:, None] * d
    for g, shapes in enumerate(groups):  # one call per kind of shape
        sel = np.flatnonzero(group == g)
        if len(sel) == 0:
            continue
        again = shapes.hit_distance(start[sel], d[sel], prim[sel])
        ok = np.isfinite(again) & (again < 2.0 * back[sel])  # the same point, to within its error
        rows = sel[ok]
        q[rows] = start[rows] + again[ok][:, None] * d[rows]
        t[rows] = t[rows] - back[rows] + again[ok]
    return q, t
