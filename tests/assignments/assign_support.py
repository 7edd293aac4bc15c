"""Shared helpers of the assignment tests: made starters (once per session), planted submissions."""

from __future__ import annotations

import atexit
import shutil
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "src"
ASSIGNMENTS = ROOT / "assignments"
NAMES = ("ray_casting", "shadows_recursion", "antialiasing_accel")

_SCRATCH = Path(tempfile.mkdtemp(prefix="whitted-assign-tests-"))
atexit.register(shutil.rmtree, _SCRATCH, True)
_MADE: dict[str, tuple[Path, Path]] = {}


def scratch(name: str) -> Path:
    """A fresh folder for one test (under the session's scratch folder)."""
    path = Path(tempfile.mkdtemp(prefix=f"{name}-", dir=_SCRATCH))
    return path


def made(name: str) -> tuple[Path, Path]:
    """(starter, hidden) of an assignment, made once per session."""
    if name not in _MADE:
        from whitted.assignments.make import make_starter

        base = scratch(name)
        make_starter(ASSIGNMENTS / name / "assignment.toml", base / "starter", base / "hidden")
        _MADE[name] = (base / "starter", base / "hidden")
    return _MADE[name]


def submission(name: str, edits=()) -> Path:
    """The project's own source as a submission, with text edits (file, old, new) planted into it."""
    dest = scratch(name) / "submission"
    shutil.copytree(SRC / "whitted", dest / "src" / "whitted", ignore=shutil.ignore_patterns("__pycache__"))
    for rel, old, new in edits:
        path = dest / "src" / rel
        text = path.read_text()
        assert old in text, f"{rel}: {old!r} not found (did the project's code change?)"
        path.write_text(text.replace(old, new, 1))
    return dest


def grade(sub: Path, assignment: str, hidden: bool = True, **options) -> dict:
    from whitted.assignments.grade import grade_submission

    starter, hidden_dir = made(assignment)
    out = scratch("out")
    return grade_submission(sub, hidden_dir / "assignment.toml" if hidden else starter / "assignment.toml", out,
                            hidden=hidden_dir if hidden else None, **options)


def scores(outcome: dict) -> dict:
    """{test name: score} for functions (by function name) and scenes (by scene name)."""
    out = {fid.split(":")[1]: f["score"] for fid, f in outcome["functions"].items()}
    out.update({name: s["score"] for name, s in outcome["scenes"].items()})
    return out


def full_marks(assignment: str, hidden: bool = True) -> dict:
    from whitted.assignments.spec import load_spec

    a = load_spec(ASSIGNMENTS / assignment / "assignment.toml")
    out = {f.function: f.points for f in a.functions}
    out.update({s.name: s.points for s in a.scenes if hidden or s.visible})
    return out
