"""A small fixed-function rasterizer (lecture, first part: the OpenGL
pipeline), and its equivalence with the local ray caster.

"This is the local non-recursive version which simply stops upon the first
intersection and does not take into account shadows or other effects. Note
this will render the same thing as the basic implementation of OpenGL's
rendering pipeline."  :func:`rasterize` is that pipeline; with a fine
enough tessellation its image approaches ``render(scene)`` with ``stage =
"local"`` (see :mod:`whitted.raster.equivalence`).

The stages, one module each:

* :mod:`~whitted.raster.tessellate` -- shapes to triangles
* :mod:`~whitted.raster.transform` -- modelview, projection, viewport
* :mod:`~whitted.raster.clip` -- clipping in homogeneous coordinates
* :mod:`~whitted.raster.rasterizer` -- triangles to fragments
* :mod:`~whitted.raster.shading` -- texturing and per-fragment Phong shading
* :mod:`~whitted.raster.fragment_ops` -- scissor, alpha, stencil, depth, blending
* :mod:`~whitted.raster.pipeline` -- draw calls and whole scenes
* :mod:`~whitted.raster.equivalence` -- against the local ray caster
* :mod:`~whitted.raster.commands` -- ``whitted raster SCENE -o OUT``

Quick use::

    from whitted.raster import rasterize
    image = rasterize(scene, tessellation=64)            # (H, W, 3), like render() with stage "local"
    image = rasterize(scene, 32, scissor=ScissorState(True, (0, 0, 100, 80)))

Multi-pass (stencil masks, blending) with :func:`prepare`, :func:`draw` and
the state classes; see ``tests/raster/test_raster_masks.py``.
"""

from whitted.raster.fragment_ops import (
    FragmentCounts, alpha_test, blend, blend_factor, compare, depth_test, process_fragments, scissor_test,
    stencil_op, stencil_test, stencil_write,
)
from whitted.raster.framebuffer import Framebuffer
from whitted.raster.pipeline import RasterScene, draw, generate_fragments, prepare, rasterize
from whitted.raster.shading import ConstantShader, PhongShader
from whitted.raster.state import AlphaState, BlendState, DepthState, PipelineState, ScissorState, StencilState
from whitted.raster.tessellate import TriangleMesh, tessellate_scene

__all__ = [
    "AlphaState", "BlendState", "ConstantShader", "DepthState", "FragmentCounts", "Framebuffer", "PhongShader",
    "PipelineState", "RasterScene", "ScissorState", "StencilState", "TriangleMesh", "alpha_test", "blend",
    "blend_factor", "compare", "depth_test", "draw", "generate_fragments", "prepare", "process_fragments",
    "rasterize", "scissor_test", "stencil_op", "stencil_test", "stencil_write", "tessellate_scene",
]
