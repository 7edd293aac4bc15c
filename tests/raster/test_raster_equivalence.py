"""Lecture: the local non-recursive ray tracer "will render the same thing as
the basic implementation of OpenGL's rendering pipeline" -- the pipeline
against ``render`` with ``stage = "local"``, same scene, same camera."""

import numpy as np
import pytest

from whitted.raster import rasterize
from whitted.raster.equivalence import agreement, local_ray_cast, local_scene, ray_cast_distance, raster_distance
from whitted.scene.load import load_scene

W, H = 80, 60


def scene(reference_scenes, name, **settings):
    s = local_scene(load_scene(reference_scenes / f"{name}.toml"), W, H)
    s.settings.accel = "bvh"
    for k, v in settings.items():
        setattr(s.settings, k, v)
    return s


@pytest.mark.parametrize("name", ["prim_sphere", "prim_cone", "whitted_1980", "prim_plane"])
def test_agreement_improves_as_the_tessellation_gets_finer(reference_scenes, name):
    results = agreement(scene(reference_scenes, name), tessellations=(8, 16, 32, 64))
    errors = [r.mean_abs for r in results]
    assert all(a > b for a, b in zip(errors, errors[1:])), errors
    assert errors[0] < 0.03 and errors[-1] < 1e-3, errors
    assert results[-1].bad_pixels < 0.01  # pixels off by more than 0.01: silhouettes only


@pytest.mark.parametrize("name", ["prim_polygon", "prim_box", "prim_triangle", "prim_patch"])
def test_flat_shapes_render_the_same_to_rounding(reference_scenes, name):
    """No tessellation error: polygons (the concave star by the even-odd
    rule), boxes, triangles and interpolated patches agree to rounding."""
    s = scene(reference_scenes, name)
    np.testing.assert_allclose(rasterize(s, 8), local_ray_cast(s), rtol=0, atol=1e-9)


def test_checker_texture_and_ambient_as_the_ray_caster(reference_scenes):
    s = scene(reference_scenes, "whitted_1980")
    image = rasterize(s, 64)
    ref = local_ray_cast(s)
    floor = slice(int(0.85 * H), H)  # the bottom rows: the checkered floor only
    np.testing.assert_allclose(image[floor], ref[floor], atol=1e-9)
    assert len(np.unique(np.round(ref[floor], 6).reshape(-1, 3), axis=0)) > 4  # a real texture


def test_physical_model_too(reference_scenes):
    s = scene(reference_scenes, "physical")
    errors = [r.mean_abs for r in agreement(s, tessellations=(8, 64))]
    assert errors[1] < errors[0] and errors[1] < 1e-3


def depth_errors(s, tessellation):
    image, fb, rs = rasterize(s, tessellation, framebuffer=True)
    t_ray = ray_cast_distance(s)
    t_raster = raster_distance(fb.depth_image(), s, rs.near, rs.far)
    hit_both = np.isfinite(t_ray) & np.isfinite(t_raster)
    rel = np.abs(t_raster[hit_both] - t_ray[hit_both]) / t_ray[hit_both]
    coverage_mismatch = int((np.isfinite(t_ray) != np.isfinite(t_raster)).sum())
    return rel, coverage_mismatch


@pytest.mark.parametrize("name", ["prim_polygon", "prim_box", "prim_triangle"])
def test_depth_buffer_holds_the_ray_casters_nearest_hit(reference_scenes, name):
    """Flat shapes: the depth buffer, turned back into distance along each
    pixel's eye ray, is the distance to the ray caster's nearest hit."""
    rel, mismatch = depth_errors(scene(reference_scenes, name), 8)
    assert mismatch == 0
    assert rel.max() < 1e-9


@pytest.mark.parametrize("name", ["prim_sphere", "whitted_1980", "prim_plane"])
def test_depth_converges_to_the_nearest_hit(reference_scenes, name):
    s = scene(reference_scenes, name)
    coarse, coarse_mismatch = depth_errors(s, 16)
    fine, fine_mismatch = depth_errors(s, 64)
    assert fine_mismatch <= coarse_mismatch and fine_mismatch <= 2
    assert np.quantile(fine, 0.99) < np.quantile(coarse, 0.99)
    # a UV sphere's flat facets lie within r (1 - cos(pi / 64)) of the sphere
    assert np.quantile(fine, 0.99) < 3e-3
    assert np.median(fine) < 1e-9  # the floor and polygons: exact


def test_culling_back_faces_changes_nothing_for_closed_shapes(reference_scenes):
    s = scene(reference_scenes, "whitted_1980")
    both = rasterize(s, 16)
    np.testing.assert_array_equal(rasterize(s, 16, cull_face="back"), both)
    inside_out = rasterize(s, 16, cull_face="front")
    assert np.abs(inside_out - both).max() > 0.1  # the spheres' insides


ROOM = """
[render]
model = "classic"
width = 64
height = 48
background = [0.1, 0.2, 0.3]
ambient = [0.2, 0.2, 0.2]

[camera]
eye = [0.0, 1.0, 0.5]
look_at = [0.3, 0.8, -1.0]
up = [0.0, 1.0, 0.0]
fov = 100

[[lights]]
type = "point"
position = [0.5, 1.8, 0.0]
intensity = 0.8

[materials.wall]
color = [0.8, 0.7, 0.6]
ka = 0.5
kd = 0.7
ks = 0.3
shininess = 20
texture = { type = "checker", color_a = [0.9, 0.9, 0.9], color_b = [0.2, 0.3, 0.8], size = 0.5 }

[materials.red]
color = [0.9, 0.1, 0.1]
ka = 0.3
kd = 0.8

[[objects]]
name = "room"
type = "box"
material = "wall"
min = [-2.0, 0.0, -3.0]
max = [2.0, 2.5, 2.0]

[[objects]]
name = "sheet through the eye"
type = "polygon"
material = "red"
vertices = [[-1.5, 0.2, 1.5], [1.5, 0.2, 1.5], [1.5, 0.9, -2.5], [0.2, 0.3, -1.0], [-1.5, 0.9, -2.5]]
"""


def test_clipping_when_the_eye_is_inside(tmp_path):
    """The camera inside a box room, a concave (and not quite planar) sheet
    passing under and behind the eye, a wide fov: every wall crosses the
    near plane, and the image is still the ray caster's, to rounding."""
    path = tmp_path / "room.toml"
    path.write_text(ROOM)
    s = local_scene(load_scene(path))
    image, fb, rs = rasterize(s, 8, framebuffer=True)
    assert rs.near < 1e-6  # the walls reach behind the eye
    np.testing.assert_allclose(image, local_ray_cast(s), rtol=0, atol=1e-9)
    assert np.all(fb.depth < 1.0)  # every pixel sees a wall
