"""How fast the grader is: one ``diff`` of two 512x512 images, and ``grade`` of a class.

Run from the repository: ``python -m whitted.grading.benchmark [--size 512]
[--submissions 50] [--workers 2]``.  The references are the first five
bundled scenes of ``reference_scenes/`` (meshes left out: slow to render) rendered at SIZE x SIZE by the
project's tracer; each submission hands in, per scene, one of: the reference
itself, its 8-bit PNG, a 3 % brighter image, an upside-down image, nothing.
It prints seconds; it asserts nothing (the targets: diff < 2 s, a class of
50 x 5 < 5 min on 2 cores).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from whitted.grading.batch import grade_class
from whitted.grading.compare import compare_files
from whitted.image_io import write_image

SCENES = Path(__file__).resolve().parents[3] / "reference_scenes"
VARIANTS = ("exact", "png", "brighter", "flipped", "missing")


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
        for j, (name, image) in enumerate(images.items()):
            variant = VARIANTS[(i + j) % len(VARIANTS)]
            target = subs / f"student{i:03d}" / name
            if variant == "exact":
                write_image(target.with_suffix(".exr"), image)
            elif variant == "png":
                write_image(target.with_suffix(".png"), image)
            elif variant == "brighter":
                write_image(target.with_suffix(".exr"), image * 1.03)
            elif variant == "flipped":
                write_image(target.with_suffix(".exr"), image[::-1])
            else:
                (subs / f"student{i:03d}").mkdir(parents=True, exist_ok=True)
    return subs, refs


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=512)
    parser.add_argument("--submissions", type=int, default=50)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        start = time.perf_counter()
        subs, refs = make_class(tmp, args.size, args.submissions)
        print(f"set-up (render 5 references, write {args.submissions} submissions): {time.perf_counter() - start:.1f} s")
        ref = sorted(refs.glob("*.exr"))[0]
        test = subs / "student001" / ref.name
        compare_files(test.with_suffix(".png"), ref)  # warm up: imports, FLIP's first call
        times = []
        for _ in range(3):
            start = time.perf_counter()
            compare_files(test.with_suffix(".png"), ref)
            times.append(time.perf_counter() - start)
        print(f"diff {args.size}x{args.size} (PNG vs EXR): best {min(times):.2f} s, worst {max(times):.2f} s of 3")
        start = time.perf_counter()
        grade_class(subs, refs, tmp / "out", workers=args.workers)
        seconds = time.perf_counter() - start
        n = args.submissions * 5
        print(f"grade {args.submissions} submissions x 5 scenes ({n} images, {args.workers} workers): "
              f"{seconds:.1f} s, {seconds / n:.2f} s per image")


if __name__ == "__main__":
    main()
