"""Adaptive sampling (lecture: "detect when the colors of two adjacent rays
differ by more than some threshold, and then whenever this occurs generate a
new ray between the two current rays.  This will continue recursively to a
user specified depth").

It starts from the rays through the pixel corners.  A square cell (at first
a whole pixel) whose two adjacent corners differ by more than the threshold
(largest RGB channel) is split into four: new rays through the midpoints of
its edges and its centre.  Cells are split level by level, all cells of a
level at once, to ``depth`` levels.  A pixel is the area-weighted mean of
its cells, each cell the mean of its four corners, so with an infinite
threshold it is exactly the corner pattern.

Rays are shared between neighbouring cells and pixels: every film position
is a multiple of 1 / 2^depth and is traced once.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from whitted.sampling.patterns import SamplePattern


def adaptive(width: int, height: int, trace: Callable[[np.ndarray], np.ndarray],
             threshold: float = 0.1, depth: int = 2) -> tuple[SamplePattern, np.ndarray]:
    """The adaptive pattern and the radiance of its rays.  ``trace(film_xy)``
    returns the radiance (N, 3) of the rays through film positions (N, 2)."""
    scale = 2**depth  # film positions on the finest grid are integers / scale
    stride = width * scale + 1

    keys = np.empty(0, dtype=np.int64)  # sorted grid keys of the rays traced so far
    key_order = np.empty(0, dtype=np.int64)  # sample index of each sorted key
    film = np.empty((0, 2))
    radiance = np.empty((0, 3))

    def samples_at(gx: np.ndarray, gy: np.ndarray) -> np.ndarray:
        """Sample indices at grid points, tracing the ones not traced yet."""
        nonlocal keys, key_order, film, radiance
        k = gy.astype(np.int64) * stride + gx.astype(np.int64)
        new = np.unique(k[~_contains(keys, k)])
        if len(new):
            xy = np.stack([new % stride, new // stride], axis=1) / scale
            start = len(film)
            film = np.concatenate([film, xy])
            radiance = np.concatenate([radiance, trace(xy)])
            keys = np.concatenate([keys, new])
            key_order = np.concatenate([key_order, np.arange(start, start + len(new))])
            order = np.argsort(keys, kind="stable")
            keys, key_order = keys[order], key_order[order]
        return key_order[np.searchsorted(keys, k)]

    # cells: owning pixel, top-left corner on the fine grid, side on the fine grid
    rows, cols = np.divmod(np.arange(width * height), width)
    pixel, gx, gy = np.arange(width * height), cols * scale, rows * scale
    side = scale
    out_pixel, out_sample, out_weight = [], [], []
    for level in range(depth + 1):  # levels of subdivision, not rays
        corners = np.stack([samples_at(gx, gy), samples_at(gx + side, gy),
                            samples_at(gx, gy + side), samples_at(gx + side, gy + side)], axis=1)
        c = radiance[corners]  # (cells, 4 corners, 3)
        # adjacent corners: top, bottom, left, right edges
        differ = np.max(np.abs(np.stack([c[:, 0] - c[:, 1], c[:, 2] - c[:, 3],
                                         c[:, 0] - c[:, 2], c[:, 1] - c[:, 3]], axis=1)), axis=(1, 2))
        split = (differ > threshold) if level < depth else np.zeros(len(pixel), bool)
        keep = ~split
        area = (side / scale) ** 2  # the cell's share of its pixel
        out_pixel.append(np.repeat(pixel[keep], 4))
        out_sample.append(corners[keep].ravel())
        out_weight.append(np.full(4 * int(keep.sum()), area / 4.0))
        # the four children of each split cell
        half = side // 2
        p, x, y = pixel[split], gx[split], gy[split]
        pixel = np.concatenate([p, p, p, p])
        gx = np.concatenate([x, x + half, x, x + half])
        gy = np.concatenate([y, y, y + half, y + half])
        side = half
        if len(pixel) == 0:
            break
    pattern = SamplePattern(width, height, film, np.concatenate(out_pixel), np.concatenate(out_sample),
                            np.concatenate(out_weight), f"adaptive:{threshold:g}:{depth}")
    return pattern, radiance


def _contains(sorted_keys: np.ndarray, k: np.ndarray) -> np.ndarray:
    if len(sorted_keys) == 0:
        return np.zeros(len(k), bool)
    i = np.minimum(np.searchsorted(sorted_keys, k), len(sorted_keys) - 1)
    return sorted_keys[i] == k


def sample_map(pattern: SamplePattern, image: np.ndarray | None = None, zoom: int = 4) -> np.ndarray:
    """A picture of where the rays went: each ray a white dot on the image
    (dimmed), magnified ``zoom`` times."""
    h, w = pattern.height * zoom, pattern.width * zoom
    if image is None:
        canvas = np.zeros((h, w, 3))
    else:
        canvas = 0.35 * np.clip(np.repeat(np.repeat(image, zoom, axis=0), zoom, axis=1), 0, 1)
    x = np.clip(np.round(pattern.film_xy[:, 0] * zoom).astype(int), 0, w - 1)
    y = np.clip(np.round(pattern.film_xy[:, 1] * zoom).astype(int), 0, h - 1)
    canvas[y, x] = 1.0
    return canvas
