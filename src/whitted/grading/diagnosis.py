"""From numbers to a verdict: each check's status against its thresholds, and the reason in words.

Every check gives a row (name, value, threshold, status) and, when it warns or
fails, a sentence naming the likely bug.  The verdict is the worst status; its
reason is the sentence of the most telling failing check, in this order:
flipped image, tone curve (gamma), global brightness, Monte Carlo bias or
speckles (shadow acne), a large bad region, many bad pixels, local
brightness, FLIP.

For Monte Carlo images (a Welch test ran) the per-pixel checks are only
information: noise fails them all.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

from whitted.grading.thresholds import Thresholds

PASS, WARN, FAIL, INFO = "PASS", "WARN", "FAIL", "INFO"
SEVERITY = {INFO: 0, PASS: 0, WARN: 1, FAIL: 2}


@dataclass
class Check:
    """One row of the metric table."""

    key: str
    name: str
    value: str
    threshold: str
    status: str
    reason: str | None = None
    priority: int = 99


@dataclass
class Diagnosis:
    """The verdict, its reason, the other findings, and the table behind them."""

    verdict: str
    reason: str
    findings: list[str] = field(default_factory=list)
    checks: list[Check] = field(default_factory=list)

    def to_dict(self) -> dict:
        return {
            "verdict": self.verdict,
            "reason": self.reason,
            "findings": self.findings,
            "checks": [asdict(c) for c in self.checks],
        }


def grade(value: float, warn: float | None, fail: float | None) -> str:
    """FAIL above ``fail``, WARN above ``warn``, else PASS; INFO when neither is set."""
    if warn is None and fail is None:
        return INFO
    if fail is not None and value > fail:
        return FAIL
    if warn is not None and value > warn:
        return WARN
    return PASS


def _bands(warn, fail, fmt="{:g}") -> str:
    parts = []
    if warn is not None:
        parts.append("warn > " + fmt.format(warn))
    if fail is not None:
        parts.append("fail > " + fmt.format(fail))
    return ", ".join(parts) or "information"


def _pct(x: float) -> str:
    return f"{100 * x:.2f} %"


# --------------------------------------------------------------- the checks


def flipped_view(errors: dict, t: Thresholds) -> str | None:
    """Which flip of the reference the test matches ("vertical", "horizontal", "both"), or None.

    Flipped means: clearly wrong as is, and much closer to a flipped reference
    (``errors`` from :func:`whitted.grading.metrics.orientation_errors`).
    """
    direct = errors["none"]
    best = min(("vertical", "horizontal", "both"), key=errors.get)
    if direct > t.pixel_tolerance / 2 and errors[best] < t.flipped_ratio * direct:
        return best
    return None


def check_orientation(errors: dict, t: Thresholds) -> Check:
    """Does the test match a flipped reference much better than the reference?"""
    direct = errors["none"]
    flipped = flipped_view(errors, t)
    best = flipped or min(("vertical", "horizontal", "both"), key=errors.get)
    ratio = errors[best] / direct if direct > 0 else 1.0
    reason = None
    if flipped:
        what = {
            "vertical": "the image is upside down: it matches the vertically flipped reference",
            "horizontal": "the image is mirrored left to right: it matches the horizontally flipped reference",
            "both": "the image is rotated by 180 degrees: it matches the reference flipped both ways",
        }[best]
        reason = (
            f"{what} (mean error {errors[best]:.4f} flipped, {direct:.4f} as is): a flipped camera axis or row order? "
            "The other checks compare with the flipped reference"
        )
    return Check(
        "orientation",
        "error vs flipped reference / error as is",
        f"{ratio:.3f} ({best})",
        f"fail < {t.flipped_ratio:g}",
        FAIL if flipped else PASS,
        reason,
        0,
    )


# A tone-curve bug moves every mid-tone alike: >= 96 % of them fit the power law
# (measured on four scenes); missing shadows or reflections leave 76-83 %.
GAMMA_MIN_INLIERS = 0.9
# ... and is a rising curve that keeps white near white: measured scale c = 1.01-1.04
# for a double encoding, 0.56 for none (sRGB decoding).  An image lit by its
# ambient term only (flipped normals) fits k = -0.5-(-0.1) with c = 0.03-0.05.
GAMMA_MIN_EXPONENT = 0.2
GAMMA_SCALES = (0.25, 4.0)


def check_gamma(fit: dict | None, t: Thresholds) -> Check:
    """Is the tone curve the reference's, or encoded twice, or not at all?"""
    name = "fitted exponent k (test = c * reference^k)"
    if fit is None:
        return Check("gamma", name, "not measured (too few smooth mid-tones)", "information", INFO, None, 1)
    k = fit["exponent"]
    if fit["inliers"] < GAMMA_MIN_INLIERS:  # a structural difference, not a tone curve
        value = f"{k:.3f}, but {100 * (1 - fit['inliers']):.0f} % of mid-tones off the fit: not a tone-curve error"
        return Check("gamma", name, value, "information", INFO, None, 1)
    if not (GAMMA_MIN_EXPONENT <= k and GAMMA_SCALES[0] <= fit["scale"] <= GAMMA_SCALES[1]):
        # a tone curve keeps white near white and rises: this is a shading change
        value = f"{k:.3f} with scale c = {fit['scale']:.3f}: not a tone-curve error"
        return Check("gamma", name, value, "information", INFO, None, 1)
    status = grade(abs(k - 1.0), t.gamma_warn, t.gamma_fail)
    reason = None
    if status != PASS:
        if k < 0.7:
            reason = f"the image looks gamma-encoded twice (fitted exponent {k:.2f}, expected 1): sRGB encoding applied to values saved as linear?"
        elif k > 1.5:
            reason = f"the image looks not gamma-encoded (fitted exponent {k:.2f}, expected 1): linear values saved where sRGB was expected?"
        else:
            reason = f"the tone curve differs from the reference (fitted exponent {k:.2f}, expected 1): gamma 2.2 instead of sRGB, or a tone map?"
    return Check("gamma", name, f"{k:.3f}", f"|k - 1|: {_bands(t.gamma_warn, t.gamma_fail)}", status, reason, 1)


KNOWN_FACTORS = (  # (factor, what it looks like, the likely bug)
    (math.pi, "about pi times too bright", "a missing 1/pi in the diffuse term?"),
    (1 / math.pi, "about pi times too dark", "an extra 1/pi?"),
    (4 * math.pi, "about 4 pi times too bright", "light power used as intensity (a missing 1/(4 pi))?"),
    (1 / (4 * math.pi), "about 4 pi times too dark", "an extra 1/(4 pi)?"),
    (2.0, "about twice too bright", "a light or a term counted twice?"),
    (0.5, "about half as bright", "a missing light or term, or an extra 1/2?"),
)


def brightness_reason(ratios: dict, is_global: bool, t: Thresholds) -> str:
    """The sentence for a brightness error: local, one channel, a known factor, or a percentage."""
    r = ratios["overall"]
    if not is_global:
        return f"brightness ratio {r:.3f} comes from a local difference (the median pixel matches): see the bad regions"
    if colour_cast(ratios, t):
        text = ", ".join(f"{n} x{c:.3f}" for n, c in zip("RGB", ratios["channels"]) if c is not None)
        return f"the colour is off, channel ratios {text} (test/reference): a wrong colour, albedo or light colour?"
    for factor, looks, bug in KNOWN_FACTORS:
        if abs(r / factor - 1.0) < 0.05:
            return f"the image is {looks} (brightness ratio {r:.3f}): {bug}"
    word = "bright" if r > 1 else "dark"
    hint = "check light intensity, falloff (1/r^2) and albedo"
    if r < UNLIT_RATIO:
        hint = (
            "lit surfaces look unlit, as if only the ambient term were left: normals facing away from the "
            "lights (N . L < 0), shadow feelers blocked everywhere, or a missing light?"
        )
    return f"the image is {abs(r - 1) * 100:.1f} % too {word} (brightness ratio {r:.3f}): {hint}"


# Darker than this (and no known factor): the lights' contribution is mostly gone.
# Flipped normals measured 0.10-0.74 on the bundled scenes.
UNLIT_RATIO = 0.8


def colour_cast(ratios: dict, t: Thresholds) -> bool:
    """Do the channels disagree, alike in every pixel (a wrong colour), more than the image is off in brightness?

    A wrong colour scales one channel everywhere: its per-pixel median ratio
    equals its mean ratio.  An image that lost its lighting (flipped normals)
    also gets channel ratios that differ, as the unchanged background weighs
    on them, but the medians then disagree with the means.
    """
    pairs = [(c, m) for c, m in zip(ratios["channels"], ratios["medians"]) if c is not None and m is not None]
    if len(pairs) < 2:
        return False
    channels = [c for c, _ in pairs]
    spread, r = max(channels) - min(channels), ratios["overall"]
    uniform = all(abs(c / m - 1.0) < 0.05 for c, m in pairs if m > 0)
    return spread > t.ratio_warn * max(1.0, r) and spread > 0.5 * abs(r - 1.0) and uniform


def check_brightness(ratios: dict, t: Thresholds) -> Check:
    """Per-channel mean ratio test / reference: a scale error somewhere in the shading."""
    name = "mean ratio test / reference (R, G, B)"
    if ratios["overall"] is None:
        return Check("mean_ratio", name, "not measured (reference black)", "information", INFO, None, 2)
    channels = [c for c in ratios["channels"] if c is not None]
    deviation = max(abs(c - 1.0) for c in channels)
    status = grade(deviation, t.ratio_warn, t.ratio_fail)
    # Global (a scale error in the shading) when the median pixel is off too, or
    # the ratio is a telltale factor; else local (a missing shadow, say).
    known = any(abs(ratios["overall"] / f - 1.0) < 0.05 for f, _, _ in KNOWN_FACTORS)
    medians = [abs(c - 1.0) for c in ratios["medians"] if c is not None]
    is_global = known or max(medians, default=0.0) > t.ratio_warn
    reason = brightness_reason(ratios, is_global, t) if status != PASS else None
    value = ", ".join("-" if c is None else f"{c:.3f}" for c in ratios["channels"])
    return Check(
        "mean_ratio", name, value, f"|ratio - 1|: {_bands(t.ratio_warn, t.ratio_fail)}", status, reason,
        2 if is_global else 6,
    )


def check_welch(result: dict | None, t: Thresholds) -> Check:
    """Tile-mean Welch test: bias beyond Monte Carlo noise."""
    name = f"tiles biased beyond noise (Welch, {t.welch_tile}x{t.welch_tile}, alpha {t.welch_alpha:g})"
    if result is None:
        return Check(
            "welch", name, "not run (give seeded renders or variance images of both sides)", "information", INFO, None, 3
        )
    k, n = result["rejected_tiles"], result["tiles"]
    status = grade(k, t.welch_warn_tiles, t.welch_fail_tiles)
    reason = None
    if status != PASS:
        rel = result["relative_difference_rejected"]
        way = "brighter" if rel > 0 else "darker"
        reason = (
            f"{k} of {n} tiles differ beyond Monte Carlo noise (Welch test, alpha {t.welch_alpha:g}): "
            f"the test is {abs(rel) * 100:.1f} % {way} there"
        )
    threshold = f"tiles: {_bands(t.welch_warn_tiles, t.welch_fail_tiles)}"
    return Check("welch", name, f"{k} of {n} (min p {result['min_p']:.2g})", threshold, status, reason, 3)


REGION_HINTS = {  # which way the region differs -> the likely bugs
    "brighter": ("brighter in the test", "a missing shadow, an extra light or highlight, or a wrong reflection or refraction?"),
    "darker": ("darker in the test", "an extra shadow, a missing light, highlight or object, or a wrong reflection or refraction?"),
    "mixed": (
        "partly brighter, partly darker",
        "a wrong reflection or refraction (index of refraction?), or a moved or missing object?",
    ),
}


def region_way(brighter_share: float | None) -> str:
    """"brighter", "darker" or "mixed": how the test differs in a region (share of its pixels brighter)."""
    if brighter_share is None:
        return "mixed"
    return "brighter" if brighter_share > 0.8 else "darker" if brighter_share < 0.2 else "mixed"


def check_region(size: int, box, pixels: int, t: Thresholds, decisive: bool, brighter_share: float | None = None) -> Check:
    """The largest connected region of pixels bad even with the shift tolerance."""
    name = "largest bad region (pixels, after shift tolerance)"
    status = grade(size, t.region_warn, t.region_fail) if decisive else INFO
    reason = None
    if status in (WARN, FAIL) and size > pixels / 2:
        reason = f"most of the image differs: one connected region of {size} of {pixels} pixels"
    elif status in (WARN, FAIL):
        r0, r1, c0, c1 = box
        way, hint = REGION_HINTS[region_way(brighter_share)]
        reason = f"a region of {size} pixels differs (rows {r0}-{r1}, columns {c0}-{c1}), {way}: {hint}"
    threshold = _bands(t.region_warn, t.region_fail) if decisive else "information (Monte Carlo)"
    return Check("region", name, f"{size}", threshold, status, reason, 4)


def check_speckle(speckles: dict | None, t: Thresholds, decisive: bool) -> Check:
    """Isolated dots in the test where the reference is smooth: shadow acne."""
    name = "speckles: isolated dots where the reference is smooth"
    if speckles is None:
        return Check("speckles", name, "not measured", "information", INFO, None, 3)
    share = speckles["share"]
    status = grade(share, t.speckle_warn, t.speckle_fail) if decisive else INFO
    reason = None
    if status in (WARN, FAIL):
        dark = speckles["darker_share"] or 0.0
        if dark >= 0.6:
            reason = (
                f"dark speckles over lit surfaces ({_pct(share)} of pixels, {100 * dark:.0f} % of them darker): "
                "shadow acne? A feeler or secondary ray that starts exactly on the surface hits it again: "
                "offset its origin by an epsilon along the normal"
            )
        else:
            reason = f"speckles where the reference is smooth ({_pct(share)} of pixels): noise, or shadow acne?"
    threshold = _bands(t.speckle_warn, t.speckle_fail, "{:.2%}") if decisive else "information (Monte Carlo)"
    return Check("speckles", name, f"{_pct(share)} ({speckles['pixels']} px)", threshold, status, reason, 3)


def check_bad_share(share: float, t: Thresholds, decisive: bool) -> Check:
    """Share of pixels still bad when a one-pixel shift is allowed."""
    tol = f"{t.pixel_tolerance * 255:.3g}/255"
    name = f"bad pixels (> {tol}), one-pixel shift tolerance"
    status = grade(share, t.bad_share_warn, t.bad_share_fail) if decisive else INFO
    reason = None
    if status in (WARN, FAIL):
        reason = f"{_pct(share)} of pixels differ by more than {tol} even allowing a one-pixel shift"
    threshold = _bands(t.bad_share_warn, t.bad_share_fail, "{:.2%}") if decisive else "information (Monte Carlo)"
    return Check("bad_share_shift", name, _pct(share), threshold, status, reason, 5)


def check_flip(mean: float | None, t: Thresholds) -> Check:
    """Mean FLIP: a perceptual summary, decisive only when the scene's thresholds set it."""
    if mean is None:
        return Check("flip", "mean FLIP (LDR)", "not measured", "information", INFO, None, 7)
    status = grade(mean, t.flip_warn, t.flip_fail)
    reason = f"mean FLIP {mean:.3f} is high: the images look different" if status in (WARN, FAIL) else None
    return Check("flip", "mean FLIP (LDR)", f"{mean:.4f}", _bands(t.flip_warn, t.flip_fail), status, reason, 7)


def info(key: str, name: str, value: str) -> Check:
    return Check(key, name, value, "information", INFO)


# ----------------------------------------------------------------- verdict


def diagnose(m: dict, t: Thresholds) -> Diagnosis:
    """The verdict and reason for the metrics ``m`` of :func:`whitted.grading.compare.measure`."""
    monte_carlo = m.get("welch") is not None
    tol = f"{t.pixel_tolerance * 255:.3g}/255"
    psnr = m["psnr"]
    checks = [
        check_orientation(m["orientation"], t),
        check_gamma(m["gamma"], t),
        check_brightness(m["mean_ratio"], t),
        check_welch(m.get("welch"), t),
        check_speckle(m.get("speckles"), t, not monte_carlo),
        check_region(
            m["largest_region"]["size"], m["largest_region"]["box"], m["width"] * m["height"], t, not monte_carlo,
            m["largest_region"].get("brighter_share"),
        ),
        check_bad_share(m["bad_share_shift"], t, not monte_carlo),
        info("bad_share_strict", f"bad pixels (> {tol}), strict", _pct(m["bad_share_strict"])),
        check_flip(m["flip_mean"], t),
        info("delta_e", "Delta E 2000, mean / 95th percentile", f"{m['delta_e_mean']:.3f} / {m['delta_e_p95']:.3f}"),
        info("ssim", "SSIM", "-" if m["ssim"] is None else f"{m['ssim']:.4f}"),
        info("psnr", "PSNR (dB)", "inf (identical)" if math.isinf(psnr) else f"{psnr:.2f}"),
    ]
    return verdict_of(checks, m, t)


def verdict_of(checks: list[Check], m: dict, t: Thresholds) -> Diagnosis:
    """The worst status wins; the reason is its most telling check's sentence."""
    flagged = sorted(
        (c for c in checks if c.status in (WARN, FAIL)), key=lambda c: (-SEVERITY[c.status], c.priority)
    )
    if flagged:
        first, others = flagged[0], [c.reason for c in flagged[1:]]
        if first.key == "orientation" and not others:
            others = ["flipped back, the image matches the reference within tolerance"]
        return Diagnosis(first.status, first.reason, others, checks)
    if m.get("welch") is not None:
        reason = f"matches the reference within Monte Carlo noise (Welch test on {m['welch']['tiles']} tiles)"
    else:
        reason = "matches the reference within tolerance"
        if m["bad_share_strict"] > t.bad_share_warn:
            reason += f" ({_pct(m['bad_share_strict'])} of pixels differ only by up to a one-pixel shift)"
    return Diagnosis(PASS, reason, [], checks)


def hard_fail(reason: str) -> Diagnosis:
    """The diagnosis of a comparison stopped by a hard error."""
    return Diagnosis(FAIL, reason, [], [Check("hard_error", "hard error", reason, "none allowed", FAIL, reason, -1)])
