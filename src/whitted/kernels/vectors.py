"""The vector helpers of :mod:`whitted.vector` on a single 3-vector, for numba.

In the numpy tracer a vector argument is an (M, 3) array of M pairs; in a
compiled kernel it is a 3-tuple of floats (no allocation).  These overloads
tell numba what ``dot``, ``norm``, ``cross``, ``- * /`` and ``np.where`` mean for 3-tuples and scalars,
component by component and in the same order as the numpy versions, so a
routine gives the same bits either way.
"""

from __future__ import annotations

import operator

import numpy as np
from numba import types
from numba.extending import overload

from whitted import vector


def _vec(t) -> bool:
    return isinstance(t, types.UniTuple) and t.count == 3 and isinstance(t.dtype, types.Float)


def _num(t) -> bool:
    return isinstance(t, (types.Float, types.Integer))


@overload(vector.dot)
def _dot(a, b):
    if _vec(a) and _vec(b):
        return lambda a, b: a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@overload(vector.norm)
def _norm(a):
    if _vec(a):
        return lambda a: np.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


@overload(vector.cross)
def _cross(a, b):
    if _vec(a) and _vec(b):
        return lambda a, b: (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _elementwise(op):
    @overload(op)
    def _impl(a, b):
        if _vec(a) and _vec(b):
            return lambda a, b: (op(a[0], b[0]), op(a[1], b[1]), op(a[2], b[2]))
        if _vec(a) and _num(b):
            return lambda a, b: (op(a[0], b), op(a[1], b), op(a[2], b))
        if _num(a) and _vec(b):
            return lambda a, b: (op(a, b[0]), op(a, b[1]), op(a, b[2]))
    return _impl


# Not ``+``: for two tuples numba keeps Python's meaning (concatenation), so a routine
# meant to compile writes a sum of vectors out by components (or as a difference).
for _op in (operator.sub, operator.mul, operator.truediv):
    _elementwise(_op)


@overload(operator.neg)
def _neg(a):
    if _vec(a):
        return lambda a: (-a[0], -a[1], -a[2])


def _scalar(t) -> bool:
    return isinstance(t, (types.Float, types.Integer, types.Boolean))


@overload(np.where, prefer_literal=False)
def _where(condition, x, y):
    # numba's own np.where gives a 0-d array for scalars (an allocation per call); for one pair
    # it is the plain choice
    if isinstance(condition, types.Boolean) and _scalar(x) and _scalar(y):
        return lambda condition, x, y: x if condition else y
