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
# (``"float64"``: the arithmetic this tracer does, which the SPD rules use).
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
