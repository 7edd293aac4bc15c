"""The SPD benchmark: Haines' Standard Procedural Databases under the SPD rules.

    python benchmarks/spd.py                         # every SPD scene, BVH, then the performance goals
    python benchmarks/spd.py --accel bvh,kdtree,grid # the counts must not depend on the structure
    python benchmarks/spd.py --scenes balls_s2 tetra_s3 --size 128 --no-goals   # quick look

The SPD rules: 512x512 pixels, rays through the 513x513 pixel corners (each
pixel the mean of its four), ray tree depth 5 with the eye ray as 1 (our
``max_depth 4``), no weight cut-off (``min_weight 0``), rules 8 and 9 on
reflection and refraction rays and the offset of secondary rays (:func:`spd_rules`).  By default every
database is generated (``whitted.spd``) at the size Haines published counts
for -- his default sizes, and size 12 for the teapot -- plus the later
databases (``shells``, ``lattice``, ``jacks``, ``sombrero``, ``sample``) at
their defaults (no published counts).  For each the table
gives our counts of eye rays that hit, reflected, refracted (transmitted)
and shadow rays next to Haines' (``whitted/spd/haines_counts.toml``, from
the SPD README: all classical ray tracers agree within about 10%), the
largest difference and whether it meets the project's goal (within 0.1%,
or 1% where the database has coplanar duplicate surfaces), and checks that
every structure gives the same counts and the same image, to the bit.  A
scene named with a size (``balls_s2``, ``teapot_default``) is one of the
files of ``reference_scenes/spd/`` (or generated at that size) and listed
with its own counts only.

Then the performance goals of issue 5, figures and ratios printed:

* ``balls_default`` (7382 primitives) at 512x512, corner rays, depth 4: our
  time, Mitsuba's time on the same rays, and the ratio (goal: at most 5).
  Mitsuba's time comes from the reference harness: call
  ``main(mitsuba_time=f)`` with ``f(scene, pattern) -> seconds``; without it
  the ratio is not printed.
* growth from ``balls_s2`` (91 spheres) to ``balls_default`` (7382) with the
  BVH: trace time ratio (goal: at most 3x);
* against ``eduray`` (PyPI; scalar Python, one call per ray) on the
  sphereflake of size 2, both at the same resolution and depth: time per
  pixel ratio (goal: at least 100x faster).  Skipped when eduray is not
  installed (``pip install eduray``).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

import sys

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench import machine  # noqa: E402  (benchmarks/bench.py, beside this script)

from whitted.sampling.patterns import pixel_corners
from whitted.scene.load import load_scene
from whitted.spd import COUNT_KINDS, DATABASES, haines_counts, reference_file, spd_scene
from whitted.trace.render import render
from whitted.stats import Stats

ROOT = Path(__file__).resolve().parents[1]
SPD = ROOT / "reference_scenes" / "spd"  # the small sizes, generated and committed

# Haines' published counts at 512x512: eye rays that hit, reflected, refracted, shadow
PUBLISHED = haines_counts()
HAINES = {name: tuple(row[k] for k in COUNT_KINDS) for name, row in PUBLISHED.items()}
COUNTS = ("eye hits", "reflected", "refracted", "shadow")
EXTRA = ("shells", "lattice", "jacks", "sombrero", "sample")  # no published counts; their default sizes


@dataclass
class Case:
    label: str
    family: str
    size: int
    load: Callable


def case(label: str) -> Case:
    """``balls`` (the published size), ``balls_s2`` or ``teapot_default`` (that size)."""
    family, _, tag = label.partition("_")
    if family not in DATABASES:
        raise SystemExit(f"spd.py: no SPD database {family!r} ({', '.join(DATABASES)})")
    if not tag:
        size = PUBLISHED[family]["size"] if family in PUBLISHED else DATABASES[family].default_size
    elif tag == "default":
        size = DATABASES[family].default_size
    elif tag.startswith("s") and tag[1:].isdigit():
        size = int(tag[1:])
    else:
        raise SystemExit(f"spd.py: cannot read the scene name {label!r} (e.g. balls, balls_s2, teapot_default)")
    path = reference_file(family, size)
    if tag and path.exists():
        return Case(label, family, size, lambda p=path: load_scene(p))
    return Case(label if tag else f"{family} (size {size})", family, size, lambda: spd_scene(family, size))


def cases(names: list[str] | None = None) -> list[Case]:
    """Every database at its published size (generated), or the scenes named."""
    return [case(n) for n in (names or [*PUBLISHED, *EXTRA])]


def spd_rules(scene):
    """The SPD's rules 8 and 9 on a loaded scene.

    Rule 8: a ray that hits a reflective *or a transmitting* surface spawns a
    reflection ray.  NFF gives the glass of ``gears`` Ks = 0, so our tracer,
    which spawns only rays with a weight, would skip those rays and their
    subtrees (70 % of gears' secondary rays).  Such fills get a reflection
    weight of 1e-300: the ray is traced and counted, and its colour adds
    nothing a float64 pixel can hold (gears' image is the same to the bit,
    measured at 64x64).

    Rule 9: under total internal reflection no refraction ray is spawned, a
    reflection ray still is: one ray, the tracer's ``tir_rule = "merged"``
    (the default, the rendering contract's, sends a second ray along the
    mirror direction).

    The rays' offset: the SPD's rules name none; a ray tree is defined by
    exact geometry, secondary rays starting *on* the surface.  Rays start
    ``ray_epsilon = "float64"`` off it: Mitsuba's rule, (1 + max|q|) x 1500
    machine epsilons, for the float64 arithmetic the tracer does (2e-12 at
    the rings' 18 units) instead of float32's (the contract's default, which
    the comparison with Mitsuba's float32 variants needs: 1.7e-3 there).
    float32's offset moves each secondary ray sideways by up to 2% of the
    rings' tube radius, and systematically away from the neighbouring tubes
    (README, rings); with float64's the counts are those of the limit of a
    vanishing offset (0.01 of float32's and smaller give the same, to
    chaotic noise of about 10 rays), and no ray starts inside a solid."""
    for material in scene.materials.values():
        if getattr(material, "coef_trans", 0.0) > 0.0 and getattr(material, "coef_refl", 1.0) == 0.0:
            material.coef_refl = 1e-300
    scene.settings.tir_rule = "merged"
    scene.settings.ray_epsilon = "float64"
    return scene


def spd_render(scene, accel: str, size: int = 512, depth: int = 4) -> tuple[Stats, float, np.ndarray]:
    """Render under the SPD rules; (statistics, seconds, image)."""
    spd_rules(scene)
    s = scene.settings
    s.width = s.height = size
    s.max_depth, s.min_weight, s.accel = depth, 0.0, accel
    stats = Stats()
    start = time.perf_counter()
    image = render(scene, pixel_corners(size, size), stats=stats)
    return stats, time.perf_counter() - start, image


def counts_of(stats: Stats) -> tuple[int, int, int, int]:
    """(eye hits, reflected, refracted, shadow), as traced: under the SPD
    rules (rule 9, ``tir_rule = "merged"``) a node of total internal
    reflection spawns one reflected ray and no refracted one; :func:`tir_of`
    says how many such nodes there were (counted apart: the SPD README's rules
    do not call them refraction rays, but see :func:`comparable`)."""
    r = stats.rays
    return stats.eye_hits, r.get("reflected", 0), r.get("transmitted", 0), r.get("shadow", 0)


def tir_of(stats: Stats) -> int:
    return int(stats.events.get("total internal reflection", 0))


def comparable(counts: tuple[int, int, int, int], tir: int) -> tuple[int, int, int, int]:
    """Our counts as Haines' published figures count: his refracted counts
    include one refraction ray per node of total internal reflection (a ray
    his tracer set out to refract and found reflected). His text does not say
    so; his numbers for gears do: 199,933 refracted + 7,605 such nodes =
    207,538 against his 207,564 (0.013%), where the rays as traced alone are
    3.7% short. (mount's glass balls have no such node: 354,770 against his
    354,769.) The table prints the rays as traced, the TIR nodes beside them,
    and the difference of the comparable counts."""
    eye, reflected, refracted, shadow = counts
    return eye, reflected, refracted + tir, shadow


def goal_of(family: str) -> float:
    """The largest relative difference from Haines' counts the project accepts."""
    return 0.01 if PUBLISHED.get(family, {}).get("coplanar_duplicates") else 0.001


def count_table(structures: list[str], size: int, names: list[str] | None) -> bool:
    """Print the SPD counts, ours against Haines'; True when every structure
    gives the same counts and the same image."""
    from whitted.geometry.build import compile_shapes

    head = (f"{'scene':<18} {'prims':>6} " + " ".join(f"{c:>10}" for c in COUNTS)
            + f"   {'Haines: ' + ' / '.join(COUNTS):<44} {'worst diff':>10} {'goal':>9} {'TIR':>6}  same counts+image"
            + "  seconds (build+trace)")
    print(head)
    print("-" * len(head))
    all_agree = True
    for c in cases(names):
        per, first_image = {}, None
        same_image = True
        for accel in structures:
            stats, seconds, image = spd_render(c.load(), accel, size)
            per[accel] = (counts_of(stats), seconds)
            tir = tir_of(stats)
            if first_image is None:
                first_image = image
            else:
                same_image &= bool(np.array_equal(image, first_image))
        ours = per[structures[0]][0]
        agree = same_image and all(n == ours for n, _ in per.values())
        all_agree &= agree
        prims = sum(g.count for g in compile_shapes(c.load().objects))
        published = HAINES.get(c.family)
        theirs, worst, goal = "(none published)", "", ""
        if published is not None:
            theirs = "(published for 512x512)" if size != 512 else f"(published for size {PUBLISHED[c.family]['size']})"
        if published is not None and size == 512 and c.size == PUBLISHED[c.family]["size"]:
            theirs = " / ".join(f"{p:,}" for p in published)
            mine = comparable(ours, tir)
            diffs = [abs(o - p) / p for o, p in zip(mine, published) if p]
            diffs += [1.0 for o, p in zip(mine, published) if not p and o]  # rays where he has none
            worst_diff = max(diffs) if diffs else 0.0
            worst = f"{100 * worst_diff:.3f}%"
            goal = f"{'met' if worst_diff <= goal_of(c.family) else 'NOT met'} {100 * goal_of(c.family):g}%"
        times = " ".join(f"{a}:{t:.1f}" for a, (_, t) in per.items())
        print(f"{c.label:<18} {prims:>6} " + " ".join(f"{n:>10,}" for n in ours)
              + f"   {theirs:<44} {worst:>10} {goal:>9} {tir:>6}  {'yes' if agree else 'NO':>17}  {times}", flush=True)
    print("worst diff: of eye hits, reflected, refracted + TIR nodes, shadow against Haines' (see comparable())")
    return all_agree


def eduray_seconds_per_pixel(size: int = 64, depth: int = 4) -> float | None:
    """eduray rendering the sphereflake of size 2 (spheres + the floor as a plane)."""
    try:
        from eduray import (LinearRenderLoop, Object, PhongMaterial, PinholeCamera, Plane, PointLight,
                            RenderConfig, Scene, Sphere, Vector, Vertex)
        from eduray.io.resolution import CustomResolution
    except ImportError:
        return None
    ours = load_scene(SPD / "balls_s2.nff")
    mirror, floor = PhongMaterial(reflectivity=0.5), PhongMaterial()
    objects = [Object(geometry=Sphere(center=Vertex(*map(float, o.shape.center)), radius=float(o.shape.radius)),
                      material=mirror) for o in ours.objects if type(o.shape).__name__ == "Sphere"]
    objects.append(Object(geometry=Plane(point=Vertex(0, 0, -0.5), normal=Vector(0, 0, 1)), material=floor))
    cam = ours.camera
    camera = PinholeCamera(origin=Vertex(*map(float, cam.eye)), direction=Vector(*map(float, cam.look_at - cam.eye)),
                           fov_deg=float(cam.fov), up_hint=Vector(*map(float, cam.up)))
    scene = Scene(camera=camera, objects=objects,
                  lights=[PointLight(position=Vertex(*map(float, l.position))) for l in ours.lights])
    loop = LinearRenderLoop(scene=scene, render_config=RenderConfig(resolution=CustomResolution(size, size),
                                                                    max_depth=depth))
    start = time.perf_counter()
    loop.render_all_pixels()
    return (time.perf_counter() - start) / (size * size)


def performance_goals(mitsuba_time: Callable | None = None, accel: str = "bvh") -> list[str]:
    """The issue's three goals, measured now."""
    lines = ["performance goals (one process):"]
    scene = load_scene(SPD / "balls_default.nff")
    stats_big, t_big, _ = spd_render(scene, accel)
    lines.append(f"  balls_default 512x512 corners depth 4, {accel}: {t_big:.2f} s "
                 f"({stats_big.intersect_seconds:.2f} s in intersections, build {stats_big.build_seconds:.2f} s), "
                 f"{sum(stats_big.rays.values()) / t_big:,.0f} rays/s")
    if mitsuba_time is not None:
        t_mi = float(mitsuba_time(scene, pixel_corners(512, 512)))
        lines.append(f"    Mitsuba on the same rays: {t_mi:.2f} s; ratio {t_big / t_mi:.1f} (goal: at most 5) "
                     f"{'met' if t_big / t_mi <= 5 else 'NOT met'}")
    else:
        lines.append("    Mitsuba's time: not given (main(mitsuba_time=f), f(scene, pattern) -> seconds)")
    stats_small, t_small, _ = spd_render(load_scene(SPD / "balls_s2.nff"), accel)
    growth = stats_big.intersect_seconds / stats_small.intersect_seconds
    lines.append(f"  growth balls_s2 (91 spheres) -> balls_default (7382): trace time "
                 f"{stats_small.intersect_seconds:.2f} s -> {stats_big.intersect_seconds:.2f} s = {growth:.2f}x, "
                 f"total {t_small:.2f} s -> {t_big:.2f} s = {t_big / t_small:.2f}x (goal: at most 3x) "
                 f"{'met' if growth <= 3 else 'NOT met'}")
    edu = eduray_seconds_per_pixel()
    if edu is None:
        lines.append("  eduray: not installed (pip install eduray), skipped")
    else:
        _, t64, _ = spd_render(load_scene(SPD / "balls_s2.nff"), accel, size=64)
        ours64 = t64 / (64 * 64)
        ours512 = t_small / (512 * 512)
        lines.append(f"  eduray, balls_s2 depth 4: {1e3 * edu:.2f} ms per pixel (64x64, centre rays); ours "
                     f"{1e3 * ours64:.3f} ms at 64x64 (corner rays) = {edu / ours64:.0f}x, "
                     f"{1e3 * ours512:.4f} ms at 512x512 = {edu / ours512:.0f}x faster (goal: at least 100x)")
    return lines


def main(argv: list[str] | None = None, mitsuba_time: Callable | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--accel", default="bvh", help="structures, comma-separated (the first is timed for the goals)")
    parser.add_argument("--size", type=int, default=512, help="image size (the SPD rule is 512)")
    parser.add_argument("--scenes", nargs="*", help="scenes (default: every database at its published size), "
                        "e.g. balls tetra (published sizes), balls_s2 teapot_default (other sizes)")
    parser.add_argument("--no-goals", action="store_true", help="skip the performance goals")
    parser.add_argument("--no-mitsuba", action="store_true", help="do not time Mitsuba on the same rays")
    args = parser.parse_args(argv)
    if mitsuba_time is None and not args.no_mitsuba:
        mitsuba_time = mitsuba_warm_seconds
    structures = [a.strip() for a in args.accel.split(",") if a.strip()]
    print(f"machine: {machine()}")
    print(f"SPD rules: {args.size}x{args.size}, corner rays, max_depth 4, min_weight 0, tir_rule merged, "
          f"ray_epsilon float64; "
          f"structures: {', '.join(structures)}")
    agree = count_table(structures, args.size, args.scenes)
    if not args.no_goals:
        print()
        print("\n".join(performance_goals(mitsuba_time, structures[0])))
    return 0 if agree else 1


def mitsuba_warm_seconds(scene, pattern) -> float:
    """Mitsuba's warm time on the same rays (the reference harness)."""
    from whitted.reference.bench import mitsuba_timing

    return mitsuba_timing(scene, pattern, repeat=2)["warm_seconds"]


if __name__ == "__main__":
    raise SystemExit(main())
