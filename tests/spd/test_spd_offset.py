"""Where secondary rays start: the setting ``ray_epsilon``.

The contract's offset (the default, ``"float32"``: Mitsuba's 1500 x 2^-24,
relative, along the normal) moves a secondary ray sideways, by up to 1.7e-3
at the rings' 18 units from the origin; the ray then misses surfaces its
exact line grazes, and more often than it meets ones its exact line misses
where primitives adjoin (README, the SPD benchmark, rings).  The SPD rules
use ``"float64"``: 1500 x 2^-53, after each hit point is solved again from
just before it (:func:`whitted.trace.optics.refine_hit_points`) so that its
error is below that offset.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

import whitted.trace.optics as optics
from whitted.api import with_overrides
from whitted.errors import InputError
from whitted.geometry.cone import ConeGroup
from whitted.geometry.sphere import SphereGroup
from whitted.scene.load import load_dict
from whitted.scene.model import RenderSettings
from whitted.spd import spd_scene
from whitted.stats import Stats
from whitted.trace.tracer import TraceContext, trace_eye_rays

ROOT = Path(__file__).resolve().parents[2]

# A mirror in the plane z = 0; the eye ray meets it at Q = (100, 0, 0) at 45 degrees and
# is reflected along (1, 0, 1) / sqrt 2; a ball that line enters by 2e-3 (of radius 0.5).
Q = np.array([100.0, 0.0, 0.0])
D_IN = np.array([1.0, 0.0, -1.0]) / np.sqrt(2.0)
D_OUT = np.array([1.0, 0.0, 1.0]) / np.sqrt(2.0)
RADIUS, INSIDE = 0.5, 2e-3
# The offset along the normal (0, 0, 1) shifts the reflected line by (1 + 100) x 1500 x 2^-24 /
# sqrt 2 = 6.4e-3 towards (-1, 0, 1): the ball sits on the other side of the line.
CENTRE = Q + 2.0 * D_OUT + (RADIUS - INSIDE) * D_IN
BALL, SKY = np.array([0.6, 0.1, 0.1]), np.array([0.1, 0.2, 0.4])


def mirror_and_ball(ray_epsilon: str | None) -> dict:
    render = {"model": "classic", "width": 2, "height": 2, "max_depth": 1, "ambient": [1.0, 1.0, 1.0],
              "background": SKY.tolist()}
    if ray_epsilon is not None:
        render["ray_epsilon"] = ray_epsilon
    return {
        "render": render,
        "camera": {"eye": (Q - 10.0 * D_IN).tolist(), "look_at": Q.tolist(), "up": [0.0, 1.0, 0.0], "fov": 10},
        "lights": [],
        "materials": {
            "mirror": {"color": [1.0, 1.0, 1.0], "ka": 0.0, "kd": 0.0, "ks": 0.0, "coef_refl": 1.0},
            "red": {"color": [1.0, 1.0 / 6.0, 1.0 / 6.0], "ka": 0.6, "kd": 0.0, "ks": 0.0},
        },
        "objects": [
            {"type": "polygon", "material": "mirror",
             "vertices": [[99.0, -1.0, 0.0], [101.0, -1.0, 0.0], [101.0, 1.0, 0.0], [99.0, 1.0, 0.0]]},
            {"type": "sphere", "material": "red", "center": CENTRE.tolist(), "radius": RADIUS},
        ],
    }


def colour_of_the_mirror(ray_epsilon: str | None) -> np.ndarray:
    ctx = TraceContext(load_dict(mirror_and_ball(ray_epsilon)), Stats())
    return trace_eye_rays(ctx, (Q - 10.0 * D_IN)[None], D_IN[None])[0]


def test_the_default_is_the_contracts_float32_offset():
    assert RenderSettings().ray_epsilon == "float32"
    q = np.array([[3.0, -18.0, 0.5]])
    n = np.array([[0.0, 0.0, 1.0]])
    np.testing.assert_array_equal(optics.offset_origin(q, n), q + 19.0 * 1500.0 * 2.0**-24 * n)
    np.testing.assert_array_equal(optics.offset_origin(q, n, "float64"), q + 19.0 * 1500.0 * 2.0**-53 * n)
    np.testing.assert_array_equal(colour_of_the_mirror(None), colour_of_the_mirror("float32"))


def test_the_float32_offset_moves_a_reflected_ray_off_a_ball_its_line_enters():
    # exact geometry: the reflected line passes RADIUS - INSIDE from the centre: it hits the ball
    offset = np.cross(CENTRE - Q, D_OUT)
    assert np.linalg.norm(offset) == pytest.approx(RADIUS - INSIDE, abs=1e-12)
    # the contract's offset shifts it 6.4e-3 away: the mirror shows the sky
    np.testing.assert_allclose(colour_of_the_mirror("float32"), SKY, rtol=0, atol=1e-15)
    # float64's (1.7e-11 here): the ball, ka C A = 0.6 x (1, 1/6, 1/6)
    np.testing.assert_allclose(colour_of_the_mirror("float64"), BALL, rtol=1e-12)


@pytest.mark.parametrize("kind", ["sphere", "cylinder"])
def test_refined_hit_points_are_within_a_few_epsilons_of_the_surface(kind):
    """A thin primitive seen from far away: the first solve's point is
    hundreds of epsilons off the surface, the refined one a few."""
    rng = np.random.default_rng(7)
    n, radius = 400, 0.006
    centre = np.array([0.3, 0.7, -0.2])
    eye = centre + np.array([0.0, -25.0, 0.0])
    aim = centre + radius * 0.99 * np.column_stack([rng.uniform(-1, 1, n), np.zeros(n), rng.uniform(-1, 1, n)])
    keep = np.linalg.norm((aim - centre)[:, [0, 2]], axis=1) < radius * 0.99
    aim = aim[keep]
    d = aim - eye
    d /= np.linalg.norm(d, axis=1)[:, None]
    p = np.broadcast_to(eye, d.shape).copy()
    if kind == "sphere":
        group = SphereGroup([centre], [radius], [0])
    else:  # along z, through the centre
        group = ConeGroup([centre - [0, 0, 1.0]], [radius], [centre + [0, 0, 1.0]], [radius], [0])
    prim = np.zeros(len(d), dtype=int)
    t = group.hit_distance(p, d, prim)
    assert np.isfinite(t).all()
    q = p + t[:, None] * d

    def off_surface(points):
        w = points - centre
        if kind == "cylinder":
            w = w[:, :2]
        return np.abs(np.linalg.norm(w, axis=1) - radius)

    epsilons = (1.0 + np.abs(q).max(axis=1)) * 2.0**-53  # one machine epsilon of each point
    offset = optics.RAY_EPSILON_FLOAT64 / 2.0**-53  # 1500 of them
    refined, t2 = optics.refine_hit_points([group], p, d, t, np.zeros(len(d), int), prim, q)
    # measured: the first solve 23,000-25,000 epsilons off (median), up to 120,000: beyond the offset;
    # refined, 0.1 (sphere) and 17 (cylinder: its |o - B|^2 - (o . a)^2 cancels along the axis), at most 49
    assert np.median(off_surface(q) / epsilons) > 10.0 * offset
    assert (off_surface(refined) / epsilons).max() < offset / 10.0
    np.testing.assert_allclose(t2, t, rtol=1e-9)  # the same point, to the first solve's error
    np.testing.assert_allclose(p + t2[:, None] * d, refined, rtol=0, atol=1e-13)


def spd_benchmark():
    spec = importlib.util.spec_from_file_location("spd_benchmark", ROOT / "benchmarks" / "spd.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("database, size, pixels", [("rings", 1, 128), ("balls", 4, 64)])
def test_the_spd_rules_count_as_a_vanishing_offset_does(monkeypatch, database, size, pixels):
    """The SPD rules' counts are those of an offset 10 and 1000 times larger:
    no ray starts on the wrong side of a surface.  Without
    the refined hit points the sphereflake's smallest balls would not pass
    (measured: 2,625 reflected and 15,066 shadow rays against 2,619 and
    15,052, the refined points' hitting themselves again)."""
    spd = spd_benchmark()
    assert spd.spd_rules(spd_scene(database, size)).settings.ray_epsilon == "float64"
    rules = spd.spd_render(spd_scene(database, size), "compiled", pixels)[0]
    counts = spd.counts_of(rules)
    base = optics.RAY_EPSILON_FLOAT64
    for factor in (10.0, 1e3):
        monkeypatch.setattr(optics, "RAY_EPSILON_FLOAT64", base * factor)
        assert spd.counts_of(spd.spd_render(spd_scene(database, size), "compiled", pixels)[0]) == counts


def test_the_contracts_offset_changes_the_rings_counts(monkeypatch):
    """rings of size 1, 128x128: the float32 offset's sideways shift changes
    the counts (3,087 reflected against 3,084) and the image."""
    spd = spd_benchmark()
    rules, _, image = spd.spd_render(spd_scene("rings", 1), "compiled", 128)
    float32 = spd.spd_rules(spd_scene("rings", 1))
    float32.settings.ray_epsilon = "float32"
    monkeypatch.setattr(spd, "spd_rules", lambda scene: float32)
    contract, _, image32 = spd.spd_render(float32, "compiled", 128)
    assert contract.eye_hits == rules.eye_hits
    assert spd.counts_of(contract) != spd.counts_of(rules)
    assert 0 < np.abs(image32 - image).max()


def test_a_bad_choice_is_one_line_naming_the_field():
    with pytest.raises(InputError) as error:
        RenderSettings().ray_epsilon = "float16"
    assert "ray_epsilon" in str(error.value) and "\n" not in str(error.value)
    scene = load_dict(mirror_and_ball(None))
    with pytest.raises(InputError) as error:
        with_overrides(scene, lambda name: "--" + name.replace("_", "-"), ray_epsilon="exact")
    assert "--ray-epsilon" in str(error.value) and "\n" not in str(error.value)
    assert with_overrides(scene, ray_epsilon="float64").settings.ray_epsilon == "float64"
    # in a scene file and on the command line: tests/spd/test_spd_rules.py, with tir_rule
