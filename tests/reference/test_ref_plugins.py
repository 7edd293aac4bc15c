"""The harness's plugins and conversion: camera rays, the phong BSDF, the
whitted integrator (both glass branches, deep trees), the scalar variant."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from ref_scenes import CLASSIC, PHYSICAL, write_scene
from whitted.camera import primary_rays
from whitted.reference.convert import mitsuba_scene
from whitted.reference.evaluate import mitsuba_radiance, mitsuba_sensor_rays
from whitted.reference.variant import mitsuba
from whitted.sampling.patterns import pixel_centres
from whitted.scene.load import load_scene
from whitted.scene.model import Camera

SRC = str(Path(__file__).resolve().parents[2] / "src")


@pytest.fixture(scope="module")
def mi():
    return mitsuba()


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    folder = tmp_path_factory.mktemp("ref_plugins")
    return {"classic": write_scene(folder, "classic", CLASSIC), "physical": write_scene(folder, "physical", PHYSICAL)}


CAMERAS = [
    (Camera(np.array([0, 1.2, 5.0]), np.array([0, 0.5, 0.0]), np.array([0, 1.0, 0]), 45.0, "x"), 64, 48),
    (Camera(np.array([0, 1.2, 5.0]), np.array([0, 0.5, 0.0]), np.array([0, 1.0, 0]), 30.0, "y"), 40, 60),
    (Camera(np.array([3, -2, 1.0]), np.array([-1, 0.5, 2.0]), np.array([0.3, 0.2, 1.0]), 60.0, "y", "centres"), 51, 51),
    (Camera(np.array([-1, -2.6, 0.5]), np.array([-1, -1.6, 0.5]), np.array([0, 0, 1.0]), 45.0, "y", "centres"), 32, 24),
]


@pytest.mark.parametrize("camera, width, height", CAMERAS)
def test_camera_rays_agree_with_mitsubas_sensor(mi, scenes, camera, width, height):
    scene = load_scene(scenes["physical"])
    scene.camera, scene.settings.width, scene.settings.height = camera, width, height
    ms = mitsuba_scene(scene)
    rng = np.random.default_rng(0)
    film = np.concatenate([pixel_centres(width, height).film_xy, rng.random((300, 2)) * [width, height]])
    o, d = primary_rays(camera, width, height, film)
    mo, md = mitsuba_sensor_rays(ms, film, width, height)
    assert np.abs(md - d).max() < 1e-6  # float32 precision
    forward = camera.basis()[0]
    eye = mo - md * (1e-2 / (md @ forward))[:, None]  # Mitsuba starts its rays on the near plane
    assert np.abs(eye - o).max() < 1e-6


def _hit(mi, bsdf_dict, direction, origin=(0.0, 0.0, 3.0)):
    """A sphere of radius 1 at the origin with the BSDF, hit by one ray."""
    scene = mi.load_dict({"type": "scene", "s": {"type": "sphere", "bsdf": bsdf_dict}})
    ray = mi.Ray3f(mi.Point3f(*map(float, origin)), mi.Vector3f(*map(float, direction)))
    si = scene.ray_intersect(ray)
    return scene, si, si.bsdf()


def _value(x):
    return np.array(x, dtype=np.float64).reshape(-1)


def test_phong_eval_is_the_classic_formula(mi):
    scene, si, bsdf = _hit(mi, {"type": "phong", "color": {"type": "rgb", "value": [0.8, 0.4, 0.2]},
                            "kd": 0.7, "ks": 0.5, "shininess": 20.0}, (0.0, 0.0, -1.0))
    wo_world = np.array([0.3, 0.2, 1.0]) / np.linalg.norm([0.3, 0.2, 1.0])
    wo = si.to_local(mi.Vector3f(*map(float, wo_world)))
    f = _value(bsdf.eval(mi.BSDFContext(), si, wo))
    n, v = np.array([0, 0, 1.0]), np.array([0, 0, 1.0])
    cos = wo_world @ n
    r = 2 * cos * n - wo_world
    expected = 0.7 * np.array([0.8, 0.4, 0.2]) * cos + 0.5 * max(0.0, r @ v) ** 20
    assert np.allclose(f, expected, atol=1e-6)
    # seen from below, it is the same (two-sided)
    scene2, si2, bsdf2 = _hit(mi, {"type": "phong", "kd": 0.7}, (0.0, 0.0, 1.0), origin=(0.0, 0.0, 0.0))
    f2 = _value(bsdf2.eval(mi.BSDFContext(), si2, si2.to_local(mi.Vector3f(0.0, 0.0, -1.0))))
    assert np.allclose(f2, 0.7 * 0.5, atol=1e-6)


def _lobe(mi, bsdf, si, flag):
    ctx = mi.BSDFContext()
    ctx.type_mask = int(flag)
    bs, w = bsdf.sample(ctx, si, 0.5, mi.Point2f(0.5))
    return _value(si.to_world(bs.wo)), _value(w)


def test_phong_delta_lobes_are_the_constant_coefficients(mi):
    F = mi.BSDFFlags
    d = np.array([0.6, 0.0, -0.8])
    scene, si, bsdf = _hit(mi, {"type": "phong", "coef_refl": 0.3, "coef_trans": 0.6, "ior": 1.5}, d,
                       origin=(-0.6 * 3, 0.3, 2.4))
    n = _value(si.n)
    r, wr = _lobe(mi, bsdf, si, F.DeltaReflection)
    t, wt = _lobe(mi, bsdf, si, F.DeltaTransmission)
    dd = d / np.linalg.norm(d)
    assert np.allclose(wr, 0.3) and np.allclose(wt, 0.6)
    assert np.allclose(r, dd - 2 * (dd @ n) * n, atol=1e-6)
    cos_i = -(dd @ n)
    eta = 1 / 1.5
    cos_t = math.sqrt(1 - eta * eta * (1 - cos_i * cos_i))
    assert np.allclose(t, eta * dd + (eta * cos_i - cos_t) * n, atol=1e-6)


def test_phong_total_internal_reflection_keeps_coef_trans(mi):
    F = mi.BSDFFlags
    # from inside the sphere, at a grazing angle: TIR for ior 1.5
    d = np.array([1.0, 0.0, 0.15])
    d /= np.linalg.norm(d)
    scene, si, bsdf = _hit(mi, {"type": "phong", "coef_trans": 0.6, "ior": 1.5}, d, origin=(0.0, 0.0, 0.9))
    t, wt = _lobe(mi, bsdf, si, F.DeltaTransmission)
    n = _value(si.n)
    assert np.allclose(wt, 0.6)
    assert np.allclose(t, d - 2 * (d @ n) * n, atol=1e-6)  # the transmitted ray becomes the mirror ray


def test_glass_spawns_both_branches_with_fresnel_weights(mi):
    from whitted.reference.plugins import _REGISTERED

    scene = mi.load_dict({"type": "scene", "integrator": {"type": "whitted", "max_depth": 3},
                          "s": {"type": "sphere", "bsdf": {"type": "dielectric", "int_ior": 1.5, "ext_ior": 1.0}}})
    integrator = scene.integrator()
    assert isinstance(integrator, _REGISTERED["integrator"])
    d = np.array([0.3, 0.0, -1.0])
    d /= np.linalg.norm(d)
    ray = mi.Ray3f(mi.Point3f(0.0, 0.0, 3.0), mi.Vector3f(*map(float, d)))
    si = scene.ray_intersect(ray)
    _, kids = integrator.shade(scene, si, ray, True, True)
    (r_ray, w_r, ok_r), (t_ray, w_t, ok_t) = kids
    assert bool(_value(ok_r)[0]) and bool(_value(ok_t)[0])
    n = _value(si.n)
    cos_i = -(d @ n)
    eta = 1 / 1.5
    cos_t = math.sqrt(1 - eta ** 2 * (1 - cos_i ** 2))
    rs = (eta * cos_i - cos_t) / (eta * cos_i + cos_t)
    rp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t)
    fresnel = 0.5 * (rs * rs + rp * rp)
    assert np.allclose(_value(w_r), fresnel, atol=1e-6)
    assert np.allclose(_value(w_t), (1 - fresnel) * eta * eta, atol=1e-6)


def test_the_integrator_is_deterministic(mi, scenes):
    scene = load_scene(scenes["physical"])
    ms = mitsuba_scene(scene)
    a = np.array(mi.render(ms))
    b = np.array(mi.render(ms, seed=7))
    assert np.array_equal(a, b)


def test_depth_sixteen_compiles_in_seconds(mi, scenes):
    """Breadth first: one kernel per level; a recursive tree of depth 16 would never compile."""
    scene = load_scene(scenes["classic"])
    scene.settings.max_depth = 15
    ms = mitsuba_scene(scene)
    s = scene.settings
    o, d = primary_rays(scene.camera, s.width, s.height, pixel_centres(s.width, s.height).film_xy)
    start = time.perf_counter()
    radiance = mitsuba_radiance(ms, o, d)
    assert time.perf_counter() - start < 60.0
    assert np.all(np.isfinite(radiance))


def test_the_scalar_variant_works_too(tmp_path):
    """Without a usable LLVM the harness falls back to scalar_rgb: slower, the same answers."""
    for name, text in (("classic", CLASSIC), ("physical", PHYSICAL)):
        small = text.replace("width = 64", "width = 24").replace("height = 48", "height = 18")
        write_scene(tmp_path, name, small)
    code = (
        "from whitted.scene.load import load_scene\n"
        "from whitted.reference.compare import same_ray\n"
        "from whitted.reference.variant import variant_info\n"
        "import sys\n"
        "for name in ('classic', 'physical'):\n"
        "    r = same_ray(load_scene(sys.argv[1] + '/' + name + '.toml'))\n"
        "    print(variant_info().variant, name, r.figures['unexplained_pixels'], r.figures['share_over_tolerance'])\n"
    )
    env = dict(os.environ, PYTHONPATH=SRC + os.pathsep + os.environ.get("PYTHONPATH", ""),
               WHITTED_MITSUBA_VARIANT="scalar_rgb")
    out = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True, env=env,
                         timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    # (Mitsuba itself logs a warning about Python integrators in scalar variants)
    lines = [line[line.index("scalar_rgb"):].split() for line in out.stdout.splitlines() if "scalar_rgb " in line]
    assert [line[:2] for line in lines] == [["scalar_rgb", "classic"], ["scalar_rgb", "physical"]]
    for line in lines:
        assert int(line[2]) == 0 and float(line[3]) <= 0.01, out.stdout
