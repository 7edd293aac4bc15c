"""The framebuffer: colour (RGBA), depth and stencil buffers, one value per pixel.

Stored the OpenGL way, row 0 at the *bottom* (window y up), indexed
``[y, x]``.  Values are float64 and are neither clamped nor quantised (the
rendering contract's linear, unclamped image); the stencil buffer holds
integers of ``stencil_bits`` bits.  :meth:`Framebuffer.image` gives the
contract's picture: (height, width, 3), row 0 at the top.
"""

from __future__ import annotations

import numpy as np


class Framebuffer:
    def __init__(self, width: int, height: int, stencil_bits: int = 8,
                 clear_color=(0.0, 0.0, 0.0, 0.0), clear_depth: float = 1.0, clear_stencil: int = 0):
        if width < 1 or height < 1:
            raise ValueError(f"a framebuffer needs at least one pixel, got {width}x{height}")
        self.width, self.height = int(width), int(height)
        self.stencil_bits = int(stencil_bits)
        self.color = np.zeros((self.height, self.width, 4))
        self.depth = np.zeros((self.height, self.width))
        self.stencil = np.zeros((self.height, self.width), dtype=np.int64)
        self.clear(clear_color, clear_depth, clear_stencil)

    def clear(self, color=None, depth: float | None = None, stencil: int | None = None) -> None:
        """glClear of the buffers whose clear value is given (glClearColor,
        glClearDepth, glClearStencil)."""
        if color is not None:
            c = np.asarray(color, dtype=np.float64).reshape(-1)
            self.color[...] = np.concatenate([c, [1.0]])[:4] if len(c) == 3 else c
        if depth is not None:
            self.depth[...] = float(np.clip(depth, 0.0, 1.0))
        if stencil is not None:
            self.stencil[...] = int(stencil) & ((1 << self.stencil_bits) - 1)

    # flat views, indexed by pixel = y * width + x
    @property
    def color_flat(self) -> np.ndarray:
        return self.color.reshape(-1, 4)

    @property
    def depth_flat(self) -> np.ndarray:
        return self.depth.reshape(-1)

    @property
    def stencil_flat(self) -> np.ndarray:
        return self.stencil.reshape(-1)

    def image(self) -> np.ndarray:
        """The colour buffer as the contract's image: (H, W, 3), row 0 at the top."""
        return self.color[::-1, :, :3].copy()

    def depth_image(self) -> np.ndarray:
        """The depth buffer, (H, W), row 0 at the top."""
        return self.depth[::-1].copy()

    def stencil_image(self) -> np.ndarray:
        """The stencil buffer, (H, W), row 0 at the top."""
        return self.stencil[::-1].copy()
