"""The tile-mean Welch test for Monte Carlo images: finds a 3 % bias, not noise."""

import numpy as np
import pytest

from grading_synthetic import noisy_runs, run_command, scene_image
from whitted.grading.compare import MonteCarlo, compare_files
from whitted.grading.welch import Estimate, tile_welch
from whitted.image_io import write_image

N, RUNS, SIGMA = 64, 4, 0.05  # 5 % per-pixel noise per render: far above the 2/255 pixel tolerance


def biased_left_half(image, bias=1.03):
    """A 3 % brighter left half: the mean ratio (1.5 %) stays inside its 2 % tolerance."""
    out = image.copy()
    out[:, : image.shape[1] // 2] *= bias
    return out


def test_detects_a_three_percent_bias():
    base = scene_image(N, N)
    result = tile_welch(
        Estimate.from_runs(noisy_runs(biased_left_half(base), RUNS, SIGMA, seed=1)),
        Estimate.from_runs(noisy_runs(base, RUNS, SIGMA, seed=2)),
    )
    assert result["rejected_tiles"] > 16
    assert result["rejected_map"][:, 4:].sum() == 0  # only the biased half
    assert result["relative_difference_rejected"] == pytest.approx(0.03, abs=0.01)


@pytest.mark.parametrize("seed", [3, 4])
def test_no_false_alarm_on_unbiased_seeds(seed):
    base = scene_image(N, N)
    result = tile_welch(
        Estimate.from_runs(noisy_runs(base, RUNS, SIGMA, seed=seed)),
        Estimate.from_runs(noisy_runs(base, RUNS, SIGMA, seed=seed + 100)),
    )
    assert result["rejected_tiles"] == 0
    assert result["min_p"] > result["alpha_per_test"]


def test_zero_variance_tiles_are_exact_tests():
    base = scene_image(16, 16)
    same = Estimate(base, np.zeros_like(base), 1)
    assert tile_welch(same, same)["rejected_tiles"] == 0
    assert tile_welch(Estimate(base * 1.001, np.zeros_like(base), 1), same)["rejected_tiles"] == 4


def write_runs(folder, name, runs):
    paths = []
    for i, run in enumerate(runs):
        paths.append(str(folder / f"{name}{i}.exr"))
        write_image(paths[-1], run)
    return paths


def test_diff_with_seeded_renders(tmp_path):
    base = scene_image(N, N)
    ref = write_runs(tmp_path, "ref", noisy_runs(base, RUNS, SIGMA, seed=2))
    good = write_runs(tmp_path, "good", noisy_runs(base, RUNS, SIGMA, seed=5))
    bad = write_runs(tmp_path, "bad", noisy_runs(biased_left_half(base), RUNS, SIGMA, seed=6))
    ref_mc = MonteCarlo(runs=ref[1:])

    result = compare_files(good[0], ref[0], test_mc=MonteCarlo(runs=good[1:]), ref_mc=ref_mc)
    assert result.verdict == "PASS", result.reason
    assert result.reason.startswith("matches the reference within Monte Carlo noise")

    result = compare_files(bad[0], ref[0], test_mc=MonteCarlo(runs=bad[1:]), ref_mc=ref_mc)
    assert result.verdict == "FAIL"
    assert "tiles differ beyond Monte Carlo noise" in result.reason and "brighter there" in result.reason
    assert "welch_tiles" in result.images

    # Without the runs the per-pixel checks see only noise and fail the good image too.
    assert compare_files(good[0], ref[0]).verdict == "FAIL"
    argv = ["diff", good[0], ref[0], "--test-runs", *good[1:], "--reference-runs", *ref[1:]]
    assert run_command(argv) == 0


def test_diff_with_variance_images(tmp_path):
    base, spp = scene_image(N, N), 16
    rng = np.random.default_rng(7)

    def render(image):  # the mean of spp samples, each with 20 % noise
        return image * (1.0 + 0.2 / np.sqrt(spp) * rng.standard_normal(image.shape))

    variance = (0.2 * base) ** 2  # per-sample variance
    write_image(tmp_path / "var.exr", variance)
    for name, image in (("ref", base), ("good", base), ("bad", biased_left_half(base))):
        write_image(tmp_path / f"{name}.exr", render(image))
    side = MonteCarlo(variance=str(tmp_path / "var.exr"), spp=spp)
    assert compare_files(tmp_path / "good.exr", tmp_path / "ref.exr", test_mc=side, ref_mc=side).verdict == "PASS"
    assert compare_files(tmp_path / "bad.exr", tmp_path / "ref.exr", test_mc=side, ref_mc=side).verdict == "FAIL"


def test_one_side_only_says_the_test_did_not_run(tmp_path):
    base = scene_image(32, 32)
    runs = write_runs(tmp_path, "t", [base, base * 1.0001])
    write_image(tmp_path / "ref.exr", base)
    result = compare_files(runs[0], tmp_path / "ref.exr", test_mc=MonteCarlo(runs=runs[1:]))
    assert result.metrics["welch"] is None
    assert any("did not run" in f for f in result.diagnosis.findings)
