"""One law body for one robot and for a batch: ``math`` on plain floats, numpy on arrays.

``elementwise(*values)`` returns the namespace of functions for its inputs:
``math`` ones when every input is a plain float or int (several times faster
per call than numpy on scalars), numpy ones otherwise. Both give sign(0) = 0
and sat(x) = x clipped to [-1, 1], clip(x, L) to [-L, L]; ``select(condition, a, b)`` is the
conditional expression / ``numpy.where``; ``any``/``all(condition)`` reduce a condition to one bool;
``wrap(angle)`` is ``nmr_msgs_util.geometry.wrap_angle`` to [-pi, pi) without its type test;
``peak(x)`` is max |x| (|x| of a float); ``complex(re, im)`` is re + i im.
Conditions combine with ``&`` and ``|``, which mean the same on bools and bool arrays
(``not``/``~`` do not: compare instead).
"""
from __future__ import annotations

import math
import types

import numpy as np

from nmr_msgs_util.geometry import wrap_array, wrap_scalar


#: the functions math and numpy both name alike
_COMMON = ('cos', 'sin', 'exp', 'expm1', 'log1p', 'sqrt', 'copysign')


def _namespace(name: str, module, **own):
    """A namespace of functions: ``module``'s for the common names, ``own`` for the rest. It is a
    module object: the interpreter looks its attributes up fastest (as ``math.sqrt``)."""
    namespace = types.ModuleType(name)
    namespace.__dict__.update({common: getattr(module, common) for common in _COMMON}, **own)
    return namespace


def _sign(value: float) -> float:
    return 1.0 if value > 0.0 else (-1.0 if value < 0.0 else 0.0)


def _sat(value: float) -> float:
    return max(-1.0, min(1.0, value))


def _select(condition, if_true, if_false):
    return if_true if condition else if_false


def _clip(value: float, limit: float) -> float:
    return max(-limit, min(limit, value))


def _array_sat(value):
    return np.minimum(np.maximum(value, -1.0), 1.0)   # np.clip costs 3x more on small arrays


def _array_clip(value, limit):
    """value clipped to [-limit, limit] (limit >= 0)."""
    return np.minimum(np.maximum(value, -limit), limit)


def _array_peak(value) -> float:
    return np.abs(value).max(initial=0.0)   # 0 for no value


def _array_complex(real, imag):
    """real + i imag (real arrays of one shape): filled in place, without re + 1j * im's two complex passes."""
    out = np.empty(real.shape, complex)
    out.real, out.imag = real, imag
    return out


def _array_any(condition) -> bool:
    return bool(condition.any())   # the method: numpy.any's wrapper costs as much again


def _array_all(condition) -> bool:
    return bool(condition.all())


_Scalar = _namespace('Scalar', math, maximum=max, minimum=min, atan=math.atan, sign=_sign, sat=_sat, select=_select, clip=_clip,
                     any=bool, all=bool, wrap=wrap_scalar,
                     peak=abs, complex=complex)
_Array = _namespace('Array', np, maximum=np.maximum, minimum=np.minimum, atan=np.arctan, sign=np.sign, select=np.where, sat=_array_sat,
                    clip=_array_clip, any=_array_any, all=_array_all, wrap=wrap_array,
                    peak=_array_peak, complex=_array_complex)


def elementwise(*values):
    """``math`` functions if every value is a plain float/int, else numpy's."""
    for value in values:   # a loop, not all(...): this runs several times per plant substep
        if value.__class__ is not float and not isinstance(value, (float, int)):
            return _Array
    return _Scalar
