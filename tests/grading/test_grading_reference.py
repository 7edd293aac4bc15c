"""`whitted reference` renders with the project's tracer (the calibration of `diff` on the
tracer's known-good variants and known bugs is in test_grading_calibration.py)."""

import dataclasses
import re

import numpy as np
import pytest

from grading_synthetic import run_command
from whitted.grading.thresholds import DEFAULTS, load_thresholds
from whitted.image_io import read_image
from whitted.scene.load import load_scene
from whitted.trace.render import render


@pytest.fixture
def small_scene(reference_scenes, tmp_path):
    """The bundled shadow scene at 64x48, written as a scene file."""
    text = (reference_scenes / "shadows.toml").read_text()
    text = re.sub(r"(?m)^width = \d+", "width = 64", text)
    text = re.sub(r"(?m)^height = \d+", "height = 48", text)
    path = tmp_path / "shadows.toml"
    path.write_text(text)
    return path


def test_reference_writes_exr_and_thresholds(small_scene, tmp_path, capsys):
    out = tmp_path / "refs"
    assert run_command(["reference", str(small_scene), "-o", str(out)]) == 0
    assert "shadows.exr  64x48" in capsys.readouterr().out
    image = read_image(out / "shadows.exr")
    np.testing.assert_allclose(image, render(load_scene(small_scene)), rtol=1e-6, atol=1e-7)  # float32
    thresholds = load_thresholds(out / "shadows.thresholds.toml")
    assert dataclasses.replace(thresholds, source="defaults") == DEFAULTS

    # A calibrated threshold file is kept, unless asked.
    (out / "shadows.thresholds.toml").write_text("ratio_warn = 0.01\n")
    assert run_command(["reference", str(small_scene), "-o", str(out)]) == 0
    assert "(kept)" in capsys.readouterr().out
    assert load_thresholds(out / "shadows.thresholds.toml").ratio_warn == 0.01
    assert run_command(["reference", str(small_scene), "-o", str(out), "--reset-thresholds"]) == 0
    assert load_thresholds(out / "shadows.thresholds.toml").ratio_warn == DEFAULTS.ratio_warn


def test_reference_input_errors(tmp_path, small_scene, capsys):
    assert run_command(["reference", str(tmp_path / "nope.toml"), "-o", str(tmp_path)]) == 2
    assert "no such scene file" in capsys.readouterr().err
    twin = tmp_path / "other"
    twin.mkdir()
    (twin / "shadows.toml").write_text(small_scene.read_text())
    assert run_command(["reference", str(small_scene), str(twin / "shadows.toml"), "-o", str(tmp_path / "r")]) == 2
    assert "both write shadows.exr" in capsys.readouterr().err


def test_reference_copies_the_scenes_calibrated_thresholds(tmp_path):
    from whitted.grading.references import render_references
    from whitted.grading.thresholds import load_thresholds

    import shutil
    from pathlib import Path

    root = Path(__file__).resolve().parents[2] / "reference_scenes"
    scene_dir = tmp_path / "scenes"
    shutil.copytree(root, scene_dir)
    render_references([scene_dir / "mesh_torus.toml"], tmp_path / "refs")
    thresholds = load_thresholds(tmp_path / "refs" / "mesh_torus.thresholds.toml")
    assert thresholds.bad_share_fail == 0.03 and thresholds.region_fail == 100
