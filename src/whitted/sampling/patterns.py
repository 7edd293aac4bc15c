"""Where the rays go through the virtual screen, and how they become pixels.

Lecture: "for (each pixel P of the virtual screen)" and "Anti-Aliasing and
Ray Tracing".  A :class:`SamplePattern` is a set of film positions (one ray
each) and a sparse reduction: each pixel is a weighted sum of some samples.
The renderer, ``explain`` and the Mitsuba harness all take a pattern, trace
its rays and reduce them, so any antialiasing scheme slots in as a new
pattern.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class SamplePattern:
    """Film positions (N, 2) in pixel units, and contributions: sample
    ``sample[k]`` adds ``weight[k]`` times its radiance to flat pixel
    ``pixel[k]`` (row * width + column)."""

    width: int
    height: int
    film_xy: np.ndarray
    pixel: np.ndarray
    sample: np.ndarray
    weight: np.ndarray
    name: str = "none"

    @property
    def ray_count(self) -> int:
        return len(self.film_xy)

    @property
    def rays_per_pixel(self) -> float:
        return self.ray_count / (self.width * self.height)

    def reduce(self, radiance: np.ndarray) -> np.ndarray:
        """Pixels (height, width, 3) from the radiance (N, 3) of the samples."""
        n_pixels = self.width * self.height
        image = np.empty((n_pixels, 3))
        for c in range(3):  # three colour channels, not rays
            image[:, c] = np.bincount(
                self.pixel, weights=self.weight * radiance[self.sample, c], minlength=n_pixels
            )
        return image.reshape(self.height, self.width, 3)


def pixel_centres(width: int, height: int) -> SamplePattern:
    """No antialiasing: one ray through the centre of each pixel (the contract)."""
    rows, cols = np.divmod(np.arange(width * height), width)
    film_xy = np.stack([cols + 0.5, rows + 0.5], axis=1).astype(np.float64)
    index = np.arange(width * height)
    return SamplePattern(width, height, film_xy, index, index, np.ones(width * height), "none")


def supersample(width: int, height: int, k: int, jitter: bool = False, seed: int = 0) -> SamplePattern:
    """Lecture: "go to 2k x 2k resolution, and then average groups of four":
    a k x k grid of rays in each pixel, averaged (k = 2 is the lecture's).
    With ``jitter`` each ray moves at random (seeded) within its grid cell."""
    if k < 1:
        raise ValueError("supersampling needs k >= 1")
    n_pixels = width * height
    rows, cols = np.divmod(np.arange(n_pixels), width)
    sub = np.arange(k * k)
    sy, sx = np.divmod(sub, k)
    if jitter:
        offsets = np.random.default_rng(seed).random((n_pixels, k * k, 2))
    else:
        offsets = np.full((n_pixels, k * k, 2), 0.5)
    x = cols[:, None] + (sx[None, :] + offsets[..., 0]) / k
    y = rows[:, None] + (sy[None, :] + offsets[..., 1]) / k
    film_xy = np.stack([x.ravel(), y.ravel()], axis=1)
    index = np.arange(n_pixels * k * k)
    name = f"supersample:{k}" + (":jitter" if jitter else "")
    return SamplePattern(width, height, film_xy, np.repeat(np.arange(n_pixels), k * k), index,
                         np.full(len(index), 1.0 / (k * k)), name)


def pixel_corners(width: int, height: int) -> SamplePattern:
    """Lecture: "run rays through the gaps between pixels, and then use the
    average of the 4 pixels": rays through the (W+1) x (H+1) pixel corners,
    each pixel the mean of its four corners -- n + m + 1 extra rays."""
    cy, cx = np.divmod(np.arange((width + 1) * (height + 1)), width + 1)
    film_xy = np.stack([cx, cy], axis=1).astype(np.float64)
    rows, cols = np.divmod(np.arange(width * height), width)
    corner = lambda i, j: i * (width + 1) + j
    samples = np.stack([corner(rows, cols), corner(rows, cols + 1),
                        corner(rows + 1, cols), corner(rows + 1, cols + 1)], axis=1)
    pixels = np.repeat(np.arange(width * height), 4)
    return SamplePattern(width, height, film_xy, pixels, samples.ravel(), np.full(pixels.size, 0.25), "corners")
