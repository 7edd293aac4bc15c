"""`whitted assignment grade`: the reference scores full marks, stubs zero, planted bugs lose exactly their tests."""

from __future__ import annotations

import json
import zipfile

import pytest

from assign_support import NAMES, SRC, full_marks, grade, made, scores, scratch, submission
from whitted.grading.gradescope import schema_problems

# (assignment, the planted bug, tests it must cost: {test: score left}, groups of the buggy function that fail)
PLANTED = {
    "wrong discriminant sign": (
        "ray_casting", ("whitted/geometry/sphere.py", "disc = b * b - 4.0 * a * c", "disc = b * b + 4.0 * a * c"),
        # the scene intersected by Haines' rules (geometric_test) keeps its points
        {"hit_distance_quadratic": 0, "three_spheres": 0, "tilted_camera": 0, "inside_sphere": 0},
        ("hit_distance_quadratic", {"rays that hit or miss", "origin inside the sphere", "grazing rays",
                                    "behind the ray, and t_min"})),
    "normal not normalised": (
        "ray_casting", ("whitted/geometry/sphere.py", "n = normalize(points - self.centers[prims])",
                        "n = points - self.centers[prims]"),
        {"SphereGroup.normals": 2, "three_spheres": 0, "tilted_camera": 0, "geometric_test": 0, "inside_sphere": 0},
        ("SphereGroup.normals", {"spheres of any radius"})),
    "missing epsilon": (
        "shadows_recursion", ("whitted/trace/shadows.py", "    origins = offset_origin(q, n, precision)\n", "    origins = q\n"),
        # global_component calls the student's own feeler (no sandbox holds a reference body of a graded function)
        {"feeler": 3, "global_component": 5, "shadows": 0, "mirrors": 0, "glass": 0, "whitted_1980_small": 0},
        ("feeler", {"points in light", "directional light", "blockers beyond the light"})),
    "wrong refraction ratio": (
        "shadows_recursion", ("whitted/trace/optics.py", "    cos_i = -dot(d, n)\n    sin2_t",
                              "    eta = 1.0 / eta\n    cos_i = -dot(d, n)\n    sin2_t"),
        # scenes without glass keep their points; global_component calls the student's own refract
        {"refract": 2, "global_component": 3, "glass": 0, "whitted_1980_small": 0},
        ("refract", {"entering glass", "leaving glass", "total internal reflection"})),
}


@pytest.mark.parametrize("name", NAMES)
def test_the_reference_solution_scores_full_marks(name):
    outcome = grade(SRC, name)
    assert scores(outcome) == full_marks(name), outcome["text"]
    assert outcome["score"] == outcome["max_score"] == sum(full_marks(name).values())
    results = outcome["results"]
    assert not schema_problems(results)
    assert results["score"] == outcome["score"]
    assert len(results["tests"]) == len(full_marks(name))  # a test per function and per scene
    assert all(t["status"] == "passed" for t in results["tests"])


def test_the_starter_scores_zero_without_crashing():
    starter, _ = made("ray_casting")
    outcome = grade(starter, "ray_casting")
    assert outcome["score"] == 0
    assert set(scores(outcome).values()) == {0.0}
    for f in outcome["functions"].values():
        assert all("not written yet" in m for m in f["messages"].values()), f["messages"]
    assert all("NotImplementedError" in s["reason"] for s in outcome["scenes"].values())


def test_phong_left_as_stubs_earns_nothing_that_needs_it():
    """Everything written but Phong's model (the starter's ClassicModel.ambient and from_light): those two, the
    loop over the lights that calls them, and every scene score 0; the geometry keeps its points."""
    import shutil

    starter, _ = made("ray_casting")
    sub = submission("phong-stubs")
    shutil.copy(starter / "src" / "whitted" / "trace" / "models.py", sub / "src" / "whitted" / "trace" / "models.py")
    outcome = grade(sub, "ray_casting")
    full = full_marks("ray_casting")
    phong = ("ClassicModel.ambient", "ClassicModel.from_light", "local_color")
    scenes = set(outcome["scenes"])
    expected = {name: 0.0 if name in phong or name in scenes else points for name, points in full.items()}
    assert scores(outcome) == expected, outcome["text"]
    assert expected["primary_rays"] > 0 and len(scenes) == 4


def test_every_starter_scores_zero():
    """Stubs earn nothing on the third assignment too (ray_casting and shadows_recursion: the tests above and below)."""
    outcome = grade(made("antialiasing_accel")[0], "antialiasing_accel")
    assert outcome["score"] == 0 and set(scores(outcome).values()) == {0.0}, outcome["text"]
    assert all("not written yet" in m for f in outcome["functions"].values() for m in f["messages"].values())


@pytest.mark.parametrize("bug", PLANTED)
def test_a_planted_bug_loses_exactly_the_points_it_should(bug):
    name, edit, losses, (function, failing_groups) = PLANTED[bug]
    outcome = grade(submission(bug.replace(" ", "-"), [edit]), name)
    expected = dict(full_marks(name), **losses)
    assert scores(outcome) == expected, outcome["text"]
    fid = next(k for k in outcome["functions"] if k.endswith(":" + function))
    groups = outcome["functions"][fid]["groups"]
    assert {g for g, ok in groups.items() if not ok} == failing_groups
    for g in failing_groups:  # the message names an input and what was expected
        assert "expected" in outcome["functions"][fid]["messages"][g]


def test_students_grade_at_home_with_the_visible_tests_only():
    """The starter's own spec and data: no --hidden, hidden scenes left out, the maximum is the visible one."""
    outcome = grade(SRC, "ray_casting", hidden=False)
    visible = full_marks("ray_casting", hidden=False)
    assert scores(outcome) == visible
    assert outcome["max_score"] == sum(visible.values())
    assert "visible tests only" in outcome["text"]


def test_a_zip_of_just_the_module_files_is_graded(tmp_path):
    path = scratch("zip") / "submission.zip"
    with zipfile.ZipFile(path, "w") as z:
        for rel in ("whitted/trace/shadows.py", "whitted/trace/optics.py", "whitted/trace/tracer.py"):
            z.write(SRC / rel, f"my work/{rel.split('/')[-1]}")  # flat, in a folder, as students zip it
        z.writestr("../../escape.py", "print('never extracted')")
    outcome = grade(path, "shadows_recursion")
    assert scores(outcome) == full_marks("shadows_recursion"), outcome["text"]


def test_outputs_for_gradescope_and_people(tmp_path):
    from whitted.assignments.grade import grade_submission

    starter, hidden = made("shadows_recursion")
    out = tmp_path / "out"
    grade_submission(starter, hidden / "assignment.toml", out, hidden=hidden)
    results = json.loads((out / "results.json").read_text())
    assert not schema_problems(results) and results["score"] == 0
    names = [t["name"] for t in results["tests"]]
    assert names[0].startswith("feeler") and "scene whitted_1980_small" in names
    hidden_test = next(t for t in results["tests"] if t["name"] == "scene whitted_1980_small")
    assert hidden_test["visibility"] == "after_published"
    assert "sandbox:" in results["output"]
    page = (out / "report.html").read_text()
    assert "scenes/glass/reference.png" in page and (out / "scenes" / "glass" / "report.html").is_file()
    assert "0 / 64" in (out / "report.txt").read_text()
