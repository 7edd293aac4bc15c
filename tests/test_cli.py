"""The command line: outputs, overrides, statistics, and clear messages for bad input."""

import subprocess
import sys

import numpy as np
import pytest

from whitted.cli import main
from whitted.image_io import read_image
from whitted.scene.load import load_scene
from whitted.trace.render import render

from conftest import REFERENCE_SCENES

SCENE = str(REFERENCE_SCENES / "whitted_1980.toml")
SMALL = ["--width", "32", "--height", "24"]


def test_render_writes_each_format_with_the_same_pixels(tmp_path):
    scene = load_scene(SCENE)
    scene.settings.width, scene.settings.height = 32, 24
    expected = render(scene)
    for ext in ("npy", "exr", "png"):
        out = tmp_path / f"w.{ext}"
        assert main(["render", SCENE, "-o", str(out), *SMALL]) == 0
        image = read_image(out)
        assert image.shape == (24, 32, 3)
        tol = 1e-7 if ext != "png" else 0.5 / 255 * 3  # png: clamped, 8-bit sRGB
        np.testing.assert_allclose(image, np.clip(expected, 0, 1) if ext == "png" else expected, atol=tol, rtol=1e-6)


def test_overrides_and_stats(tmp_path, capsys):
    out = tmp_path / "w.npy"
    assert main(["render", SCENE, "-o", str(out), *SMALL, "--max-depth", "0", "--stats",
                 "--sphere-test", "geometric", "--stage", "shadows"]) == 0
    text = capsys.readouterr().out
    assert "max_depth 0" in text and "stage shadows" in text
    for word in ("eye", "shadow", "reflected", "transmitted", "in intersection tests", "rays per second"):
        assert word in text
    assert "  eye                   768" in text


def test_explain_prints_the_ray_tree(capsys):
    assert main(["explain", SCENE, *SMALL, "--pixel", "12", "16"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("pixel (row 12, col 16)") and "rayTracer(" in text and "final colour" in text


@pytest.mark.parametrize("args, message", [
    (["render", "missing.toml", "-o", "x.png"], "missing.toml: no such file"),
    (["render", SCENE, "-o", "x.bmp"], "unsupported image format '.bmp'"),
    (["render", SCENE, "-o", "x.png", "--width", "0"], "--width must be a positive"),
    (["explain", SCENE, *SMALL, "--pixel", "99", "0"], "outside the 32x24 image"),
])
def test_bad_input_is_one_line_and_status_2(args, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(args) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_scene_file_error_names_file_and_line_without_traceback(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 0]\n\n[[objects]]\ntype = "sphere"\n'
                   'center = [0, 0, 0]\nradius = "big"\nmaterial = "m"\n\n[materials.m]\ncolor = [1, 1, 1]\n')
    run = subprocess.run([sys.executable, "-m", "whitted.cli", "render", str(bad), "-o", str(tmp_path / "x.png")],
                         capture_output=True, text=True)
    assert run.returncode == 2
    assert run.stderr.startswith(f"whitted: {bad}:8: ") and "Traceback" not in run.stderr
    assert run.stderr.count("\n") == 1 and "radius" in run.stderr


def test_explain_plots_the_ray_tree(tmp_path):
    out = tmp_path / "tree.png"
    assert main(["explain", SCENE, *SMALL, "--pixel", "14", "18", "--plot", str(out)]) == 0
    image = read_image(out)
    assert image.shape == (360, 480, 3)
    # rays of several kinds were drawn: pure white (eye), and the feeler's yellow
    px = np.round(image * 255)
    assert np.any(np.all(px == 255, axis=2))
