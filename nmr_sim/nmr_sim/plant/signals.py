"""Memoryless signal shaping used by the plant (pure numpy, vectorised).

Both functions accept Python floats or equally shaped numpy arrays and
return a float for scalar input, an array otherwise, so the same code serves
the single-robot plant and a batch simulator.
"""
from __future__ import annotations

import numpy as np


def _out(result, *inputs):
    if all(np.ndim(value) == 0 for value in inputs):
        return float(result)
    return result


def deadband(value, width):
    """Body velocity deadband of seed 001, Sec. 7.

    ``value - width * sign(value)`` if ``|value| > width`` else ``0``
    (same unit as ``value``, e.g. m/s or rad/s; ``width >= 0``).
    ``width = 0`` returns ``value`` unchanged.
    """
    value_a = np.asarray(value, dtype=float)
    width_a = np.asarray(width, dtype=float)
    result = np.where(np.abs(value_a) > width_a,
                      value_a - width_a * np.sign(value_a), 0.0)
    return _out(result, value, width)


def rate_limit(current, target, max_delta):
    """Move ``current`` towards ``target`` by at most ``max_delta`` (>= 0).

    ``max_delta = inf`` jumps to ``target``. Used for the acceleration limit
    (``max_delta = a_max * h``).
    """
    current_a = np.asarray(current, dtype=float)
    delta = np.clip(np.asarray(target, dtype=float) - current_a,
                    -np.asarray(max_delta, dtype=float), np.asarray(max_delta, dtype=float))
    return _out(current_a + delta, current, target, max_delta)
