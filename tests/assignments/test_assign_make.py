"""`whitted assignment make`: the starter has stubs and visible material only; the hidden folder has the rest."""

from __future__ import annotations

import ast
import json
import subprocess
import sys

import pytest

from assign_support import ASSIGNMENTS, NAMES, SRC, made, scratch
from whitted.assignments.make import make_starter, rewrite_cli
from whitted.assignments.spec import load_spec
from whitted.assignments.stubs import find_function, is_stub
from whitted.errors import InputError


@pytest.mark.parametrize("name", NAMES)
def test_starter_has_stubs_and_the_rest_of_the_tracer_byte_for_byte(name):
    starter, _ = made(name)
    a = load_spec(ASSIGNMENTS / name)
    stubbed_modules = {f.module for f in a.functions}
    for f in a.functions:
        text = (starter / "src" / f.path).read_text()
        assert is_stub(text, f.function), f.id
        doc = ast.get_docstring(find_function(ast.parse(text), f.function))
        assert "Lecture step:" in doc
        original_doc = ast.get_docstring(find_function(ast.parse((SRC / f.path).read_text()), f.function))
        if original_doc:
            assert doc.startswith(original_doc)
    made_at = (starter / ".whitted-starter").stat().st_mtime
    for path in (SRC / "whitted").rglob("*.py"):
        rel = path.relative_to(SRC)
        if path.stat().st_mtime > made_at - 1:
            continue  # edited since the starter was made (others work in this tree too)
        module = ".".join(rel.with_suffix("").parts)
        copied = starter / "src" / rel
        if any(module == m or module.startswith(m + ".") for m in a.exclude):
            assert not copied.exists(), f"{rel} should be left out"
        elif module not in stubbed_modules and rel.name != "cli.py":
            assert copied.read_bytes() == path.read_bytes(), rel


def test_starter_holds_visible_things_only():
    starter, hidden = made("ray_casting")
    a = load_spec(ASSIGNMENTS / "ray_casting")
    visible = {s.name for s in a.scenes if s.visible}
    hidden_scenes = {s.name for s in a.scenes if not s.visible}
    files = {p.relative_to(starter).as_posix() for p in starter.rglob("*") if p.is_file()}
    assert not any(n in f for n in hidden_scenes for f in files), "a hidden scene leaked into the starter"
    assert not any(f.endswith(".hidden.json") or ".hidden." in f for f in files)
    assert {p.stem for p in (starter / "grading" / "visible" / "references").glob("*.npy")} == visible
    assert {p.stem for p in (hidden / "references").glob("*.npy")} == visible | hidden_scenes
    assert json.loads((hidden / "manifest.json").read_text())["parts"] == ["visible", "hidden"]
    assert {s.name for s in load_spec(starter).scenes} == visible
    for f in ("README.md", "pyproject.toml", "tests/test_ray_casting_visible.py", "scenes/three_spheres.toml"):
        assert (starter / f).is_file(), f
    readme = (starter / "README.md").read_text()
    assert "primary_rays" in readme and "Lecture" not in readme.split("## What you write")[0]


def test_cli_of_the_starter_registers_assignment_and_drops_left_out_modules():
    text = 'COMMAND_MODULES = (\n    "whitted.trace.commands",\n    "whitted.reference.commands",\n)\nrest = 1\n'
    out = rewrite_cli(text, ["reference"])
    assert '"whitted.reference.commands"' not in out and '"whitted.assignments.commands"' in out
    assert out.endswith("rest = 1\n")


def test_starter_tests_fail_cleanly_on_the_stubs():
    starter, _ = made("ray_casting")
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-k",
                           "pixel or three_spheres", str(starter / "tests")], cwd=starter, capture_output=True,
                          text=True, timeout=180)
    assert done.returncode == 1, done.stdout + done.stderr
    assert "2 failed" in done.stdout and "error" not in done.stdout.splitlines()[-1], done.stdout
    assert "NotImplementedError" in done.stdout
    assert "ImportError" not in done.stdout and "ModuleNotFoundError" not in done.stdout, done.stdout


def test_a_student_who_writes_the_functions_passes_the_starters_own_tests():
    """The rest of the tracer is in the starter: once the functions work, it renders and its tests pass."""
    import shutil

    starter, _ = made("ray_casting")
    student = scratch("student") / "project"
    shutil.copytree(starter, student)
    for f in load_spec(ASSIGNMENTS / "ray_casting").functions:
        shutil.copy(SRC / f.path, student / "src" / f.path)
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(student / "tests")],
                          cwd=student, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
    assert "passed" in done.stdout.splitlines()[-1]


def test_make_refuses_to_overwrite_what_it_did_not_make():
    folder = scratch("make")
    (folder / "keep.txt").write_text("mine")
    with pytest.raises(InputError, match="not empty"):
        make_starter(ASSIGNMENTS / "ray_casting", folder)
    with pytest.raises(InputError, match="only a folder made by"):
        make_starter(ASSIGNMENTS / "ray_casting", folder, force=True)
    assert (folder / "keep.txt").read_text() == "mine"
