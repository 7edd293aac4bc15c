"""Shared test helpers: paths to the bundled and shared scenes."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
REFERENCE_SCENES = ROOT / "reference_scenes"
SPD = ROOT.parent / "shared" / "scenes" / "spd"


@pytest.fixture
def reference_scenes() -> Path:
    return REFERENCE_SCENES


@pytest.fixture
def spd_dir() -> Path:
    if not SPD.is_dir():
        pytest.skip(f"the SPD scenes are not at {SPD}")
    return SPD
