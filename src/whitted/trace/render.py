"""The lecture's top-level routine: "for (each pixel P of the virtual screen)
color of P = rayTracer(positionEye, d, maxDepth)".

The pixels' rays come from a sample pattern (pixel centres unless an
antialiasing pattern is given); they are traced in bundles of
``RAYS_PER_BUNDLE`` and reduced into pixels by the pattern.
"""

from __future__ import annotations

import time

import numpy as np

from whitted.camera import primary_rays
from whitted.sampling.patterns import SamplePattern, pixel_centres
from whitted.scene.model import Scene
from whitted.trace.stats import Stats
from whitted.trace.tracer import TraceContext, ray_tracer

RAYS_PER_BUNDLE = 1 << 15


def trace_rays(ctx: TraceContext, origins: np.ndarray, directions: np.ndarray, progress: bool = False) -> np.ndarray:
    """Radiance (N, 3) of eye rays, traced with ``max_depth`` in bundles."""
    n = len(origins)
    out = np.empty((n, 3))
    starts = range(0, n, RAYS_PER_BUNDLE)  # bundles of rays, not single rays
    if progress:
        from tqdm import tqdm

        starts = tqdm(starts, desc="render", unit="bundle", delay=1.0, leave=False)
    start_time = time.perf_counter()
    for start in starts:
        stop = min(n, start + RAYS_PER_BUNDLE)
        ctx.stats.rays["eye"] += stop - start
        out[start:stop] = ray_tracer(ctx, origins[start:stop], directions[start:stop], ctx.settings.max_depth)
    ctx.stats.total_seconds += time.perf_counter() - start_time
    return out


def pattern_rays(scene: Scene, pattern: SamplePattern) -> tuple[np.ndarray, np.ndarray]:
    """The eye rays of a sample pattern."""
    return primary_rays(scene.camera, pattern.width, pattern.height, pattern.film_xy)


def render(scene: Scene, pattern: SamplePattern | None = None, stats: Stats | None = None,
           progress: bool = False) -> np.ndarray:
    """Render the scene: a linear float image (height, width, 3)."""
    s = scene.settings
    if pattern is None:
        pattern = pixel_centres(s.width, s.height)
    ctx = TraceContext(scene, stats)
    origins, directions = pattern_rays(scene, pattern)
    return pattern.reduce(trace_rays(ctx, origins, directions, progress))
