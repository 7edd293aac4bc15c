"""The per-fragment operations (lecture: "Per-Fragment Ops ... 4 tests in
order: Scissor test, Alpha test, Stencil test, Depth test, followed by
Blending").

A *fragment* is a raster pixel with colour data and a z value.  Each
operation is a function of arrays of fragments (and the buffer values at
their pixels), so a million fragments are tested at once:

* :func:`scissor_test` -- inside the scissor box?
* :func:`alpha_test` -- ``alpha func ref``
* :func:`stencil_test` -- ``(ref & mask) func (stencil & mask)``, and
  :func:`stencil_op` / :func:`stencil_write` for glStencilOp and glStencilMask
* :func:`depth_test` -- ``z func stored z``
* :func:`blend` -- glBlendFuncSeparate / glBlendEquationSeparate, with
  :func:`blend_factor` the table of OpenGL's blend factors

:func:`process_fragments` runs them in the lecture's order on fragments in
submission order, against a :class:`~whitted.raster.framebuffer.Framebuffer`.
The outcome is exactly OpenGL's, where each fragment sees the buffers as
every earlier fragment left them, yet nothing loops over fragments: the
fragments are dealt into *layers*, the k-th fragment of every pixel into
layer k, so that no two fragments of a layer share a pixel; the layers are
processed in turn, each one at once (as many rounds as the deepest pixel has
fragments).

The framebuffer is floating point: no clamping of colours to [0, 1] (as
with ARB_color_buffer_float), so blending works on the linear, unclamped
values of the rendering contract.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from whitted.raster.state import (
    BLEND_FACTORS, COMPARE_FUNCS, STENCIL_OPS, BlendState, PipelineState, gl_name,
)

# ---------------------------------------------------------------------------
# Comparison functions (glAlphaFunc, glStencilFunc, glDepthFunc)
# ---------------------------------------------------------------------------


def compare(func: str, a, b) -> np.ndarray:
    """OpenGL's comparison ``a func b``, elementwise: never, less, equal,
    lequal, greater, notequal, gequal, always."""
    func = gl_name(func, COMPARE_FUNCS, "comparison function")
    a, b = np.asarray(a), np.asarray(b)
    shape = np.broadcast_shapes(a.shape, b.shape)
    if func == "never":
        return np.zeros(shape, dtype=bool)
    if func == "always":
        return np.ones(shape, dtype=bool)
    op = {"less": np.less, "equal": np.equal, "lequal": np.less_equal, "greater": np.greater,
          "notequal": np.not_equal, "gequal": np.greater_equal}[func]
    return np.broadcast_to(op(a, b), shape).copy()


# ---------------------------------------------------------------------------
# The four tests
# ---------------------------------------------------------------------------


def scissor_test(x, y, box) -> np.ndarray:
    """glScissor(bx, by, w, h): pixel (x, y) passes when bx <= x < bx + w and
    by <= y < by + h (window coordinates, y up)."""
    bx, by, bw, bh = (int(v) for v in box)
    if bw < 0 or bh < 0:
        raise ValueError(f"the scissor box needs a width and height >= 0, got {box}")
    x, y = np.asarray(x), np.asarray(y)
    return (x >= bx) & (x < bx + bw) & (y >= by) & (y < by + bh)


def alpha_test(alpha, func: str, ref: float) -> np.ndarray:
    """glAlphaFunc(func, ref): the fragment passes when ``alpha func ref``;
    ``ref`` is clamped to [0, 1] as OpenGL does."""
    return compare(func, np.asarray(alpha, dtype=np.float64), float(np.clip(ref, 0.0, 1.0)))


def _bits_mask(bits: int) -> int:
    return (1 << int(bits)) - 1


def stencil_test(stencil, func: str, ref: int, mask: int, bits: int = 8) -> np.ndarray:
    """glStencilFunc(func, ref, mask): the fragment passes when
    ``(ref & mask) func (stencil & mask)`` -- the reference on the left.
    ``ref`` is clamped to [0, 2^bits - 1]."""
    top = _bits_mask(bits)
    ref = min(max(int(ref), 0), top)
    mask = int(mask) & top
    return compare(func, ref & mask, np.asarray(stencil, dtype=np.int64) & mask)


def stencil_op(stencil, op: str, ref: int, bits: int = 8) -> np.ndarray:
    """The value glStencilOp's ``op`` computes from the stored ``stencil``:
    keep, zero, replace (by ref), incr / decr (clamped to [0, 2^bits - 1]),
    incr_wrap / decr_wrap (modulo 2^bits), invert (bitwise).  The write mask
    is applied by :func:`stencil_write`."""
    op = gl_name(op, STENCIL_OPS, "stencil operation")
    s = np.asarray(stencil, dtype=np.int64)
    top = _bits_mask(bits)
    if op == "keep":
        return s.copy()
    if op == "zero":
        return np.zeros_like(s)
    if op == "replace":
        return np.full_like(s, min(max(int(ref), 0), top))
    if op == "incr":
        return np.minimum(s + 1, top)
    if op == "decr":
        return np.maximum(s - 1, 0)
    if op == "incr_wrap":
        return (s + 1) & top
    if op == "decr_wrap":
        return (s - 1) & top
    return ~s & top  # invert


def stencil_write(stored, new, write_mask: int, bits: int = 8) -> np.ndarray:
    """glStencilMask(write_mask): only the bits set in the mask are written:
    ``(stored & ~mask) | (new & mask)``."""
    m = int(write_mask) & _bits_mask(bits)
    stored = np.asarray(stored, dtype=np.int64)
    return (stored & ~m & _bits_mask(bits)) | (np.asarray(new, dtype=np.int64) & m)


def depth_test(z, stored, func: str) -> np.ndarray:
    """glDepthFunc(func): the fragment passes when ``z func stored``."""
    return compare(func, np.asarray(z, dtype=np.float64), np.asarray(stored, dtype=np.float64))


# ---------------------------------------------------------------------------
# Blending
# ---------------------------------------------------------------------------


def blend_factor(name: str, src: np.ndarray, dst: np.ndarray, constant) -> np.ndarray:
    """OpenGL's blend factor table: (n, 4) factors, the first three the RGB
    factor and the last the alpha factor of ``name``, for source and
    destination colours src, dst (n, 4) and the constant colour (4,)."""
    name = gl_name(name, BLEND_FACTORS, "blend factor")
    src, dst = np.asarray(src, dtype=np.float64), np.asarray(dst, dtype=np.float64)
    c = np.broadcast_to(np.asarray(constant, dtype=np.float64), src.shape)
    one = np.ones_like(src)
    if name == "zero":
        return np.zeros_like(src)
    if name == "one":
        return one
    if name == "src_alpha_saturate":
        f = np.minimum(src[:, 3], 1.0 - dst[:, 3])
        return np.stack([f, f, f, np.ones_like(f)], axis=1)
    inverse = name.startswith("one_minus_")
    base = name[len("one_minus_"):] if inverse else name
    which, kind = base.rsplit("_", 1)  # ("src" | "dst" | "constant", "color" | "alpha")
    colour = {"src": src, "dst": dst, "constant": c}[which]
    f = colour.copy() if kind == "color" else np.repeat(colour[:, 3:4], 4, axis=1)
    return one - f if inverse else f


def _equation(name: str, s: np.ndarray, d: np.ndarray, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """s, d: the weighted source and destination; src, dst: the unweighted
    colours (min and max ignore the factors, as in OpenGL)."""
    if name == "func_add":
        return s + d
    if name == "func_subtract":
        return s - d
    if name == "func_reverse_subtract":
        return d - s
    if name == "min":
        return np.minimum(src, dst)
    return np.maximum(src, dst)


def blend(src, dst, state: BlendState | None = None, **kwargs) -> np.ndarray:
    """Blend source fragments src (n, 4) over the colours dst (n, 4) in the
    framebuffer: ``rgb = eq(S_rgb * src, D_rgb * dst)``, ``a = eq_a(S_a * src_a,
    D_a * dst_a)`` with the factors of :func:`blend_factor`.  ``state`` or
    keywords of :class:`~whitted.raster.state.BlendState`
    (``blend(src, dst, src_rgb="src_alpha", dst_rgb="one_minus_src_alpha")``)."""
    if state is None:
        state = BlendState(enabled=True, **kwargs)
    src = np.asarray(src, dtype=np.float64).reshape(-1, 4)
    dst = np.asarray(dst, dtype=np.float64).reshape(-1, 4)
    constant = state.color
    out = np.empty_like(src)
    s_rgb = blend_factor(state.src_rgb, src, dst, constant)[:, :3] * src[:, :3]
    d_rgb = blend_factor(state.dst_rgb, src, dst, constant)[:, :3] * dst[:, :3]
    out[:, :3] = _equation(state.equation, s_rgb, d_rgb, src[:, :3], dst[:, :3])
    s_a = blend_factor(state.src_alpha, src, dst, constant)[:, 3] * src[:, 3]
    d_a = blend_factor(state.dst_alpha, src, dst, constant)[:, 3] * dst[:, 3]
    out[:, 3] = _equation(state.equation_alpha, s_a, d_a, src[:, 3], dst[:, 3])
    return out


# ---------------------------------------------------------------------------
# All of them, in order, on a stream of fragments
# ---------------------------------------------------------------------------


@dataclass
class FragmentCounts:
    """What became of the fragments of one call: how many each test
    discarded, and how many reached the colour buffer (or, with the colour
    mask all off, survived every test)."""

    submitted: int = 0
    outside: int = 0  # not on the framebuffer (pixel ownership)
    scissor: int = 0
    alpha: int = 0
    stencil: int = 0
    depth: int = 0
    passed: int = 0
    layers: int = 0

    def add(self, other: "FragmentCounts") -> None:
        for name in ("submitted", "outside", "scissor", "alpha", "stencil", "depth", "passed"):
            setattr(self, name, getattr(self, name) + getattr(other, name))
        self.layers = max(self.layers, other.layers)


def layers_of(pixels: np.ndarray) -> list[np.ndarray]:
    """Deal fragments (their pixel numbers, in submission order) into layers:
    layer k holds the k-th fragment of every pixel that has one, so no two
    fragments in a layer share a pixel.  Returns the fragment indices of
    each layer."""
    n = len(pixels)
    if n == 0:
        return []
    order = np.argsort(pixels, kind="stable")  # by pixel, submission order within each
    sp = pixels[order]
    first = np.ones(n, dtype=bool)
    first[1:] = sp[1:] != sp[:-1]
    start = np.maximum.accumulate(np.where(first, np.arange(n), 0))
    rank = np.arange(n) - start
    by_rank = np.argsort(rank, kind="stable")
    counts = np.bincount(rank)
    return np.split(order[by_rank], np.cumsum(counts)[:-1])


def process_fragments(fb, x, y, z, state: PipelineState, rgba: np.ndarray | None = None, *,
                      alpha: np.ndarray | None = None,
                      shade: Callable[[np.ndarray], np.ndarray] | None = None) -> FragmentCounts:
    """Run the per-fragment operations on fragments at window pixels (x, y)
    with window depth z, in submission order, updating the framebuffer
    ``fb`` as OpenGL would.

    Colours come either as ``rgba`` (n, 4), or from ``shade(indices) ->
    (k, 4)``, called only for fragments whose colour is needed (deferred
    shading: with blending off, only for the last fragment written at each
    pixel).  ``alpha`` (n,) is what the alpha test reads; it defaults to the
    colours' alpha.

    Order: pixel ownership (on the framebuffer), scissor test, alpha test,
    stencil test (sfail), depth test (dpfail / dppass; the depth buffer is
    written when the test is on and ``depth.write``), then blending and the
    colour write mask."""
    x = np.asarray(x, dtype=np.int64).reshape(-1)
    y = np.asarray(y, dtype=np.int64).reshape(-1)
    z = np.asarray(z, dtype=np.float64).reshape(-1)
    n = len(x)
    counts = FragmentCounts(submitted=n)
    if rgba is None and shade is None:
        raise ValueError("give the fragments' colours (rgba) or a shade function")
    if rgba is not None:
        rgba = np.asarray(rgba, dtype=np.float64).reshape(n, 4)
        shade = lambda idx: rgba[idx]  # noqa: E731
    if state.alpha.enabled and alpha is None:
        alpha = shade(np.arange(n))[:, 3]
    alpha = None if alpha is None else np.broadcast_to(np.asarray(alpha, dtype=np.float64), (n,))

    on_buffer = (x >= 0) & (x < fb.width) & (y >= 0) & (y < fb.height)
    counts.outside = int(n - on_buffer.sum())
    pixel = np.where(on_buffer, y * fb.width + x, -1)
    keep = np.flatnonzero(on_buffer)

    st, dp, bl = state.stencil, state.depth, state.blend
    color_mask = np.asarray(state.color_mask, dtype=bool)
    writes_color = bool(color_mask.any())
    # with blending off and whole-pixel writes, a pixel's colour is that of the
    # last fragment to pass: shade only those, at the end
    deferred = writes_color and not bl.enabled and bool(color_mask.all())
    writer = np.full(fb.width * fb.height, -1, dtype=np.int64) if deferred else None
    colour, depth, stencil = fb.color_flat, fb.depth_flat, fb.stencil_flat
    bits = fb.stencil_bits

    layers = layers_of(pixel[keep])
    counts.layers = len(layers)
    for layer in layers:
        f = keep[layer]  # fragments, each at a different pixel
        p = pixel[f]
        alive = np.ones(len(f), dtype=bool)
        # 1. scissor test
        if state.scissor.enabled:
            ok = scissor_test(x[f], y[f], state.scissor.box)
            counts.scissor += int((alive & ~ok).sum())
            alive &= ok
        # 2. alpha test
        if state.alpha.enabled:
            ok = alpha_test(alpha[f], state.alpha.func, state.alpha.ref)
            counts.alpha += int((alive & ~ok).sum())
            alive &= ok
        # 3. stencil test
        if st.enabled:
            stored = stencil[p]
            ok = stencil_test(stored, st.func, st.ref, st.mask, bits)
            failed = alive & ~ok
            counts.stencil += int(failed.sum())
            if st.sfail != "keep" and failed.any():
                new = stencil_op(stored[failed], st.sfail, st.ref, bits)
                stencil[p[failed]] = stencil_write(stored[failed], new, st.write_mask, bits)
            alive &= ok
        # 4. depth test
        if dp.enabled:
            ok = depth_test(z[f], depth[p], dp.func)
        else:
            ok = np.ones(len(f), dtype=bool)
        if st.enabled:
            for op, sel in ((st.dpfail, alive & ~ok), (st.dppass, alive & ok)):
                if op != "keep" and sel.any():
                    stored = stencil[p[sel]]
                    stencil[p[sel]] = stencil_write(stored, stencil_op(stored, op, st.ref, bits), st.write_mask, bits)
        counts.depth += int((alive & ~ok).sum())
        alive &= ok
        if dp.enabled and dp.write:
            depth[p[alive]] = z[f[alive]]
        counts.passed += int(alive.sum())
        # 5. blending, then the colour write
        if not writes_color or not alive.any():
            continue
        f, p = f[alive], p[alive]
        if deferred:
            writer[p] = f
            continue
        src = np.asarray(shade(f), dtype=np.float64).reshape(len(f), 4)
        dst = colour[p]
        out = blend(src, dst, bl) if bl.enabled else src
        colour[p] = np.where(color_mask[None, :], out, dst)
    if deferred:
        p = np.flatnonzero(writer >= 0)
        if len(p):
            colour[p] = np.asarray(shade(writer[p]), dtype=np.float64).reshape(len(p), 4)
    return counts
