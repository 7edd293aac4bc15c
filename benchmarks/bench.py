"""Benchmark: rays per second of the tracer on the bundled scenes and SPD files.

    python benchmarks/bench.py                  # every reference scene, balls_s2 at 512x512
    python benchmarks/bench.py --scenes reference_scenes/whitted_1980.toml --repeat 3

Prints one row per scene: resolution, max_depth, rays traced (eye, shadow,
reflected, transmitted), wall time and rays per second, the share of time
in intersection tests, and the machine it ran on.  Figures, not a pass/fail:
timed tests would be flaky.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import numpy as np

from whitted.scene.load import load_scene
from whitted.trace.render import render
from whitted.trace.stats import RAY_KINDS, Stats

ROOT = Path(__file__).resolve().parents[1]
SPD = ROOT.parent / "shared" / "scenes" / "spd"


def default_cases() -> list[tuple[Path, dict]]:
    cases = [(p, {}) for p in sorted((ROOT / "reference_scenes").glob("*.toml"))]
    cases.append((ROOT / "reference_scenes" / "whitted_1980.toml", dict(width=640, height=480, max_depth=5)))
    if (SPD / "balls_s2.nff").exists():
        cases.append((SPD / "balls_s2.nff", dict(width=512, height=512, max_depth=4)))
    return cases


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, numpy {np.__version__}"


def bench(path: Path, overrides: dict, repeat: int) -> dict:
    scene = load_scene(path)
    for k, v in overrides.items():
        setattr(scene.settings, k, v)
    best, best_stats = float("inf"), None
    for _ in range(repeat):
        stats = Stats()
        start = time.perf_counter()
        render(scene, stats=stats)
        seconds = time.perf_counter() - start
        if seconds < best:
            best, best_stats = seconds, stats
    s = scene.settings
    rays = {k: best_stats.rays.get(k, 0) for k in RAY_KINDS}
    total = sum(rays.values())
    return dict(scene=path.name, size=f"{s.width}x{s.height}", depth=s.max_depth, rays=rays, total=total,
                seconds=best, rays_per_second=total / best,
                intersect_share=best_stats.intersect_seconds / max(best_stats.busy_seconds, 1e-12))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", nargs="*", type=Path, help="scene files (default: reference scenes + balls_s2)")
    parser.add_argument("--repeat", type=int, default=1, help="renders per scene; the fastest counts")
    args = parser.parse_args(argv)
    cases = [(p, {}) for p in args.scenes] if args.scenes else default_cases()
    print(f"machine: {machine()}")
    header = f"{'scene':<22} {'size':>9} {'depth':>5} {'eye':>9} {'shadow':>10} {'refl':>9} {'trans':>9} " \
             f"{'seconds':>8} {'rays/s':>11} {'isect':>6}"
    print(header)
    print("-" * len(header))
    for path, overrides in cases:
        r = bench(path, overrides, args.repeat)
        print(f"{r['scene']:<22} {r['size']:>9} {r['depth']:>5} {r['rays']['eye']:>9,} {r['rays']['shadow']:>10,} "
              f"{r['rays']['reflected']:>9,} {r['rays']['transmitted']:>9,} {r['seconds']:>8.2f} "
              f"{r['rays_per_second']:>11,.0f} {100 * r['intersect_share']:>5.0f}%", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
