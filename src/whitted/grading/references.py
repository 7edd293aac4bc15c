"""Reference images for an assignment, rendered with the project's own tracer.

For each scene file, ``REFERENCES/<scene name>.exr`` (linear float32) and, next
to it, ``<scene name>.thresholds.toml`` holding every default threshold, for
staff to calibrate.  An existing threshold file is kept (it may have been
calibrated) unless ``reset_thresholds`` is set; the image is always rendered
again.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from whitted.errors import InputError
from whitted.grading.thresholds import default_file_text, threshold_file_for
from whitted.image_io import write_image


def _tracer():
    """The tracer's scene loader and renderer (imported late: the grader does not need them)."""
    try:
        from whitted.scene.load import load_scene
        from whitted.trace.render import render
    except ImportError as exc:
        raise InputError(f"the tracer cannot be imported ({exc}); `whitted reference` needs it") from None
    return load_scene, render


def render_references(scenes: list[str | Path], out_dir: str | Path, reset_thresholds: bool = False) -> list[dict]:
    """Render every scene into ``out_dir``; return what was written for each."""
    out_dir = Path(out_dir)
    by_name: dict[str, Path] = {}
    for scene in map(Path, scenes):
        if not scene.is_file():
            raise InputError("no such scene file", str(scene))
        if scene.stem in by_name:
            raise InputError(f"two scenes would both write {scene.stem}.exr: {by_name[scene.stem]} and {scene}", str(scene))
        by_name[scene.stem] = scene
    load_scene, render = _tracer()
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, scene_path in by_name.items():
        start = time.perf_counter()
        image = np.asarray(render(load_scene(scene_path)), dtype=np.float64)
        if image.ndim != 3 or image.shape[2] != 3:
            raise InputError(f"the renderer returned an array of shape {image.shape}, not (height, width, 3)", str(scene_path))
        if not np.all(np.isfinite(image)):
            raise InputError("the render has NaN or Inf values; not a usable reference", str(scene_path))
        exr = out_dir / f"{name}.exr"
        write_image(exr, image)
        thresholds = threshold_file_for(exr)
        kept = thresholds.is_file() and not reset_thresholds
        if not kept:
            thresholds.write_text(default_file_text(str(scene_path)))
        written.append(
            {
                "scene": str(scene_path),
                "image": str(exr),
                "thresholds": str(thresholds),
                "thresholds_kept": kept,
                "size": f"{image.shape[1]}x{image.shape[0]}",
                "seconds": round(time.perf_counter() - start, 3),
            }
        )
    return written
