"""Primary rays (lecture: "d = unit vector from positionEye toward the center point of P").

The camera turns film positions into eye rays.  A film position is (x, y) in
pixel units: x runs along a row from the left edge of the image, y down the
columns from the top edge, so pixel (row i, column j) has its centre at
(j + 0.5, i + 0.5) (the rendering contract).  Antialiasing patterns
(``whitted.sampling``) choose the film positions; the camera does not care
which.  The rays are the ones Mitsuba's ``perspective`` sensor makes for the
same film positions (its origin lies on the near plane; ours is the eye).
"""

from __future__ import annotations

import numpy as np

from whitted.scene.model import Camera
from whitted.vector import normalize


def primary_rays(camera: Camera, width: int, height: int, film_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eye rays (origins, unit directions), each (N, 3), through film positions (N, 2)."""
    forward, right, up = camera.basis()
    pitch = camera.pixel_pitch(width, height)
    film_xy = np.asarray(film_xy, dtype=np.float64)
    # the virtual screen at distance 1 from the eye, centred on the view axis
    x = (film_xy[:, 0] - width / 2.0) * pitch
    y = (height / 2.0 - film_xy[:, 1]) * pitch
    directions = normalize(forward[None, :] + x[:, None] * right[None, :] + y[:, None] * up[None, :])
    origins = np.broadcast_to(camera.eye, directions.shape).copy()
    return origins, directions


def project(camera: Camera, width: int, height: int, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The inverse of :func:`primary_rays`: film positions (N, 2) of points
    (N, 3), and their depth along the view axis (<= 0: behind the eye)."""
    forward, right, up = camera.basis()
    pitch = camera.pixel_pitch(width, height)
    rel = np.asarray(points, dtype=np.float64) - camera.eye
    depth = rel @ forward
    with np.errstate(divide="ignore", invalid="ignore"):
        x = (rel @ right) / depth / pitch + width / 2.0
        y = height / 2.0 - (rel @ up) / depth / pitch
    return np.stack([x, y], axis=1), depth
