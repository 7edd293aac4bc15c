"""The fixed-function pipeline's switches and settings (OpenGL 1.x state).

Every per-fragment operation of the lecture ("Scissor test, Alpha test,
Stencil test, Depth test, followed by Blending") is switched on and off and
configured as in the fixed-function API; the names follow OpenGL, in lower
case and without the ``GL_`` prefix (``"GL_LEQUAL"``, ``"LEQUAL"`` and
``"lequal"`` are all accepted):

=================  ===========================================  ==========================
operation          OpenGL call                                  here
=================  ===========================================  ==========================
scissor test       glEnable(GL_SCISSOR_TEST), glScissor         :class:`ScissorState`
alpha test         glEnable(GL_ALPHA_TEST), glAlphaFunc         :class:`AlphaState`
stencil test       glEnable(GL_STENCIL_TEST), glStencilFunc,    :class:`StencilState`
                   glStencilOp, glStencilMask, glClearStencil
depth test         glEnable(GL_DEPTH_TEST), glDepthFunc,        :class:`DepthState`
                   glDepthMask, glClearDepth
blending           glEnable(GL_BLEND), glBlendFunc(Separate),   :class:`BlendState`
                   glBlendEquation(Separate), glBlendColor
colour write mask  glColorMask                                  ``PipelineState.color_mask``
face culling       glEnable(GL_CULL_FACE), glCullFace,          ``PipelineState.cull_face``,
                   glFrontFace                                  ``front_face``
viewport           glViewport, glDepthRange                     ``viewport``, ``depth_range``
transforms         glMatrixMode(GL_MODELVIEW / GL_PROJECTION)   ``modelview``, ``projection``
=================  ===========================================  ==========================

Window coordinates are OpenGL's: x to the right, y *up* from the bottom
edge, pixel (x, y) covering [x, x+1) x [y, y+1) with its centre at
(x + 0.5, y + 0.5).  The scissor box and the viewport are given in them.
The framebuffer's picture (:meth:`whitted.raster.framebuffer.Framebuffer.image`)
is turned the other way up into the rendering contract's row 0 at the top.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

COMPARE_FUNCS = ("never", "less", "equal", "lequal", "greater", "notequal", "gequal", "always")
STENCIL_OPS = ("keep", "zero", "replace", "incr", "incr_wrap", "decr", "decr_wrap", "invert")
BLEND_FACTORS = (
    "zero", "one",
    "src_color", "one_minus_src_color", "dst_color", "one_minus_dst_color",
    "src_alpha", "one_minus_src_alpha", "dst_alpha", "one_minus_dst_alpha",
    "constant_color", "one_minus_constant_color", "constant_alpha", "one_minus_constant_alpha",
    "src_alpha_saturate",
)
BLEND_EQUATIONS = ("func_add", "func_subtract", "func_reverse_subtract", "min", "max")
CULL_FACES = ("none", "front", "back", "front_and_back")
FRONT_FACES = ("ccw", "cw")


def gl_name(value: str, allowed: tuple[str, ...], what: str) -> str:
    """``"GL_ONE_MINUS_SRC_ALPHA"`` -> ``"one_minus_src_alpha"``; a clear error
    for a name that is not one of ``allowed``."""
    name = str(value).strip().lower()
    if name.startswith("gl_"):
        name = name[3:]
    if what == "blend equation" and name in ("add", "subtract", "reverse_subtract"):
        name = "func_" + name
    if name not in allowed:
        raise ValueError(f"unknown {what} {value!r}; choose from {', '.join(allowed)}")
    return name


@dataclass
class ScissorState:
    """glScissor(x, y, width, height): fragments outside the box are discarded.
    The box is in window coordinates (y up from the bottom edge)."""

    enabled: bool = False
    box: tuple[int, int, int, int] = (0, 0, 0, 0)


@dataclass
class AlphaState:
    """glAlphaFunc(func, ref): a fragment passes when ``alpha func ref``."""

    enabled: bool = False
    func: str = "always"
    ref: float = 0.0

    def __post_init__(self):
        self.func = gl_name(self.func, COMPARE_FUNCS, "comparison function")


@dataclass
class StencilState:
    """glStencilFunc(func, ref, mask), glStencilOp(sfail, dpfail, dppass),
    glStencilMask(write_mask).  A fragment passes when
    ``(ref & mask) func (stencil & mask)``; ``sfail`` is applied where the
    stencil test fails, ``dpfail`` where it passes but the depth test fails,
    ``dppass`` where both pass (or the depth test is off).  ``bits`` is the
    depth of the stencil buffer (8 by default, as on most hardware)."""

    enabled: bool = False
    func: str = "always"
    ref: int = 0
    mask: int = 0xFF
    sfail: str = "keep"
    dpfail: str = "keep"
    dppass: str = "keep"
    write_mask: int = 0xFF
    bits: int = 8

    def __post_init__(self):
        self.func = gl_name(self.func, COMPARE_FUNCS, "comparison function")
        for name in ("sfail", "dpfail", "dppass"):
            setattr(self, name, gl_name(getattr(self, name), STENCIL_OPS, "stencil operation"))
        if not 1 <= self.bits <= 31:
            raise ValueError(f"stencil bits must be between 1 and 31, got {self.bits}")


@dataclass
class DepthState:
    """glDepthFunc(func), glDepthMask(write).  A fragment passes when
    ``z func stored``.  As in OpenGL, the depth buffer is written only when
    the test is enabled and ``write`` is on."""

    enabled: bool = False
    func: str = "less"
    write: bool = True

    def __post_init__(self):
        self.func = gl_name(self.func, COMPARE_FUNCS, "comparison function")


@dataclass
class BlendState:
    """glBlendFuncSeparate(src_rgb, dst_rgb, src_alpha, dst_alpha),
    glBlendEquationSeparate(equation, equation_alpha), glBlendColor(color).
    ``src_alpha``/``dst_alpha``/``equation_alpha`` default to the RGB ones
    (plain glBlendFunc / glBlendEquation)."""

    enabled: bool = False
    src_rgb: str = "one"
    dst_rgb: str = "zero"
    src_alpha: str | None = None
    dst_alpha: str | None = None
    equation: str = "func_add"
    equation_alpha: str | None = None
    color: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    def __post_init__(self):
        self.src_rgb = gl_name(self.src_rgb, BLEND_FACTORS, "blend factor")
        self.dst_rgb = gl_name(self.dst_rgb, BLEND_FACTORS, "blend factor")
        self.src_alpha = self.src_rgb if self.src_alpha is None else gl_name(self.src_alpha, BLEND_FACTORS, "blend factor")
        self.dst_alpha = self.dst_rgb if self.dst_alpha is None else gl_name(self.dst_alpha, BLEND_FACTORS, "blend factor")
        self.equation = gl_name(self.equation, BLEND_EQUATIONS, "blend equation")
        self.equation_alpha = (self.equation if self.equation_alpha is None
                               else gl_name(self.equation_alpha, BLEND_EQUATIONS, "blend equation"))


def _identity() -> np.ndarray:
    return np.eye(4)


@dataclass
class PipelineState:
    """Everything a draw call reads.  ``viewport`` None means the whole
    framebuffer; matrices are 4x4, column vectors (``clip = P @ MV @ v``)."""

    modelview: np.ndarray = field(default_factory=_identity)
    projection: np.ndarray = field(default_factory=_identity)
    viewport: tuple[int, int, int, int] | None = None
    depth_range: tuple[float, float] = (0.0, 1.0)
    cull_face: str = "none"
    front_face: str = "ccw"
    scissor: ScissorState = field(default_factory=ScissorState)
    alpha: AlphaState = field(default_factory=AlphaState)
    stencil: StencilState = field(default_factory=StencilState)
    depth: DepthState = field(default_factory=DepthState)
    blend: BlendState = field(default_factory=BlendState)
    color_mask: tuple[bool, bool, bool, bool] = (True, True, True, True)

    def __post_init__(self):
        self.cull_face = gl_name(self.cull_face, CULL_FACES, "cull face")
        self.front_face = gl_name(self.front_face, FRONT_FACES, "front face")
        self.modelview = np.asarray(self.modelview, dtype=np.float64)
        self.projection = np.asarray(self.projection, dtype=np.float64)
        if self.modelview.shape != (4, 4) or self.projection.shape != (4, 4):
            raise ValueError("the modelview and projection matrices must be 4x4")
