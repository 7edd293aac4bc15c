"""TOML: transform lists, groups and instances, spot lights, disks, rectangles,
closed cones, textures; every mistake one line with the file and line (exit 2)."""

import subprocess
import sys

import numpy as np
import pytest

from whitted.cli import main
from whitted.errors import InputError
from whitted.scene import matrices
from whitted.scene.model import Disk, ImageTexture, Pattern, SpotLight
from whitted.scene.toml_format import load_toml
from whitted.trace.lights import spot_falloff

HEAD = """\
[render]
width = 16
height = 12

[camera]
eye = [0, 1, 6]
look_at = [0, 0, 0]

[[lights]]
type = "point"
position = [2, 4, 3]

[materials.m]
color = [0.8, 0.5, 0.3]
"""


def scene_file(tmp_path, body: str):
    path = tmp_path / "scene.toml"
    path.write_text(HEAD + body)
    return path


def line_of(path, fragment: str) -> int:
    return next(i for i, text in enumerate(path.read_text().splitlines(), 1) if fragment in text)


def test_transform_steps_compose_in_the_order_written(tmp_path):
    path = scene_file(tmp_path, """
[[objects]]
type = "sphere"
center = [0, 0, 0]
radius = 1
material = "m"
transform = [{scale = [2, 1, 1]}, {rotate = {axis = [0, 0, 1], angle = 90}}, {translate = [1, 0, 0]},
             {matrix = [[1, 0, 0, 0], [0, 1, 0, 3], [0, 0, 1, 0], [0, 0, 0, 1]]}]
""")
    m = load_toml(path).objects[0].transform
    # (1, 0, 0): scaled to (2, 0, 0), turned to (0, 2, 0), moved to (1, 2, 0), then up 3
    np.testing.assert_allclose(matrices.apply_point(m, [1.0, 0.0, 0.0]), [1.0, 5.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(matrices.apply_vector(m, [0.0, 1.0, 0.0]), [-1.0, 0.0, 0.0], atol=1e-12)


def test_look_at_step_matches_mitsubas_convention(tmp_path):
    m = matrices.look_at([1, 1, 1], [1, 2, 1], [0, 0, 1])
    np.testing.assert_allclose(matrices.apply_vector(m, [0, 0, 1]), [0, 1, 0], atol=1e-12)  # +z to the target
    np.testing.assert_allclose(matrices.apply_point(m, [0, 0, 0]), [1, 1, 1])


@pytest.mark.parametrize("step", ["{scale = 0}", "{scale = [1, 0, 1]}",
                                  "{matrix = [[1, 2, 3, 0], [2, 4, 6, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}"])
def test_degenerate_transform_is_an_error_at_its_line(tmp_path, step):
    path = scene_file(tmp_path, f"""
[[objects]]
type = "box"
min = [-1, -1, -1]
max = [1, 1, 1]
material = "m"
transform = [{{rotate = {{axis = [0, 1, 0], angle = 10}}}}, {step}]
""")
    with pytest.raises(InputError) as caught:
        load_toml(path)
    assert caught.value.file == str(path) and caught.value.line == line_of(path, "transform =")
    assert "degenerate" in caught.value.message


def test_degenerate_transform_exits_2_with_one_line(tmp_path):
    path = scene_file(tmp_path, """
[[objects]]
type = "sphere"
center = [0, 0, 0]
radius = 1
material = "m"
transform = [{scale = [1, 0, 1]}]
""")
    run = subprocess.run([sys.executable, "-m", "whitted.cli", "render", str(path), "-o", str(tmp_path / "x.png")],
                         capture_output=True, text=True)
    assert run.returncode == 2
    assert run.stderr.startswith(f"whitted: {path}:{line_of(path, 'transform =')}: ")
    assert run.stderr.count("\n") == 1 and "Traceback" not in run.stderr and "degenerate" in run.stderr


@pytest.mark.parametrize("body, fragment, key", [
    ('transform = [{shear = 1}]', "must be one of {translate, scale, rotate, matrix, look_at", "transform ="),
    ('transform = [{rotate = {axis = [0, 0, 0], angle = 5}}]', "must not be the zero vector", "transform ="),
    ('transform = [{matrix = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [1, 0, 0, 1]]}]', "[0, 0, 0, 1]",
     "transform ="),
])
def test_bad_steps_name_the_line(tmp_path, body, fragment, key):
    path = scene_file(tmp_path, f'\n[[objects]]\ntype = "sphere"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = "m"\n{body}\n')
    with pytest.raises(InputError) as caught:
        load_toml(path)
    assert caught.value.line == line_of(path, key) and fragment in caught.value.message, str(caught.value)


def test_groups_are_placed_by_instances(tmp_path):
    path = scene_file(tmp_path, """
[groups.pair]
transform = [{translate = [0, 1, 0]}]
[[groups.pair.objects]]
type = "sphere"
center = [0, 0, 0]
radius = 0.5
material = "m"
[[groups.pair.objects]]
type = "disk"
radius = 0.7
material = "m"

[[objects]]
type = "instance"
group = "pair"
transform = [{translate = [2, 0, 0]}]

[[objects]]
type = "instance"
group = "pair"
name = "left"
transform = [{scale = 2}, {translate = [-2, 0, 0]}]
""")
    scene = load_toml(path)
    assert [o.instance for o in scene.objects] == [("pair", 0, 0), ("pair", 0, 1), ("pair", 1, 0), ("pair", 1, 1)]
    assert scene.objects[2].name == "left/sphere 1" and isinstance(scene.objects[3].shape, Disk)
    # member in the group's space, under the group's transform, under the instance's placement
    np.testing.assert_allclose(matrices.apply_point(scene.objects[2].transform, [0, 0, 0]), [-2, 2, 0])
    np.testing.assert_allclose(matrices.apply_point(scene.objects[3].transform, [1, 0, 0]), [-0.6, 2, 0])


def test_instance_of_an_unknown_group(tmp_path):
    path = scene_file(tmp_path, '\n[[objects]]\ntype = "instance"\ngroup = "nope"\n')
    with pytest.raises(InputError) as caught:
        load_toml(path)
    assert caught.value.line == line_of(path, 'group = "nope"') and "no group named 'nope'" in caught.value.message


def test_spot_light_keys(tmp_path):
    path = scene_file(tmp_path, """
[[lights]]
type = "spot"
position = [0, 4, 0]
look_at = [0, 0, 0]
cutoff_angle = 30
""")
    spot = load_toml(path).lights[1]
    assert isinstance(spot, SpotLight) and spot.beam_width == pytest.approx(22.5)  # Mitsuba: 3/4 of the cutoff
    np.testing.assert_allclose(spot.direction, [0, -1, 0])
    bad = scene_file(tmp_path, '\n[[lights]]\ntype = "spot"\nposition = [0, 4, 0]\ndirection = [0, -1, 0]\n'
                               'cutoff_angle = 10\nbeam_width = 12\n')
    with pytest.raises(InputError) as caught:
        load_toml(bad)
    assert caught.value.line == line_of(bad, "beam_width") and "must not exceed" in caught.value.message


def test_spot_falloff_at_the_beam_and_cutoff_angles():
    spot = SpotLight(position=np.zeros(3), direction=np.array([0.0, 0.0, -1.0]), intensity=np.ones(3),
                     cutoff_angle=30.0, beam_width=20.0)

    def at(degrees):  # the direction from a point at that angle off the axis back to the light
        a = np.radians(degrees)
        return spot_falloff(spot, -np.array([[np.sin(a), 0.0, -np.cos(a)]]))[0]

    assert at(0.0) == 1.0 and at(19.9) == 1.0
    assert at(20.0) == pytest.approx(1.0, abs=1e-9)  # the beam's edge: still full
    assert at(25.0) == pytest.approx(0.5, abs=1e-9)  # linear in the angle between them
    assert at(27.5) == pytest.approx(0.25, abs=1e-9)
    assert at(29.999) == pytest.approx(1e-4, abs=1e-6)
    assert at(30.0) == pytest.approx(0.0, abs=1e-9) and at(31.0) == 0.0 and at(120.0) == 0.0


def test_textures_and_shapes_parse(tmp_path):
    from PIL import Image

    Image.fromarray(np.full((2, 2, 3), 255, np.uint8)).save(tmp_path / "white.png")
    path = scene_file(tmp_path, """
[materials.striped]
color = [1, 1, 1]
texture = { type = "stripes", color_a = [1, 0, 0], color_b = [0, 0, 1], transform = [{scale = 0.25}] }

[materials.picture]
texture = { type = "image", file = "white.png", uv_scale = 2 }

[[objects]]
type = "cylinder"
base = [0, 0, 0]
apex = [0, 1, 0]
radius = 0.5
closed = true
material = "striped"

[[objects]]
type = "rectangle"
half_size = [2, 1]
material = "picture"
""")
    scene = load_toml(path)
    assert scene.objects[0].shape.closed
    tex = scene.materials["striped"].texture
    assert isinstance(tex, Pattern) and tex.kind == "stripes" and tex.transform[0, 0] == 0.25
    image = scene.materials["picture"].texture
    assert isinstance(image, ImageTexture) and image.pixels.shape == (2, 2, 3) and image.uv_scale == 2.0
    np.testing.assert_allclose(image.pixels, 1.0)
    np.testing.assert_allclose(matrices.apply_point(scene.objects[1].transform, [1, 1, 0]), [2, 1, 0])


def test_missing_texture_image_is_an_error(tmp_path, capsys):
    path = scene_file(tmp_path, """
[materials.picture]
texture = { type = "image", file = "nowhere.png" }
""")
    assert main(["render", str(path), "-o", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert f"{path}:{line_of(path, 'nowhere.png')}:" in err and err.count("\n") == 1


def test_a_plane_in_a_group_keeps_its_planar_texture_coordinates(tmp_path):
    """An image on a plane repeats every uv_scale scene units, whether the plane is an object or
    a member of a group placed by an instance: the same image, and not the texture's one colour
    that (u, v) in [0, 1] on a stretch of the plane would give."""
    from PIL import Image

    from whitted.trace.render import render

    checks = np.indices((8, 8)).sum(axis=0) % 2  # an 8x8 checkerboard
    Image.fromarray(np.where(checks[..., None] == 1, 230, 20).astype(np.uint8).repeat(3, axis=2)).save(
        tmp_path / "checks.png")
    material = """
[materials.wall]
ka = 0.5
kd = 0.5
texture = { type = "image", file = "checks.png", uv_scale = 2 }
"""
    plane = """type = "plane"
point = [0, -1, 0]
normal = [0, 1, 0]
material = "wall"
"""
    direct = render(load_toml(scene_file(tmp_path, material + "\n[[objects]]\n" + plane)))
    grouped = render(load_toml(scene_file(tmp_path, material + "\n[groups.floor]\n[[groups.floor.objects]]\n" + plane
                                          + '\n[[objects]]\ntype = "instance"\ngroup = "floor"\n')))
    np.testing.assert_array_equal(grouped, direct)
    assert direct.std(axis=(0, 1)).min() > 0.05  # the checks show: not one texel's colour everywhere
