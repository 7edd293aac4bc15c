"""The starter's visible tests, in the student's own process (pytest shows their tracebacks).

``tests/test_<assignment>_visible.py`` in a starter parametrises over
:func:`visible_groups` and :func:`visible_scenes`; the grader's sandbox is
for the official grade (``whitted assignment grade``), this is for debugging.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from whitted.assignments import data as testdata
from whitted.assignments.cases import adapter_for, outputs_of, verdict
from whitted.assignments.spec import load_spec


@dataclass(frozen=True)
class GroupRef:
    function: str  # function id
    group: str

    def __str__(self) -> str:
        return f"{self.function.split(':')[1]}: {self.group}"


def _data_root(spec) -> Path:
    return load_spec(spec).root / "grading" / "visible"


def visible_groups(spec) -> list[GroupRef]:
    return [GroupRef(f.id, g) for f in load_spec(spec).functions for g in f.groups]


def visible_scenes(spec) -> list[str]:
    return [s.name for s in load_spec(spec).scenes if s.visible]


def check_function_group(spec, ref: GroupRef) -> str | None:
    """None if the function answers every visible input of the group as the reference does."""
    assignment = load_spec(spec)
    fspec = next(f for f in assignment.functions if f.id == ref.function)
    adapter = adapter_for(fspec.id)
    stem = testdata.group_stem(_data_root(spec), fspec, ref.group, "visible")
    calls = testdata.load_calls(stem)
    expected = testdata.load_expected(testdata.file_of(stem, ".expected.npz"), len(calls))
    for k, (call, exp) in enumerate(zip(calls, expected)):
        got = outputs_of(adapter.run(call))
        message = verdict(adapter, call, exp, got)
        if message:
            return f"{ref} (input {k + 1} of {len(calls)}): {message}"
    return None


def check_scene(spec, name: str, folder: Path) -> str | None:
    """None if the scene, rendered with the student's functions, PASSes against the visible reference."""
    from whitted.grading.compare import compare_files
    from whitted.grading.report import format_table, write_report
    from whitted.scene.load import load_scene
    from whitted.trace.render import render

    assignment = load_spec(spec)
    s = next(x for x in assignment.scenes if x.name == name)
    scene = load_scene(assignment.scene_path(s))
    aa = testdata.apply_overrides(scene, s.overrides)
    image = np.asarray(render(scene, aa=aa, workers=1), dtype=np.float64)
    folder = Path(folder)
    test = folder / f"{name}.npy"
    np.save(test, image.astype(np.float32))
    ref = _data_root(spec) / "references" / f"{name}.npy"
    result = compare_files(test, ref, assignment.thresholds_of(s))
    if result.verdict == "PASS":
        return None
    page = write_report(result, folder / "report", title=f"{assignment.title}: {name}")
    return f"{format_table(result)}\n  diff report: {page}"
