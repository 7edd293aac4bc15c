"""The shared vector helpers (whitted.vector) give numpy's own numbers to the bit: the tracer's images must not
move when a helper is written out component by component for speed."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings, strategies as st
from hypothesis.extra.numpy import array_shapes, arrays

from whitted.vector import add_rows, cross, max_component, normalize, put_rows, take_rows

FLOATS = st.floats(allow_nan=True, allow_infinity=True, width=64)


def rows(shape):
    return arrays(np.float64, shape, elements=FLOATS)


@settings(max_examples=200, deadline=None)
@given(st.data())
def test_cross_is_numpys_cross_to_the_bit(data):
    lead = data.draw(array_shapes(min_dims=0, max_dims=2, max_side=5))
    a = data.draw(rows(lead + (3,)))
    b = data.draw(rows(data.draw(st.sampled_from([lead, lead[1:], ()])) + (3,)))  # broadcast against a row
    with np.errstate(all="ignore"):
        expected, got = np.cross(a, b), cross(a, b)
    assert got.shape == expected.shape and got.dtype == expected.dtype
    assert np.array_equal(got.view(np.int64), expected.view(np.int64))  # NaN payloads and signed zeros too


@settings(max_examples=100, deadline=None)
@given(rows(st.tuples(st.integers(0, 6), st.just(3))))
def test_max_component_is_numpys_max(a):
    expected = np.max(a, axis=-1) if len(a) else np.zeros(0)
    got = max_component(a)
    assert np.array_equal(got, expected, equal_nan=True)


def test_cross_of_the_axes():
    x, y, z = np.eye(3)
    assert np.array_equal(cross(x, y), z) and np.array_equal(cross(y, z), x) and np.array_equal(cross(z, x), y)
    assert np.array_equal(cross(np.stack([x, y]), z), [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])


def _normalize_by_the_formula(a):
    """a / |a| row by row, zero rows zero: the plain formula the helper must equal to the bit."""
    n = np.sqrt(a[..., 0] * a[..., 0] + a[..., 1] * a[..., 1] + a[..., 2] * a[..., 2])
    with np.errstate(invalid="ignore", divide="ignore"):
        out = a / n[..., None]
    return np.where(n[..., None] > 0, out, 0.0)


@settings(max_examples=200, deadline=None)
@given(st.data())
def test_normalize_is_the_formula_to_the_bit(data):
    shape = data.draw(array_shapes(min_dims=0, max_dims=2, max_side=6)) + (3,)
    dtype = data.draw(st.sampled_from([np.float64, np.float32]))
    a = data.draw(arrays(dtype, shape, elements=st.floats(allow_nan=True, allow_infinity=True, width=32)
                         | st.just(0.0)))
    with np.errstate(all="ignore"):
        expected, got = _normalize_by_the_formula(a), normalize(a)
    assert got.shape == expected.shape and got.dtype == expected.dtype
    bits = np.int64 if dtype == np.float64 else np.int32
    assert np.array_equal(got.view(bits), expected.view(bits))  # NaN payloads and signed zeros too


@settings(max_examples=150, deadline=None)
@given(st.data())
def test_rows_taken_put_and_added_by_index_are_fancy_indexings_to_the_bit(data):
    n, k = data.draw(st.integers(1, 12)), data.draw(st.sampled_from([1, 2, 3, 4]))
    a = data.draw(rows((n, k)))
    index = np.array(data.draw(st.lists(st.integers(0, n - 1), unique=True, max_size=n)), dtype=np.int64)
    values = data.draw(rows((len(index), k)))
    assert np.array_equal(take_rows(a, index).view(np.int64), a[index].view(np.int64))
    expected, got = a.copy(), a.copy()
    expected[index] = values
    put_rows(got, index, values)
    assert np.array_equal(got.view(np.int64), expected.view(np.int64))
    expected, got = a.copy(), a.copy()
    with np.errstate(all="ignore"):
        expected[index] += values
        add_rows(got, index, values)
    assert np.array_equal(got.view(np.int64), expected.view(np.int64))
    strided = np.zeros((n, 2 * k))[:, ::2]  # not contiguous: the plain assignment
    put_rows(strided, index, values)
    assert np.array_equal(strided[index].view(np.int64), values.view(np.int64))
