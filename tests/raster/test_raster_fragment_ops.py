"""The per-fragment operations, each against hand-computed fragments, and
all of them in order against a one-fragment-at-a-time reference."""

import numpy as np
import pytest

from whitted.raster import (
    AlphaState, BlendState, DepthState, Framebuffer, PipelineState, ScissorState, StencilState, alpha_test, blend,
    blend_factor, compare, depth_test, process_fragments, scissor_test, stencil_op, stencil_test, stencil_write,
)
from whitted.raster.fragment_ops import layers_of
from whitted.raster.state import BLEND_FACTORS, COMPARE_FUNCS, STENCIL_OPS

# ---------------------------------------------------------------------------
# comparison functions
# ---------------------------------------------------------------------------

A = np.array([0.25, 0.5, 0.75])
B = 0.5
EXPECTED = {
    "never": [False, False, False], "less": [True, False, False], "equal": [False, True, False],
    "lequal": [True, True, False], "greater": [False, False, True], "notequal": [True, False, True],
    "gequal": [False, True, True], "always": [True, True, True],
}


@pytest.mark.parametrize("func", COMPARE_FUNCS)
def test_compare_functions(func):
    assert compare(func, A, B).tolist() == EXPECTED[func]


def test_gl_names_accepted_and_bad_names_refused():
    assert compare("GL_LEQUAL", A, B).tolist() == EXPECTED["lequal"]
    assert AlphaState(True, "GL_GREATER", 0.5).func == "greater"
    assert BlendState(True, "GL_SRC_ALPHA", "GL_ONE_MINUS_SRC_ALPHA").dst_rgb == "one_minus_src_alpha"
    with pytest.raises(ValueError, match="comparison function"):
        compare("smaller", A, B)
    with pytest.raises(ValueError, match="stencil operation"):
        StencilState(True, dppass="increment")
    with pytest.raises(ValueError, match="blend factor"):
        BlendState(True, "src_alpha", "one_minus_alpha")


# ---------------------------------------------------------------------------
# scissor, alpha, stencil, depth
# ---------------------------------------------------------------------------


def test_scissor_test():
    # box x in [2, 5), y in [1, 3)
    x = np.array([1, 2, 4, 5, 3, 3, 3])
    y = np.array([1, 1, 2, 2, 0, 3, 2])
    assert scissor_test(x, y, (2, 1, 3, 2)).tolist() == [False, True, True, False, False, False, True]
    assert not scissor_test(x, y, (0, 0, 0, 0)).any()


@pytest.mark.parametrize("func", COMPARE_FUNCS)
def test_alpha_test(func):
    assert alpha_test(A, func, 0.5).tolist() == EXPECTED[func]


def test_alpha_reference_is_clamped():
    assert alpha_test([1.0], "equal", 7.0).tolist() == [True]  # ref clamped to 1
    assert alpha_test([0.0], "equal", -1.0).tolist() == [True]


def test_stencil_test_masks_both_sides_reference_on_the_left():
    stored = np.array([0b0000, 0b0101, 0b1101, 0b0111])
    # (ref & mask) func (stencil & mask), ref = 0b0101, mask = 0b0111
    assert stencil_test(stored, "equal", 0b0101, 0b0111).tolist() == [False, True, True, False]
    # less: ref < stencil, i.e. 5 < (s & 7): only 0b0111 = 7
    assert stencil_test(stored, "less", 0b0101, 0b0111).tolist() == [False, False, False, True]
    assert stencil_test(stored, "greater", 0b0101, 0b0111).tolist() == [True, False, False, False]
    # ref clamped to the buffer's range: 300 -> 255 with 8 bits
    assert stencil_test([255], "equal", 300, 0xFF).tolist() == [True]


@pytest.mark.parametrize("op, expected", [
    ("keep", [0, 1, 254, 255]),
    ("zero", [0, 0, 0, 0]),
    ("replace", [7, 7, 7, 7]),
    ("incr", [1, 2, 255, 255]),
    ("incr_wrap", [1, 2, 255, 0]),
    ("decr", [0, 0, 253, 254]),
    ("decr_wrap", [255, 0, 253, 254]),
    ("invert", [255, 254, 1, 0]),
])
def test_stencil_ops(op, expected):
    assert stencil_op(np.array([0, 1, 254, 255]), op, 7, bits=8).tolist() == expected


def test_stencil_ops_cover_the_api():
    assert set(STENCIL_OPS) == {"keep", "zero", "replace", "incr", "incr_wrap", "decr", "decr_wrap", "invert"}


def test_stencil_write_mask():
    # only the low nibble may change
    assert stencil_write([0xA5, 0xA5], [0x3C, 0xFF], 0x0F).tolist() == [0xAC, 0xAF]
    assert stencil_write([0xA5], [0x00], 0x00).tolist() == [0xA5]


@pytest.mark.parametrize("func", COMPARE_FUNCS)
def test_depth_test(func):
    assert depth_test(A, np.full(3, 0.5), func).tolist() == EXPECTED[func]


# ---------------------------------------------------------------------------
# blending
# ---------------------------------------------------------------------------

SRC = np.array([[0.8, 0.4, 0.2, 0.6]])
DST = np.array([[0.1, 0.3, 0.5, 0.25]])
CONST = (0.2, 0.4, 0.6, 0.5)

FACTORS = {  # (RGB factor, alpha factor), OpenGL's table
    "zero": ([0, 0, 0], 0), "one": ([1, 1, 1], 1),
    "src_color": ([0.8, 0.4, 0.2], 0.6), "one_minus_src_color": ([0.2, 0.6, 0.8], 0.4),
    "dst_color": ([0.1, 0.3, 0.5], 0.25), "one_minus_dst_color": ([0.9, 0.7, 0.5], 0.75),
    "src_alpha": ([0.6] * 3, 0.6), "one_minus_src_alpha": ([0.4] * 3, 0.4),
    "dst_alpha": ([0.25] * 3, 0.25), "one_minus_dst_alpha": ([0.75] * 3, 0.75),
    "constant_color": ([0.2, 0.4, 0.6], 0.5), "one_minus_constant_color": ([0.8, 0.6, 0.4], 0.5),
    "constant_alpha": ([0.5] * 3, 0.5), "one_minus_constant_alpha": ([0.5] * 3, 0.5),
    "src_alpha_saturate": ([0.6] * 3, 1.0),  # min(As, 1 - Ad) = min(0.6, 0.75)
}


@pytest.mark.parametrize("name", BLEND_FACTORS)
def test_blend_factor_table(name):
    rgb, a = FACTORS[name]
    np.testing.assert_allclose(blend_factor(name, SRC, DST, CONST)[0], rgb + [a], atol=1e-15)


def test_src_alpha_saturate_takes_the_smaller():
    f = blend_factor("src_alpha_saturate", np.array([[1, 1, 1, 0.9]]), np.array([[0, 0, 0, 0.5]]), CONST)
    np.testing.assert_allclose(f[0], [0.5, 0.5, 0.5, 1.0])


@pytest.mark.parametrize("src_f", BLEND_FACTORS)
@pytest.mark.parametrize("dst_f", ["zero", "one", "one_minus_src_alpha", "dst_color", "constant_alpha"])
def test_blend_func_add_every_source_factor(src_f, dst_f):
    out = blend(SRC, DST, src_rgb=src_f, dst_rgb=dst_f, color=CONST)
    s_rgb, s_a = FACTORS[src_f]
    d_rgb, d_a = FACTORS[dst_f]
    expect_rgb = np.array(s_rgb) * SRC[0, :3] + np.array(d_rgb) * DST[0, :3]
    expect_a = s_a * SRC[0, 3] + d_a * DST[0, 3]
    np.testing.assert_allclose(out[0], list(expect_rgb) + [expect_a], atol=1e-15)


def test_the_classic_over_operator_by_hand():
    # glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA): 0.6 * src + 0.4 * dst
    out = blend(SRC, DST, src_rgb="src_alpha", dst_rgb="one_minus_src_alpha")
    np.testing.assert_allclose(out[0], [0.52, 0.36, 0.32, 0.46])
    # additive: glBlendFunc(GL_ONE, GL_ONE)
    np.testing.assert_allclose(blend(SRC, DST, src_rgb="one", dst_rgb="one")[0], [0.9, 0.7, 0.7, 0.85])
    # modulate: glBlendFunc(GL_DST_COLOR, GL_ZERO)
    np.testing.assert_allclose(blend(SRC, DST, src_rgb="dst_color", dst_rgb="zero")[0], [0.08, 0.12, 0.1, 0.15])


@pytest.mark.parametrize("equation, expected", [
    ("func_add", [0.52, 0.36, 0.32, 0.46]),
    ("func_subtract", [0.44, 0.12, -0.08, 0.26]),  # S - D: no clamping (float framebuffer)
    ("func_reverse_subtract", [-0.44, -0.12, 0.08, -0.26]),
    ("min", [0.1, 0.3, 0.2, 0.25]),  # factors ignored
    ("max", [0.8, 0.4, 0.5, 0.6]),
])
def test_blend_equations(equation, expected):
    out = blend(SRC, DST, src_rgb="src_alpha", dst_rgb="one_minus_src_alpha", equation=equation)
    np.testing.assert_allclose(out[0], expected, atol=1e-15)


def test_blend_func_separate():
    # glBlendFuncSeparate(SRC_ALPHA, ONE_MINUS_SRC_ALPHA, ONE, ZERO), glBlendEquationSeparate(ADD, MAX)
    out = blend(SRC, DST, src_rgb="src_alpha", dst_rgb="one_minus_src_alpha", src_alpha="one", dst_alpha="zero")
    np.testing.assert_allclose(out[0], [0.52, 0.36, 0.32, 0.6])
    out = blend(SRC, DST, src_rgb="one", dst_rgb="one", equation_alpha="max")
    np.testing.assert_allclose(out[0], [0.9, 0.7, 0.7, 0.6])


# ---------------------------------------------------------------------------
# all of them, in the lecture's order
# ---------------------------------------------------------------------------


def fb4():
    fb = Framebuffer(4, 3, clear_color=(0.0, 0.0, 0.0, 0.0))
    return fb


def test_order_scissor_then_alpha_then_stencil_then_depth():
    fb = fb4()
    fb.stencil[...] = 1
    state = PipelineState(
        scissor=ScissorState(True, (0, 0, 2, 3)),
        alpha=AlphaState(True, "greater", 0.5),
        stencil=StencilState(True, "equal", 1, 0xFF, sfail="incr", dpfail="replace", dppass="zero"),
        depth=DepthState(True, "less"),
    )
    fb.depth[...] = 0.5
    fb.stencil[0, 1] = 3  # the fragment at (1, 0) fails the stencil test
    x = np.array([3, 0, 1, 0, 1])
    y = np.array([0, 1, 0, 0, 1])
    z = np.array([0.1, 0.1, 0.1, 0.9, 0.1])
    rgba = np.array([[1, 0, 0, 1], [0, 1, 0, 0.2], [0, 0, 1, 1], [1, 1, 0, 1], [1, 1, 1, 1]], dtype=float)
    counts = process_fragments(fb, x, y, z, state, rgba)
    # (3, 0): outside the scissor box -- nothing changes there, not even the stencil
    assert fb.stencil[0, 3] == 1 and fb.depth[0, 3] == 0.5 and not fb.color[0, 3].any()
    # (0, 1): alpha 0.2 fails GREATER 0.5 -- discarded before the stencil test
    assert fb.stencil[1, 0] == 1 and not fb.color[1, 0].any()
    # (1, 0): stencil 3 != 1 -> sfail = incr, discarded before the depth test
    assert fb.stencil[0, 1] == 4 and fb.depth[0, 1] == 0.5
    # (0, 0): stencil passes, z 0.9 fails LESS 0.5 -> dpfail = replace (by 1)
    assert fb.stencil[0, 0] == 1 and fb.depth[0, 0] == 0.5 and not fb.color[0, 0].any()
    # (1, 1): everything passes -> dppass = zero, depth and colour written
    assert fb.stencil[1, 1] == 0 and fb.depth[1, 1] == 0.1
    np.testing.assert_array_equal(fb.color[1, 1], [1, 1, 1, 1])
    assert (counts.scissor, counts.alpha, counts.stencil, counts.depth, counts.passed) == (1, 1, 1, 1, 1)


def test_depth_test_keeps_the_nearest_whatever_the_order():
    fb = fb4()
    state = PipelineState(depth=DepthState(True, "less"))
    x = np.zeros(3, dtype=int)
    y = np.zeros(3, dtype=int)
    z = np.array([0.6, 0.3, 0.4])
    rgba = np.array([[1, 0, 0, 1], [0, 1, 0, 1], [0, 0, 1, 1]], dtype=float)
    process_fragments(fb, x, y, z, state, rgba)
    assert fb.depth[0, 0] == 0.3
    np.testing.assert_array_equal(fb.color[0, 0], [0, 1, 0, 1])


def test_depth_mask_off_tests_without_writing_and_disabled_depth_neither():
    fb = fb4()
    fb.depth[...] = 0.5
    state = PipelineState(depth=DepthState(True, "less", write=False))
    process_fragments(fb, [0, 0], [0, 0], [0.4, 0.45], state, np.ones((2, 4)))
    assert fb.depth[0, 0] == 0.5  # not written
    assert fb.color[0, 0, 0] == 1.0  # both passed against 0.5
    state = PipelineState(depth=DepthState(False, "never"))
    process_fragments(fb, [1], [0], [0.9], state, np.full((1, 4), 0.5))
    assert fb.depth[0, 1] == 0.5 and fb.color[0, 1, 0] == 0.5  # test off: passes, no depth write


def test_blending_in_submission_order():
    fb = fb4()
    fb.clear(color=(0.0, 0.0, 1.0, 1.0))
    state = PipelineState(blend=BlendState(True, "src_alpha", "one_minus_src_alpha"))
    rgba = np.array([[1, 0, 0, 0.5], [0, 1, 0, 0.5]], dtype=float)
    process_fragments(fb, [2, 2], [1, 1], [0.5, 0.5], state, rgba)
    # first red over blue: (0.5, 0, 0.5); then green over that: (0.25, 0.5, 0.25)
    np.testing.assert_allclose(fb.color[1, 2], [0.25, 0.5, 0.25, 0.625])


def test_color_mask():
    fb = fb4()
    state = PipelineState(color_mask=(True, False, True, False))
    process_fragments(fb, [0], [0], [0.5], state, np.array([[0.3, 0.4, 0.5, 0.6]]))
    np.testing.assert_array_equal(fb.color[0, 0], [0.3, 0.0, 0.5, 0.0])


def test_fragments_off_the_framebuffer_are_dropped():
    fb = fb4()
    counts = process_fragments(fb, [-1, 4, 0], [0, 0, 3], [0.5] * 3, PipelineState(), np.ones((3, 4)))
    assert counts.outside == 3 and not fb.color.any()


def test_layers_hold_at_most_one_fragment_per_pixel_in_order():
    pixels = np.array([5, 3, 5, 5, 3, 9])
    layers = layers_of(pixels)
    # layer k: the k-th fragment of every pixel (pixel 3: 1, 4; pixel 5: 0, 2, 3; pixel 9: 5)
    assert [l.tolist() for l in layers] == [[1, 0, 5], [4, 2], [3]]


# ---------------------------------------------------------------------------
# the layered, vectorised pipeline equals one fragment at a time
# ---------------------------------------------------------------------------


def reference_process(fb, x, y, z, state, rgba):
    """OpenGL's per-fragment operations, literally: one fragment at a time."""
    bits = fb.stencil_bits
    for i in range(len(x)):
        xi, yi = x[i], y[i]
        if not (0 <= xi < fb.width and 0 <= yi < fb.height):
            continue
        if state.scissor.enabled and not scissor_test([xi], [yi], state.scissor.box)[0]:
            continue
        if state.alpha.enabled and not alpha_test([rgba[i, 3]], state.alpha.func, state.alpha.ref)[0]:
            continue
        st = state.stencil
        s = fb.stencil[yi, xi]
        if st.enabled and not stencil_test([s], st.func, st.ref, st.mask, bits)[0]:
            fb.stencil[yi, xi] = stencil_write([s], stencil_op([s], st.sfail, st.ref, bits), st.write_mask, bits)[0]
            continue
        ok = depth_test([z[i]], [fb.depth[yi, xi]], state.depth.func)[0] if state.depth.enabled else True
        if st.enabled:
            op = st.dppass if ok else st.dpfail
            fb.stencil[yi, xi] = stencil_write([s], stencil_op([s], op, st.ref, bits), st.write_mask, bits)[0]
        if not ok:
            continue
        if state.depth.enabled and state.depth.write:
            fb.depth[yi, xi] = z[i]
        src = rgba[i:i + 1]
        dst = fb.color[yi, xi][None]
        out = blend(src, dst, state.blend) if state.blend.enabled else src
        fb.color[yi, xi] = np.where(np.array(state.color_mask), out[0], dst[0])


def random_state(rng):
    pick = lambda options: options[rng.integers(len(options))]  # noqa: E731
    return PipelineState(
        scissor=ScissorState(bool(rng.integers(2)), (1, 0, 3, 2)),
        alpha=AlphaState(bool(rng.integers(2)), pick(COMPARE_FUNCS), float(rng.random())),
        stencil=StencilState(bool(rng.integers(2)), pick(COMPARE_FUNCS), int(rng.integers(4)), int(rng.integers(1, 8)),
                             pick(STENCIL_OPS), pick(STENCIL_OPS), pick(STENCIL_OPS), int(rng.integers(256)), bits=3),
        depth=DepthState(bool(rng.integers(2)), pick(COMPARE_FUNCS), bool(rng.integers(2))),
        blend=BlendState(bool(rng.integers(2)), pick(BLEND_FACTORS), pick(BLEND_FACTORS), pick(BLEND_FACTORS),
                         pick(BLEND_FACTORS), pick(("func_add", "func_subtract", "func_reverse_subtract", "min", "max")),
                         color=tuple(rng.random(4))),
        color_mask=tuple(bool(v) for v in rng.integers(0, 2, 4)) if rng.integers(3) == 0 else (True,) * 4,
    )


@pytest.mark.parametrize("seed", range(40))
def test_vectorised_equals_one_at_a_time(seed):
    rng = np.random.default_rng(seed)
    state = random_state(rng)
    n = 60
    x = rng.integers(-1, 5, n)
    y = rng.integers(0, 3, n)
    z = np.round(rng.random(n), 1)  # ties on purpose
    rgba = rng.random((n, 4))
    fbs = []
    for _ in range(2):
        fb = Framebuffer(4, 3, stencil_bits=3, clear_color=(0.1, 0.2, 0.3, 0.4), clear_depth=0.7)
        fb.stencil[...] = np.arange(12).reshape(3, 4) % 8
        fbs.append(fb)
    process_fragments(fbs[0], x, y, z, state, rgba)
    reference_process(fbs[1], x, y, z, state, rgba)
    np.testing.assert_allclose(fbs[0].color, fbs[1].color, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(fbs[0].depth, fbs[1].depth)
    np.testing.assert_array_equal(fbs[0].stencil, fbs[1].stencil)


def test_deferred_shading_shades_only_the_visible():
    fb = fb4()
    state = PipelineState(depth=DepthState(True, "less"))
    shaded = []

    def shade(idx):
        shaded.append(np.asarray(idx).copy())
        return np.tile([1.0, 0.5, 0.25, 1.0], (len(idx), 1))

    process_fragments(fb, [0, 0, 0, 1], [0, 0, 0, 0], [0.9, 0.2, 0.5, 0.3], state, shade=shade)
    assert sorted(np.concatenate(shaded).tolist()) == [1, 3]
