"""The plant's signal path, each stage once, on floats (one robot) or numpy arrays (N robots).

``DiffDrivePlant`` (floats, one robot) and ``nmr_sim.batch.BatchPlant``
((2, N) arrays: rows (v, omega) on the body side, (left, right) on the
wheel side) call these same functions in this order::

    command (v_d, omega_d)
      [a command delay line would sit here: the one place both plants feed]
      -> deadband(value, d)                      seed 001 Sec. 7
      -> rate_limit(current, target, a_max h)    acceleration limit, mid-substep value
      -> wheel_setpoints(v, omega, r, b)         w_R,L = (v +- omega b/2) / r
      -> limit_wheel_speeds(left, right, w_max)  'scale' (keeps omega/v) or 'clip'
      -> wheel loop: exp_integrals(a, h), linear_ode(...)   J w' = drive - friction
      -> + Gauss-Markov disturbance: gauss_markov(h, sigma, T)
      -> wheels_to_body(left, right, r, b)       v = r (w_R + w_L)/2, omega = r (w_R - w_L)/b

A function picks ``math`` for plain floats and numpy for arrays
(``nmr_controllers.laws.elementwise``), so the scalar plant keeps its speed
and the batch plant its vectorisation, with the same floating-point result
for the same numbers. Units: m/s, rad/s for body velocities, rad/s for wheel
speeds, m for r and b, s for h.
"""
from __future__ import annotations

import math

import numpy as np

from nmr_controllers.laws.elementwise import elementwise


def deadband(value, width):
    """Body velocity deadband of seed 001, Sec. 7: ``value - width sign(value)`` if
    ``|value| > width`` else 0 (written sign(value) max(|value| - width, 0): the same
    floating-point result). ``width = 0`` returns ``value`` unchanged; a float for floats."""
    f = elementwise(value, width)
    return f.sign(value) * f.maximum(abs(value) - width, 0.0)


def rate_limit(current, target, max_delta):
    """``current`` moved towards ``target`` by at most ``max_delta`` (>= 0; inf jumps to the
    target): the acceleration limit with ``max_delta = a_max h``."""
    delta = target - current
    if isinstance(delta, float):   # one robot: no dispatch on the plant's hottest path
        return current + max(-max_delta, min(max_delta, delta))
    return current + np.minimum(np.maximum(delta, -max_delta), max_delta)


def wheel_setpoints(v, omega, r, b):
    """(v m/s, omega rad/s) -> (w_L, w_R) rad/s: w_R,L = (v +- omega b/2) / r."""
    half = 0.5 * omega * b
    return (v - half) / r, (v + half) / r


def limit_wheel_speeds(left, right, limit, scale: bool):
    """Motor limit |w| <= ``limit`` (> 0) on both wheel setpoints: ``scale`` (both by one
    factor, keeping the curvature omega/v) or clip each on its own."""
    f = elementwise(left, right, limit)
    if not scale:
        return f.clip(left, limit), f.clip(right, limit)
    factor = limit / f.maximum(f.maximum(abs(left), abs(right)), limit)   # 1 unless the peak > limit
    return left * factor, right * factor


def wheels_to_body(left, right, r, b):
    """(w_L, w_R) rad/s -> (v m/s, omega rad/s): v = r (w_R + w_L)/2, omega = r (w_R - w_L)/b."""
    return r * (right + left) * 0.5, r * (right - left) / b


def exp_integrals(a, h):
    """For dw/dt = alpha - a w (a >= 0) over h: exp(-a h), phi1 = int_0^h exp(-a s) ds and
    phi2 = int_0^h phi1(s) ds (a series below a h = 1e-3, exact at a = 0)."""
    x = a * h
    if not isinstance(x, np.ndarray):   # plain floats: only the branch taken is evaluated
        if x < 1e-3:
            return math.exp(-x), _series1(x, h), _series2(x, h)
        phi1 = -math.expm1(-x) / a
        return math.exp(-x), phi1, (h - phi1) / a
    series1, series2 = _series1(x, h), _series2(x, h)
    with np.errstate(divide='ignore', invalid='ignore'):
        phi1 = np.where(x < 1e-3, series1, -np.expm1(-x) / a)
        phi2 = np.where(x < 1e-3, series2, (h - phi1) / a)
    return np.exp(-x), phi1, phi2


def _series1(x, h):
    return h * (1.0 - x / 2.0 + x * x / 6.0 - x ** 3 / 24.0 + x ** 4 / 120.0)


def _series2(x, h):
    return h * h * (0.5 - x / 6.0 + x * x / 24.0 - x ** 3 / 120.0 + x ** 4 / 720.0)


def linear_ode(w0, alpha, a, h):
    """dw/dt = alpha - a w over h: (w(h), integral of w over [0, h])."""
    decay, phi1, phi2 = exp_integrals(a, h)
    return w0 * decay + alpha * phi1, w0 * phi1 + alpha * phi2


def gauss_markov(h, sigma, correlation_time):
    """(decay, kick) of the exact discrete Gauss-Markov disturbance n' = -n/T + white noise of
    stationary std sigma: n_{k+1} = decay n_k + kick N(0, 1)."""
    f = elementwise(h, sigma, correlation_time)
    return (f.exp(-h / correlation_time),
            sigma * f.sqrt(-f.expm1(-2.0 * h / correlation_time)))
