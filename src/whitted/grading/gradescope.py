"""Points per scene, and Gradescope's ``results.json`` for one submission.

The points file (``whitted grade --points FILE``) is TOML::

    default = 1        # points of a scene not listed under [scenes]
    warn_credit = 0.5  # share of a scene's points that a WARN earns
    [scenes]           # scene = reference image name without its extension
    balls = 2

A PASS earns all of a scene's points, a WARN ``warn_credit`` of them, a FAIL
none.  ``results.json`` follows Gradescope's autograder specification
(https://gradescope-autograders.readthedocs.io/en/latest/specs/): a top-level
``score`` and one test per scene with ``name``, ``score``, ``max_score``,
``output`` (and ``status``, ``visibility``).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from whitted.errors import InputError


@dataclass(frozen=True)
class Points:
    """How many points each scene is worth, and what a WARN earns."""

    default: float = 1.0
    warn_credit: float = 0.5
    scenes: dict = field(default_factory=dict)

    def max_score(self, scene: str) -> float:
        return float(self.scenes.get(scene, self.default))

    def score(self, scene: str, verdict: str) -> float:
        share = {"PASS": 1.0, "WARN": self.warn_credit}.get(verdict, 0.0)
        return round(share * self.max_score(scene), 6)


def _number(value, what: str, path: Path) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or value < 0:
        raise InputError(f"{what} must be a number >= 0, got {value!r}", str(path))
    return float(value)


def load_points(path: str | Path | None) -> Points:
    """Read a points file (None: every scene 1 point, WARN half)."""
    if path is None:
        return Points()
    path = Path(path)
    try:
        with open(path, "rb") as f:
            data = tomllib.load(f)
    except FileNotFoundError:
        raise InputError("no such points file", str(path)) from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"not valid TOML: {exc}", str(path)) from None
    unknown = set(data) - {"default", "warn_credit", "scenes"}
    if unknown:
        raise InputError(f"unknown key {sorted(unknown)[0]!r}; use default, warn_credit and [scenes]", str(path))
    scenes = data.get("scenes", {})
    if not isinstance(scenes, dict):
        raise InputError("'scenes' must be a table: [scenes] then scene = points", str(path))
    points = Points(
        _number(data.get("default", 1.0), "'default'", path),
        _number(data.get("warn_credit", 0.5), "'warn_credit'", path),
        {name: _number(v, f"the points of scene {name!r}", path) for name, v in scenes.items()},
    )
    if points.warn_credit > 1:
        raise InputError(f"'warn_credit' is a share of the points, at most 1, got {points.warn_credit}", str(path))
    return points


def results_json(outcomes: list[dict], points: Points, seconds: float | None = None) -> dict:
    """Gradescope results for one submission; ``outcomes`` have scene, verdict, reason, table."""
    tests = []
    for number, o in enumerate(outcomes, start=1):
        test = {
            "name": o["scene"],
            "number": str(number),
            "score": points.score(o["scene"], o["verdict"]),
            "max_score": points.max_score(o["scene"]),
            "output": f"{o['verdict']}: {o['reason']}" + (f"\n\n{o['table']}" if o.get("table") else ""),
            "visibility": "visible",
        }
        if o["verdict"] in ("PASS", "FAIL"):
            test["status"] = "passed" if o["verdict"] == "PASS" else "failed"
        tests.append(test)
    passed = sum(o["verdict"] == "PASS" for o in outcomes)
    data = {
        "score": round(sum(t["score"] for t in tests), 6),
        "output": f"{passed} of {len(outcomes)} scenes match the reference.",
        "visibility": "visible",
        "stdout_visibility": "hidden",
        "tests": tests,
    }
    if seconds is not None:
        data["execution_time"] = round(seconds, 3)
    return data


VISIBILITIES = {"hidden", "after_due_date", "after_published", "visible"}


def schema_problems(data: dict) -> list[str]:
    """What in ``data`` breaks Gradescope's results.json format (empty if nothing)."""
    problems = []
    number = (int, float)

    def is_number(v):
        return isinstance(v, number) and not isinstance(v, bool)

    if not isinstance(data.get("tests"), list):
        return ["'tests' must be a list"]
    if "score" in data and not is_number(data["score"]):
        problems.append("'score' must be a number")
    if "score" not in data and not all("score" in t for t in data["tests"]):
        problems.append("a top-level 'score' is required unless every test has one")
    for key in ("visibility", "stdout_visibility"):
        if key in data and data[key] not in VISIBILITIES:
            problems.append(f"'{key}' must be one of {sorted(VISIBILITIES)}")
    for i, t in enumerate(data["tests"]):
        for key in ("score", "max_score"):
            if key in t and not is_number(t[key]):
                problems.append(f"test {i}: '{key}' must be a number")
        for key in ("name", "output", "number"):
            if key in t and not isinstance(t[key], str):
                problems.append(f"test {i}: '{key}' must be a string")
        if t.get("status") not in (None, "passed", "failed"):
            problems.append(f"test {i}: 'status' must be 'passed' or 'failed'")
        if t.get("visibility") not in (None, *VISIBILITIES):
            problems.append(f"test {i}: bad 'visibility'")
    return problems
