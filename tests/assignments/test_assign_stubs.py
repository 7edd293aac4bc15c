"""Stubs and splices (ast surgery): signatures and docstrings kept, everything else byte for byte."""

from __future__ import annotations

import ast

import pytest

from assign_support import SRC
from whitted.assignments.stubs import SourceError, find_function, is_stub, splice_function, stub_function

SPHERE = (SRC / "whitted" / "geometry" / "sphere.py").read_text()


def _outside(text: str, qualname: str) -> tuple[str, str]:
    """The text before the function's first line and after its last."""
    node = find_function(ast.parse(text), qualname)
    lines = text.splitlines(keepends=True)
    start = min([node.lineno] + [d.lineno for d in node.decorator_list])
    return "".join(lines[: start - 1]), "".join(lines[node.end_lineno:])


@pytest.mark.parametrize("qualname", ["hit_distance_quadratic", "SphereGroup.normals", "SphereGroup.bounds"])
def test_stub_keeps_everything_else_byte_for_byte(qualname):
    stubbed = stub_function(SPHERE, qualname, "Lecture: the step.", hint="a hint", assignment="Assignment 1")
    assert _outside(stubbed, qualname) == _outside(SPHERE, qualname)
    assert is_stub(stubbed, qualname) and not is_stub(SPHERE, qualname)
    ours, theirs = find_function(ast.parse(SPHERE), qualname), find_function(ast.parse(stubbed), qualname)
    assert ast.dump(ours.args) == ast.dump(theirs.args) and ast.dump(ours.returns or ast.Pass()) == ast.dump(theirs.returns or ast.Pass())
    doc = ast.get_docstring(theirs)
    assert "Lecture step: Lecture: the step." in doc and "Hint: a hint" in doc and "Assignment 1" in doc
    old_doc = ast.get_docstring(ours)
    if old_doc:
        assert doc.startswith(old_doc)
    with pytest.raises(NotImplementedError):
        namespace: dict = {}
        exec(compile(stubbed, "sphere.py", "exec"), namespace)
        target = namespace[qualname.split(".")[0]]
        if "." in qualname:
            target = getattr(target, qualname.split(".")[1])
            target(None, None, None) if qualname.endswith("normals") else target(None)
        else:
            target(None, None, None, None)


def test_splice_is_the_inverse_of_stub():
    stubbed = stub_function(stub_function(SPHERE, "hit_distance_quadratic", "x"), "SphereGroup.normals", "y")
    back = splice_function(splice_function(stubbed, "hit_distance_quadratic", SPHERE), "SphereGroup.normals", SPHERE)
    assert back == SPHERE


def test_splice_brings_the_students_own_helpers_and_imports_only():
    student = '''import math
from collections import OrderedDict as OD
UNUSED = 1

def _helper(x):
    return math.sqrt(x) + SCALE

SCALE = 2.0

def hit_distance_quadratic(origins, directions, centers, radii, t_min=0.0):
    return _helper(4.0) + dot(origins, origins)  # dot comes from the project's module

def hit_distance_geometric(*args):
    return "the student's other edits are ignored"
'''
    spliced = splice_function(SPHERE, "hit_distance_quadratic", student)
    assert "def _helper" in spliced and "SCALE = 2.0" in spliced and "import math" in spliced
    assert "UNUSED" not in spliced and "OrderedDict" not in spliced and "other edits are ignored" not in spliced
    namespace: dict = {}
    exec(compile(spliced, "sphere.py", "exec"), namespace)
    import numpy as np

    assert namespace["hit_distance_quadratic"](np.ones((1, 3)), None, None, None)[0] == 7.0


def test_splice_reindents_a_method_written_at_another_depth():
    student = "class SphereGroup:\n        def normals(self, points, prims):\n            return points, points\n"
    spliced = splice_function(SPHERE, "SphereGroup.normals", student)
    node = find_function(ast.parse(spliced), "SphereGroup.normals")
    assert ast.unparse(node.body[0]) == "return (points, points)"


@pytest.mark.parametrize("student, message", [
    ("def hit_distance_quadratic(:\n", "does not parse"),
    ("def something_else():\n    pass\n", "has no function"),
])
def test_splice_refuses_clearly(student, message):
    with pytest.raises(SourceError, match=message):
        splice_function(SPHERE, "hit_distance_quadratic", student)
