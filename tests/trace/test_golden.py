"""Restructuring keeps behaviour: every reference scene and SPD file, under
each setting that takes its own path through trace/ and accel/, renders to
the very bytes (and ray counts) it rendered to at commit 92c40e5, before
the restructuring of issue 14 (``golden.py`` made the tables, one per CPU's
numpy math)."""

import pytest

import golden
from conftest import SPD

GOLDEN = golden.golden_table()
FILES = golden.table_scenes()


def test_every_table_holds_the_same_renders():
    first, *others = golden.tables().values()
    # the maths differ in a few renders' bits only: the same renders, rays and counts everywhere
    counts = lambda entry: {k: v for k, v in entry.items() if k not in ("sha256", "mean")}  # noqa: E731
    for table in others:
        assert table.keys() == first.keys()
        for key in first:
            assert counts(table[key]) == counts(first[key]), key


@pytest.mark.parametrize("name", FILES)
def test_same_bytes_as_before_the_restructuring(name, monkeypatch):
    # the numpy path, whose counters (tests, nodes) the table holds; the compiled
    # engine's bytes are held to the same table in tests/accel/test_engine.py
    monkeypatch.setenv("WHITTED_ENGINE", "numpy")
    if GOLDEN is None:
        pytest.skip(golden.no_table_reason())
    folder, file = name.split("/")
    if folder == "spd":
        if not SPD.is_dir():
            pytest.skip(f"the SPD scenes are not at {SPD}")
        path = SPD / file
    else:
        path = golden.ROOT / folder / file
    wrong = []
    for key, expected in GOLDEN.items():
        if key.split(":")[0] != name:
            continue
        got = golden.render_summary(path, key.split(":")[1])
        if got != expected:
            wrong.append(f"{key}: {got} != {expected}")
    assert not wrong, "\n".join(wrong)
