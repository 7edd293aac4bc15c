"""The record of one comparison: a terminal table, report.json and report.html with its PNGs.

The report folder holds ``report.html`` (test, reference, difference, bad
pixels and FLIP map side by side, the metric table with thresholds, the
diagnosis), ``report.json`` (every number; Infinity and NaN become null) and
the pictures as PNG.
"""

from __future__ import annotations

import html
import json
import math
from importlib import metadata
from pathlib import Path

import numpy as np

from whitted.grading.compare import DIFFERENCE_GAIN, Result

PICTURES = {  # file stem -> caption, in display order
    "test": "test",
    "reference": "reference",
    "difference": f"|test - reference| x{DIFFERENCE_GAIN:g} (sRGB)",
    "bad_pixels": "bad pixels: red even with a 1-px shift, yellow only without, magenta speckles",
    "flip": "FLIP error map (magma)",
    "welch_tiles": "tiles biased beyond noise (Welch), red",
}


def jsonable(value):
    """Plain JSON types: numpy scalars and arrays converted, Infinity and NaN as None."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def versions() -> dict:
    """The versions of the tools behind the numbers (for reproducibility)."""
    found = {}
    for dist in ("whitted", "numpy", "scipy", "scikit-image", "flip-evaluator", "colour-science"):
        try:
            found[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            found[dist] = None
    return found


def result_dict(result: Result, pictures: dict | None = None) -> dict:
    """Everything about a comparison, as JSON-ready data."""
    return jsonable(
        {
            "verdict": result.verdict,
            "reason": result.reason,
            "findings": result.diagnosis.findings,
            "test": result.test,
            "reference": result.reference,
            "thresholds": result.thresholds.to_dict(),
            "checks": result.diagnosis.to_dict()["checks"],
            "metrics": result.metrics,
            "psnr_identical": bool(result.metrics) and math.isinf(result.metrics.get("psnr", 0.0)),
            "pictures": pictures or {},
            "seconds": round(result.seconds, 4),
            "versions": versions(),
        }
    )


def format_table(result: Result) -> str:
    """The verdict line, the reason, and the metric table, for the terminal."""
    lines = [f"{result.verdict}: {result.reason}"]
    lines += [f"  also: {f}" for f in result.diagnosis.findings]
    rows = [(c.name, c.value, c.threshold, c.status) for c in result.diagnosis.checks if c.key != "hard_error"]
    if rows:
        widths = [max(len(r[i]) for r in rows + [("check", "value", "threshold", "status")]) for i in range(3)]
        lines.append("")
        for r in [("check", "value", "threshold", "status")] + rows:
            lines.append("  " + "  ".join(cell.ljust(w) for cell, w in zip(r[:3], widths)) + "  " + r[3])
    lines.append(f"  (test {result.test}, reference {result.reference}, thresholds: {result.thresholds.source})")
    return "\n".join(lines)


def write_png(path: Path, display: np.ndarray) -> None:
    """Write a display image in [0, 1] (already sRGB-encoded) as an 8-bit PNG."""
    from PIL import Image

    Image.fromarray(np.round(np.clip(display, 0.0, 1.0) * 255.0).astype(np.uint8), mode="RGB").save(path)


STYLE = """
body { font-family: sans-serif; margin: 1.5em; color: #222; }
.verdict { font-size: 1.4em; font-weight: bold; padding: .4em .8em; display: inline-block; border-radius: 4px; }
.PASS { background: #c8f0c8; } .WARN { background: #fbe7a6; } .FAIL { background: #f6c0c0; }
.INFO { color: #666; }
figure { display: inline-block; margin: 0 .8em .8em 0; vertical-align: top; }
figure img { image-rendering: pixelated; border: 1px solid #aaa; }
figcaption { font-size: .85em; max-width: 260px; }
table { border-collapse: collapse; margin-top: 1em; }
td, th { border: 1px solid #ccc; padding: .25em .6em; text-align: left; }
td.status { font-weight: bold; }
code { background: #f3f3f3; padding: 0 .2em; }
"""


def html_page(result: Result, pictures: dict, title: str | None = None) -> str:
    """The HTML report of one comparison (pictures are file names in the same folder)."""
    e = html.escape
    width = result.metrics.get("width") if result.metrics else None
    shown = 256 if not width or width < 256 else min(width, 512)
    captions = dict(PICTURES, reference=(result.metrics or {}).get("compared_with", "reference"))
    figures = "".join(
        f'<figure><img src="{e(name)}" width="{shown}" alt="{e(stem)}"><figcaption>{e(captions[stem])}</figcaption></figure>'
        for stem, name in pictures.items()
    )
    rows = "".join(
        f'<tr><td>{e(c.name)}</td><td>{e(c.value)}</td><td>{e(c.threshold)}</td><td class="status {c.status}">{c.status}</td></tr>'
        for c in result.diagnosis.checks
    )
    findings = "".join(f"<li>{e(f)}</li>" for f in result.diagnosis.findings)
    t = result.thresholds
    return f"""<!doctype html>
<html><head><meta charset="utf-8"><title>{e(title or 'whitted diff')}</title><style>{STYLE}</style></head>
<body>
<h1>{e(title or Path(result.test).name)}</h1>
<p><span class="verdict {result.verdict}">{result.verdict}</span></p>
<p><b>Diagnosis:</b> {e(result.reason)}</p>
{f'<p>Also:</p><ul>{findings}</ul>' if findings else ''}
<div>{figures}</div>
<table><tr><th>check</th><th>value</th><th>threshold</th><th>status</th></tr>{rows}</table>
<p class="INFO">Test <code>{e(result.test)}</code>, reference <code>{e(result.reference)}</code>;
thresholds from <code>{e(t.source)}</code>; {result.seconds:.2f} s.
Pixel checks compare sRGB-encoded values clipped to [0, 1]; mean ratios and the exponent use linear values.
Every number is in <code>report.json</code>.</p>
</body></html>
"""


def write_report(result: Result, folder: str | Path, title: str | None = None) -> Path:
    """Write report.html, report.json and the PNGs of ``result`` into ``folder``; return report.html."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    pictures = {}
    for stem in PICTURES:
        if stem in result.images:
            write_png(folder / f"{stem}.png", result.images[stem])
            pictures[stem] = f"{stem}.png"
    with open(folder / "report.json", "w") as f:
        json.dump(result_dict(result, pictures), f, indent=2, allow_nan=False)
    page = folder / "report.html"
    page.write_text(html_page(result, pictures, title))
    return page
