"""``whitted stages``: the walkthrough's contact sheet."""

from __future__ import annotations

import argparse
from pathlib import Path

from whitted.errors import InputError


def cmd_stages(args: argparse.Namespace) -> int:
    from PIL import Image

    from whitted.lectures.stages import stages
    from whitted.trace.commands import load_with_overrides

    if Path(args.output).suffix.lower() != ".png":
        raise InputError("the contact sheet is a picture: give a .png output", args.output)
    scene = load_with_overrides(args)
    if args.width is None and args.height is None:
        aspect = scene.settings.height / scene.settings.width
        scene.settings.width, scene.settings.height = 200, max(1, round(200 * aspect))
    sheet = stages(scene, args.max_depth)
    Path(args.output).parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(sheet).save(args.output)
    print(f"wrote {args.output}")
    return 0


def register(subparsers) -> None:
    from whitted.trace.commands import add_scene_options

    p = subparsers.add_parser("stages", help="a labelled contact sheet of the lecture's steps for one scene")
    add_scene_options(p)
    p.add_argument("-o", "--output", required=True, help="the sheet, a .png")
    p.set_defaults(func=cmd_stages)
