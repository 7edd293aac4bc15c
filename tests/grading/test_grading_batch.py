"""`whitted grade` on a small class: every output, the right scores, Gradescope's format."""

import csv
import json

import numpy as np
import pytest

from grading_synthetic import EXPECTED, make_course, run_command
from whitted.grading import batch
from whitted.grading.gradescope import load_points, schema_problems
from whitted.errors import InputError
from whitted.image_io import write_image


@pytest.fixture
def course(tmp_path):
    """References (room 2 points, balls 3 points), and four submissions."""
    return make_course(tmp_path)




def test_grade_a_class(course, capsys):
    out = course / "out"
    argv = ["grade", str(course / "subs"), str(course / "refs"), "-o", str(out),
            "--points", str(course / "points.toml"), "--workers", "2"]
    assert run_command(argv) == 0
    printed = capsys.readouterr().out
    assert "ada: 5 / 5 (2 PASS, 0 WARN, 0 FAIL)" in printed

    with open(out / "summary.csv", newline="") as f:
        rows = {r["submission"]: r for r in csv.DictReader(f)}
    assert {name: float(r["score"]) for name, r in rows.items()} == EXPECTED
    assert rows["bob"]["balls_verdict"] == "FAIL" and "missing image" in rows["bob"]["balls_reason"]
    assert rows["cy"]["room_verdict"] == "FAIL" and "cannot read the test image room.exr" in rows["cy"]["room_reason"]
    assert rows["dee"]["balls_verdict"] == "WARN" and rows["dee"]["balls_score"] == "1.5"
    summary = (out / "summary.html").read_text()
    assert 'href="bob/index.html"' in summary and 'href="ada/balls/report.html"' in summary

    for name, score in EXPECTED.items():
        folder = out / name
        for f in ("index.html", "report.json", "results.json", "room/report.html", "balls/report.json"):
            assert (folder / f).is_file(), f"{name}/{f}"
        results = json.loads((folder / "results.json").read_text())
        assert schema_problems(results) == []
        assert results["score"] == score == sum(t["score"] for t in results["tests"])
        assert [t["name"] for t in results["tests"]] == ["balls", "room"]
        assert [t["max_score"] for t in results["tests"]] == [3.0, 2.0]
        for test in results["tests"]:
            assert set(test) >= {"name", "score", "max_score", "output"}
            assert test["output"].split(":")[0] in ("PASS", "WARN", "FAIL")
    bob = json.loads((out / "bob" / "results.json").read_text())["tests"]
    assert bob[0]["status"] == "failed" and "missing image: no balls.exr, balls.npy, balls.png" in bob[0]["output"]
    assert bob[1]["status"] == "passed"
    assert (out / "ada" / "room" / "flip.png").is_file()
    missing = out / "bob" / "balls"  # a missing image's report still shows what was expected
    assert (missing / "reference.png").is_file() and 'src="reference.png"' in (missing / "report.html").read_text()
    assert "missing image" in (missing / "report.html").read_text()


def test_gradescope_top_level_format(course):
    batch.grade_class(course / "subs", course / "refs", course / "out", load_points(course / "points.toml"), 1, False)
    results = json.loads((course / "out" / "dee" / "results.json").read_text())
    allowed = {"score", "execution_time", "output", "output_format", "test_output_format", "test_name_format",
               "visibility", "stdout_visibility", "extra_data", "tests", "leaderboard"}
    assert set(results) <= allowed
    assert isinstance(results["score"], float) and isinstance(results["execution_time"], float)
    assert "status" not in results["tests"][0]  # a WARN's partial credit: Gradescope colours it by score


def test_one_broken_job_does_not_stop_the_others(course, monkeypatch):
    real = batch.compare_files

    def explode(test, ref, thresholds):
        if "cy" in str(test):
            raise RuntimeError("boom")
        return real(test, ref, thresholds)

    monkeypatch.setattr(batch, "compare_files", explode)
    rows = {r["submission"]: r for r in batch.grade_class(course / "subs", course / "refs", course / "out",
                                                          workers=1, progress=False)}
    assert rows["cy"]["scenes"]["balls"]["reason"] == "the grader failed on this image (RuntimeError: boom)"
    assert rows["ada"]["score"] == 2.0  # default points: 1 each


def test_staff_mistakes_are_input_errors(course, tmp_path):
    with pytest.raises(InputError, match="no reference images"):
        batch.grade_class(course / "subs", course / "subs", tmp_path / "o", progress=False)
    (course / "refs" / "room.thresholds.toml").write_text("ratio_warn = 'high'\n")
    with pytest.raises(InputError, match="must be a number"):
        batch.grade_class(course / "subs", course / "refs", tmp_path / "o", progress=False)
    bad = tmp_path / "p.toml"
    bad.write_text("[scenes]\nroom = -1\n")
    with pytest.raises(InputError, match="room"):
        load_points(bad)
    write_image(course / "refs" / "room.png", np.ones((4, 4, 3)) * 0.5)
    with pytest.raises(InputError, match="two reference images"):
        batch.reference_scenes(course / "refs")


def test_output_inside_submissions_is_not_a_submission(course):
    out = course / "subs" / "_graded"
    batch.grade_class(course / "subs", course / "refs", out, workers=1, progress=False)
    rows = batch.grade_class(course / "subs", course / "refs", out, workers=1, progress=False)
    assert [r["submission"] for r in rows] == ["ada", "bob", "cy", "dee"]
