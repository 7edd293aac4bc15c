"""Synthetic linear images with known errors, for the grading tests.

``scene_image`` draws a small asymmetric "render": a shaded floor gradient,
three discs of different colours (one lit from the upper left) and a soft
shadow, analytically, so that a camera shift by whole pixels can be drawn
exactly, including the new content at the border.
"""

from __future__ import annotations

import numpy as np


def scene_image(height: int = 48, width: int = 48, dy: float = 0.0, dx: float = 0.0) -> np.ndarray:
    """A linear float64 (H, W, 3) image; (dy, dx) moves the camera by pixels."""
    y, x = np.mgrid[0:height, 0:width].astype(np.float64)
    y = (y + 0.5 + dy) / height
    x = (x + 0.5 + dx) / width
    image = np.empty((height, width, 3))
    # background: a vertical sky-to-floor gradient, asymmetric left to right
    image[..., 0] = 0.05 + 0.25 * y + 0.05 * x
    image[..., 1] = 0.06 + 0.20 * y
    image[..., 2] = 0.12 + 0.10 * (1 - y) + 0.04 * x
    # a soft shadow on the floor
    shadow = np.exp(-(((x - 0.62) / 0.16) ** 2 + ((y - 0.86) / 0.05) ** 2))
    image *= (1.0 - 0.7 * shadow)[..., None]
    discs = [  # centre x, centre y, radius, colour
        (0.30, 0.35, 0.17, (0.70, 0.15, 0.10)),
        (0.68, 0.55, 0.22, (0.15, 0.55, 0.20)),
        (0.80, 0.20, 0.09, (0.20, 0.25, 0.75)),
    ]
    for cx, cy, r, colour in discs:
        d2 = ((x - cx) ** 2 + (y - cy) ** 2) / r**2
        inside = d2 < 1.0
        # diffuse shading from the upper left, like a lit sphere
        nz = np.sqrt(np.clip(1.0 - d2, 0.0, 1.0))
        nx, ny = (x - cx) / r, (y - cy) / r
        lit = np.clip(-0.5 * nx - 0.5 * ny + 0.7 * nz, 0.0, None) + 0.08
        image[inside] = np.asarray(colour) * lit[inside][:, None]
    return image


def noisy_runs(image: np.ndarray, runs: int, sigma: float, seed: int) -> list[np.ndarray]:
    """``runs`` Monte Carlo-like renders of ``image``: unbiased, relative noise ``sigma``."""
    rng = np.random.default_rng(seed)
    return [image * (1.0 + sigma * rng.standard_normal(image.shape)) for _ in range(runs)]


COURSE_SIZE = 32
EXPECTED = {"ada": 5.0, "bob": 2.0, "cy": 3.0, "dee": 3.5}  # the scores of make_course's submissions


def make_course(root):
    """A small class under ``root``: refs/ (room 2 points, balls 3 points), points.toml, and
    four submissions in subs/ (good; one missing; one corrupt; one found in a subfolder and
    3 % too bright, a WARN).  Returns ``root``."""
    from whitted.image_io import write_image

    room = scene_image(COURSE_SIZE, COURSE_SIZE)
    balls = scene_image(COURSE_SIZE, COURSE_SIZE)[:, ::-1] * [0.8, 1.0, 1.2]
    refs = root / "refs"
    write_image(refs / "room.exr", room)
    write_image(refs / "balls.exr", balls)
    (refs / "balls.thresholds.toml").write_text("pixel_tolerance = 0.05\n")  # WARN, not FAIL, for 3 % brighter
    (root / "points.toml").write_text("default = 1\nwarn_credit = 0.5\n[scenes]\nroom = 2\nballs = 3\n")
    subs = root / "subs"
    write_image(subs / "ada" / "room.png", room)  # good: a PNG and an EXR
    write_image(subs / "ada" / "balls.exr", balls)
    write_image(subs / "bob" / "Room.EXR", room)  # names match ignoring case; balls is missing
    (subs / "cy").mkdir()
    (subs / "cy" / "room.exr").write_bytes(b"\x76\x2f\x31\x01 this is not an EXR")  # corrupt
    write_image(subs / "cy" / "balls.npy", balls)
    write_image(subs / "dee" / "hw3" / "room.exr", room)  # found in a subfolder
    write_image(subs / "dee" / "balls.exr", balls * 1.03)  # WARN: half of 3 points
    (subs / "dee" / "notes.txt").write_text("hello")
    return root


def run_command(argv: list[str]) -> int:
    """Run a ``whitted`` command line: through ``whitted.cli.main`` once the grading
    commands are wired into it, else through their own ``register`` and argparse
    (with the same InputError -> 2 rule as the CLI)."""
    import argparse

    from whitted import cli
    from whitted.errors import InputError

    if "whitted.grading.commands" in cli.COMMAND_MODULES:
        return cli.main(argv)
    from whitted.grading import commands

    parser = argparse.ArgumentParser(prog="whitted")
    commands.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        import sys

        print(f"whitted: {exc}", file=sys.stderr)
        return 2
