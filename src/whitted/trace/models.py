"""The two shading models, one class each (``docs/rendering-contract.md``).

The tracer (:mod:`whitted.trace.tracer`, :mod:`whitted.trace.shading`) runs
the lecture's steps; whatever a step computes differently in the two models
is a method here, so the tracer has no ``if model == ...``:

==========================  =================================  ==================================
step                        :class:`ClassicModel` (Phong)      :class:`PhysicalModel` (Mitsuba)
==========================  =================================  ==================================
``ambient``                 ka C (A + sum of A_L)              none
``shaded_by_lights``        every surface                      diffuse surfaces only
``from_light``              kd C I (N.L) + ks I (R.V)^n        rho / pi I (N.L) / r^2
``SAMPLE_PATCHES``          a light sample: a point, a I       a patch: 4 a I cos at the emitter
``coefficients``            coef_refl, coef_trans, 1/ior       mirror tint, exact Fresnel
``total_internal_reflect``  d2 becomes the mirror ray (or one  F = 1 went to the reflected ray
                            ray of kr + kt: ``tir_rule``)
``feeler_transmission``     coef_trans                         glass lets the feeler through
==========================  =================================  ==================================

Each model has its own :class:`MaterialTable`: the parameters of its
material kind (``scene.model.ClassicMaterial`` or ``PhysicalMaterial``) as
arrays indexed by material number.  A third model is one more class and an
entry in :data:`MODELS`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from whitted.errors import InputError
from whitted.scene.model import Checker, ClassicMaterial, ImageTexture, Pattern, PhysicalMaterial, Scene
from whitted.trace.lights import distance_falloff
from whitted.trace.optics import fresnel_dielectric
from whitted.vector import dot, take_rows


@dataclass
class MaterialTable:
    """Every material's parameters as arrays indexed by material number, so a
    bundle of hits looks its materials up at once.  The colour columns are
    common to both models; each model's table adds its own."""

    names: list[str]
    color: np.ndarray  # (M, 3) classic C, physical reflectance rho
    checker: np.ndarray  # bool: colour from a checker texture
    color_a: np.ndarray
    color_b: np.ndarray
    checker_size: np.ndarray

    @classmethod
    def from_scene(cls, scene: Scene, model: str, material_type: type, base, columns) -> "MaterialTable":
        """The table of the scene's materials, each of ``material_type``; ``base(m)``
        is its colour, ``columns(m)`` its model's own parameters (a dict)."""
        names = list(scene.materials)
        rows = []
        for name in names:
            m = scene.materials[name]
            if not isinstance(m, material_type):
                raise InputError(f"material {name!r} is not a {model}-model material", scene.source or None)
            tex = m.texture if isinstance(m.texture, Checker) else None  # the others: whitted.textures
            color = base(m)
            rows.append(dict(
                color=color,
                checker=tex is not None,
                color_a=tex.color_a if tex is not None else color,
                color_b=tex.color_b if tex is not None else color,
                checker_size=tex.size if tex is not None else 1.0,
                **columns(m),
            ))
        table = {key: np.array([r[key] for r in rows]) for key in rows[0]} if rows else {}
        made = cls(names=names, **table)
        # per material: a solid pattern or an image texture (whitted.textures, trace.shading.textured_color)
        made.others = [m.texture if isinstance(m.texture, (Pattern, ImageTexture)) else None
                       for m in (scene.materials[name] for name in names)]
        return made

    def surface_color(self, mat: np.ndarray, q: np.ndarray, n_geom: np.ndarray) -> np.ndarray:
        """The colour C (classic) or reflectance rho (physical) at each hit: the
        material's own, or its checker texture evaluated at q (see model.Checker)."""
        color = take_rows(self.color, mat).astype(np.float64)
        textured = np.flatnonzero(self.checker[mat])
        if len(textured):
            m = mat[textured]
            p, n = q[textured], np.abs(n_geom[textured])
            dominant = np.argmax(n, axis=1)
            # the two axes other than the dominant one, in increasing order
            first = np.where(dominant == 0, 1, 0)
            second = np.where(dominant == 2, 1, 2)
            rows = np.arange(len(textured))
            size = self.checker_size[m]
            squares = np.floor(p[rows, first] / size) + np.floor(p[rows, second] / size)
            even = (squares % 2.0) == 0.0
            color[textured] = np.where(even[:, None], self.color_a[m], self.color_b[m])
        return color


@dataclass
class ClassicTable(MaterialTable):
    ka: np.ndarray
    kd: np.ndarray
    ks: np.ndarray
    shininess: np.ndarray
    coef_refl: np.ndarray
    coef_trans: np.ndarray
    ior: np.ndarray


@dataclass
class PhysicalTable(MaterialTable):
    kind: np.ndarray  # KIND_CODES
    specular: np.ndarray  # (M, 3) mirror tint
    int_ior: np.ndarray
    ext_ior: np.ndarray


KIND_CODES = {"diffuse": 0, "mirror": 1, "glass": 2}


@dataclass
class Incoming:
    """Light arriving at some hits (``rows``) from one point of one light:
    the unit vectors L toward it and the distances, its intensity (I_L times
    the point's weight and the share the feeler let through), N.L (k, 1),
    and, for a patch of a spherical light, the patch's outward normal."""

    light: object
    rows: np.ndarray
    L: np.ndarray
    dist: np.ndarray
    intensity: np.ndarray
    cos: np.ndarray
    from_point: bool  # False for a directional light
    emitter_normal: np.ndarray | None


class ClassicModel:
    """The lecture's Phong model.  Ambient always; diffuse and specular only
    from lights the feeler reaches; constant coef_refl and coef_trans."""

    name = "classic"
    SAMPLE_PATCHES = False  # a sampled spherical light is points of intensity a I_L

    def __init__(self, scene: Scene):
        self.table: ClassicTable = ClassicTable.from_scene(
            scene, self.name, ClassicMaterial, lambda m: m.color,
            lambda m: dict(ka=m.ka, kd=m.kd, ks=m.ks, shininess=m.shininess, coef_refl=m.coef_refl,
                           coef_trans=m.coef_trans, ior=m.ior))
        ambient = np.asarray(scene.settings.ambient, dtype=np.float64)
        self.ambient_total = ambient + sum((np.asarray(l.ambient) for l in scene.lights), np.zeros(3))
        self.merged_tir = scene.settings.tir_rule == "merged"

    def ambient(self, hit, C: np.ndarray) -> np.ndarray:
        """ambient = ka * C * (A + sum of A_L): there whether or not q is shadowed."""
        return self.table.ka[hit.mat][:, None] * C * self.ambient_total[None, :]

    def shaded_by_lights(self, hit) -> np.ndarray:
        """Which hits the lights shade directly: all of them."""
        return np.ones(len(hit.q), bool)

    def from_light(self, hit, C: np.ndarray, arriving: Incoming) -> tuple[np.ndarray, np.ndarray]:
        """Lecture: "color computed at q, due to light from L, using Phong's
        model": the diffuse kd C I (N.L) and the specular ks I (R.V)^n."""
        t, lit, I, cos = self.table, arriving.rows, arriving.intensity, arriving.cos
        if distance_falloff(arriving.light):
            I = I / arriving.dist[:, None] ** 2
        m = hit.mat[lit]
        diffuse = t.kd[m][:, None] * take_rows(C, lit) * I * cos
        R = 2.0 * cos * take_rows(hit.n, lit) - arriving.L
        r_dot_v = np.maximum(0.0, dot(R, take_rows(hit.v, lit)))
        specular = t.ks[m][:, None] * I * (r_dot_v ** t.shininess[m])[:, None]
        return diffuse, specular

    def coefficients(self, hit) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(coefRefl, coefTrans, eta) at each hit: the material's constants;
        eta = eta_incident / eta_transmitted, 1/ior entering and ior leaving."""
        t, m = self.table, hit.mat
        ior = np.where(t.ior[m] > 0.0, t.ior[m], 1.0)  # NFF files give ior 0 to opaque surfaces
        eta = np.where(hit.entering, 1.0 / ior, ior)
        kr = np.repeat(t.coef_refl[m][:, None], 3, axis=1)
        kt = np.repeat(t.coef_trans[m][:, None], 3, axis=1)
        return kr, kt, eta

    def total_internal_reflection(self, d1, d2, coef_refl, coef_trans, tir) -> None:
        """Total internal reflection, by ``tir_rule``: "mirror_ray" (the contract's) makes the
        transmitted ray the mirror ray, weight coefTrans, beside the reflected ray; "merged" (the
        SPD's rule 9) spawns no transmitted ray, the one reflected ray carrying coefRefl + coefTrans."""
        if self.merged_tir:
            coef_refl[tir] += coef_trans[tir]
            coef_trans[tir] = 0.0
        else:
            d2[tir] = d1[tir]

    def feeler_transmission(self, mat: np.ndarray) -> np.ndarray:
        """The share of a transparent-shadow feeler's light a surface lets through: coef_trans."""
        return self.table.coef_trans[mat]


class PhysicalModel:
    """What Mitsuba's built-in plugins compute.  Lambertian rho/pi under point
    (I cos / r^2) and directional (E cos) lights; ideal mirror; glass with
    exact Fresnel, the transmitted weight scaled by (eta_i / eta_t)^2."""

    name = "physical"
    SAMPLE_PATCHES = True  # a sampled spherical light is patches radiating 4 a I cos

    def __init__(self, scene: Scene):
        self.table: PhysicalTable = PhysicalTable.from_scene(
            scene, self.name, PhysicalMaterial, lambda m: m.reflectance,
            lambda m: dict(kind=KIND_CODES[m.kind], specular=m.specular_reflectance, int_ior=m.int_ior,
                           ext_ior=m.ext_ior))

    def ambient(self, hit, C: np.ndarray) -> np.ndarray:
        """No ambient term: light comes from the lights only."""
        return np.zeros((len(hit.q), 3))

    def shaded_by_lights(self, hit) -> np.ndarray:
        """Which hits the lights shade directly: the diffuse surfaces (a mirror
        or glass only passes light on)."""
        return self.table.kind[hit.mat] == KIND_CODES["diffuse"]

    def from_light(self, hit, C: np.ndarray, arriving: Incoming) -> tuple[np.ndarray, np.ndarray]:
        """Lambertian: rho / pi * I cos / r^2 (a directional light: E cos), times
        the cosine at the emitter for a patch of a spherical light; no specular."""
        dist = arriving.dist
        falloff = 1.0 / dist ** 2 if arriving.from_point else np.ones(len(arriving.rows))
        if arriving.emitter_normal is not None:  # a patch of a spherical light: cosine at the emitter
            falloff = falloff * np.maximum(0.0, -dot(arriving.L, arriving.emitter_normal))
        diffuse = take_rows(C, arriving.rows) / np.pi * arriving.intensity * arriving.cos * falloff[:, None]
        return diffuse, np.zeros_like(diffuse)

    def coefficients(self, hit) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(coefRefl, coefTrans, eta): the mirror's tint; glass by exact Fresnel,
        eta = ext/int entering and int/ext leaving."""
        t, m = self.table, hit.mat
        kind = t.kind[m]
        eta = np.where(hit.entering, t.ext_ior[m] / t.int_ior[m], t.int_ior[m] / t.ext_ior[m])
        kr = np.zeros((len(m), 3))
        kt = np.zeros((len(m), 3))
        mirror = kind == KIND_CODES["mirror"]
        kr[mirror] = t.specular[m[mirror]]
        glass = np.flatnonzero(kind == KIND_CODES["glass"])
        if len(glass):
            cos_i = -dot(hit.d[glass], hit.n[glass])
            F = fresnel_dielectric(cos_i, eta[glass])
            kr[glass] = F[:, None]
            # radiance leaving through the surface is scaled by (eta_i / eta_t)^2
            kt[glass] = ((1.0 - F) * eta[glass] ** 2)[:, None]
        return kr, kt, eta

    def total_internal_reflection(self, d1, d2, coef_refl, coef_trans, tir) -> None:
        """Total internal reflection: Fresnel F = 1 already went to the reflected ray (one ray,
        under either ``tir_rule``)."""
        coef_trans[tir] = 0.0

    def feeler_transmission(self, mat: np.ndarray) -> np.ndarray:
        """Glass lets a transparent-shadow feeler through whole; anything else stops it."""
        return np.where(self.table.kind[mat] == KIND_CODES["glass"], 1.0, 0.0)


MODELS = {model.name: model for model in (ClassicModel, PhysicalModel)}


def shading_model(scene: Scene):
    """The scene's model (``settings.model``), made ready for its materials."""
    return MODELS[scene.settings.model](scene)
