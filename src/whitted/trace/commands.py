"""``whitted render`` and ``whitted explain``: the tracer's subcommands.

Also the scene options every command that renders a scene shares
(:func:`add_scene_options`), each subcommand offering only the groups that
apply to it.  The commands are thin layers over :mod:`whitted.api`: every
check (options, scene, output paths) runs before the first ray.
"""

from __future__ import annotations

import argparse
import json
import sys

from whitted.errors import InputError

# The --accel names (whitted.accel.INTERSECTORS and COHERENCY_OPTIONS; a test
# keeps this help in step with them, so that --help need not import the structures).
ACCEL_HELP = ("how the first hit is found: auto (default: none up to 8 primitives; above, the compiled engine "
              "where numba is installed, else bvh), compiled, none (every ray against every object), bounds, bvh, "
              "grid, octree, kdtree; add +shadow-cache and/or +hit-cache for object coherency, e.g. bvh+shadow-cache")

# Groups of scene options; a subcommand asks for the groups that apply to it.
SCENE_OPTION_GROUPS = ("size", "depth", "stage", "tests", "accel", "aa", "shadows")


def add_scene_options(p: argparse.ArgumentParser, groups=SCENE_OPTION_GROUPS) -> None:
    """The scene file and the options that override its render settings."""
    p.add_argument("scene", help="scene file: .toml (the project's), .nff (Haines' NFF) or .xml (Mitsuba 3)")
    if "size" in groups:
        p.add_argument("--width", type=int, help="image width (overrides the scene; alone, keeps its aspect ratio)")
        p.add_argument("--height", type=int, help="image height (overrides the scene; alone, keeps its aspect ratio)")
    if "depth" in groups:
        p.add_argument("--max-depth", type=int, help="recursive levels below the eye ray (0 = local)")
        p.add_argument("--min-weight", type=float, help="accumulated-weight cut-off (lecture: 0.01 to 0.05)")
        p.add_argument("--tir-rule", choices=("mirror_ray", "merged"),
                       help="total internal reflection (classic model): the transmitted ray along the mirror "
                            "direction beside the reflected one (mirror_ray, the default), or one reflected ray "
                            "of weight coef_refl + coef_trans (merged, the SPD's rule)")
        p.add_argument("--ray-epsilon", choices=("float32", "float64"),
                       help="where secondary rays and feelers start: (1 + max|q|) x 1500 machine epsilons off "
                            "the surface, of float32 (the default, Mitsuba's) or float64 (the SPD rules')")
    if "stage" in groups:
        p.add_argument("--stage", choices=("local", "shadows", "full"),
                       help="the lecture's versions: local only, with shadow feelers, full recursive")
    if "tests" in groups:
        p.add_argument("--sphere-test", choices=("quadratic", "geometric"), help="ray-sphere routine")
        p.add_argument("--polygon-test", choices=("crossing", "angle_sum"), help="point-in-polygon test")
    if "accel" in groups:
        p.add_argument("--accel", metavar="NAME", help=ACCEL_HELP)
    if "aa" in groups:
        p.add_argument("--aa", default="none", metavar="MODE",
                       help="antialiasing: none, supersample:K[:jitter], corners, adaptive[:THRESHOLD[:DEPTH]], "
                            "between[:THRESHOLD[:DEPTH]]")
        p.add_argument("--seed", type=int, default=0, help="seed of the jittered and sampled modes (0 or more)")
    if "shadows" in groups:
        p.add_argument("--soft-shadows", choices=("none", "sampled", "fake"),
                       help="for lights with a radius: points on the sphere with a feeler each, or a faked penumbra")
        p.add_argument("--shadow-samples", type=int, help="points on a spherical light (sampled soft shadows)")
        p.add_argument("--transparent-shadows", action="store_true", default=None,
                       help="feelers pass through transmitting surfaces, attenuated by coef_trans (not physical); "
                            "with --soft-shadows fake they replace the penumbra (no penumbra is drawn)")


def option_name(name: str) -> str:
    """A setting's name as typed on the command line: max_depth -> --max-depth."""
    return "--" + name.replace("_", "-")


def scene_settings(args: argparse.Namespace) -> dict:
    """The render-setting overrides the command line gave (the api's keywords)."""
    from whitted.api import OVERRIDES

    return {name: getattr(args, name, None) for name in OVERRIDES}


def load_with_overrides(args: argparse.Namespace):
    """Load the scene named on the command line, with the overrides applied and checked."""
    from whitted.api import load, with_overrides

    seed = getattr(args, "seed", None)
    return with_overrides(load(args.scene), option_name, seed=seed, **scene_settings(args))


def antialiasing(args: argparse.Namespace):
    from whitted.api import antialiasing as parse

    return parse(getattr(args, "aa", "none"), getattr(args, "seed", 0) or 0)


def cmd_render(args: argparse.Namespace) -> int:
    from whitted.api import RenderJob, load
    from whitted.image_io import check_image_output, write_image

    # every check before the first ray: the outputs, the options, the scene
    check_image_output(args.output, "--output")
    if args.aa_map:
        check_image_output(args.aa_map, "--aa-map")
    if args.stats_json:
        from whitted.outputs import check_output_file

        check_output_file(args.stats_json, "--stats-json")
    job = RenderJob(load(args.scene), args.aa, args.seed, args.workers, stats=args.stats,
                    progress=sys.stderr.isatty(), option=option_name, **scene_settings(args))
    image, pattern, stats = job.run()
    image.save(args.output)
    if args.aa_map:
        from whitted.sampling.adaptive import sample_map

        write_image(args.aa_map, sample_map(pattern, image._linear))
    i = image.info
    print(f"wrote {args.output} ({i['width']}x{i['height']}, {i['model']} model, stage {i['stage']}, "
          f"max_depth {i['max_depth']}, aa {i['aa']}: {i['rays_per_pixel']:.4g} rays per pixel) in {i['seconds']:.2f} s")
    if args.stats:
        print(stats.report())
    if args.stats_json:
        with open(args.stats_json, "w") as f:
            json.dump(image.stats, f, indent=2)
    return 0


def cmd_explain(args: argparse.Namespace) -> int:
    from whitted.api import RayTree
    from whitted.trace.explain import explain_pixel

    if args.plot:
        from whitted.outputs import check_output_file

        check_output_file(args.plot, "--plot", (".png",))
    scene = load_with_overrides(args)
    row, col = args.pixel
    tree = RayTree(scene, explain_pixel(scene, row, col, antialiasing(args)))
    print(tree.explanation.text(numbered=True) if args.numbered else tree)
    if args.plot:
        tree.plot(args.plot)
        print(f"wrote {args.plot}")
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("render", help="render a scene to an image (.png, .exr, .npy)")
    add_scene_options(p)
    p.add_argument("-o", "--output", required=True, help="output image: .png (sRGB), .exr or .npy (linear)")
    p.add_argument("--stats", action="store_true", help="print rays by kind, tests and where the time went")
    p.add_argument("--stats-json", metavar="FILE", help="write the statistics as JSON")
    p.add_argument("--aa-map", metavar="FILE", help="also write a picture of where the rays went")
    p.add_argument("--workers", type=int, help="worker processes (default: all cores for 2^22 eye rays or more, such as 2048x2048, else "
                        "1, whose bundles share the cores in threads: starting workers takes about a second); any "
                        "number gives the same bytes")
    p.set_defaults(func=cmd_render)

    p = subparsers.add_parser("explain", help="print the ray tree of one pixel, step by step")
    add_scene_options(p)
    p.add_argument("--pixel", nargs=2, type=int, metavar=("ROW", "COL"), required=True,
                   help="the pixel to explain: row from the top, column from the left, both from 0")
    p.add_argument("--plot", metavar="PNG", help="draw the ray tree over a view of the scene")
    p.add_argument("--numbered", action="store_true", help="number the lines (as the walkthroughs' schematic trees do)")
    p.set_defaults(func=cmd_explain)
