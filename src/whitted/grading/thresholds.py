"""The tolerances of a comparison: documented defaults and the per-scene TOML file.

A reference image ``scenes/balls.exr`` may have its own thresholds in
``scenes/balls.thresholds.toml`` (the reference's file name with its extension
replaced by ``.thresholds.toml``), next to it.  The file holds flat
``key = value`` lines; keys it leaves out keep their defaults.  ``whitted
reference`` writes one with every default, commented.

Where the defaults come from: ``shared/design/image-diff-notes.md`` sections 6.2
and 9 (measured on a deterministic, Whitted-like Cornell box).  Pixel values are
compared sRGB-encoded, clipped to [0, 1].
"""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from whitted.errors import InputError

SUFFIX = ".thresholds.toml"


@dataclass(frozen=True)
class Thresholds:
    """Every tolerance of ``whitted diff``; each field documents its default."""

    # Bad pixels: a pixel is bad if any channel differs by more than this
    # (sRGB-encoded, [0, 1]).  2/255 leaves room for 8-bit rounding (+-1 LSB).
    pixel_tolerance: float = 2.0 / 255.0
    # Share of pixels still bad when each may match any pixel of the other
    # image's 3x3 neighbourhood (a one-pixel shift tolerance).
    bad_share_warn: float = 0.005
    bad_share_fail: float = 0.02
    # Largest 8-connected region of such pixels, in pixels: a missing shadow,
    # reflection or object, as opposed to scattered edge pixels.
    region_warn: int = 25
    region_fail: int = 50
    # |mean(test) / mean(reference) - 1| in any channel (linear values).
    ratio_warn: float = 0.02
    ratio_fail: float = 0.04
    # |k - 1| for the exponent k fitted in test = c * reference^k (mid-tones).
    gamma_warn: float = 0.05
    gamma_fail: float = 0.10
    # The image counts as flipped when its mean error against a flipped
    # reference is below this fraction of its error against the reference.
    flipped_ratio: float = 0.5
    # Mean FLIP (LDR).  Off unless set: on small images a one-pixel shift
    # scores 0.1, as much as a 5 % brightness error (measured, 48x48 and 64x64);
    # at 512x512 the notes measured <= 0.01 for convention noise, 0.02-0.04 for
    # sub-pixel shifts, >= 0.045 for gamma or +5 % bugs, 0.2-0.6 for missing terms.
    flip_warn: float | None = None
    flip_fail: float | None = None
    # Monte Carlo images (Welch test on tile means): tile size in pixels, the
    # family-wise significance level (Sidak over tiles and channels), and how
    # many rejected tiles make a WARN and a FAIL (more than this many).
    welch_tile: int = 8
    welch_alpha: float = 0.01
    welch_warn_tiles: int = 0
    welch_fail_tiles: int = 1
    # Where these values came from: "defaults" or a file name (not a threshold).
    source: str = field(default="defaults", compare=False)

    def to_dict(self) -> dict:
        """The thresholds as plain numbers (for report.json)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


FIELDS = {f.name: f for f in dataclasses.fields(Thresholds) if f.name != "source"}
DEFAULTS = Thresholds()


def threshold_file_for(reference: str | Path) -> Path:
    """The per-scene threshold file of a reference image (it may not exist)."""
    reference = Path(reference)
    return reference.with_name(reference.stem + SUFFIX)


def load_thresholds(path: str | Path) -> Thresholds:
    """Read a threshold file; unknown keys and wrong types are an InputError."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            values = tomllib.load(f)
    except FileNotFoundError:
        raise InputError("no such threshold file", str(path)) from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"not valid TOML: {exc}", str(path)) from None
    except OSError as exc:
        raise InputError(f"cannot read threshold file: {exc.strerror}", str(path)) from None
    checked = {}
    for key, value in values.items():
        if key not in FIELDS:
            raise InputError(f"unknown threshold {key!r}; known: {', '.join(FIELDS)}", str(path))
        integer = FIELDS[key].type in ("int", int)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or (integer and not isinstance(value, int)):
            kind = "a whole number" if integer else "a number"
            raise InputError(f"threshold {key!r} must be {kind}, got {value!r}", str(path))
        if value < 0:
            raise InputError(f"threshold {key!r} must not be negative, got {value!r}", str(path))
        checked[key] = value
    if checked.get("welch_tile", 1) < 1:
        raise InputError("threshold 'welch_tile' must be at least 1", str(path))
    return dataclasses.replace(DEFAULTS, **checked, source=str(path))


def thresholds_for(reference: str | Path, explicit: str | Path | None = None) -> Thresholds:
    """The thresholds for a reference: ``explicit`` file, else the file next to it, else defaults."""
    if explicit is not None:
        return load_thresholds(explicit)
    beside = threshold_file_for(reference)
    return load_thresholds(beside) if beside.is_file() else DEFAULTS


def default_file_text(scene: str | None = None) -> str:
    """A threshold file holding every default, for ``whitted reference`` to write."""
    lines = ["# Thresholds of `whitted diff` for this reference image."]
    if scene:
        lines.append(f"# Scene: {scene}")
    lines += [
        "# Every key is optional: a missing key keeps its default (shown here).",
        "# Pixel values are compared sRGB-encoded in [0, 1]; see whitted.grading.thresholds.",
        "",
    ]
    for name, f in FIELDS.items():
        value = f.default
        if value is None:
            example = {"flip_warn": 0.02, "flip_fail": 0.05}.get(name, 0.0)
            lines.append(f"# {name} = {example}    # off by default")
        elif isinstance(value, float):
            lines.append(f"{name} = {value:.6g}")
        else:
            lines.append(f"{name} = {value}")
    return "\n".join(lines) + "\n"
