"""Threshold files: defaults, the file next to the reference, clear errors."""

import dataclasses

import pytest

from whitted.errors import InputError
from whitted.grading.thresholds import DEFAULTS, default_file_text, load_thresholds, threshold_file_for, thresholds_for


def test_the_file_lives_next_to_the_reference(tmp_path):
    assert threshold_file_for(tmp_path / "balls.exr") == tmp_path / "balls.thresholds.toml"
    assert thresholds_for(tmp_path / "balls.exr") is DEFAULTS
    (tmp_path / "balls.thresholds.toml").write_text("region_fail = 80\n")
    found = thresholds_for(tmp_path / "balls.exr")
    assert found.region_fail == 80 and found.ratio_fail == DEFAULTS.ratio_fail
    explicit = tmp_path / "strict.toml"
    explicit.write_text("region_fail = 10\nflip_warn = 0.03\n")
    chosen = thresholds_for(tmp_path / "balls.exr", explicit)
    assert (chosen.region_fail, chosen.flip_warn, chosen.source) == (10, 0.03, str(explicit))


def test_default_file_round_trips(tmp_path):
    path = tmp_path / "a.thresholds.toml"
    path.write_text(default_file_text("scenes/a.toml"))
    assert dataclasses.replace(load_thresholds(path), source="defaults") == DEFAULTS
    assert "# Scene: scenes/a.toml" in path.read_text()


@pytest.mark.parametrize("text, words", [
    ("pixel_tolerence = 0.01", "unknown threshold 'pixel_tolerence'"),
    ("ratio_warn = 'a lot'", "'ratio_warn' must be a number"),
    ("region_fail = 12.5", "'region_fail' must be a whole number"),
    ("gamma_fail = -0.1", "must not be negative"),
    ("welch_alpha = 2", "between 0 and 1"),
    ("ratio_warn = = 1", "not valid TOML"),
])
def test_mistakes_are_input_errors(tmp_path, text, words):
    path = tmp_path / "t.toml"
    path.write_text(text + "\n")
    with pytest.raises(InputError, match=words) as info:
        load_thresholds(path)
    assert info.value.file == str(path)


def test_missing_explicit_file(tmp_path):
    with pytest.raises(InputError, match="no such threshold file"):
        thresholds_for(tmp_path / "r.exr", tmp_path / "nope.toml")
