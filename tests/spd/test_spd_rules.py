"""The SPD's rule 9 as a setting of the tracer: ``tir_rule``.

Under total internal reflection the rendering contract (the default,
``"mirror_ray"``) sends the transmitted ray along the mirror direction beside
the reflected ray; ``"merged"`` spawns no refraction ray there and one
reflection ray of weight coef_refl + coef_trans, as the SPD README's rule 9
asks.  One ray through a glass cube, traced by hand: it enters the top face at
45 degrees (refracted to 28.1 degrees, ior 1.5) and meets the side x = 1 at
61.9 degrees from its normal, beyond the critical angle of 41.8.

The scene-file and command-line tests also take the SPD rules' other setting,
``ray_epsilon`` (its own tests: ``test_spd_offset.py``).
"""

from __future__ import annotations

import numpy as np
import pytest

from whitted.api import with_overrides
from whitted.errors import InputError
from whitted.scene.load import load_dict
from whitted.scene.model import RenderSettings
from whitted.stats import Stats
from whitted.trace.tracer import TraceContext, trace_eye_rays


def glass_cube(coef_refl: float, tir_rule: str | None = None) -> dict:
    render = {"model": "classic", "width": 4, "height": 4, "max_depth": 2, "ambient": [0.3, 0.3, 0.3],
              "background": [0.1, 0.2, 0.4]}
    if tir_rule is not None:
        render["tir_rule"] = tir_rule
    return {
        "render": render,
        "camera": {"eye": [0.0, 0.0, 5.0], "look_at": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0], "fov": 40},
        "lights": [],
        "materials": {"glass": {"color": [0.9, 0.8, 0.7], "ka": 0.5, "kd": 0.1, "ks": 0.0, "coef_refl": coef_refl,
                                "coef_trans": 0.8, "ior": 1.5}},
        "objects": [{"type": "box", "material": "glass", "min": [-1.0, -1.0, -1.0], "max": [1.0, 1.0, 1.0]}],
    }


def trace_one(coef_refl: float, tir_rule: str | None):
    ctx = TraceContext(load_dict(glass_cube(coef_refl, tir_rule)), Stats())
    p = np.array([[-2.0, 3.0, 0.0]])
    d = np.array([[1.0, -1.0, 0.0]]) / np.sqrt(2.0)
    colour = trace_eye_rays(ctx, p, d)[0]
    return colour, ctx.stats


def test_default_is_the_contracts_mirror_ray():
    assert RenderSettings().tir_rule == "mirror_ray"
    _, default = trace_one(0.1, None)
    _, named = trace_one(0.1, "mirror_ray")
    assert default.rays == named.rays


@pytest.mark.parametrize("coef_refl", [0.1, 0.0])
def test_merged_traces_one_reflected_ray_at_total_internal_reflection(coef_refl):
    colour_two, two = trace_one(coef_refl, "mirror_ray")
    colour_one, one = trace_one(coef_refl, "merged")
    # one node of total internal reflection (the side face), in both
    assert two.events["total internal reflection"] == one.events["total internal reflection"] == 1
    top_reflected = 1 if coef_refl > 0 else 0  # the top face's reflection (to the background)
    # contract: the top's refraction and, at the side, the mirror ray as a transmitted ray
    assert two.rays["transmitted"] == 2
    assert two.rays.get("reflected", 0) == top_reflected + (1 if coef_refl > 0 else 0)
    # SPD rule 9: no refraction ray at the side, a reflection ray still (even with coef_refl 0)
    assert one.rays["transmitted"] == 1
    assert one.rays["reflected"] == top_reflected + 1
    # the one ray carries kr + kt: the same colour as the two identical rays, to rounding
    np.testing.assert_allclose(colour_one, colour_two, rtol=1e-12, atol=0.0)
    assert colour_one.max() > 0.1


def test_physical_model_traces_one_ray_under_either_rule():
    base = {"render": {"model": "physical", "width": 4, "height": 4, "max_depth": 2},
            "camera": {"eye": [0.0, 0.0, 5.0], "look_at": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0], "fov": 40},
            "lights": [],
            "materials": {"glass": {"type": "glass", "int_ior": 1.5}},
            "objects": [{"type": "box", "material": "glass", "min": [-1.0, -1.0, -1.0], "max": [1.0, 1.0, 1.0]}]}
    results = []
    for rule in ("mirror_ray", "merged"):
        scene = load_dict({**base, "render": {**base["render"], "tir_rule": rule}})
        ctx = TraceContext(scene, Stats())
        colour = trace_eye_rays(ctx, np.array([[-2.0, 3.0, 0.0]]), np.array([[1.0, -1.0, 0.0]]) / np.sqrt(2.0))
        results.append((colour, dict(ctx.stats.rays), ctx.stats.events["total internal reflection"]))
    (c1, rays1, tir1), (c2, rays2, tir2) = results
    assert np.array_equal(c1, c2) and rays1 == rays2
    assert tir1 == tir2
    assert rays1["reflected"] == 2 and rays1["transmitted"] == 1  # top: both; side: F = 1, reflected only


def test_a_bad_rule_is_one_line_naming_the_field():
    with pytest.raises(InputError) as error:
        RenderSettings().tir_rule = "both"
    assert "tir_rule" in str(error.value) and "\n" not in str(error.value)
    scene = load_dict(glass_cube(0.1))
    with pytest.raises(InputError) as error:
        with_overrides(scene, lambda name: "--" + name.replace("_", "-"), tir_rule="both")
    assert "--tir-rule" in str(error.value) and "\n" not in str(error.value)


@pytest.mark.parametrize("key, bad", [("tir_rule", "one"), ("ray_epsilon", "double")])  # the SPD rules' settings
def test_a_bad_rule_in_a_scene_file_names_the_file(tmp_path, key, bad):
    path = tmp_path / "cube.toml"
    path.write_text(f'[render]\n{key} = "{bad}"\n\n[camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 0]\n')
    from whitted.scene.load import load_scene

    with pytest.raises(InputError) as error:
        load_scene(path)
    message = str(error.value)
    assert "cube.toml" in message and key in message and "\n" not in message


@pytest.mark.parametrize("option, value, bad", [("--tir-rule", "merged", "one"), ("--ray-epsilon", "float64", "exact")])
def test_the_command_line_takes_the_rule(tmp_path, capsys, option, value, bad):
    from whitted.cli import main

    path = tmp_path / "cube.toml"

    path.write_text(
        '[render]\nmodel = "classic"\nwidth = 8\nheight = 8\nmax_depth = 3\nambient = [0.3, 0.3, 0.3]\n\n'
        '[camera]\neye = [2.0, 3.0, 4.0]\nlook_at = [0.0, 0.0, 0.0]\nup = [0.0, 1.0, 0.0]\nfov = 40\n\n'
        '[materials.glass]\ncolor = [0.9, 0.8, 0.7]\nka = 0.5\ncoef_refl = 0.1\ncoef_trans = 0.8\nior = 1.5\n\n'
        '[[objects]]\ntype = "box"\nmaterial = "glass"\nmin = [-1.0, -1.0, -1.0]\nmax = [1.0, 1.0, 1.0]\n')
    out = tmp_path / "cube.npy"
    assert main(["render", str(path), option, value, "-o", str(out)]) == 0
    merged = np.load(out)
    assert main(["render", str(path), "-o", str(out)]) == 0
    np.testing.assert_allclose(merged, np.load(out), rtol=1e-12, atol=1e-15)  # the same colours, to rounding
    with pytest.raises(SystemExit) as exit_:
        main(["render", str(path), option, bad, "-o", str(out)])
    assert exit_.value.code == 2


def test_the_spd_benchmark_selects_the_merged_rule():
    import importlib.util
    import sys
    from pathlib import Path

    from whitted.spd import spd_scene

    root = Path(__file__).resolve().parents[2]
    spec = importlib.util.spec_from_file_location("spd_benchmark", root / "benchmarks" / "spd.py")
    spd = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = spd
    spec.loader.exec_module(spd)
    scene = spd.spd_rules(spd_scene("gears", 1))
    assert scene.settings.tir_rule == "merged"
    merged, _, image = spd.spd_render(spd_scene("gears", 1), "bvh", size=24)
    tir = spd.tir_of(merged)
    assert tir > 0
    # the same scene and settings with the contract's rule: one more transmitted ray per TIR node, at least
    from whitted.sampling.patterns import pixel_corners
    from whitted.trace.render import render

    default = spd.spd_rules(spd_scene("gears", 1))
    s = default.settings
    s.tir_rule, s.width, s.height, s.max_depth, s.min_weight, s.accel = "mirror_ray", 24, 24, 4, 0.0, "bvh"
    two = Stats()
    image_two = render(default, pixel_corners(24, 24), stats=two)
    assert two.rays["transmitted"] >= merged.rays["transmitted"] + tir
    assert two.rays["reflected"] > merged.rays["reflected"]  # the second ray's subtree
    assert merged.eye_hits == two.eye_hits
    np.testing.assert_allclose(image, image_two, rtol=1e-9, atol=1e-12)
