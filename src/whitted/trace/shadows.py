"""Shadow feelers (lecture: "Going Global: Shadows").

"If a ray through a pixel intersects a surface and then sends a feeler ray
towards each light source and these intersect an object's surface prior to
reaching the light, then the original point of intersection is in the shadow
of the object struck by the feeler ray."
"""

from __future__ import annotations

import numpy as np

from whitted.scene.model import DirectionalLight, Light, PointLight
from whitted.trace.optics import SHADOW_EPSILON, offset_origin
from whitted.vector import norm


def toward_light(light: Light, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors L from each point q (n, 3) to the light, and the distances
    (inf for a directional light)."""
    if isinstance(light, PointLight):
        to_light = light.position[None, :] - q
        dist = norm(to_light)
        return to_light / dist[:, None], dist
    assert isinstance(light, DirectionalLight)
    direction = -light.direction / np.linalg.norm(light.direction)
    return np.broadcast_to(direction, q.shape), np.full(len(q), np.inf)


def feeler_blocker(ctx, light: Light, q: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Cast a feeler from each q (off the surface on the side of the facing
    normal n) toward the light.  Returns the object that blocks it before it
    reaches the light, or -1 where the light is reached."""
    origins = offset_origin(q, n)
    directions, dist = toward_light(light, origins)
    t_max = dist * (1.0 - SHADOW_EPSILON)
    ctx.stats.rays["shadow"] += len(q)
    with ctx.stats.intersecting():
        return ctx.intersector.any_hit(origins, directions, t_max, ctx.stats)
