"""The local colour (lecture: "color computed at q, due to light from L,
using Phong's model", for each light source L).

:func:`local_color` is the lecture's loop over the lights; what it adds at
each step comes from the scene's shading model
(:mod:`whitted.trace.models`: the classic Phong model or the physical one),
whether the feeler gets through from :mod:`whitted.trace.shadows`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from whitted import textures
from whitted.sampling.keys import child_keys, feeler_branch, keys_or_index
from whitted.scene.model import Pattern
from whitted.trace.lights import spot_falloff
from whitted.trace.models import Incoming
from whitted.trace.shadows import feeler, light_points, toward_light
from whitted.vector import add_rows, dot, take_rows


@dataclass
class LightTerms:
    """One light's part at each of n hits: whether the hit faces it (N.L > 0
    on a surface the lights shade), the feelers cast toward it, the share of
    its light that got through (1 lit, 0 in shadow), the object that blocked
    a feeler (-1: none), and the diffuse and specular terms it adds."""

    faces: np.ndarray
    feelers: np.ndarray
    passed: np.ndarray
    blocker: np.ndarray
    diffuse: np.ndarray
    specular: np.ndarray

    @classmethod
    def none(cls, n: int) -> "LightTerms":
        return cls(np.zeros(n, bool), np.zeros(n, dtype=np.int64), np.zeros(n), np.full(n, -1),
                   np.zeros((n, 3)), np.zeros((n, 3)))


def local_color(ctx, hit, use_feelers: bool) -> np.ndarray:
    """Lecture: the "Local Component" loop, ``for (each light source L)``.

    ``hit`` holds the compacted hits: q, N (unit, facing the ray), V = -d,
    the geometric normal, material and node ids.  Returns colour (n, 3)."""
    model = ctx.model
    C = model.table.surface_color(hit.mat, hit.q, hit.n_geom)
    C = textured_color(ctx, hit, C)  # solid patterns and image textures
    computed = model.ambient(hit, C)  # there whether or not q is shadowed
    ctx.recorder.ambient(hit.ids, computed)
    keys = keys_or_index(getattr(hit, "keys", None), len(hit.q))  # the rays' integer names seed the soft-shadow jitter
    for index, light in enumerate(ctx.lights):  # a few lights, not rays
        terms = light_at(ctx, hit, C, light, use_feelers, child_keys(keys, feeler_branch(index)))
        computed += terms.diffuse + terms.specular
        ctx.recorder.light(hit.ids, index, terms)
    return computed


def light_at(ctx, hit, C: np.ndarray, light, use_feelers: bool, keys: np.ndarray | None = None) -> LightTerms:
    """One light's part at each hit: "if (feeler ray from q toward L does not
    intersect the surface of any object before reaching L) computedColor +=
    color computed at q, due to light from L" -- the light is one point, or
    many on its sphere for sampled soft shadows, each with its own feeler
    (``keys``: the integer names of the feelers toward this light, which seed
    the points' jitter)."""
    model = ctx.model
    terms = LightTerms.none(len(hit.q))
    shaded = model.shaded_by_lights(hit)
    points = light_points(light, ctx.settings, keys_or_index(keys, len(hit.q)), patches=model.SAMPLE_PATCHES)
    for position, emitter_normal, weight in points:
        L, dist = toward_light(light, position, hit.q)
        n_dot_l = dot(hit.n, L)
        candidates = np.flatnonzero((n_dot_l > 0.0) & shaded)
        terms.faces[candidates] = True
        share = np.ones(len(candidates))
        if use_feelers:
            terms.feelers[candidates] += 1
            # "if (feeler ray from q toward L does not intersect the surface of any object before reaching L)"
            at = position if position is None or position.ndim == 1 else take_rows(position, candidates)
            share, blocked_by = feeler(ctx, light, at, take_rows(hit.q, candidates), take_rows(hit.n, candidates))
            blocker = terms.blocker[candidates]
            terms.blocker[candidates] = np.where(blocker < 0, blocked_by, blocker)
        lit, share = candidates[share > 0.0], share[share > 0.0]
        terms.passed[lit] += share / len(points)
        L_lit = take_rows(L, lit)
        # a spot light's share in this direction (1 for the other lights)
        intensity = np.broadcast_to(light.intensity, (len(lit), 3)) * (weight * share * spot_falloff(light, L_lit))[:, None]
        normal = emitter_normal
        if normal is not None and normal.ndim == 2:  # one per hit: the lit ones
            normal = take_rows(normal, lit)
        arriving = Incoming(light, lit, L_lit, dist[lit], intensity, n_dot_l[lit][:, None], position is not None,
                            normal)
        diffuse, specular = model.from_light(hit, C, arriving)
        add_rows(terms.diffuse, lit, diffuse)
        add_rows(terms.specular, lit, specular)
    return terms


def textured_color(ctx, hit, color: np.ndarray) -> np.ndarray:
    """``color`` with the hits on materials with a solid pattern or an image
    texture (see :mod:`whitted.textures`) replaced by the texture's colour:
    a pattern at the hit in pattern space, an image at the surface's (u, v)."""
    others = getattr(ctx.materials, "others", None)
    if not others or not any(t is not None for t in others):
        return color
    for m in np.unique(hit.mat):  # a few textured materials, not rays
        texture = others[m]
        if texture is None:
            continue
        sel = np.flatnonzero(hit.mat == m)
        q = hit.q[sel]
        if isinstance(texture, Pattern):
            to_object = ctx.object_inverse[hit.obj[sel]] if texture.space == "object" else np.eye(4)[None]
            p = textures.pattern_space(np.broadcast_to(to_object, (len(sel), 4, 4)), np.linalg.inv(texture.transform), q)
            color[sel] = textures.pattern_color(texture, p)
            continue
        uv = np.zeros((len(sel), 2))
        planar = np.zeros(len(sel), bool)
        for g in np.unique(hit.group[sel]):  # one call per kind of shape
            k = np.flatnonzero(hit.group[sel] == g)
            group = ctx.groups[g]
            uv[k] = group.surface_uv(q[k], hit.prim[sel][k])
            planar[k] = group.planar_uv(hit.prim[sel][k])
        color[sel] = textures.image_color(texture, uv, planar)
    return color
