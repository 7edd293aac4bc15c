"""Shadow feelers and soft shadows (lecture: "Going Global: Shadows" and
"Soft Shadows").

"If a ray through a pixel intersects a surface and then sends a feeler ray
towards each light source and these intersect an object's surface prior to
reaching the light, then the original point of intersection is in the shadow
of the object struck by the feeler ray."

A feeler asks only whether *anything* lies between the point and the light,
so it uses the intersector's any-hit query, which may stop at the first
blocker found ("we can stop looking for closer objects' intersections").

Soft shadows, for point lights with a ``radius`` (``settings.soft_shadows``):

* ``sampled``, the brute-force method: the light is represented by
  ``shadow_samples`` points on its sphere (stratified in height and angle;
  the strata are the same for every shading point, the jitter within each
  stratum is drawn afresh for each shading point, seeded by ``shadow_seed``
  and the integer key of the ray that made the hit, so it never depends on
  the hit point's floating-point bits), each
  a light with its share a of the sphere's area (about 1 / N) and a feeler of
  its own.  Classic model: each point has intensity a I_L.  Physical model:
  each point is a patch of a sphere of radiance I / (pi r^2), radiant
  intensity 4 a I cos(angle from its outward normal), so the points add up to
  Mitsuba's spherical area light (and to the point light when the whole
  sphere is in view).
* ``fake``: the hard shadow of the centre point, made lighter toward its edge.
  A feeler blocked by an object at distance t_b from the point (the light at
  distance D) lies inside a penumbra of width w = r t_b / (D - t_b) (similar
  triangles).  The blocking primitive tells how far inside its silhouette the
  feeler passed (``edge_distance``: the radius minus the closest approach to
  the centre for a sphere, the distance to the nearest edge for polygons,
  triangles and box faces, to the rim or side for cones); the light let
  through is 1 - min(1, edge distance / w): 0 deep in the shadow, 1 at its edge.

``transparent_shadows`` (off by default, not physical): a feeler passes
through surfaces that transmit light, its light multiplied by what the model
lets through (``feeler_transmission``: ``coef_trans`` classic, glass whole
physical), and is stopped only by opaque ones.  It is a feeler of its own
kind: with ``sampled`` soft shadows every point of the light gets a
transparent feeler; with ``fake`` it takes the fake penumbra's place (the
feeler stops hard at the first opaque surface: no penumbra is drawn, since
the penumbra rule is about one blocker and a transparent feeler may cross
several).
"""

from __future__ import annotations

import numpy as np

from whitted.accel.interface import Query
from whitted.sampling.keys import uniforms
from whitted.scene.model import DirectionalLight, Light
from whitted.trace.optics import offset_origin, shadow_epsilon
from whitted.stats import Stats
from whitted.vector import norm

MAX_TRANSPARENT_SURFACES = 32  # surfaces a transparent-shadow feeler may cross


def light_points(light: Light, settings, keys: np.ndarray | None = None, patches: bool = False):
    """The points a light is represented by: (position, outward normal,
    weight) each; a point light without radius (or soft shadows off, or
    fake) is its centre, weight 1; a directional light has no position.
    ``patches`` (the physical model's ``SAMPLE_PATCHES``): each sample is a
    patch of the sphere with its outward normal, weight 4 a (see above),
    else a point of weight a, without a normal.

    For sampled soft shadows the strata are the same for every shading point;
    given the keys of the shading points' feelers (n,) (integers naming the
    pixel, the sample, the ray's path in the tree and the light:
    :mod:`whitted.sampling.keys`), the jitter within each stratum is drawn
    for each point afresh from ``shadow_seed`` and its key, so a ray gets the
    same points in any bundle, process or command and on any CPU; positions
    and normals are then (n, 3) arrays, and the noise of one pixel is
    independent of its neighbours'."""
    if isinstance(light, DirectionalLight):
        return [(None, None, 1.0)]
    if light.radius <= 0.0 or settings.soft_shadows != "sampled":
        return [(light.position, None, 1.0)]
    jitter = None if keys is None else uniforms(keys, settings.shadow_seed, settings.shadow_samples)
    normals, share = stratified_sphere(settings.shadow_samples, settings.shadow_seed, jitter)
    scale = 4.0 if patches else 1.0  # a patch: times the cosine at its normal
    return [(light.position + light.radius * nk, nk if patches else None, scale * a)
            for nk, a in zip(normals, share)]


def stratified_sphere(n: int, seed: int, jitter: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """n unit vectors spread evenly over the sphere: strata of equal area in
    height (z uniform gives uniform area) and angle, jittered within each;
    and the share of the sphere's area each stands for (they add up to 1).
    ``jitter`` (m, n, 2) in [0, 1) gives m sets at once: vectors (n, m, 3)."""
    rows = max(1, int(round(np.sqrt(n / 2))))
    counts = np.full(rows, n // rows)
    counts[: n - counts.sum()] += 1
    row = np.repeat(np.arange(rows), counts)
    column = np.concatenate([np.arange(c) for c in counts])  # a handful of strata, not rays
    if jitter is None:
        jitter = np.random.default_rng(seed).random((1, n, 2))
    z = -1.0 + 2.0 * (row + jitter[..., 0]) / rows
    phi = 2.0 * np.pi * (column + jitter[..., 1]) / counts[row]
    s = np.sqrt(np.maximum(0.0, 1.0 - z**2))
    points = np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=-1).swapaxes(0, 1)  # (n, m, 3)
    share = 1.0 / (rows * counts[row])
    return (points[:, 0] if points.shape[1] == 1 and jitter.shape[0] == 1 else points), share


def toward_light(light: Light, position: np.ndarray | None, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors L from each point q (n, 3) to the light (or to one of its
    points), and the distances (inf for a directional light)."""
    if position is not None:
        to_light = position - q  # position (3,), or one per point (n, 3)
        dist = norm(to_light)
        return to_light / dist[:, None], dist
    assert isinstance(light, DirectionalLight)
    direction = -light.direction / np.linalg.norm(light.direction)
    return np.broadcast_to(direction, q.shape), np.full(len(q), np.inf)


def feeler(ctx, light: Light, position, q: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cast feelers from each q (off the surface on the side of the facing
    normal n) toward the light point.  Returns the share of its light that
    gets through (1 reached, 0 blocked, between for fake soft shadows and
    transparent shadows) and the object that blocked it (-1: none)."""
    precision = ctx.settings.ray_epsilon  # the spawn offset's precision (optics.ray_epsilon)
    origins = offset_origin(q, n, precision)
    directions, dist = toward_light(light, position, origins)  # position: (3,) or one per q
    t_max = dist * (1.0 - shadow_epsilon(precision))
    ctx.stats.rays["shadow"] += len(q)
    s = ctx.settings
    if s.transparent_shadows:  # first: it takes the place of the fake penumbra (module docstring)
        return _transparent_feeler(ctx, origins, directions, t_max)
    if s.soft_shadows == "fake" and not isinstance(light, DirectionalLight) and light.radius > 0.0:
        return _fake_soft_feeler(ctx, light, origins, directions, t_max)
    stats = ctx.stats
    before = sum(stats.tests.values())
    with stats.intersecting():
        blocker = ctx.intersector.any_hit(Query(origins, directions, t_max=t_max, stats=stats))
    stats.feeler_tests += sum(stats.tests.values()) - before
    if stats.compare_feelers:  # what closest-hit feelers would have cost (--stats)
        closest = Stats()
        with stats.intersecting():  # intersection work: timed as such, so --stats does not skew the share
            ctx.intersector.first_hit(Query(origins, directions, stats=closest))
        stats.closest_feeler_tests += sum(closest.tests.values())
    return (blocker < 0).astype(np.float64), blocker


def _fake_soft_feeler(ctx, light, origins, directions, t_max):
    """The fake soft shadow: the blocker's edge distance against the penumbra width."""
    with ctx.stats.intersecting():
        hits = ctx.intersector.first_hit(Query(origins, directions, stats=ctx.stats))
    blocked = np.flatnonzero(hits.t < t_max)
    passed = np.ones(len(origins))
    edge = np.zeros(len(blocked))
    t_b = hits.t[blocked]
    points = origins[blocked] + t_b[:, None] * directions[blocked]
    for g, group in enumerate(ctx.groups):  # one call per kind of shape
        sel = np.flatnonzero(hits.group[blocked] == g)
        if len(sel):
            edge[sel] = group.edge_distance(points[sel], directions[blocked][sel], hits.prim[blocked][sel])
    dist_to_light = t_max[blocked] / (1.0 - shadow_epsilon(ctx.settings.ray_epsilon))
    width = light.radius * t_b / np.maximum(dist_to_light - t_b, 1e-12)
    with np.errstate(invalid="ignore", divide="ignore"):
        passed[blocked] = 1.0 - np.minimum(1.0, np.where(width > 0, edge / width, np.inf))
    blocker = np.full(len(origins), -1)
    blocker[blocked] = hits.obj[blocked]
    return passed, blocker


def _transparent_feeler(ctx, origins, directions, t_max):
    """Transparent shadows: walk each feeler through the surfaces it meets,
    multiplying by their transmission, until it reaches the light or meets an
    opaque surface."""
    passed = np.ones(len(origins))
    blocker = np.full(len(origins), -1)
    live = np.arange(len(origins))
    o, remaining = origins.copy(), t_max.copy()
    for _ in range(MAX_TRANSPARENT_SURFACES):  # surfaces crossed, not rays
        if len(live) == 0:
            break
        with ctx.stats.intersecting():
            hits = ctx.intersector.first_hit(Query(o[live], directions[live], stats=ctx.stats))
        crossed = hits.t < remaining[live]
        live, t, obj = live[crossed], hits.t[crossed], hits.obj[crossed]
        through = ctx.model.feeler_transmission(ctx.material_of_object[obj])
        passed[live] *= through
        opaque = through <= 0.0
        blocker[live[opaque]] = obj[opaque]
        keep = ~opaque
        live, t = live[keep], t[keep]
        # continue just beyond the surface
        q = o[live] + t[:, None] * directions[live]
        o[live] = offset_origin(q, directions[live], ctx.settings.ray_epsilon)
        remaining[live] -= norm(o[live] - (q - t[:, None] * directions[live]))
    return passed, blocker
