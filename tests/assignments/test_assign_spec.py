"""The assignment specs: the three ready ones load; mistakes are one line and exit status 2."""

from __future__ import annotations

import pytest

from assign_support import ASSIGNMENTS, NAMES, scratch
from whitted.assignments.__main__ import main
from whitted.assignments.cases import ADAPTERS
from whitted.assignments.spec import load_spec
from whitted.errors import InputError

GOOD = """
[assignment]
name = "tiny"
title = "A tiny assignment"

[[functions]]
module = "whitted.trace.optics"
function = "reflect"
points = 5
lecture = "d1 = unit vector from q in direction of perfect reflection"
"""


@pytest.mark.parametrize("name", NAMES)
def test_the_ready_assignments_load(name):
    a = load_spec(ASSIGNMENTS / name)
    assert a.name == name and a.functions and a.scenes
    assert any(not s.visible for s in a.scenes) and any(s.visible for s in a.scenes)
    for f in a.functions:
        assert f.id in ADAPTERS
        assert abs(sum(f.groups.values()) - f.points) < 1e-9
        assert all(p == int(p) for p in f.groups.values()), "whole points per group"


def test_every_edge_case_the_issue_names_has_a_group():
    names = {g.name for a in ADAPTERS.values() for g in a.groups}
    for wanted in ("origin inside the sphere", "grazing rays", "rays parallel to a slab", "total internal reflection"):
        assert wanted in names


def test_defaults_share_the_points():
    path = scratch("spec") / "assignment.toml"
    path.write_text(GOOD)
    a = load_spec(path)
    assert a.functions[0].groups == {"random directions": 3.0, "head-on and grazing": 2.0}
    assert a.limits.memory_mb == 1024 and a.scenes == ()


@pytest.mark.parametrize("change, message", [
    (('points = 5', 'points = "five"'), "points must be a number"),
    (('function = "reflect"', 'function = "no_such_function"'), "no unit tests exist for whitted.trace.optics:no_such_function"),
    (('title = "A tiny assignment"', 'title = "x"\ncolour = 1'), "unknown key 'colour'"),
    (('points = 5', 'points = 5\ngroups = { "sideways" = 1 }'), "has no test group 'sideways'"),
    (('[assignment]', '[assignment]\n[render]'), "unknown table 'render'"),
    (('name = "tiny"', 'name = "no spaces allowed"'), "may hold only letters"),
])
def test_mistakes_are_one_line(change, message):
    path = scratch("spec") / "assignment.toml"
    path.write_text(GOOD.replace(*change))
    with pytest.raises(InputError, match=message) as info:
        load_spec(path)
    assert "\n" not in str(info.value) and str(path) in str(info.value)


def test_scene_file_must_exist_and_overrides_are_checked():
    folder = scratch("spec")
    (folder / "assignment.toml").write_text(GOOD + '\n[[scenes]]\nfile = "scenes/none.toml"\npoints = 1\n')
    with pytest.raises(InputError, match="no such scene file"):
        load_spec(folder / "assignment.toml")
    (folder / "scenes").mkdir()
    (folder / "scenes" / "none.toml").write_text("")
    (folder / "assignment.toml").write_text(GOOD + '\n[[scenes]]\nfile = "scenes/none.toml"\npoints = 1\naa = "sideways"\n')
    with pytest.raises(InputError, match="--aa"):
        load_spec(folder / "assignment.toml")


def test_command_line_exit_status_2_without_traceback(capsys):
    path = scratch("spec") / "assignment.toml"
    path.write_text(GOOD.replace("points = 5", "points = -1"))
    assert main(["make", str(path), "-o", str(path.parent / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("whitted: ") and "Traceback" not in err and err.count("\n") == 1
    assert main(["grade", str(path.parent / "nothing-here"), "--spec", str(ASSIGNMENTS / "ray_casting")]) == 2
    assert "no such submission" in capsys.readouterr().err


def test_whitted_assignment_once_the_lead_wires_it(capsys):
    from whitted import cli

    if "whitted.assignments.commands" not in cli.COMMAND_MODULES:
        pytest.skip("whitted.assignments.commands is not in whitted.cli.COMMAND_MODULES yet")
    assert cli.main(["assignment", "sandbox"]) == 0
    assert "mode:" in capsys.readouterr().out
