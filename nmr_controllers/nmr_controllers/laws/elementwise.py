"""One law body for one robot and for a batch: ``math`` on plain floats, numpy on arrays.

``elementwise(*values)`` returns the namespace of functions for its inputs:
``math`` ones when every input is a plain float or int (several times faster
per call than numpy on scalars), numpy ones otherwise. Both give sign(0) = 0
and sat(x) = x clipped to [-1, 1], clip(x, L) to [-L, L]; ``select(condition, a, b)`` is the
conditional expression / ``numpy.where``.
"""
from __future__ import annotations

import math

import numpy as np


class _Scalar:
    cos = staticmethod(math.cos)
    sin = staticmethod(math.sin)
    exp = staticmethod(math.exp)
    expm1 = staticmethod(math.expm1)
    sqrt = staticmethod(math.sqrt)
    maximum = staticmethod(max)
    atan = staticmethod(math.atan)
    copysign = staticmethod(math.copysign)

    @staticmethod
    def sign(value: float) -> float:
        return 1.0 if value > 0.0 else (-1.0 if value < 0.0 else 0.0)

    @staticmethod
    def sat(value: float) -> float:
        return max(-1.0, min(1.0, value))

    @staticmethod
    def select(condition, if_true, if_false):
        return if_true if condition else if_false

    @staticmethod
    def clip(value: float, limit: float) -> float:
        return max(-limit, min(limit, value))


class _Array:
    cos = staticmethod(np.cos)
    sin = staticmethod(np.sin)
    exp = staticmethod(np.exp)
    expm1 = staticmethod(np.expm1)
    sqrt = staticmethod(np.sqrt)
    maximum = staticmethod(np.maximum)
    atan = staticmethod(np.arctan)
    copysign = staticmethod(np.copysign)
    sign = staticmethod(np.sign)
    select = staticmethod(np.where)

    @staticmethod
    def sat(value):
        return np.minimum(np.maximum(value, -1.0), 1.0)   # np.clip costs 3x more on small arrays

    @staticmethod
    def clip(value, limit):
        """value clipped to [-limit, limit] (limit >= 0)."""
        return np.minimum(np.maximum(value, -limit), limit)


def elementwise(*values):
    """``_Scalar`` if every value is a plain float/int, else ``_Array``."""
    return _Scalar if all(isinstance(v, (float, int)) for v in values) else _Array
