"""The test data of an assignment: unit-test inputs with the reference's answers, and reference images.

Made by ``whitted assignment make`` with the project's own functions; read by
the grader and by the starter's visible tests.  Layout of a data folder::

    manifest.json                       assignment, spec hash, parts, what is inside
    functions/<function>/<group>.<part>.json       the calls' parameters
    functions/<function>/<group>.<part>.npz        their input arrays ("<call>.<name>")
    functions/<function>/<group>.<part>.expected.npz   the reference's outputs
    references/<scene>.npy              the reference render (linear float32)
    references/<scene>.png              to look at
    references/<scene>.thresholds.toml  the diff thresholds (spec defaults + the scene's own)

``part`` is ``visible`` (in the starter) or ``hidden`` (only in the staff's
hidden folder, which holds the visible part too).
"""

from __future__ import annotations

import json
import re
import zlib
from pathlib import Path

import numpy as np

from whitted.assignments.cases import adapter_for
from whitted.assignments.spec import Assignment, FunctionSpec, SceneSpec
from whitted.errors import InputError

PARTS = ("visible", "hidden")
FORMAT = 1


def slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")


def group_rng(assignment: Assignment, fspec: FunctionSpec, group: str, part: str) -> np.random.Generator:
    words = [assignment.seed, zlib.crc32(fspec.id.encode()), zlib.crc32(group.encode()), PARTS.index(part)]
    return np.random.default_rng([abs(int(w)) for w in words])


def case_count(fspec: FunctionSpec, group, part: str) -> int:
    own = fspec.visible_cases if part == "visible" else fspec.hidden_cases
    return own or (group.visible if part == "visible" else group.hidden)


def file_of(stem: Path, extension: str) -> Path:
    """``stem`` + extension (not Path.with_suffix: stems hold dots, e.g. ``group.visible``)."""
    return stem.parent / (stem.name + extension)


def save_calls(stem: Path, calls: list[dict]) -> None:
    stem.parent.mkdir(parents=True, exist_ok=True)
    file_of(stem, ".json").write_text(json.dumps([c["params"] for c in calls]))
    np.savez(file_of(stem, ".npz"), **{f"{k}.{name}": np.asarray(a) for k, c in enumerate(calls)
                                          for name, a in c["arrays"].items()})


def load_calls(stem: Path) -> list[dict]:
    params = json.loads(file_of(stem, ".json").read_text())
    with np.load(file_of(stem, ".npz"), allow_pickle=False) as z:
        arrays = {key: z[key] for key in z.files}
    calls = [{"params": p, "arrays": {}} for p in params]
    for key, a in arrays.items():
        k, name = key.split(".", 1)
        calls[int(k)]["arrays"][name] = a
    return calls


def save_expected(path: Path, outputs: list[dict]) -> None:
    np.savez(path, **{f"{k}.{name}": np.asarray(a) for k, out in enumerate(outputs) for name, a in out.items()})


def load_expected(path: Path, count: int) -> list[dict]:
    out = [{} for _ in range(count)]
    with np.load(path, allow_pickle=False) as z:
        for key in z.files:
            k, name = key.split(".", 1)
            out[int(k)][name] = z[key]
    return out


def group_stem(root: Path, fspec: FunctionSpec, group: str, part: str) -> Path:
    return root / "functions" / fspec.slug / f"{slug(group)}.{part}"


def build_function_data(assignment: Assignment, fspec: FunctionSpec, root: Path, parts=PARTS) -> dict:
    """Draw every group's inputs, run the reference on them, write them; returns counts."""
    adapter = adapter_for(fspec.id)
    counts = {}
    for group_name in fspec.groups:
        group = adapter.group(group_name)
        for part in parts:
            calls = adapter.build(group_name, group_rng(assignment, fspec, group_name, part), case_count(fspec, group, part))
            outputs = [adapter.run(call) for call in calls]
            stem = group_stem(root, fspec, group_name, part)
            save_calls(stem, calls)
            save_expected(file_of(stem, ".expected.npz"), outputs)
            counts[f"{group_name} ({part})"] = len(calls)
    return counts


def apply_overrides(scene, overrides: dict):
    """The spec's [render] overrides on a loaded scene; returns the antialiasing to render with."""
    from whitted.sampling import parse_aa

    overrides = dict(overrides)
    aa = parse_aa(overrides.pop("aa", "none"), overrides.pop("seed", 0))
    for key, value in overrides.items():
        setattr(scene.settings, key, value)
    return aa


def render_reference(assignment: Assignment, scene_spec: SceneSpec, root: Path) -> Path:
    """Render a scene with the project's tracer into ``root/references``; return the .npy."""
    from whitted.grading.report import write_png
    from whitted.grading.metrics import encode
    from whitted.scene.load import load_scene
    from whitted.trace.render import render

    scene = load_scene(assignment.scene_path(scene_spec))
    aa = apply_overrides(scene, scene_spec.overrides)
    image = np.asarray(render(scene, aa=aa, workers=1), dtype=np.float64)
    if not np.all(np.isfinite(image)):
        raise InputError("the reference render has NaN or Inf values", str(assignment.scene_path(scene_spec)))
    folder = root / "references"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{scene_spec.name}.npy"
    np.save(path, image.astype(np.float32))
    write_png(folder / f"{scene_spec.name}.png", encode(image))
    (folder / f"{scene_spec.name}.thresholds.toml").write_text(thresholds_text(assignment, scene_spec))
    return path


def thresholds_text(assignment: Assignment, scene_spec: SceneSpec) -> str:
    from whitted.grading.thresholds import FIELDS

    t = assignment.thresholds_of(scene_spec)
    lines = [f"# Thresholds of `whitted diff` for {scene_spec.name}, from {assignment.path.name}.", ""]
    for name, f in FIELDS.items():
        value = getattr(t, name)
        lines.append(f"# {f.metadata['doc']}")
        lines.append(f"{name} = {value!r}" if value is not None else f"# {name} = (off)")
    return "\n".join(lines) + "\n"


def reference_digest(fspec: FunctionSpec) -> str | None:
    """A hash of the installed package's source of a function (None if it cannot be read or is a stub)."""
    import ast
    import hashlib

    import whitted
    from whitted.assignments.stubs import find_function, is_stub

    path = Path(whitted.__file__).resolve().parent.parent / Path(*fspec.module.split(".")).with_suffix(".py")
    try:
        text = path.read_text()
        node = find_function(ast.parse(text), fspec.function)
    except (OSError, SyntaxError):
        return None
    if node is None or is_stub(text, fspec.function):
        return None
    return hashlib.sha256(ast.unparse(node).encode()).hexdigest()


def write_manifest(assignment: Assignment, root: Path, parts, scenes: list[SceneSpec]) -> None:
    from whitted import __version__

    data = {"format": FORMAT, "assignment": assignment.name, "spec_sha256": assignment.sha256, "parts": list(parts),
            "whitted": __version__, "functions": {f.id: list(f.groups) for f in assignment.functions},
            "references": {f.id: reference_digest(f) for f in assignment.functions},
            "scenes": [s.name for s in scenes]}
    (root / "manifest.json").write_text(json.dumps(data, indent=2) + "\n")


def build_data(assignment: Assignment, root: Path, parts=PARTS, scenes: list[SceneSpec] | None = None) -> dict:
    """All of an assignment's data for ``parts`` into ``root``."""
    root.mkdir(parents=True, exist_ok=True)
    scenes = list(assignment.scenes) if scenes is None else scenes
    summary = {"functions": {}, "scenes": []}
    for fspec in assignment.functions:
        summary["functions"][fspec.id] = build_function_data(assignment, fspec, root, parts)
    for s in scenes:
        summary["scenes"].append(str(render_reference(assignment, s, root)))
    write_manifest(assignment, root, parts, scenes)
    return summary


def read_manifest(root: Path) -> dict:
    path = root / "manifest.json"
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise InputError("not a test-data folder (no manifest.json); make one with `whitted assignment make`",
                         str(root)) from None
    except json.JSONDecodeError as exc:
        raise InputError(f"manifest.json is not valid JSON: {exc}", str(root)) from None
    if data.get("format") != FORMAT:
        raise InputError(f"test data of format {data.get('format')}, this grader reads format {FORMAT}", str(root))
    return data
