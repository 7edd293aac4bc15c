"""Small renders of every reference scene and SPD file under the settings
that select different code paths, summarised by a hash of the exact float64
radiance and the ray counts.  The tables hold them as rendered at commit
92c40e5, before the trace/accel restructuring (issue 14), the sampled soft
shadows at b553e29 (their jitter seeded from ray keys: meant to change); the
test ``test_golden.py`` renders them again and asks for the same bytes.

The exact bytes follow numpy's elementary functions (power, exp, arctan2,
...), whose implementation numpy picks by the CPU: with AVX-512 on x86-64 it
runs vectorised ones that differ from the C library's in the last bit now and
then.  So there is one table per such "math" (:data:`TABLES`, keyed by
:func:`math_fingerprint`), each made under it from those two commits; where
none matches, the tests skip and say so.

Regenerate (only when an image is *meant* to change), in a checkout of the
commit, with this file copied in; ``NPY_DISABLE_CPU_FEATURES="AVX512_ICL X86_V4"``
(numpy 2.4) gives the table of a CPU without AVX-512 on one with it:
``PYTHONPATH=src WHITTED_SPD=reference_scenes/spd python3 tests/trace/golden.py tests/trace/golden_renders.json``
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
REFERENCE_SCENES = ROOT / "reference_scenes"
SPD = Path(os.environ.get("WHITTED_SPD", ROOT / "reference_scenes" / "spd"))
BIG = {"balls_default", "teapot_default"}
# math_fingerprint() -> the table made under that math
TABLES = {
    "43c2ac07567d73e6": "golden_renders.json",  # numpy 2.4's own loops and the C library (x86-64 without AVX-512)
    "dc220a35f55a84ee": "golden_renders_avx512.json",  # numpy 2.4 on x86-64 with AVX-512 (its vectorised functions)
}

# name -> (settings changes, antialiasing); every path through trace/ and accel/
VARIANTS = {
    "default": ({}, None),
    "local": ({"stage": "local"}, None),
    "shadows": ({"stage": "shadows"}, None),
    "depth1": ({"max_depth": 1}, None),
    "weight": ({"min_weight": 0.05}, None),
    "sampled": ({"soft_shadows": "sampled", "shadow_samples": 5, "shadow_seed": 3}, None),
    "fake": ({"soft_shadows": "fake"}, None),
    "transparent": ({"transparent_shadows": True}, None),
    "transparent_fake": ({"transparent_shadows": True, "soft_shadows": "fake"}, None),
    "transparent_sampled": ({"transparent_shadows": True, "soft_shadows": "sampled", "shadow_samples": 3}, None),
    "geometric": ({"sphere_test": "geometric", "polygon_test": "angle_sum"}, None),
    "bvh": ({"accel": "bvh+shadow-cache+hit-cache"}, None),
    "grid": ({"accel": "grid"}, None),
    "corners": ({}, "corners"),
    "adaptive": ({}, "adaptive:0.05:1"),
    "supersample": ({}, "supersample:2:jitter"),
}
SPD_VARIANTS = ("default", "local", "fake", "transparent")


def math_fingerprint() -> str:
    """A hash of numpy's elementary functions on fixed arguments, as this process computes them."""
    x = np.linspace(0.01, 0.99, 997)
    values = (x ** 7.3, x ** 20.0, np.exp(x), np.log(x), np.log2(x), np.exp2(x), np.expm1(x), np.log1p(x),
              np.sin(x), np.cos(x), np.tan(x), np.arcsin(x), np.arccos(x), np.arctan(x), np.arctan2(x, 1.0 - x),
              np.sinh(x), np.tanh(x), np.cbrt(x))
    return hashlib.sha256(b"".join(v.tobytes() for v in values)).hexdigest()[:16]


def golden_table() -> dict | None:
    """The golden renders made under this process's math (None: no table was)."""
    name = TABLES.get(math_fingerprint())
    return None if name is None else tables()[name]


@functools.cache
def tables() -> dict[str, dict]:
    """Every table, by file name (read once)."""
    return {name: json.loads((Path(__file__).parent / name).read_text()) for name in TABLES.values()}


def table_scenes() -> list[str]:
    """The scenes the tables hold (each the same keys: test_golden checks)."""
    return sorted({key.split(":")[0] for key in tables()["golden_renders.json"]})


def no_table_reason() -> str:
    return (f"no golden table was made under this machine's numpy math (fingerprint {math_fingerprint()}, "
            f"numpy {np.__version__}); see tests/trace/golden.py on making one")


def scene_files() -> list[Path]:
    files = sorted(REFERENCE_SCENES.glob("*.toml"))
    if SPD.is_dir():
        files += sorted(SPD.glob("*.nff"))
    return files


def key(path: Path, variant: str) -> str:
    return f"{path.parent.name}/{path.name}:{variant}"


def render_summary(path: Path, variant: str) -> dict:
    from whitted.sampling import parse_aa
    from whitted.scene.load import load_scene
    from whitted.trace.render import render
    try:
        from whitted.stats import Stats
    except ImportError:  # before the move (the commit the golden renders come from)
        from whitted.trace.stats import Stats

    changes, aa = VARIANTS[variant]
    scene = load_scene(path)
    s = scene.settings
    big = path.stem in BIG
    s.width, s.height = (8, 6) if big else (32, 24)
    if big:
        s.accel = "bvh"
    for name, value in changes.items():
        setattr(s, name, value)
    if "soft_shadows" in changes:  # give every point light a size, so soft shadows do something
        for light in scene.lights:
            if hasattr(light, "radius") and light.radius <= 0.0:
                light.radius = 0.25
    stats = Stats()
    image = render(scene, stats=stats, aa=parse_aa(aa, seed=1) if aa else None)
    image = np.ascontiguousarray(image, dtype=np.float64)
    return {
        "sha256": hashlib.sha256(image.tobytes()).hexdigest(),
        "rays": {k: int(v) for k, v in sorted(stats.rays.items())},
        "events": {k: int(v) for k, v in sorted(stats.events.items())},
        "eye_hits": int(stats.eye_hits),
        "tests": {k: int(v) for k, v in sorted(stats.tests.items())},
        "feeler_tests": int(stats.feeler_tests),
        "traversal": {k: int(v) for k, v in sorted(stats.traversal.items())},
        "mean": float(image.mean()),
    }


def cases() -> list[tuple[Path, str]]:
    out = []
    for path in scene_files():
        names = VARIANTS if path.suffix == ".toml" else SPD_VARIANTS
        out += [(path, v) for v in names]
    return out


def main(out: str) -> None:
    table = {key(p, v): render_summary(p, v) for p, v in cases()}
    Path(out).write_text(json.dumps(table, indent=1, sort_keys=True) + "\n")
    print(f"{len(table)} renders -> {out}")


if __name__ == "__main__":
    main(sys.argv[1])
