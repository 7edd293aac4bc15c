"""Tests of the NFF loader (whitted.scene.nff): every entity, the mapping of
the rendering contract, the SPD files, and the error messages."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from whitted.errors import InputError
from whitted.scene.model import ClassicMaterial, Cone, Patch, PointLight, Polygon, Sphere, Triangle
from whitted.scene.nff import load_nff, tokenise

SPD = Path(__file__).resolve().parents[2].parent / "shared" / "scenes" / "spd"

VIEW = """\
v
from 1 2 3
at 0 0 0
up 0 0 1
angle 45
hither 0.01
resolution 64 48
"""

FILL = "f 1 0.5 0.25 0.7 0.3 20 0.1 1.5\n"


def write(tmp_path: Path, text: str, name: str = "scene.nff") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def load_text(tmp_path: Path, text: str):
    return load_nff(write(tmp_path, text))


def expect_error(tmp_path: Path, text: str, line: int | None, fragment: str) -> InputError:
    path = write(tmp_path, text)
    with pytest.raises(InputError) as caught:
        load_nff(path)
    error = caught.value
    assert error.file == str(path)
    assert error.line == line, str(error)
    assert fragment in error.message, str(error)
    return error


# -- tokens ----------------------------------------------------------------------


def test_tokenise_gives_lines_and_drops_comments():
    text = "s 0 0 0 1 # a ball\n# a whole comment line\n\n  p 3\n"
    assert tokenise(text) == [
        ("s", 1), ("0", 1), ("0", 1), ("0", 1), ("1", 1), ("p", 4), ("3", 4)
    ]


# -- the viewpoint -------------------------------------------------------------


def test_camera_mapping(tmp_path):
    scene = load_text(tmp_path, VIEW + FILL + "s 0 0 0 1\n")
    camera = scene.camera
    np.testing.assert_array_equal(camera.eye, [1, 2, 3])
    np.testing.assert_array_equal(camera.look_at, [0, 0, 0])
    np.testing.assert_array_equal(camera.up, [0, 0, 1])
    assert camera.fov == 45.0
    assert camera.fov_axis == "y"
    assert camera.fov_between == "centres"
    assert (scene.settings.width, scene.settings.height) == (64, 48)
    # the contract: pixel pitch 2 tan(angle/2) / (H - 1)
    assert camera.pixel_pitch(64, 48) == pytest.approx(2 * math.tan(math.radians(22.5)) / 47)


def test_settings_for_spd(tmp_path):
    scene = load_text(tmp_path, VIEW + FILL + "s 0 0 0 1\n")
    assert scene.settings.model == "classic"
    assert scene.settings.max_depth == 4  # SPD "tree depth 5, eye ray = depth 1"
    np.testing.assert_array_equal(scene.settings.background, [0, 0, 0])
    assert scene.source == str(tmp_path / "scene.nff")


def test_viewpoint_on_one_line_and_in_any_order(tmp_path):
    scene = load_text(
        tmp_path, "v resolution 8 8 angle 30 up 0 1 0 at 0 0 -1 from 0 0 0\n" + FILL + "s 0 0 -5 1"
    )
    assert scene.camera.fov == 30.0
    np.testing.assert_array_equal(scene.camera.look_at, [0, 0, -1])
    assert (scene.settings.width, scene.settings.height) == (8, 8)


def test_hither_is_optional_and_ignored(tmp_path):
    without = load_text(tmp_path, VIEW.replace("hither 0.01\n", "") + FILL + "s 0 0 0 1\n")
    assert without.camera.fov == 45.0


# -- background, lights, fills -----------------------------------------------


def test_background(tmp_path):
    scene = load_text(tmp_path, "b 0.078 0.361 0.753\n" + VIEW + FILL + "s 0 0 0 1\n")
    np.testing.assert_allclose(scene.settings.background, [0.078, 0.361, 0.753])


def test_uncoloured_lights_get_sqrt_k_over_2k(tmp_path):
    scene = load_text(tmp_path, VIEW + "l 1 0 0\nl 0 1 0\nl 0 0 1\n" + FILL + "s 0 0 0 1\n")
    share = math.sqrt(3) / 6
    assert len(scene.lights) == 3
    for light in scene.lights:
        assert isinstance(light, PointLight)
        np.testing.assert_allclose(light.intensity, [share] * 3)
        np.testing.assert_array_equal(light.ambient, [0, 0, 0])
        assert light.falloff is False
    np.testing.assert_allclose(scene.settings.ambient, [share] * 3)
    np.testing.assert_array_equal(scene.lights[1].position, [0, 1, 0])
    assert [light.name for light in scene.lights] == ["light 1", "light 2", "light 3"]


def test_coloured_and_uncoloured_lights(tmp_path):
    # the coloured light keeps its colour; k counts all lights
    scene = load_text(tmp_path, VIEW + "l 1 0 0 0.5 0.25 1\nl 0 1 0\n" + FILL + "s 0 0 0 1\n")
    np.testing.assert_allclose(scene.lights[0].intensity, [0.5, 0.25, 1])
    share = math.sqrt(2) / 4
    np.testing.assert_allclose(scene.lights[1].intensity, [share] * 3)
    np.testing.assert_allclose(scene.settings.ambient, [share] * 3)


def test_light_colour_followed_by_entity_on_same_line(tmp_path):
    scene = load_text(tmp_path, VIEW + "l 1 0 0 l 0 1 0 0.2 0.2 0.2 " + FILL + "s 0 0 0 1\n")
    assert len(scene.lights) == 2
    np.testing.assert_allclose(scene.lights[0].intensity, [math.sqrt(2) / 4] * 3)
    np.testing.assert_allclose(scene.lights[1].intensity, [0.2] * 3)


def test_fill_maps_to_classic_material(tmp_path):
    scene = load_text(tmp_path, VIEW + FILL + "s 0 0 0 1\n")
    assert list(scene.materials) == ["f1"]
    material = scene.materials["f1"]
    assert isinstance(material, ClassicMaterial)
    np.testing.assert_array_equal(material.color, [1, 0.5, 0.25])
    assert (material.kd, material.ka) == (0.7, 0.7)
    assert (material.ks, material.coef_refl) == (0.3, 0.3)
    assert material.shininess == 20
    assert material.coef_trans == 0.1
    assert material.ior == 1.5
    assert material.name == "f1"


def test_each_fill_is_a_new_material_for_the_objects_after_it(tmp_path):
    text = VIEW + FILL + "s 0 0 0 1\n" + FILL + "s 1 0 0 1\nf 0 0 1 1 0 1 0 1\ns 2 0 0 1 s 3 0 0 1\n"
    scene = load_text(tmp_path, text)
    assert list(scene.materials) == ["f1", "f2", "f3"]
    assert [o.material for o in scene.objects] == ["f1", "f2", "f3", "f3"]


# -- objects ---------------------------------------------------------------------


def test_sphere(tmp_path):
    scene = load_text(tmp_path, VIEW + FILL + "s 1 2 3 0.5\n")
    (obj,) = scene.objects
    assert isinstance(obj.shape, Sphere)
    np.testing.assert_array_equal(obj.shape.center, [1, 2, 3])
    assert obj.shape.radius == 0.5
    assert obj.name == "sphere 1"
    assert obj.where == f"{tmp_path / 'scene.nff'}:9"


def test_polygon_with_three_vertices_is_a_triangle(tmp_path):
    scene = load_text(tmp_path, VIEW + FILL + "p 3\n0 0 0\n1 0 0\n0 1 0\n")
    (obj,) = scene.objects
    assert isinstance(obj.shape, Triangle)
    np.testing.assert_array_equal(obj.shape.v1, [1, 0, 0])
    np.testing.assert_array_equal(obj.shape.v2, [0, 1, 0])
    assert obj.name == "triangle 1"


def test_polygon_with_five_vertices(tmp_path):
    scene = load_text(tmp_path, VIEW + FILL + "p 5\n0 0 0\n2 0 0\n3 1 0\n1 2 0\n-1 1 0\n")
    (obj,) = scene.objects
    assert isinstance(obj.shape, Polygon)
    assert obj.shape.vertices.shape == (5, 3)
    np.testing.assert_array_equal(obj.shape.vertices[3], [1, 2, 0])
    assert obj.name == "polygon 1"


def test_patch(tmp_path):
    text = VIEW + FILL + "pp 3\n0 0 0 0 0 1\n1 0 0 0 0.5 1\n0 1 0 0.5 0 1\n"
    (obj,) = load_text(tmp_path, text).objects
    assert isinstance(obj.shape, Patch)
    np.testing.assert_array_equal(obj.shape.vertices[1], [1, 0, 0])
    np.testing.assert_array_equal(obj.shape.normals[1], [0, 0.5, 1])
    assert obj.name == "patch 1"


def test_cone_and_cylinder(tmp_path):
    text = VIEW + FILL + "c\n0 0 0 1\n0 0 2 0.5\nc 0 0 0 0.3 1 0 0 0.3\n"
    cone, cylinder = load_text(tmp_path, text).objects
    assert isinstance(cone.shape, Cone)
    np.testing.assert_array_equal(cone.shape.base, [0, 0, 0])
    np.testing.assert_array_equal(cone.shape.apex, [0, 0, 2])
    assert (cone.shape.base_radius, cone.shape.apex_radius) == (1, 0.5)
    assert cylinder.shape.base_radius == cylinder.shape.apex_radius == 0.3
    assert (cone.name, cylinder.name) == ("cone 1", "cone 2")
    assert cylinder.where.endswith(":12")


def test_entities_spread_over_lines_and_sharing_lines(tmp_path):
    text = (
        "v from 0 0 5 at 0 0 0 up 0 1 0 angle 40 resolution 16 16\n"
        "f 1 1 1 1 0 1 0 1 s 0 0 0 1 s 3\n"
        "0\n0\n0.5 p 3 0 0 0\n1 0 0 0 1 0\n"
        "   pp 3 0 0 0 0 0 1 1 0 0 0 0 1 0 1 0 0 0 1\n"
    )
    scene = load_text(tmp_path, text)
    assert [o.name for o in scene.objects] == ["sphere 1", "sphere 2", "triangle 1", "patch 1"]
    assert [o.where.rsplit(":", 1)[1] for o in scene.objects] == ["2", "2", "5", "7"]
    np.testing.assert_array_equal(scene.objects[1].shape.center, [3, 0, 0])
    assert scene.objects[1].shape.radius == 0.5


def test_comments_anywhere(tmp_path):
    text = "# header comment\n" + VIEW + "# fills\n" + FILL + "s 0 0 0 # centre\n 1 # radius\n"
    (obj,) = load_text(tmp_path, text).objects
    assert obj.shape.radius == 1.0


def test_counts_per_kind(tmp_path):
    text = VIEW + FILL + "s 0 0 0 1 p 3 0 0 0 1 0 0 0 1 0 s 1 1 1 1 p 4 0 0 0 1 0 0 1 1 0 0 1 0 s 2 2 2 1"
    names = [o.name for o in load_text(tmp_path, text).objects]
    assert names == ["sphere 1", "triangle 1", "sphere 2", "polygon 1", "sphere 3"]


def test_no_lights_gives_no_ambient(tmp_path):
    scene = load_text(tmp_path, VIEW + FILL + "s 0 0 0 1\n")
    assert scene.lights == []
    np.testing.assert_array_equal(scene.settings.ambient, [0, 0, 0])


# -- mistakes --------------------------------------------------------------------


def test_object_before_any_fill(tmp_path):
    expect_error(tmp_path, VIEW + "s 0 0 0 1\n", 8, "before any fill")


def test_unknown_entity(tmp_path):
    expect_error(tmp_path, VIEW + FILL + "\nq 1 2 3\n", 10, "unknown NFF entity 'q'")


def test_too_many_numbers(tmp_path):
    expect_error(tmp_path, VIEW + FILL + "s 0 0 0 1 2\n", 9, "unexpected number '2'")


def test_word_where_number_expected(tmp_path):
    expect_error(tmp_path, VIEW + FILL + "s 0 0\nzero 1\n", 10, "expected sphere centre (z), got 'zero'")


def test_unexpected_end_of_file(tmp_path):
    expect_error(tmp_path, VIEW + FILL + "p 4\n0 0 0\n1 0 0\n0 1 0\n", 12, "unexpected end of file")


def test_polygon_too_few_vertices(tmp_path):
    expect_error(tmp_path, VIEW + FILL + "p 2 0 0 0 1 0 0\n", 9, "at least 3 vertices")


def test_negative_sphere_radius(tmp_path):
    expect_error(tmp_path, VIEW + FILL + "s 0 0 0 -1\n", 9, "radius must be positive")


def test_missing_viewpoint(tmp_path):
    expect_error(tmp_path, FILL + "s 0 0 0 1\n", None, "no viewpoint")


def test_incomplete_viewpoint(tmp_path):
    expect_error(tmp_path, "\nv from 0 0 1 at 0 0 0 angle 45\n", 2, "missing: up, resolution")


def test_view_keyword_outside_viewpoint(tmp_path):
    expect_error(tmp_path, VIEW + FILL + "angle 30\n", 9, "must follow 'v'")


def test_view_keyword_twice(tmp_path):
    expect_error(tmp_path, VIEW + "angle 30\n", 8, "'angle' given twice")


def test_non_integer_count(tmp_path):
    expect_error(tmp_path, VIEW + FILL + "p 3.5\n", 9, "whole number")


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        load_nff(tmp_path / "absent.nff")


# -- the SPD files -----------------------------------------------------------------

SPD_FILES = sorted(SPD.glob("*.nff")) if SPD.is_dir() else []


@pytest.mark.skipif(not SPD_FILES, reason=f"SPD scenes not found in {SPD}")
@pytest.mark.parametrize("path", SPD_FILES, ids=lambda p: p.name)
def test_every_spd_file_loads(path):
    scene = load_nff(path)
    assert scene.objects
    assert (scene.settings.width, scene.settings.height) == (512, 512)
    assert scene.camera.fov == 45.0
    assert all(o.material in scene.materials for o in scene.objects)


def _kinds(scene) -> dict[str, int]:
    counts: dict[str, int] = {}
    for obj in scene.objects:
        kind = obj.name.split()[0]
        counts[kind] = counts.get(kind, 0) + 1
    return counts


@pytest.mark.skipif(not SPD_FILES, reason=f"SPD scenes not found in {SPD}")
@pytest.mark.parametrize(
    "name, kinds, lights, fills",
    [
        ("balls_s1.nff", {"polygon": 1, "sphere": 10}, 3, 2),
        ("tree_s2.nff", {"polygon": 1, "cone": 7, "sphere": 7}, 7, 2),
        ("teapot_s1.nff", {"polygon": 1, "patch": 56}, 2, 3),
        ("mount_s1.nff", {"sphere": 4, "triangle": 8}, 1, 2),
    ],
)
def test_spd_object_counts(name, kinds, lights, fills):
    path = SPD / name
    if not path.exists():
        pytest.skip(f"{path} not found")
    scene = load_nff(path)
    assert _kinds(scene) == kinds
    assert len(scene.lights) == lights
    assert len(scene.materials) == fills
    share = math.sqrt(lights) / (2 * lights)
    np.testing.assert_allclose(scene.settings.ambient, [share] * 3)
    np.testing.assert_allclose(scene.settings.background, [0.078, 0.361, 0.753])
