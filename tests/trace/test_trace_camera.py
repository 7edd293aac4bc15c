"""Primary rays: pixel centres, the fov conventions, the NFF angle rule."""

import numpy as np

from whitted.camera import primary_rays
from whitted.sampling.patterns import pixel_centres
from whitted.scene.model import Camera


def camera(**kw):
    return Camera(np.array([1.0, 2.0, 3.0]), np.array([1.0, 2.0, -7.0]), np.array([0.0, 1.0, 0.2]), **kw)


def test_centre_pixel_looks_along_the_view_axis_and_up_is_orthogonalised():
    o, d = primary_rays(camera(), 5, 3, pixel_centres(5, 3).film_xy)
    np.testing.assert_allclose(d[7], [0, 0, -1], atol=1e-15)  # row 1, col 2 of a 5x3 image
    np.testing.assert_allclose(o, np.tile([1.0, 2.0, 3.0], (15, 1)))
    assert d[0, 0] < 0 and d[0, 1] > 0  # top-left pixel: left and up
    assert d[14, 0] > 0 and d[14, 1] < 0  # bottom-right: right and down


def test_fov_spans_the_image_edges_horizontally():
    w, h = 64, 48
    cam = camera(fov=60.0)
    edges = np.array([[0.0, h / 2], [w, h / 2]])  # left and right edge midpoints
    _, d = primary_rays(cam, w, h, edges)
    angle = np.degrees(np.arccos(np.clip(np.dot(d[0], d[1]), -1, 1)))
    assert abs(angle - 60.0) < 1e-10
    cam_y = camera(fov=40.0, fov_axis="y")
    _, d = primary_rays(cam_y, w, h, np.array([[w / 2, 0.0], [w / 2, h]]))
    assert abs(np.degrees(np.arccos(np.dot(d[0], d[1]))) - 40.0) < 1e-10


def test_nff_angle_is_between_the_centres_of_the_edge_pixels():
    w, h = 16, 9
    cam = camera(fov=45.0, fov_axis="y", fov_between="centres")
    _, d = primary_rays(cam, w, h, np.array([[w / 2, 0.5], [w / 2, h - 0.5]]))
    assert abs(np.degrees(np.arccos(np.dot(d[0], d[1]))) - 45.0) < 1e-10
    # pixels are square: the pitch is the same along a row
    assert abs(cam.pixel_pitch(w, h) - 2 * np.tan(np.radians(22.5)) / (h - 1)) < 1e-15


def test_project_inverts_primary_rays():
    cam = camera(fov=50.0)
    film = np.array([[0.5, 0.5], [10.25, 3.75], [31.5, 23.5]])
    o, d = primary_rays(cam, 32, 24, film)
    from whitted.camera import project

    back, depth = project(cam, 32, 24, o + 7.0 * d)
    np.testing.assert_allclose(back, film, atol=1e-9)
    assert np.all(depth > 0)
