"""Tests of load_scene (whitted.scene.load): choosing the loader by extension."""

from __future__ import annotations


import pytest

from whitted.errors import InputError
from whitted.scene.load import LOADERS, load_scene

NFF = """\
v from 0 0 5 at 0 0 0 up 0 1 0 angle 45 hither 0.1 resolution 16 12
l 0 5 5
f 1 0 0 1 0 1 0 1
s 0 0 0 1
"""

TOML = """\
[camera]
eye = [0, 0, 5]
look_at = [0, 0, 0]

[materials.red]
color = [1, 0, 0]

[[objects]]
type = "sphere"
center = [0, 0, 0]
radius = 1
material = "red"
"""


def test_nff_by_extension(tmp_path):
    path = tmp_path / "ball.nff"
    path.write_text(NFF)
    scene = load_scene(path)
    assert scene.camera.fov_axis == "y"
    assert [o.name for o in scene.objects] == ["sphere 1"]


def test_toml_by_extension(tmp_path):
    path = tmp_path / "ball.toml"
    path.write_text(TOML)
    scene = load_scene(str(path))  # a str works as well as a Path
    assert scene.camera.fov_axis == "x"
    assert [o.name for o in scene.objects] == ["sphere 1"]


def test_extension_is_case_insensitive(tmp_path):
    path = tmp_path / "BALL.NFF"
    path.write_text(NFF)
    assert len(load_scene(path).objects) == 1


def test_missing_file(tmp_path):
    path = tmp_path / "absent.toml"
    with pytest.raises(InputError) as caught:
        load_scene(path)
    assert caught.value.message == "no such file"
    assert caught.value.file == str(path)


def test_unsupported_extension_names_the_supported_ones(tmp_path):
    path = tmp_path / "scene.obj"
    path.write_text("v 0 0 0\n")
    with pytest.raises(InputError) as caught:
        load_scene(path)
    assert "unsupported scene format '.obj'" in caught.value.message
    assert ".nff, .toml" in caught.value.message
    assert caught.value.file == str(path)


def test_directory_is_not_a_scene(tmp_path):
    with pytest.raises(InputError, match="directory"):
        load_scene(tmp_path)


def test_supported_formats():
    assert {".toml", ".nff"} <= set(LOADERS)


def test_errors_carry_the_file_and_line(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(TOML.replace("radius = 1", "radius = -2"))
    with pytest.raises(InputError) as caught:
        load_scene(path)
    assert str(caught.value).startswith(f"{path}:11: ")
