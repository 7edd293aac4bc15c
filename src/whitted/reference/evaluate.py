"""Mitsuba's radiance for rays of the project's choosing (the same-ray comparison).

The project's camera, or any sampling pattern, makes the rays; Mitsuba's
``whitted`` integrator evaluates exactly those rays (float32) and hands the
radiance back as numpy, so both sides can be reduced into pixels by the same
:class:`whitted.sampling.patterns.SamplePattern`.

In the JIT variants the rays go to the integrator as one wide ray (in
chunks of ``CHUNK`` rays), so each level of the Whitted tree is one kernel;
the input arrays are created in a fixed order and made opaque, so the
kernels hit Dr.Jit's cache on later calls.  In ``scalar_rgb`` the
integrator runs once per ray from Python (slow, but it works).
"""

from __future__ import annotations

import time

import numpy as np

from whitted.reference.variant import mitsuba

CHUNK = 1 << 20


def integrator_of(mi_scene):
    """The scene's integrator; it must be the project's ``whitted`` plugin."""
    integrator = mi_scene.integrator()
    if not hasattr(integrator, "trace"):
        raise TypeError(f"the scene's integrator is not the 'whitted' plugin: {integrator}")
    return integrator


def _jit_rays(mi, origins: np.ndarray, directions: np.ndarray):
    import drjit as dr

    o = np.ascontiguousarray(origins.T, dtype=np.float32)
    d = np.ascontiguousarray(directions.T, dtype=np.float32)
    parts = [mi.Float(o[0]), mi.Float(o[1]), mi.Float(o[2]), mi.Float(d[0]), mi.Float(d[1]), mi.Float(d[2])]
    for p in parts:
        dr.make_opaque(p)
    return mi.Ray3f(mi.Point3f(*parts[:3]), mi.Vector3f(*parts[3:]))


def mitsuba_sensor_rays(mi_scene, film_xy: np.ndarray, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """The rays Mitsuba's sensor makes through film positions (N, 2) in pixel
    units: (origins, unit directions), float64 copies of its float32 rays.
    Mitsuba's origins lie on the near plane, not at the eye."""
    mi = mitsuba()
    sensor = mi_scene.sensors()[0]
    uv = np.asarray(film_xy, float) / np.array([width, height], float)
    if mi.variant().startswith("scalar"):
        o, d = np.empty((len(uv), 3)), np.empty((len(uv), 3))
        for k, (u, v) in enumerate(uv):
            ray, _ = sensor.sample_ray(0.0, 0.0, mi.Point2f(float(u), float(v)), mi.Point2f(0.5))
            o[k], d[k] = list(ray.o), list(ray.d)
        return o, d
    sample = mi.Point2f(mi.Float(uv[:, 0].astype(np.float32)), mi.Float(uv[:, 1].astype(np.float32)))
    ray, _ = sensor.sample_ray(0.0, 0.0, sample, mi.Point2f(0.5))
    return np.array(ray.o, dtype=np.float64).reshape(3, -1).T, np.array(ray.d, dtype=np.float64).reshape(3, -1).T


def mitsuba_radiance(mi_scene, origins: np.ndarray, directions: np.ndarray, integrator=None,
                     timing: dict | None = None) -> np.ndarray:
    """Radiance (N, 3) float64 of the rays (origins, directions), each (N, 3),
    by the scene's ``whitted`` integrator (or ``integrator``)."""
    mi = mitsuba()
    integrator = integrator or integrator_of(mi_scene)
    n = len(origins)
    out = np.empty((n, 3))
    start = time.perf_counter()
    if mi.variant().startswith("scalar"):
        for k in range(n):  # one Python call per ray: the scalar variant's way
            o, d = origins[k], directions[k]
            ray = mi.Ray3f(mi.Point3f(float(o[0]), float(o[1]), float(o[2])),
                           mi.Vector3f(float(d[0]), float(d[1]), float(d[2])))
            L = integrator.trace(mi_scene, ray)
            out[k] = (L[0], L[1], L[2])
    else:
        for lo in range(0, n, CHUNK):
            hi = min(n, lo + CHUNK)
            ray = _jit_rays(mi, origins[lo:hi], directions[lo:hi])
            L = integrator.trace(mi_scene, ray)
            out[lo:hi] = np.array(L, dtype=np.float64).reshape(3, -1).T
    if timing is not None:
        timing["seconds"] = time.perf_counter() - start
    return out
