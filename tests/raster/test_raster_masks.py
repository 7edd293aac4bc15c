"""The per-fragment operations on a whole scene, where they visibly cut the
image: scissor box, stencil mask, stencil counting, alpha test, blending."""

import numpy as np
import pytest

from whitted.raster import (
    AlphaState, BlendState, ConstantShader, DepthState, PipelineState, ScissorState, StencilState, draw,
    prepare, rasterize,
)
from whitted.raster.equivalence import local_scene
from whitted.raster.tessellate import TriangleMesh
from whitted.scene.load import load_scene

W, H = 80, 60


@pytest.fixture
def whitted(reference_scenes):
    return local_scene(load_scene(reference_scenes / "whitted_1980.toml"), W, H)


def background(s):
    return np.broadcast_to(s.settings.background, (H, W, 3))


def test_scissor_box_cuts_the_image(whitted):
    full = rasterize(whitted, 16)
    box = (10, 20, 30, 25)  # x, y from the bottom-left corner, width, height
    cut = rasterize(whitted, 16, scissor=ScissorState(True, box))
    # image rows are counted from the top: window rows y .. y + h are image rows H - y - h .. H - y
    inside = np.zeros((H, W), bool)
    inside[H - 20 - 25:H - 20, 10:40] = True
    np.testing.assert_array_equal(cut[inside], full[inside])
    np.testing.assert_array_equal(cut[~inside], background(whitted)[~inside])
    # visibly: the scene had something there that is now gone
    assert np.abs(full[~inside] - background(whitted)[~inside]).max(axis=1).mean() > 0.1


def ndc_triangle_mesh(corners_ndc) -> TriangleMesh:
    """A triangle given in normalised device coordinates, to be drawn with
    identity matrices (the classic way to draw a stencil mask)."""
    p = np.array([[[x, y, 0.0] for x, y in corners_ndc]])
    n = np.array([[0.0, 0.0, 1.0]])
    normals = np.repeat(n[:, None], 3, axis=1)
    return TriangleMesh(p, normals, normals.copy(), n, np.zeros(1, int), np.zeros(1, int), np.zeros(1, bool))


def test_stencil_mask_cuts_the_image(whitted):
    rs = prepare(whitted, 16)
    full = rasterize(whitted, 16)
    fb = rs.framebuffer()
    # pass 1: a triangle into the stencil buffer only: colour and depth untouched
    mask = ndc_triangle_mesh([(-0.9, -0.9), (0.9, -0.6), (-0.2, 0.95)])
    draw(fb, mask, PipelineState(
        stencil=StencilState(True, "always", 1, 0xFF, dppass="replace"),
        color_mask=(False, False, False, False)), ConstantShader((1.0, 1.0, 1.0)))
    assert not np.any(fb.depth != 1.0) and np.all(fb.image() == background(whitted))
    # pass 2: the scene where the stencil is 1
    draw(fb, rs.mesh, rs.with_state(stencil=StencilState(True, "equal", 1, 0xFF)), rs.shader)
    image = fb.image()
    # the mask by hand: pixel centres inside the triangle (window coordinates, y up)
    corners = (np.array([(-0.9, -0.9), (0.9, -0.6), (-0.2, 0.95)]) + 1) / 2 * [W, H]
    xs, ys = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5)
    edge = lambda a, b: (b[0] - a[0]) * (ys - a[1]) - (b[1] - a[1]) * (xs - a[0])  # noqa: E731
    inside = (edge(corners[0], corners[1]) > 0) & (edge(corners[1], corners[2]) > 0) & (edge(corners[2], corners[0]) > 0)
    inside = inside[::-1]  # window rows to image rows
    assert 0.3 < inside.mean() < 0.7
    np.testing.assert_array_equal(fb.stencil_image() == 1, inside)
    np.testing.assert_array_equal(image[inside], full[inside])
    np.testing.assert_array_equal(image[~inside], background(whitted)[~inside])
    assert np.abs(full[~inside] - background(whitted)[~inside]).max(axis=1).mean() > 0.1


def test_stencil_counts_the_fragments_per_pixel(whitted):
    """Depth test off, stencil incremented on every fragment: the stencil
    buffer holds each pixel's depth complexity -- 2 where a ray crosses a
    sphere (front and back), one more where the floor lies behind."""
    rs = prepare(whitted, 32)
    fb = rs.framebuffer()
    state = rs.with_state(depth=DepthState(False), stencil=StencilState(True, "always", 0, 0xFF, dppass="incr"))
    draw(fb, rs.mesh, state, rs.shader)
    count = fb.stencil_image()
    from whitted.raster.equivalence import pixel_rays
    from whitted.scene.model import Sphere

    # how many surfaces each eye ray crosses: two per sphere it meets, one for the floor
    o, d = pixel_rays(whitted)
    crossings = np.zeros(len(o), int)
    for obj in whitted.objects:
        if isinstance(obj.shape, Sphere):
            oc = obj.shape.center - o
            b = (d * oc).sum(axis=1)
            crossings += 2 * (b * b - (oc * oc).sum(axis=1) + obj.shape.radius ** 2 > 0)
        else:
            floor = obj.shape.vertices
            t = (floor[0, 1] - o[:, 1]) / d[:, 1]
            q = o + t[:, None] * d
            crossings += (t > 0) & (np.abs(q[:, 0]) < 6) & (q[:, 2] < 4) & (q[:, 2] > -14)
    crossings = crossings.reshape(H, W)
    assert set(np.unique(count)) <= {0, 1, 2, 3, 4, 5}
    agree = (count == crossings).mean()
    assert agree > 0.98  # all but the silhouettes of the tessellated spheres
    assert (count == 3).sum() > 50  # sphere over floor


def test_alpha_test_removes_the_glass_sphere(whitted):
    """Fragment alpha is 1 - coef_trans: the glass sphere's 0.15 fails
    GREATER 0.5, and the image is the scene without the glass sphere."""
    cut = rasterize(whitted, 16, alpha=AlphaState(True, "greater", 0.5))
    without = local_scene(whitted)
    without.objects = [o for o in without.objects if o.name != "glass sphere"]
    np.testing.assert_array_equal(cut, rasterize(without, 16))
    assert np.abs(cut - rasterize(whitted, 16)).max() > 0.1


def test_blending_the_glass_sphere_over_the_scene(whitted):
    """Opaque objects first; then the glass sphere's front faces, blended
    with SRC_ALPHA, ONE_MINUS_SRC_ALPHA, depth test on, depth writes off."""
    rs = prepare(whitted, 32)
    glass = rs.objects("glass sphere")
    opaque = rs.mesh.take(np.flatnonzero(~np.isin(rs.mesh.obj, np.unique(glass.obj))))
    fb = rs.framebuffer()
    draw(fb, opaque, rs.state, rs.shader)
    under = fb.image()
    draw(fb, glass, rs.with_state(depth=DepthState(True, "less", write=False), cull_face="back",
                                  blend=BlendState(True, "src_alpha", "one_minus_src_alpha")), rs.shader)
    blended = fb.image()
    full, full_fb, _ = rasterize(whitted, 32, framebuffer=True)
    # where the glass sphere is what the full image shows: 0.15 glass + 0.85 what is behind it
    glass_only = rs.framebuffer()
    draw(glass_only, glass, rs.with_state(cull_face="back"), rs.shader)
    in_front = (glass_only.depth_image() <= full_fb.depth_image()) & (glass_only.depth_image() < 1.0)
    assert in_front.sum() > 100
    a = 0.15
    np.testing.assert_allclose(blended[in_front], a * full[in_front] + (1 - a) * under[in_front], atol=1e-12)
    np.testing.assert_array_equal(blended[~in_front], under[~in_front])


def test_viewport_draws_into_part_of_the_framebuffer(whitted):
    """glViewport to the left half: the whole scene, squeezed, in the left
    half; the right half untouched."""
    rs = prepare(whitted, 16)
    fb = rs.framebuffer()
    draw(fb, rs.mesh, rs.with_state(viewport=(0, 0, W // 2, H)), rs.shader)
    image = fb.image()
    np.testing.assert_array_equal(image[:, W // 2:], background(whitted)[:, W // 2:])
    assert np.abs(image[:, :W // 2] - background(whitted)[:, :W // 2]).max() > 0.1
