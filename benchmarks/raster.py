"""Benchmark: the fixed-function rasterizer against the local ray caster.

    python benchmarks/raster.py
    python benchmarks/raster.py --scenes reference_scenes/prim_cone.toml --tessellations 16 64 --repeat 3

For each scene: the local, non-recursive ray caster (``render`` with
``stage = "local"``, one process, the scene's own --accel unless --accel is
given) and the pipeline (``whitted.raster.rasterize``) at several
tessellations, on the same camera and pixels.  Printed: wall time (the
fastest of --repeat runs), triangles and fragments, the pipeline's time by
stage, and how far its image is from the ray caster's (mean |difference|,
share of pixels off by more than 0.01).  Figures, not a pass/fail.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from whitted.raster.equivalence import local_scene
from whitted.raster.pipeline import rasterize
from whitted.scene.load import load_scene
from whitted.trace.render import render

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench import machine  # noqa: E402  (benchmarks/bench.py, beside this script)
DEFAULT_CASES = [
    (ROOT / "reference_scenes" / "whitted_1980.toml", (640, 480)),
    (ROOT / "reference_scenes" / "prim_sphere.toml", (640, 480)),
    (ROOT / "reference_scenes" / "mesh_torus.toml", (320, 240)),  # 1,152 triangles: brute force is slow
]


def fastest(fn, repeat: int, patience: float = 5.0):
    """(result, seconds) of the fastest of ``repeat`` runs; a run longer than
    ``patience`` seconds is not repeated."""
    best = None
    for _ in range(repeat):
        start = time.perf_counter()
        result = fn()
        seconds = time.perf_counter() - start
        if best is None or seconds < best[1]:
            best = (result, seconds)
        if seconds > patience:
            break
    return best


def bench_scene(path: Path, size, tessellations, repeat: int, accels) -> None:
    scene = local_scene(load_scene(path), *size)
    s = scene.settings
    print(f"\n{path.name}  {s.width}x{s.height}, {len(scene.objects)} objects, {s.model} model")
    ray_seconds = None
    for accel in dict.fromkeys(accels or [s.accel, "bvh"]):  # the scene's own, then a BVH
        s.accel = accel
        image, seconds = fastest(lambda: render(scene), repeat)
        if ray_seconds is None:
            ref, ray_seconds = image, seconds
        print(f"  local ray caster, accel {accel:<6} {seconds:8.3f} s")
    print("  rasterizer ('vs ray': its time over the first ray caster's)")
    header = (f"  {'tess':>5} {'triangles':>10} {'fragments':>10} {'seconds':>8} {'vs ray':>7} "
              f"{'geometry':>9} {'raster':>8} {'shade':>7} {'frag ops':>9} {'mean|diff|':>11} {'>0.01':>7}")
    print(header)
    for n in tessellations:
        (image, _, rs), seconds = fastest(lambda: rasterize(scene, n, framebuffer=True), repeat)
        st = rs.stats
        diff = np.abs(image - ref)
        print(f"  {n:>5} {len(rs.mesh):>10,} {st.fragments:>10,} {seconds:>8.3f} {seconds / ray_seconds:>6.2f}x "
              f"{st.seconds['geometry']:>9.3f} {st.seconds['rasterize']:>8.3f} {st.seconds['shade']:>7.3f} "
              f"{st.seconds['fragment ops']:>9.3f} {diff.mean():>11.6f} {(diff.max(axis=2) > 0.01).mean():>6.2%}",
              flush=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", nargs="*", type=Path, help="scene files (default: whitted_1980, prim_sphere, mesh_torus)")
    parser.add_argument("--size", nargs=2, type=int, metavar=("W", "H"), help="image size for every scene")
    parser.add_argument("--tessellations", nargs="*", type=int, default=[16, 32, 64, 128])
    parser.add_argument("--accel", nargs="*", help="the ray caster's acceleration structures (default: the scene's, bvh)")
    parser.add_argument("--repeat", type=int, default=3, help="runs per case; the fastest counts")
    args = parser.parse_args(argv)
    cases = [(p, tuple(args.size) if args.size else (None, None)) for p in args.scenes] if args.scenes else \
        [(p, tuple(args.size) if args.size else size) for p, size in DEFAULT_CASES]
    print(f"machine: {machine()}")
    print("times: wall clock, one process; 'seconds' includes tessellation and setup")
    for path, size in cases:
        bench_scene(path, size, args.tessellations, args.repeat, args.accel)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
