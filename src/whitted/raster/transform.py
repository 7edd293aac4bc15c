"""Vertex transforms (lecture: the synthetic-camera pipeline): modelview,
projection, perspective division and the viewport mapping.

The matrices are OpenGL's (column vectors, ``clip = P @ MV @ (x, y, z, 1)``):

* :func:`look_at` is gluLookAt: the eye at the origin looking down -z, image
  right = forward x up (the same basis as ``Camera.basis()``);
* :func:`frustum` is glFrustum, :func:`ortho` glOrtho;
* :func:`camera_matrices` chooses the frustum that makes the pipeline see
  exactly what :func:`whitted.camera.primary_rays` sends rays through: the
  frustum's window at the near plane is the camera's virtual screen scaled by
  ``near``, so the centre of window pixel (x, y) is the direction of the eye
  ray through film position (x + 0.5, H - y - 0.5), i.e. image pixel
  (row H - 1 - y, column x);
* :func:`viewport_transform` is the perspective division and glViewport /
  glDepthRange: NDC [-1, 1]^3 to window x, y (pixels, y up) and depth z.
"""

from __future__ import annotations

import numpy as np

from whitted.scene.model import Camera


def look_at(eye, center, up) -> np.ndarray:
    """gluLookAt(eye, center, up): world to eye coordinates."""
    eye, center, up = (np.asarray(v, dtype=np.float64) for v in (eye, center, up))
    f = center - eye
    f = f / np.linalg.norm(f)
    s = np.cross(f, up)
    s = s / np.linalg.norm(s)
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def frustum(left: float, right: float, bottom: float, top: float, near: float, far: float) -> np.ndarray:
    """glFrustum: the perspective projection of the box [l, r] x [b, t] at
    distance ``near`` (0 < near < far)."""
    if not 0.0 < near < far:
        raise ValueError(f"the frustum needs 0 < near < far, got near={near}, far={far}")
    m = np.zeros((4, 4))
    m[0, 0] = 2.0 * near / (right - left)
    m[0, 2] = (right + left) / (right - left)
    m[1, 1] = 2.0 * near / (top - bottom)
    m[1, 2] = (top + bottom) / (top - bottom)
    m[2, 2] = -(far + near) / (far - near)
    m[2, 3] = -2.0 * far * near / (far - near)
    m[3, 2] = -1.0
    return m


def ortho(left: float, right: float, bottom: float, top: float, near: float, far: float) -> np.ndarray:
    """glOrtho: the parallel projection of the box [l, r] x [b, t] x [-near, -far]."""
    m = np.eye(4)
    m[0, 0] = 2.0 / (right - left)
    m[1, 1] = 2.0 / (top - bottom)
    m[2, 2] = -2.0 / (far - near)
    m[0, 3] = -(right + left) / (right - left)
    m[1, 3] = -(top + bottom) / (top - bottom)
    m[2, 3] = -(far + near) / (far - near)
    return m


def camera_projection(camera: Camera, width: int, height: int, near: float, far: float) -> np.ndarray:
    """The frustum that matches the ray caster's camera: at distance 1 the
    virtual screen spans W x H pixels of ``camera.pixel_pitch(W, H)``,
    centred on the view axis."""
    pitch = camera.pixel_pitch(width, height)
    half_w, half_h = 0.5 * width * pitch * near, 0.5 * height * pitch * near
    return frustum(-half_w, half_w, -half_h, half_h, near, far)


def camera_matrices(camera: Camera, width: int, height: int, near: float, far: float) -> tuple[np.ndarray, np.ndarray]:
    """(modelview, projection) of the scene camera."""
    return look_at(camera.eye, camera.look_at, camera.up), camera_projection(camera, width, height, near, far)


def to_clip(points: np.ndarray, modelview: np.ndarray, projection: np.ndarray) -> np.ndarray:
    """World points (..., 3) to clip coordinates (..., 4)."""
    points = np.asarray(points, dtype=np.float64)
    homogeneous = np.concatenate([points, np.ones(points.shape[:-1] + (1,))], axis=-1)
    return homogeneous @ (projection @ modelview).T


def to_eye(points: np.ndarray, modelview: np.ndarray) -> np.ndarray:
    """World points (..., 3) to eye coordinates (..., 3)."""
    points = np.asarray(points, dtype=np.float64)
    return points @ modelview[:3, :3].T + modelview[:3, 3]


def viewport_transform(clip: np.ndarray, viewport: tuple[int, int, int, int],
                       depth_range: tuple[float, float] = (0.0, 1.0)) -> tuple[np.ndarray, np.ndarray]:
    """Perspective division and glViewport(x, y, w, h) / glDepthRange(n, f):
    clip coordinates (..., 4), w > 0, to window coordinates (..., 3) --
    x, y in pixels (y up), z in [n, f] -- and 1 / w (..., ) for
    perspective-correct interpolation."""
    vx, vy, vw, vh = viewport
    dn, df = depth_range
    inv_w = 1.0 / clip[..., 3]
    ndc = clip[..., :3] * inv_w[..., None]
    window = np.empty_like(ndc)
    window[..., 0] = vx + (ndc[..., 0] + 1.0) * 0.5 * vw
    window[..., 1] = vy + (ndc[..., 1] + 1.0) * 0.5 * vh
    window[..., 2] = dn + (ndc[..., 2] + 1.0) * 0.5 * (df - dn)
    return window, inv_w


def eye_depth(window_z, near: float, far: float, depth_range: tuple[float, float] = (0.0, 1.0)) -> np.ndarray:
    """Undo glFrustum and glDepthRange: window depth to the distance in front
    of the eye along the view axis (eye-space -z)."""
    dn, df = depth_range
    z_ndc = 2.0 * (np.asarray(window_z, dtype=np.float64) - dn) / (df - dn) - 1.0
    return 2.0 * far * near / ((far + near) - z_ndc * (far - near))
