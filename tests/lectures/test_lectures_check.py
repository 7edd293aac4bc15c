"""The figures that ``whitted lectures build`` writes match the committed ones.

``build --check`` at the documented size (scale 1) for a subset of the
walkthroughs: 01 (pipeline), 02 (overview), 03 (basic algorithm) and 05
(intersections), chosen because they are deterministic and cheap (about 20 s
together).  For each, every block runs in a scratch copy of the layout, and

* every figure it writes is compared with the committed one by the
  project's image-diff grader (identical bytes or a PASS verdict match);
* every ``output`` block is what its code block prints now;
* the committed notebook is the one its Markdown generates.

The other walkthroughs (04, 06, 07, 08) are left out here for time: their
blocks run at fast settings in test_lectures_blocks.py, and their notebooks in
test_lectures_notebooks.py; ``whitted lectures build --check`` checks them all.
"""

from whitted.lectures.build import build

SUBSET = ["01", "02", "03", "05"]


def test_figures_outputs_and_notebooks_of_a_subset_match_what_is_committed(monkeypatch):
    monkeypatch.delenv("WHITTED_LECTURES_SCALE", raising=False)
    report = build(SUBSET, check=True, log=lambda *a: None)
    assert report.problems == []
    assert len(report.built) == len(SUBSET)
    assert len(report.figures) >= 20
