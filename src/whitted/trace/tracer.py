"""The lecture's ray tracer, on bundles of rays.

    Color rayTracer(Point p, Direction d, int depth) {
        if (ray from p along d does not intersect the surface of any object)
            return background;
        q = first point of intersection
        computedColor = local component (for each light source L, with a feeler)
        if (depth > 0) {                                   // global component
            d1 = unit vector from q in direction of perfect reflection
            d2 = unit vector from q in direction of transmission
            computedColor += coefRefl  * rayTracer(q, d1, depth - 1)
            computedColor += coefTrans * rayTracer(q, d2, depth - 1)
        }
        return computedColor;
    }

:func:`ray_tracer` is that function, where ``p`` and ``d`` are arrays of N
rays.  Rays that miss are answered at once; the rest are compacted (index
arrays) before shading; the reflected and transmitted rays that survive the
depth and weight cut-offs are gathered into one bundle for the recursive
call, and their colours are added back to the rays that spawned them.  A
single ray (``explain``) is a bundle of one and runs the same code.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from whitted.accel import make_intersector
from whitted.accel.interface import Query
from whitted.geometry.build import compile_shapes
from whitted.sampling.keys import REFLECTED, TRANSMITTED, child_keys, keys_or_index
from whitted.scene.model import Scene
from whitted.stats import Stats
from whitted.trace.models import shading_model
from whitted.trace.optics import offset_origin, reflect, refine_hit_points, refract
from whitted.trace.recorder import NO_RECORDER, Recorder
from whitted.trace.shading import local_color
from whitted.vector import add_rows, dot, max_component, put_rows, take_rows

STAGES = ("local", "shadows", "full")  # the lecture's three versions of the tracer


class TraceContext:
    """A scene made ready for tracing: primitive groups, the intersector,
    the shading model (with its material table), and the settings; plus the
    statistics and the recorder (:mod:`whitted.trace.recorder`) that every
    step reports to."""

    def __init__(self, scene: Scene, stats: Stats | None = None, recorder: Recorder | None = None):
        s = scene.settings
        self.scene = scene
        self.settings = s
        self.groups = compile_shapes(scene.objects, sphere_test=s.sphere_test, polygon_test=s.polygon_test,
                                     groups=scene.groups)
        self.intersector = make_intersector(s.accel, self.groups)
        self.model = shading_model(scene)
        self.materials = self.model.table
        index = {name: i for i, name in enumerate(self.materials.names)}
        self.material_of_object = np.array([index[o.material] for o in scene.objects], dtype=int)
        # each object's world-to-object matrix, for textures in the object's own space
        matrices = np.array([np.eye(4) if o.transform is None else o.transform for o in scene.objects])
        self.object_inverse = np.linalg.inv(matrices.reshape(-1, 4, 4))
        self.lights = scene.lights
        self.background = np.asarray(s.background, dtype=np.float64)
        self.stats = stats if stats is not None else Stats()
        self.recorder = recorder if recorder is not None else NO_RECORDER


@dataclass
class HitPoints:
    """The rays of a bundle that hit something, compacted: where (q), the
    unit normal facing the ray (n), the geometric normal (n_geom, facing),
    whether the ray enters the surface, V = -d, d, material, object and the
    index of each in the bundle (rows) and the recorder's ids; the group and
    primitive hit; the integer key of each ray (:mod:`whitted.sampling.keys`)."""

    rows: np.ndarray
    q: np.ndarray
    n: np.ndarray
    n_geom: np.ndarray
    entering: np.ndarray
    d: np.ndarray
    v: np.ndarray
    t: np.ndarray
    obj: np.ndarray
    mat: np.ndarray
    ids: np.ndarray | None
    group: np.ndarray | None = None
    prim: np.ndarray | None = None
    keys: np.ndarray | None = None


def first_point_of_intersection(ctx: TraceContext, p: np.ndarray, d: np.ndarray, ids=None,
                                keys=None) -> HitPoints:
    """Lecture: "q = first point of intersection with an object's surface",
    with the normals there turned to face the ray."""
    with ctx.stats.intersecting():
        hits = ctx.intersector.first_hit(Query(p, d, stats=ctx.stats))
    rows = np.flatnonzero(hits.mask)
    t, d_hit = hits.t[rows], take_rows(d, rows)
    group, prim = hits.group[rows], hits.prim[rows]
    p_hit = take_rows(p, rows)
    q = p_hit + t[:, None] * d_hit
    if ctx.settings.ray_epsilon == "float64":  # the offset it spawns with needs q to float64 precision
        q, t = refine_hit_points(ctx.groups, p_hit, d_hit, t, group, prim, q)
    n_geom = np.empty_like(q)
    n_shade = np.empty_like(q)
    for g, shapes in enumerate(ctx.groups):  # one call per kind of shape
        sel = np.flatnonzero(group == g)
        if len(sel) == len(q):  # every hit on this kind of shape: no gathering
            n_geom[:], n_shade[:] = shapes.normals(q, prim)
        elif len(sel):
            geometric, shading = shapes.normals(take_rows(q, sel), prim[sel])
            put_rows(n_geom, sel, geometric)
            put_rows(n_shade, sel, shading)
    # N faces the ray: N . d < 0 (contract); the ray enters where it meets the outward side
    entering = dot(n_geom, d_hit) < 0.0
    flip = np.where(entering, 1.0, -1.0)[:, None]
    n_geom, n_shade = n_geom * flip, n_shade * flip
    # an interpolated normal may lean away from the ray; keep it on the ray's side
    away = dot(n_shade, d_hit) >= 0.0
    n_shade[away] = n_geom[away]
    obj = hits.obj[rows]
    hit = HitPoints(rows, q, n_shade, n_geom, entering, d_hit, -d_hit, t, obj,
                    ctx.material_of_object[obj], None if ids is None else ids[rows], group, prim,
                    keys_or_index(keys, len(d))[rows])
    ctx.recorder.hits(ids, hit)
    return hit


def trace_eye_rays(ctx: TraceContext, p: np.ndarray, d: np.ndarray, depth: int | None = None,
                   keys: np.ndarray | None = None) -> np.ndarray:
    """The top-level routine's call ``rayTracer(positionEye, d, maxDepth)``
    for a bundle of eye rays (``depth``: ``max_depth`` unless given;
    ``keys``: the rays' integer names, :func:`whitted.sampling.keys.eye_ray_keys`
    of their film positions, by default their place in the bundle).
    Returns their colours (N, 3)."""
    depth = ctx.settings.max_depth if depth is None else depth
    weight = np.ones((len(p), 3))  # the product of coefficients along the path: 1 for an eye ray
    ids = ctx.recorder.new_rays("eye", None, p, d, depth, weight)
    return ray_tracer(ctx, p, d, depth, weight, ids, eye=True, keys=keys)


def ray_tracer(ctx: TraceContext, p: np.ndarray, d: np.ndarray, depth: int, weight: np.ndarray,
               ids: np.ndarray | None = None, eye: bool = False, keys: np.ndarray | None = None) -> np.ndarray:
    """Lecture: ``Color rayTracer(Point p, Direction d, int depth)``, for a
    bundle of rays p, d (N, 3).  ``weight`` (N, 3) is the product of the
    coefficients along each ray's path, for the min_weight cut-off; ``eye``:
    these are the eye rays (counted here, for --stats); ``keys`` (N,) name each
    ray by integers (its pixel, sample and path: :mod:`whitted.sampling.keys`),
    to seed its random choices.  Returns the colours (N, 3)."""
    n = len(p)
    stage = ctx.settings.stage
    # if (ray from p along d does not intersect the surface of any object) return background
    color = np.tile(ctx.background, (n, 1))
    hit = first_point_of_intersection(ctx, p, d, ids, keys)
    if eye:
        ctx.stats.rays["eye"] += n
        ctx.stats.eye_hits += len(hit.rows)
    if len(hit.rows) == 0:
        return color
    # the local component, with feelers unless this is the local-only tracer
    computed = local_color(ctx, hit, use_feelers=stage != "local")
    # the global component: reflection and transmission, while depth > 0
    if stage == "full":
        computed += global_component(ctx, hit, depth, weight[hit.rows])
    color[hit.rows] = computed
    ctx.recorder.color(hit.ids, computed)
    return color


def global_component(ctx: TraceContext, hit: HitPoints, depth: int, weight: np.ndarray) -> np.ndarray:
    """Lecture: the "Global Component": ``computedColor += coefRefl *
    rayTracer(q, d1, depth - 1) + coefTrans * rayTracer(q, d2, depth - 1)``.

    Both kinds of secondary ray go down in one bundle; each carries the
    index of the hit that spawned it so its colour is added back there."""
    n = len(hit.q)
    coef_refl, coef_trans, eta = ctx.model.coefficients(hit)
    # d1: perfect reflection; d2: transmission by Snell's law, where the surface lets light through
    d1 = reflect(hit.d, hit.n)
    d2, tir = d1.copy(), np.zeros(n, bool)  # d1 where nothing is transmitted: never traced
    transmits = max_component(coef_trans) > 0.0  # before the rule, which may move coefTrans away
    clear = np.flatnonzero(transmits)
    transmitted, tir[clear] = refract(take_rows(hit.d, clear), take_rows(hit.n, clear), eta[clear])
    put_rows(d2, clear, transmitted)
    ctx.model.total_internal_reflection(d1, d2, coef_refl, coef_trans, tir)  # each model has its rule

    spawned = []  # (kind, rows of the hits, origins, directions, coefficients, path weights, keys)
    for kind, coef, dirs in (("reflected", coef_refl, d1), ("transmitted", coef_trans, d2)):
        wanted = max_component(coef) > 0.0
        path_weight = weight * coef
        if depth <= 0:
            ctx.stats.events["depth limit"] += int(wanted.sum())
            ctx.recorder.stopped(hit.ids, kind, wanted, "depth")
            continue
        # accumulated-weight cut-off: stop when the path's weight falls below min_weight
        heavy = max_component(path_weight) >= ctx.settings.min_weight
        ctx.stats.events["weight cut-off"] += int((wanted & ~heavy).sum())
        ctx.recorder.stopped(hit.ids, kind, wanted & ~heavy, "weight")
        if kind == "transmitted":
            ctx.stats.events["total internal reflection"] += int((transmits & tir).sum())
        rows = np.flatnonzero(wanted & heavy)
        ctx.stats.rays[kind] += len(rows)
        # the ray starts just off the surface on the side it leaves by: the normal's side for
        # a reflection (a total internal reflection too), the far side for a transmission
        n_rows = take_rows(hit.n, rows)
        leaves_by = n_rows if kind == "reflected" else np.where(tir[rows, None], n_rows, -n_rows)
        branch = REFLECTED if kind == "reflected" else TRANSMITTED
        origins = offset_origin(take_rows(hit.q, rows), leaves_by, ctx.settings.ray_epsilon)
        spawned.append((kind, rows, origins, *(take_rows(a, rows) for a in (dirs, coef, path_weight)),
                        child_keys(keys_or_index(hit.keys, n)[rows], branch)))

    computed = np.zeros((n, 3))
    if not spawned or sum(len(s[1]) for s in spawned) == 0:
        return computed
    ids = [ctx.recorder.new_rays(kind, None if hit.ids is None else hit.ids[rows], o, d_, depth - 1, w, c,
                                 tir[rows] if kind == "transmitted" else None)
           for kind, rows, o, d_, c, w, _ in spawned]
    colours = ray_tracer(
        ctx,
        np.concatenate([s[2] for s in spawned]),
        np.concatenate([s[3] for s in spawned]),
        depth - 1,
        np.concatenate([s[5] for s in spawned]),
        None if ids[0] is None else np.concatenate(ids),
        keys=np.concatenate([s[6] for s in spawned]),
    )
    # each spawned ray's colour, times its coefficient, added to the hit it came from
    start = 0
    for _, rows, _, _, coef, _, _ in spawned:  # reflected, then transmitted
        add_rows(computed, rows, coef * colours[start:start + len(rows)])
        start += len(rows)
    return computed
