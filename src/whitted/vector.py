"""Small vector helpers on arrays of 3-vectors (..., 3), shared by every module.

The dot product is written out component by component so that a ray gives
the same bits whether it is traced alone or in a bundle of a million.
:mod:`whitted.kernels.vectors` teaches numba the same helpers on a single
3-vector (a tuple), so the routines that use them also compile per ray.
"""

from __future__ import annotations

import numpy as np


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot product of (..., 3) arrays."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (..., 3) arrays: numpy's ``np.cross`` to the
    bit (the same products and differences), without its copies and axis moves
    (several times faster on a mesh's rows)."""
    a, b = np.asarray(a), np.asarray(b)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


# Gathering and scattering rows by an integer index array.  numpy's fancy indexing
# ``a[index]`` on (N, 3) rows copies them three numbers at a time, and holds Python's
# lock while it does; these helpers move the same bytes several times faster.


def take_rows(a: np.ndarray, index: np.ndarray) -> np.ndarray:
    """``a[index]``: the rows of an (N, ...) array at the integer indices ``index`` (numpy's ``take``)."""
    return np.take(a, index, axis=0)


def put_rows(out: np.ndarray, index: np.ndarray, values: np.ndarray) -> None:
    """``out[index] = values`` for rows of an (N, k) array and integer indices: each row moved
    as one item of k numbers (a view of the rows as single items), where the layout allows."""
    values = np.asarray(values, dtype=out.dtype)
    if out.ndim == 2 and out.shape[1] and out.flags.c_contiguous and values.shape == (len(index), out.shape[1]):
        item = np.dtype((np.void, out.shape[1] * out.itemsize))
        out.view(item).reshape(-1)[index] = np.ascontiguousarray(values).view(item).reshape(-1)
    else:
        out[index] = values


def add_rows(out: np.ndarray, index: np.ndarray, values: np.ndarray) -> None:
    """``out[index] += values`` for rows of an (N, k) array and integer indices without repeats."""
    put_rows(out, index, take_rows(out, index) + values)


def max_component(a: np.ndarray) -> np.ndarray:
    """The largest of the three components of each row of a (..., 3): the
    same numbers as ``np.max(a, axis=-1)``, without numpy's slow reduction
    along a short axis."""
    return np.maximum(np.maximum(a[..., 0], a[..., 1]), a[..., 2])


def norm(a: np.ndarray) -> np.ndarray:
    return np.sqrt(dot(a, a))


def normalize(a: np.ndarray) -> np.ndarray:
    """Unit vectors along the rows of a (zero rows stay zero)."""
    n = norm(a)[..., None]
    out = np.zeros(np.broadcast_shapes(a.shape, n.shape), dtype=np.result_type(a, n))
    with np.errstate(invalid="ignore", divide="ignore"):
        np.divide(a, n, out=out, where=n > 0)  # one pass, no second array for the zero rows
    return out


def point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points p to the segments a-b, all (..., 3)."""
    ab = b - a
    length2 = dot(ab, ab)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.clip(np.where(length2 > 0, dot(p - a, ab) / length2, 0.0), 0.0, 1.0)
    return norm(p - (a + s[..., None] * ab))
