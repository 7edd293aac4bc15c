"""`whitted diff` on synthetic images with known errors: verdict, reason, exit status, report."""

import json

import numpy as np
import pytest
from PIL import Image

from grading_synthetic import run_command, scene_image
from whitted.grading.compare import compare_files
from whitted.image_io import srgb_decode, srgb_encode, write_image

N = 48


@pytest.fixture(scope="module")
def ref_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("ref") / "scene.exr"
    write_image(path, scene_image(N, N))
    return path


def diff(tmp_path, ref_path, image, name="test.exr"):
    path = tmp_path / name
    write_image(path, image)
    return compare_files(path, ref_path)


@pytest.mark.parametrize("ext", ["exr", "png", "npy"])
def test_identical_images_pass(tmp_path, ref_path, ext):
    result = diff(tmp_path, ref_path, scene_image(N, N), f"same.{ext}")
    assert result.verdict == "PASS", result.reason
    assert result.reason.startswith("matches the reference")


def test_missing_one_over_pi_names_pi(tmp_path, ref_path):
    result = diff(tmp_path, ref_path, scene_image(N, N) * np.pi)
    assert result.verdict == "FAIL"
    assert "pi times too bright" in result.reason and "missing 1/pi" in result.reason
    assert "brightness ratio 3.14" in result.reason


def test_extra_one_over_pi_in_a_png(tmp_path, ref_path):
    result = diff(tmp_path, ref_path, scene_image(N, N) / np.pi, "dark.png")
    assert result.verdict == "FAIL"
    assert "pi times too dark" in result.reason and "brightness ratio 0.318" in result.reason


def test_double_gamma(tmp_path, ref_path):
    result = diff(tmp_path, ref_path, srgb_encode(scene_image(N, N)))  # encoded values saved as linear
    assert result.verdict == "FAIL"
    assert "gamma-encoded twice" in result.reason
    assert result.metrics["gamma"]["exponent"] == pytest.approx(0.45, abs=0.1)


def test_missing_gamma(tmp_path, ref_path):
    result = diff(tmp_path, ref_path, srgb_decode(scene_image(N, N)))
    assert result.verdict == "FAIL" and "not gamma-encoded" in result.reason


def test_upside_down(tmp_path, ref_path):
    result = diff(tmp_path, ref_path, scene_image(N, N)[::-1])
    assert result.verdict == "FAIL"
    assert "upside down" in result.reason and "vertically flipped reference" in result.reason
    assert result.diagnosis.findings == ["flipped back, the image matches the reference within tolerance"]


def test_mirrored(tmp_path, ref_path):
    result = diff(tmp_path, ref_path, scene_image(N, N)[:, ::-1])
    assert result.verdict == "FAIL" and "mirrored left to right" in result.reason


@pytest.mark.parametrize("dy, dx", [(1, 0), (0, -1), (1, 1)])
def test_one_pixel_shift_is_forgiven(tmp_path, ref_path, dy, dx):
    result = diff(tmp_path, ref_path, scene_image(N, N, dy, dx))
    assert result.verdict == "PASS", result.reason
    assert result.metrics["bad_share_shift"] == 0.0
    assert result.metrics["bad_share_strict"] > 0.2  # strictly, many pixels differ
    assert "differ only by up to a one-pixel shift" in result.reason


def test_half_pixel_shift(tmp_path):
    # Point-sampled sphere rims reveal values no neighbour has: 0.8 % of a
    # 48x48 image (WARN), 0.4 % of a 96x96 one (PASS).
    for n, verdict in ((48, "WARN"), (96, "PASS")):
        ref = tmp_path / f"ref{n}.exr"
        write_image(ref, scene_image(n, n))
        write_image(tmp_path / "half.exr", scene_image(n, n, 0.5, 0.5))
        assert compare_files(tmp_path / "half.exr", ref).verdict == verdict


def test_two_pixel_shift_is_not(tmp_path, ref_path):
    result = diff(tmp_path, ref_path, scene_image(N, N, 2, 0))
    assert result.verdict == "FAIL"


def test_missing_shadow_names_a_region(tmp_path, ref_path):
    image = scene_image(N, N)
    image[30:40, 10:20] *= 0.3
    result = diff(tmp_path, ref_path, image)
    assert result.verdict == "FAIL"
    assert "a region of 100 pixels differs (rows 30-39, columns 10-19)" in result.reason


def test_dark_speckles_are_shadow_acne(tmp_path, ref_path):
    image = scene_image(N, N)
    rng = np.random.default_rng(1)
    dots = rng.random((N, N)) < 0.08
    dots[:, : N // 2] = False  # on the right half only
    image[dots] *= 0.25  # single pixels in shadow: feelers that hit their own surface
    result = diff(tmp_path, ref_path, image)
    assert result.verdict == "FAIL"
    assert result.reason.startswith("dark speckles over lit surfaces") and "shadow acne" in result.reason
    speckles = result.metrics["speckles"]
    assert speckles["pixels"] > 0.3 * dots.sum() and speckles["darker_share"] == 1.0  # not on edges or dark floor
    # a smooth local difference (a missing shadow) is a region, not speckles
    image = scene_image(N, N)
    image[30:40, 10:20] *= 1.5
    result = diff(tmp_path, ref_path, image)
    assert result.metrics["speckles"]["pixels"] == 0 and "brighter in the test: a missing shadow" in result.reason


def test_five_percent_brighter_and_one_channel(tmp_path, ref_path):
    result = diff(tmp_path, ref_path, scene_image(N, N) * 1.05)
    assert result.verdict == "FAIL" and "5.0 % too bright (brightness ratio 1.050)" in result.reason
    result = diff(tmp_path, ref_path, scene_image(N, N) * [0.9, 1.0, 1.0])
    assert result.verdict == "FAIL" and "R x0.900" in result.reason


# ------------------------------------------------------------- hard errors


def test_nan(tmp_path, ref_path):
    image = scene_image(N, N)
    image[5, 7, 1] = np.nan
    result = diff(tmp_path, ref_path, image)
    assert result.verdict == "FAIL"
    assert "1 NaN and 0 Inf values" in result.reason and "row 5, column 7" in result.reason
    assert result.diagnosis.checks[0].key == "hard_error"


def test_size_mismatch(tmp_path, ref_path):
    result = diff(tmp_path, ref_path, scene_image(N // 2, N))
    assert result.verdict == "FAIL"
    assert result.reason == f"size mismatch: the test image is {N}x{N // 2} pixels, the reference {N}x{N} (width x height)"


def test_channel_mismatch(tmp_path, ref_path):
    grey = np.round(srgb_encode(scene_image(N, N)).mean(axis=2) * 255).astype(np.uint8)
    Image.fromarray(grey, mode="L").save(tmp_path / "grey.png")
    result = compare_files(tmp_path / "grey.png", ref_path)
    assert result.verdict == "FAIL" and "channel mismatch" in result.reason and "grey" in result.reason


def test_constant_image(tmp_path, ref_path):
    result = diff(tmp_path, ref_path, np.zeros((N, N, 3)))
    assert result.verdict == "FAIL"
    assert "constant, every pixel black" in result.reason


@pytest.mark.parametrize("name, content, words", [
    ("broken.png", b"not a png at all", "cannot read the test image broken.png"),
    ("broken.exr", b"\x76\x2f\x31\x01 truncated", "cannot read the test image broken.exr"),
    ("picture.jpg", b"\xff\xd8\xff", "unsupported image format '.jpg'"),
])
def test_unreadable_file(tmp_path, ref_path, name, content, words):
    (tmp_path / name).write_bytes(content)
    result = compare_files(tmp_path / name, ref_path)
    assert result.verdict == "FAIL" and words in result.reason


def test_missing_file(tmp_path, ref_path):
    result = compare_files(tmp_path / "nothing.exr", ref_path)
    assert result.verdict == "FAIL" and "no such image file" in result.reason


# ------------------------------------------- command, thresholds, report


def test_command_exit_status_and_report(tmp_path, ref_path, capsys):
    write_image(tmp_path / "good.png", scene_image(N, N))
    write_image(tmp_path / "flipped.png", scene_image(N, N)[::-1])
    assert run_command(["diff", str(tmp_path / "good.png"), str(ref_path)]) == 0
    assert capsys.readouterr().out.startswith("PASS: matches the reference")
    out = tmp_path / "report"
    assert run_command(["diff", str(tmp_path / "flipped.png"), str(ref_path), "-o", str(out)]) == 1
    printed = capsys.readouterr().out
    assert printed.startswith("FAIL: the image is upside down")
    assert "mean ratio test / reference" in printed  # the table follows the verdict
    report = json.loads((out / "report.json").read_text())  # strict JSON: no Infinity or NaN
    assert report["verdict"] == "FAIL" and report["metrics"]["orientation"]["vertical"] < 0.01
    assert {c["key"] for c in report["checks"]} >= {"orientation", "gamma", "mean_ratio", "welch", "region",
                                                    "bad_share_shift", "bad_share_strict", "flip", "delta_e",
                                                    "ssim", "psnr"}
    page = (out / "report.html").read_text()
    for picture in ("test", "reference", "difference", "flip"):
        assert (out / f"{picture}.png").is_file() and f'src="{picture}.png"' in page
    assert "upside down" in page


def test_hard_error_is_a_fail_not_a_traceback(tmp_path, ref_path, capsys):
    (tmp_path / "bad.exr").write_bytes(b"junk")
    assert run_command(["diff", str(tmp_path / "bad.exr"), str(ref_path), "-o", str(tmp_path / "r")]) == 1
    assert capsys.readouterr().out.startswith("FAIL: cannot read the test image bad.exr")
    assert json.loads((tmp_path / "r" / "report.json").read_text())["verdict"] == "FAIL"


def test_identical_psnr_is_null_in_json(tmp_path, ref_path):
    assert run_command(["diff", str(ref_path), str(ref_path), "-o", str(tmp_path / "r")]) == 0
    report = json.loads((tmp_path / "r" / "report.json").read_text())
    assert report["metrics"]["psnr"] is None and report["psnr_identical"] is True


def test_threshold_file_next_to_the_reference(tmp_path):
    ref = tmp_path / "room.exr"
    write_image(ref, scene_image(N, N))
    write_image(tmp_path / "bright.exr", scene_image(N, N) * 1.03)
    result = compare_files(tmp_path / "bright.exr", ref)
    assert result.verdict == "WARN" and "3.0 % too bright" in result.reason  # defaults: warn > 2 %, fail > 4 %
    assert result.thresholds.source == "defaults"
    assert run_command(["diff", str(tmp_path / "bright.exr"), str(ref)]) == 0  # WARN exits 0
    beside = tmp_path / "room.thresholds.toml"
    beside.write_text("# this scene is strict\nratio_fail = 0.025\n")
    result = compare_files(tmp_path / "bright.exr", ref)
    assert result.verdict == "FAIL" and result.thresholds.source == str(beside)
    assert run_command(["diff", str(tmp_path / "bright.exr"), str(ref)]) == 1
    beside.write_text("pixel_tolerance = 0.05\nratio_warn = 0.05\nratio_fail = 0.1\n")
    assert compare_files(tmp_path / "bright.exr", ref).verdict == "PASS"


def test_bad_threshold_file_is_an_input_error(tmp_path, ref_path, capsys):
    bad = tmp_path / "t.toml"
    bad.write_text("pixel_tolerence = 0.01\n")
    assert run_command(["diff", str(ref_path), str(ref_path), "--thresholds", str(bad)]) == 2
    assert "unknown threshold 'pixel_tolerence'" in capsys.readouterr().err


@pytest.mark.parametrize("shape", [(2, 2), (1, 8), (5, 6)])
def test_tiny_images_still_get_a_verdict(tmp_path, shape):
    ref = np.random.default_rng(0).random(shape + (3,)) * 0.8
    write_image(tmp_path / "ref.exr", ref)
    assert diff(tmp_path, tmp_path / "ref.exr", ref).verdict == "PASS"
    result = diff(tmp_path, tmp_path / "ref.exr", ref * 2)
    assert result.verdict == "FAIL" and "about twice too bright" in result.reason
