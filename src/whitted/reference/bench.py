"""Mitsuba's time on the same scene and the same rays, for the benchmark script.

:func:`mitsuba_timing` builds the Mitsuba scene and evaluates the scene's
pixel-centre rays (or a given pattern's) with the ``whitted`` integrator,
``repeat`` + 1 times: the first call includes Dr.Jit's kernel compilation
(or loading the kernels from its cache in ``~/.drjit``), the later ones are
warm.  Both are reported, with the rays per second of the warm run
(eye rays only: Mitsuba does not count its secondary and shadow rays).
:func:`mitsuba_caller` gives one warm call at a time, to alternate with one's own.

    from whitted.reference.bench import mitsuba_timing
    t = mitsuba_timing(scene)           # {'variant', 'rays', 'first_seconds', 'warm_seconds', ...}
    ratio = ours_seconds / t["warm_seconds"]
"""

from __future__ import annotations

import time

from whitted.sampling.patterns import SamplePattern, pixel_centres
from whitted.scene.model import Scene


def mitsuba_caller(scene: Scene, pattern: SamplePattern | None = None):
    """Mitsuba's scene for the scene's pixel-centre rays (or a given pattern's), built once,
    and a function that evaluates those rays once and returns its seconds; also the build's
    seconds.  A benchmark may then alternate Mitsuba's calls with its own renders, so that
    both meet the machine in the same state."""
    from whitted.reference.convert import mitsuba_scene
    from whitted.reference.evaluate import mitsuba_radiance
    from whitted.trace.render import pattern_rays

    s = scene.settings
    pattern = pattern or pixel_centres(s.width, s.height)
    origins, directions = pattern_rays(scene, pattern)
    start = time.perf_counter()
    ms = mitsuba_scene(scene)
    build = time.perf_counter() - start

    def call() -> float:
        t: dict = {}
        mitsuba_radiance(ms, origins, directions, timing=t)
        return t["seconds"]

    return call, build


def mitsuba_timing(scene: Scene, pattern: SamplePattern | None = None, repeat: int = 3) -> dict:
    """Mitsuba's seconds for the scene's rays: scene build, first call, best warm call."""
    from whitted.reference.variant import variant_info

    pattern = pattern or pixel_centres(scene.settings.width, scene.settings.height)
    call, build = mitsuba_caller(scene, pattern)
    times = [call() for _ in range(max(1, repeat) + 1)]
    warm = min(times[1:])
    return {
        "variant": variant_info().variant,
        "rays": int(pattern.ray_count),
        "scene_seconds": build,
        "first_seconds": times[0],
        "warm_seconds": warm,
        "eye_rays_per_second": pattern.ray_count / warm if warm > 0 else float("inf"),
    }


def ratio_line(ours_seconds: float, timing: dict) -> str:
    """One line for the benchmark's output: Mitsuba's times and ours / Mitsuba."""
    return (f"mitsuba ({timing['variant']}): first {timing['first_seconds']:.3f} s, warm "
            f"{timing['warm_seconds']:.3f} s; ours / mitsuba (warm) = {ours_seconds / timing['warm_seconds']:.1f}")
