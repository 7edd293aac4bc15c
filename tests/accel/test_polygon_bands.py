"""The crossing test over bands in the compiled engine: the same images and counts as over all edges.

* SPD gears (144-sided concave faces) at 64x64: the compiled engine with
  bands renders the bytes, ray counts, events and (same structure) the test
  and node counts of the engine without bands, and the numpy path's image
  and ray counts;
* in the two-level walk, banded polygons in instances and beside them give
  brute force's hits (the band tables of the levels concatenated).
"""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from whitted import kernels
from whitted.accel import make_intersector
from whitted.accel.interface import Query
from whitted.geometry import polygon
from whitted.geometry.build import compile_shapes
from whitted.scene.load import load_scene
from whitted.scene.toml_format import load_toml
from whitted.stats import Stats
from whitted.trace.render import render

needs_numba = pytest.mark.skipif(not kernels.AVAILABLE, reason=kernels.REASON)


def summary(path, accel, engine, monkeypatch, bands=True):
    monkeypatch.setenv("WHITTED_ENGINE", engine)
    monkeypatch.setattr(polygon, "BAND_MIN_VERTICES", polygon.BAND_MIN_VERTICES if bands else 10**9)
    scene = load_scene(path)
    scene.settings.width = scene.settings.height = 64
    scene.settings.accel = accel
    stats = Stats()
    image = np.ascontiguousarray(render(scene, stats=stats, workers=1), dtype=np.float64)
    return {"sha256": hashlib.sha256(image.tobytes()).hexdigest(), "rays": dict(stats.rays),
            "events": dict(stats.events), "eye_hits": int(stats.eye_hits), "tests": dict(stats.tests),
            "traversal": dict(stats.traversal)}


@needs_numba
def test_gears_render_the_same_with_bands_and_without(spd_dir, monkeypatch):
    from whitted.accel.engine import CompiledBVH

    path = spd_dir / "gears_s1.nff"
    groups = compile_shapes(load_scene(path).objects)
    big = [g for g in groups if isinstance(g, polygon.PolygonGroup)][0]
    assert np.count_nonzero(big.band_start >= 0) == np.count_nonzero(big.counts >= polygon.BAND_MIN_VERTICES) > 0
    assert isinstance(make_intersector("compiled", groups), CompiledBVH)
    banded = summary(path, "compiled", "compiled", monkeypatch)
    assert banded == summary(path, "compiled", "compiled", monkeypatch, bands=False)  # to the counters
    numpy_path = summary(path, "bvh", "numpy", monkeypatch, bands=False)
    for field in ("sha256", "rays", "events", "eye_hits"):  # the tests and nodes are each structure's own
        assert banded[field] == numpy_path[field], field
    assert banded["sha256"] == summary(path, "bvh", "numpy", monkeypatch)["sha256"]  # numpy with bands too


def star(k, centre, radius, y):
    """A horizontal star of k vertices (concave) at height y, as TOML vertices."""
    angles = np.linspace(0, 2 * np.pi, k, endpoint=False)
    r = radius * np.where(np.arange(k) % 2, 1.0, 0.55)
    xs, zs = centre[0] + r * np.cos(angles), centre[1] + r * np.sin(angles)
    return "[" + ", ".join(f"[{float(x)!r}, {float(y)!r}, {float(z)!r}]" for x, z in zip(xs, zs)) + "]"


def instanced_stars_scene(tmp_path):
    text = f"""\
[render]
width = 24
height = 18

[camera]
eye = [0.5, 4.0, 7.0]
look_at = [0, 0, 0]
fov = 50

[[lights]]
type = "point"
position = [3, 6, 4]

[materials.m]
color = [0.8, 0.5, 0.3]
kd = 0.7

[[objects]]
type = "polygon"
vertices = {star(60, (0.0, 0.0), 2.5, -0.5)}
material = "m"

[groups.flower]
[[groups.flower.objects]]
type = "polygon"
vertices = {star(40, (0.0, 0.0), 0.8, 0.0)}
material = "m"
[[groups.flower.objects]]
type = "polygon"
vertices = [[-0.2, 0.3, -0.2], [0.2, 0.3, -0.2], [0.2, 0.3, 0.2], [-0.2, 0.3, 0.2]]
material = "m"

[[objects]]
type = "instance"
group = "flower"
transform = [{{translate = [-1, 0.2, 0]}}]

[[objects]]
type = "instance"
group = "flower"
transform = [{{rotate = {{axis = [1, 0, 0], angle = 30}}}}, {{translate = [1, 0.5, 0.5]}}]
"""
    path = tmp_path / "stars.toml"
    path.write_text(text)
    return load_toml(path)


@needs_numba
def test_banded_polygons_in_instances_hit_as_brute_force(tmp_path, monkeypatch):
    from whitted.accel.engine.two_level import TwoLevelBVH

    monkeypatch.delenv("WHITTED_ENGINE", raising=False)
    scene = instanced_stars_scene(tmp_path)
    groups = compile_shapes(scene.objects, groups=scene.groups)
    engine = make_intersector("compiled", groups)
    assert isinstance(engine, TwoLevelBVH), "the two-level walk did not take the scene"
    monkeypatch.setattr(polygon, "BAND_MIN_VERTICES", 10**9)
    brute = make_intersector("none", compile_shapes(scene.objects, groups=scene.groups))  # every edge
    rng = np.random.default_rng(2)
    o = np.array([0.5, 4.0, 7.0]) + rng.normal(scale=0.2, size=(20000, 3))
    d = rng.uniform([-2.5, -0.6, -2.5], [2.5, 0.8, 2.5], size=(20000, 3)) - o
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    a, b = engine.first_hit(Query(o, d)), brute.first_hit(Query(o, d))
    for field in ("t", "group", "prim", "obj"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
    hit_objects = np.unique(a.obj[a.mask])
    assert len(hit_objects) == 5  # the big star, both instances' stars and squares
    t_max = np.where(a.mask, a.t, 20.0) * rng.uniform(0.5, 1.5, len(o))
    np.testing.assert_array_equal(engine.any_hit(Query(o, d, t_max=t_max)) >= 0,
                                  brute.any_hit(Query(o, d, t_max=t_max)) >= 0)
