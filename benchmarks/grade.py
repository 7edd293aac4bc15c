"""Benchmark: how fast the grader is (issue 6, "Speed").

    python benchmarks/grade.py                      # diff at 512x512, grade 50 submissions x 5 scenes, 2 workers
    python benchmarks/grade.py --submissions 10 --size 256
    python benchmarks/grade.py --scheduler tcp://head-node:8786   # grade on a Dask cluster

Targets: ``diff`` of two 512x512 images in under 2 s; ``grade`` of 50
submissions x 5 scenes in under 5 minutes on 2 cores.  The references are the
first five bundled scenes of ``reference_scenes/`` that have no mesh (meshes
are slow to render), rendered at SIZE x SIZE by the project's tracer; each
submission hands in, per scene, one of: the reference itself, its 8-bit PNG,
a 3 % brighter image, an upside-down image, nothing (in turn).  It prints
seconds and whether the targets are met; it asserts nothing (timed tests would
be flaky).
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

from whitted.grading.batch import available_cpus, grade_class
from whitted.grading.compare import compare_files
from whitted.image_io import write_image

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "reference_scenes"
VARIANTS = ("exact", "png", "brighter", "flipped", "missing")
DIFF_TARGET, GRADE_TARGET = 2.0, 300.0  # seconds, for 512x512 and for 50 x 5 on 2 cores


def make_class(folder: Path, size: int, submissions: int) -> tuple[Path, Path]:
    """Render the references and write the submissions; return both folders."""
    from whitted.scene.load import load_scene
    from whitted.trace.render import render

    refs, subs = folder / "refs", folder / "subs"
    images = {}
    for path in [p for p in sorted(SCENES.glob("*.toml")) if not p.stem.startswith("mesh")][:5]:
        scene = load_scene(path)
        scene.settings.width = scene.settings.height = size
        images[path.stem] = render(scene)
        write_image(refs / f"{path.stem}.exr", images[path.stem])
    for i in range(submissions):
        folder_i = subs / f"student{i:03d}"
        folder_i.mkdir(parents=True, exist_ok=True)
        for j, (name, image) in enumerate(images.items()):
            variant = VARIANTS[(i + j) % len(VARIANTS)]
            target = folder_i / name
            if variant == "exact":
                write_image(target.with_suffix(".exr"), image)
            elif variant == "png":
                write_image(target.with_suffix(".png"), image)
            elif variant == "brighter":
                write_image(target.with_suffix(".exr"), image * 1.03)
            elif variant == "flipped":
                write_image(target.with_suffix(".exr"), image[::-1])
    return subs, refs


def time_diff(test: Path, ref: Path, repeat: int) -> tuple[list[float], list[float]]:
    """Wall and CPU seconds of ``repeat`` diffs (CPU time: this process, FLIP's OpenMP threads included)."""
    compare_files(test, ref)  # warm up: imports, FLIP's first call
    wall, cpu = [], []
    for _ in range(repeat):
        start, start_cpu = time.perf_counter(), time.process_time()
        compare_files(test, ref)
        wall.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    return wall, cpu


def verdict(seconds: float, target: float) -> str:
    return f"target < {target:g} s: {'met' if seconds < target else 'NOT met'}"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="How fast `whitted diff` and `whitted grade` are.")
    parser.add_argument("--size", type=int, default=512, help="reference size in pixels, square (default 512)")
    parser.add_argument("--submissions", type=int, default=50, help="submissions in the class (default 50)")
    parser.add_argument("--workers", type=int, default=2, help="local processes for grade (default 2)")
    parser.add_argument("--repeat", type=int, default=3, help="timed diffs of each kind (default 3)")
    parser.add_argument("--scheduler", metavar="ADDRESS", help="grade on this Dask cluster instead")
    args = parser.parse_args(argv)

    load = ", load average %.1f" % os.getloadavg()[0] if hasattr(os, "getloadavg") else ""
    print(f"machine: {platform.processor() or platform.machine()}, {available_cpus()} CPUs available{load}, "
          f"Python {platform.python_version()}, OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')}")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        start = time.perf_counter()
        subs, refs = make_class(tmp, args.size, args.submissions)
        print(f"set-up: 5 references at {args.size}x{args.size} and {args.submissions} submissions "
              f"in {time.perf_counter() - start:.1f} s")

        ref = sorted(refs.glob("*.exr"))[0]
        exact = next(p for p in sorted(subs.glob(f"*/{ref.name}")))
        png = next(p for p in sorted(subs.glob(f"*/{ref.stem}.png")))
        for label, test in (("EXR vs EXR, identical", exact), ("8-bit PNG vs EXR", png)):
            times, cpu = time_diff(test, ref, args.repeat)
            print(f"diff {args.size}x{args.size} ({label}): best {min(times):.2f} s, worst {max(times):.2f} s "
                  f"of {args.repeat} (CPU {min(cpu):.2f}-{max(cpu):.2f} s); "
                  f"{verdict(max(times), DIFF_TARGET) if args.size == 512 else ''}")

        start = time.perf_counter()
        where = f"Dask cluster {args.scheduler}" if args.scheduler else f"{args.workers} local processes"
        grade_class(subs, refs, tmp / "out", workers=None if args.scheduler else args.workers,
                    progress=True, scheduler=args.scheduler)
        seconds = time.perf_counter() - start
        n = args.submissions * 5
        target = verdict(seconds, GRADE_TARGET) if (args.submissions, args.size) == (50, 512) else ""
        load = " (load average %.1f)" % os.getloadavg()[0] if hasattr(os, "getloadavg") else ""
        print(f"grade {args.submissions} submissions x 5 scenes ({n} images, {where}): "
              f"{seconds:.1f} s, {seconds / n:.2f} s per image{load}; {target}")


if __name__ == "__main__":
    main()
