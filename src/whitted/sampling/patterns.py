"""Where the rays go through the virtual screen, and how they become pixels.

Lecture: "for (each pixel P of the virtual screen)" and "Anti-Aliasing and
Ray Tracing".  A :class:`SamplePattern` is a set of film positions (one ray
each) and a sparse reduction: each pixel is a weighted sum of some samples.
The renderer, ``explain`` and the Mitsuba harness all take a pattern, trace
its rays and reduce them, so any antialiasing scheme slots in as a new
pattern.  Only pixel centres exist yet.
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

    def samples_of_pixel(self, row: int, col: int) -> np.ndarray:
        """Indices of the samples that contribute to one pixel (for ``explain``)."""
        return self.sample[self.pixel == row * self.width + col]


def pixel_centres(width: int, height: int) -> SamplePattern:
    """No antialiasing: one ray through the centre of each pixel (the contract)."""
    rows, cols = np.divmod(np.arange(width * height), width)
    film_xy = np.stack([cols + 0.5, rows + 0.5], axis=1).astype(np.float64)
    index = np.arange(width * height)
    return SamplePattern(width, height, film_xy, index, index, np.ones(width * height), "none")
