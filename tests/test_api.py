"""The Python API (``import whitted as wt``): the same code and results as the command line,
scenes validated on every change, and the one-ray, one-point functions against hand-worked values."""

from __future__ import annotations

import io
import subprocess
import sys
import tomllib

import numpy as np
import pytest

import whitted as wt
from whitted.cli import main
from whitted.image_io import to_png_bytes

from conftest import REFERENCE_SCENES

WHITTED = REFERENCE_SCENES / "whitted_1980.toml"
SPHERE = REFERENCE_SCENES / "prim_sphere.toml"


def test_import_whitted_is_light_and_lists_the_api():
    probe = "import sys, whitted; print(sorted(m for m in ('numpy', 'whitted.api', 'colour') if m in sys.modules))"
    run = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    assert run.stdout.strip() == "[]"
    for name in ("load", "load_dict", "render", "explain", "trace_ray", "local_color", "is_shadowed", "compare",
                 "diff", "Image"):
        assert name in dir(wt) and callable(getattr(wt, name))
    with pytest.raises(AttributeError):
        wt.no_such_thing


def test_render_is_the_command_line_render(tmp_path):
    scene = wt.load(WHITTED)
    img = wt.render(scene, width=40, max_depth=3, aa="corners")
    assert (scene.settings.width, scene.settings.max_depth) == (640, 5)  # the scene is not changed
    assert img.array.dtype == np.float32 and img.array.shape == (30, 40, 3)  # --width alone keeps 4:3
    out = tmp_path / "cli.npy"
    assert main(["render", str(WHITTED), "-o", str(out), "--width", "40", "--max-depth", "3", "--aa", "corners"]) == 0
    np.testing.assert_array_equal(np.load(out), img.array)
    png = tmp_path / "cli.png"
    assert main(["render", str(WHITTED), "-o", str(png), "--width", "40", "--max-depth", "3", "--aa", "corners"]) == 0
    from PIL import Image as PILImage

    with PILImage.open(png) as cli_png, PILImage.open(img.save(tmp_path / "api.png")) as api_png:
        np.testing.assert_array_equal(np.asarray(cli_png), np.asarray(api_png))
        np.testing.assert_array_equal(np.asarray(api_png), img.srgb())
    with PILImage.open(io.BytesIO(img._repr_png_())) as shown:
        np.testing.assert_array_equal(np.asarray(shown), img.srgb())
    assert img.stats["rays"]["eye"] == 41 * 31  # corners: (W+1) x (H+1) eye rays
    assert img.info["rays_per_pixel"] == pytest.approx(41 * 31 / (40 * 30))


def test_save_formats_and_refusals(tmp_path):
    img = wt.render(wt.load(SPHERE), width=16)
    for ext in ("npy", "exr", "png"):
        assert img.save(tmp_path / f"x.{ext}").is_file()
    with pytest.raises(wt.InputError, match="unsupported image format"):
        img.save(tmp_path / "x.bmp")
    with pytest.raises(wt.InputError, match="does not exist"):
        img.save(tmp_path / "missing" / "x.png")


def test_load_dict_is_the_toml_reader():
    data = tomllib.loads(WHITTED.read_text())
    a, b = wt.render(wt.load(WHITTED), width=32), wt.render(wt.load_dict(data), width=32)
    np.testing.assert_array_equal(a.array, b.array)
    data["objects"][0]["radius"] = "big"
    data["objects"][0]["type"] = "sphere"
    with pytest.raises(wt.InputError) as error:
        wt.load_dict(data)
    assert str(error.value).startswith("<dict>: object 1 (sphere): ")
    with pytest.raises(wt.InputError, match="missing the required \\[camera\\] table"):
        wt.load_dict({"objects": []})


def test_every_change_to_a_scene_is_checked_with_the_loaders_messages(tmp_path):
    scene = wt.load(WHITTED)
    cases = [
        (scene.settings, "stage", "bogus", "'stage' must be one of local, shadows, full; got \"bogus\""),
        (scene.settings, "max_depth", -1, "'max_depth' must be at least 0, got -1"),
        (scene.settings, "width", 2.5, "'width' must be a whole number, got 2.5"),
        (scene.materials["mirror"], "color", [1, -1, 0], "'color' must not be negative, got [1.0, -1.0, 0.0]"),
        (scene.camera, "fov", 200, "'fov' must be between 0 and 180 degrees, got 200"),
        (scene.lights[0], "position", [0, 1], "'position' must have 3 numbers, got 2"),
    ]
    for thing, field, value, message in cases:
        with pytest.raises(wt.InputError) as error:
            setattr(thing, field, value)
        assert str(error.value).endswith(message), str(error.value)
    # the same message a scene file gets for the same value
    bad = tmp_path / "bad.toml"
    bad.write_text(WHITTED.read_text().replace("[render]", '[render]\nstage = "bogus"', 1))
    with pytest.raises(wt.InputError) as from_file:
        wt.load(bad)
    assert str(from_file.value).endswith(cases[0][3])
    with pytest.raises(wt.InputError, match="has no field 'centre'"):
        scene.objects[1].shape.centre = [0, 0, 0]
    # a valid change takes effect, converted as a loader would
    scene.materials["mirror"].color = 0.5
    assert isinstance(scene.materials["mirror"].color, np.ndarray) and scene.materials["mirror"].color.tolist() == [0.5] * 3
    before = wt.render(scene, width=32).array
    scene.objects[1].shape.center = scene.objects[1].shape.center + [0.3, 0, 0]
    assert not np.array_equal(before, wt.render(scene, width=32).array)


def test_render_keywords_are_checked_before_work():
    scene = wt.load(SPHERE)
    for keywords, message in [({"stage": "bogus"}, "stage must be one of"), ({"max_depth": -1}, "max_depth must be"),
                              ({"seed": -1}, "seed must be"), ({"workers": 0}, "workers must be 1 or more"),
                              ({"aa": "blur"}, "--aa 'blur'"), ({"accel": "octopus"}, "unknown acceleration"),
                              ({"colour": 1}, "unknown setting 'colour'")]:
        with pytest.raises(wt.InputError, match=message):
            wt.render(scene, **keywords)
    with pytest.warns(wt.WhittedWarning, match="no light has a radius"):
        wt.render(scene, width=8, soft_shadows="sampled")


def test_explain_is_the_command_lines_and_the_rendered_pixel(capsys):
    scene = wt.load(WHITTED)
    tree = wt.explain(scene, pixel=(12, 16), width=32)
    assert main(["explain", str(WHITTED), "--width", "32", "--pixel", "12", "16"]) == 0
    assert capsys.readouterr().out == str(tree) + "\n"
    img = wt.render(scene, width=32)
    np.testing.assert_array_equal(tree.color.astype(np.float32), img.array[12, 16])
    assert tree.roots[0].kind == "eye" and tree.roots[0].children
    picture = tree.plot()
    assert picture.size == (480, 360)


def test_trace_ray_is_the_pixel_and_splits_its_colour():
    from whitted.camera import primary_rays

    scene = wt.load(WHITTED)
    s = scene.settings
    origins, directions = primary_rays(scene.camera, s.width, s.height, np.array([[320.5, 200.5]]))
    ray = wt.trace_ray(scene, origins[0], directions[0])
    tree = wt.explain(scene, pixel=(200, 320))
    np.testing.assert_allclose(ray.color, tree.color, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ray.local + ray.reflected + ray.transmitted, ray.color, rtol=0, atol=1e-12)
    assert ray.hit is not None and ray.tree.nodes[0].depth == s.max_depth
    shallow = wt.trace_ray(scene, origins[0], directions[0], depth=0)
    assert np.all(shallow.reflected == 0) and np.all(shallow.transmitted == 0)
    np.testing.assert_allclose(shallow.color, ray.local, atol=1e-12)
    miss = wt.trace_ray(scene, [0, 100, 0], [0, 1, 0])
    assert miss.hit is None and np.array_equal(miss.color, s.background)


ONE_LIGHT = {
    "render": {"ambient": [0.1, 0.1, 0.1]},
    "camera": {"eye": [0, 0, 5], "look_at": [0, 0, 0]},
    "lights": [{"type": "point", "position": [0, 10, 0], "intensity": [1, 0.5, 0.25]}],
    "materials": {"m": {"color": [1, 1, 1], "ka": 0.2, "kd": 0.6, "ks": 0.3, "shininess": 10}},
    "objects": [{"type": "sphere", "center": [0, 5, 0], "radius": 1, "material": "m"},
                {"type": "plane", "point": [0, -1, 0], "normal": [0, 1, 0], "material": "m"}],
}


def test_local_color_is_phong_at_one_point():
    scene = wt.load_dict(ONE_LIGHT)
    I = np.array([1, 0.5, 0.25])
    point, normal = np.array([3.0, -1.0, 0.0]), np.array([0.0, 1.0, 0.0])
    view = np.array([0.0, 1.0, 1.0]) / np.sqrt(2)
    L = np.array([0, 10, 0]) - point
    L = L / np.linalg.norm(L)
    R = 2 * (normal @ L) * normal - L
    expected = 0.2 * 0.1 + 0.6 * I * (normal @ L) + 0.3 * I * max(0.0, R @ view) ** 10
    np.testing.assert_allclose(wt.local_color(scene, point, normal, view, "m"), expected, rtol=1e-12)
    # under the sphere: the feeler is blocked, only the ambient term is left
    np.testing.assert_allclose(wt.local_color(scene, [0, -1, 0], normal, view, "m"), [0.02] * 3, rtol=1e-12)
    lit = wt.local_color(scene, [0, -1, 0], normal, view, "m", shadows=False)
    assert lit[0] > 0.5
    other = wt.load_dict({**ONE_LIGHT, "materials": {"m": {"color": [1, 0, 0], "kd": 1.0}}}).materials["m"]
    red = wt.local_color(scene, point, normal, view, other)
    np.testing.assert_allclose(red, [normal @ L, 0, 0], rtol=1e-12)


def test_is_shadowed_is_the_feeler():
    scene = wt.load_dict(ONE_LIGHT)
    assert wt.is_shadowed(scene, [0, -1, 0], 0)
    assert not wt.is_shadowed(scene, [3, -1, 0], "light 1", normal=[0, 1, 0])
    assert wt.is_shadowed(scene, [0.5, -1, 0], scene.lights[0])
    with pytest.raises(wt.InputError, match="no light named"):
        wt.is_shadowed(scene, [0, 0, 0], "sun")


def test_diff_grades_images_and_files(tmp_path):
    img = wt.render(wt.load(WHITTED), width=64)
    same = wt.diff(img, img)
    assert same.verdict == "PASS"
    dark = wt.diff(img.array / np.pi, img)
    assert dark.verdict == "FAIL" and "pi" in dark.reason
    img.save(tmp_path / "ref.exr")
    assert wt.diff(img.array, tmp_path / "ref.exr").verdict == "PASS"
    broken = wt.diff(np.full((48, 64, 3), np.nan), img)
    assert broken.verdict == "FAIL" and "NaN" in broken.reason


def test_srgb_is_colour_sciences_to_the_bit():
    """image_io writes the sRGB curve itself (colour-science's import costs a second): same numbers."""
    from whitted.image_io import _colour, srgb_decode, srgb_encode

    colour = _colour()
    rng = np.random.default_rng(7)
    linear = np.concatenate([rng.random(100_000) * 1.2 - 0.1, [0.0, 0.0031308, 1.0, 0.18]])
    encoded = np.concatenate([rng.random(100_000), np.arange(256) / 255, [srgb_encode(0.0031308)]])
    np.testing.assert_array_equal(srgb_encode(linear), colour.models.eotf_inverse_sRGB(np.clip(linear, 0, 1)))
    np.testing.assert_array_equal(srgb_decode(encoded), colour.models.eotf_sRGB(encoded))
    pixels = linear[:99_999].reshape(-1, 1, 3)
    np.testing.assert_array_equal(
        to_png_bytes(pixels), np.round(colour.models.eotf_inverse_sRGB(np.clip(pixels, 0, 1)) * 255).astype(np.uint8))


def test_workers_none_is_every_core_for_big_renders_only(monkeypatch):
    """workers=None (the command's default): every core from 2^22 eye rays on, one process below,
    where starting the workers costs more than they save; a number given is kept."""
    import whitted.trace.render as render_module
    from whitted.api import RenderJob

    monkeypatch.setattr(render_module, "default_workers", lambda: 6)
    scene = wt.load(REFERENCE_SCENES / "prim_sphere.toml")
    jobs = {(size, aa): RenderJob(scene, aa, workers=None, width=size, height=size).workers
            for size in (1024, 2048) for aa in ("none", "supersample:2", "corners")}
    assert jobs == {(1024, "none"): 1, (1024, "supersample:2"): 6, (1024, "corners"): 1,
                    (2048, "none"): 6, (2048, "supersample:2"): 6, (2048, "corners"): 6}
    assert RenderJob(scene, workers=3, width=64, height=64).workers == 3
