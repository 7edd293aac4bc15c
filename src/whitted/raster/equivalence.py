"""The pipeline against the local ray caster (lecture: the local
non-recursive ray tracer "will render the same thing as the basic
implementation of OpenGL's rendering pipeline").

* :func:`local_ray_cast` -- the scene through ``render`` with ``stage = "local"``;
* :func:`ray_cast_distance` -- the distance to the ray caster's nearest hit
  through each pixel centre;
* :func:`raster_distance` -- the same distance read back from the
  pipeline's depth buffer;
* :func:`agreement` -- image differences at a series of tessellations.
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass

import numpy as np

from whitted.camera import primary_rays
from whitted.raster.transform import eye_depth
from whitted.sampling.patterns import pixel_centres
from whitted.scene.model import Scene


def local_scene(scene: Scene, width: int | None = None, height: int | None = None) -> Scene:
    """A copy of the scene set up for the local, non-recursive ray caster."""
    s = copy.deepcopy(scene)
    s.settings.stage = "local"
    if width:
        s.settings.width = int(width)
    if height:
        s.settings.height = int(height)
    return s


def local_ray_cast(scene: Scene, width: int | None = None, height: int | None = None) -> np.ndarray:
    """``render`` of the scene with ``stage = "local"``: (H, W, 3)."""
    from whitted.trace.render import render

    return render(local_scene(scene, width, height))


def pixel_rays(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """The eye rays through the pixel centres, row by row from the top."""
    s = scene.settings
    return primary_rays(scene.camera, s.width, s.height, pixel_centres(s.width, s.height).film_xy)


def ray_cast_distance(scene: Scene) -> np.ndarray:
    """(H, W): distance from the eye to the ray caster's nearest hit through
    each pixel centre, inf where the ray hits nothing."""
    from whitted.trace.tracer import TraceContext, first_point_of_intersection

    s = scene.settings
    origins, directions = pixel_rays(scene)
    hit = first_point_of_intersection(TraceContext(scene), origins, directions)
    t = np.full(len(origins), np.inf)
    t[hit.rows] = hit.t
    return t.reshape(s.height, s.width)


def raster_distance(depth_image: np.ndarray, scene: Scene, near: float, far: float,
                    depth_range: tuple[float, float] = (0.0, 1.0), cleared: float = 1.0) -> np.ndarray:
    """(H, W): the depth buffer (top row first) turned back into the distance
    from the eye along each pixel's eye ray; inf where it still holds the
    clear value.  Window z -> eye-space depth D (undoing glDepthRange and
    glFrustum) -> D / (d . forward) for the pixel's unit ray direction d."""
    _, directions = pixel_rays(scene)
    forward, _, _ = scene.camera.basis()
    cos = (directions @ forward).reshape(depth_image.shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = eye_depth(depth_image, near, far, depth_range) / cos
    return np.where(depth_image == cleared, np.inf, t)


@dataclass
class Agreement:
    tessellation: int
    triangles: int
    mean_abs: float  # mean over pixels and channels of |raster - ray|
    rms: float
    max_abs: float
    bad_pixels: float  # share of pixels off by more than 0.01 in some channel
    seconds: float


def agreement(scene: Scene, tessellations=(8, 16, 32, 64), width: int | None = None,
              height: int | None = None, reference: np.ndarray | None = None) -> list[Agreement]:
    """The rasterized image against the local ray caster's at each
    tessellation."""
    from whitted.raster.pipeline import rasterize

    scene = local_scene(scene, width, height)
    ref = local_ray_cast(scene) if reference is None else reference
    out = []
    for n in tessellations:
        start = time.perf_counter()
        image, _, rs = rasterize(scene, n, framebuffer=True)
        seconds = time.perf_counter() - start
        diff = np.abs(image - ref)
        out.append(Agreement(n, len(rs.mesh), float(diff.mean()), float(np.sqrt((diff ** 2).mean())),
                             float(diff.max()), float((diff.max(axis=2) > 0.01).mean()), seconds))
    return out
