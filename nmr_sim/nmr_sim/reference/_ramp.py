"""Smooth 0 -> 1 speed ramps shared by ``line`` and ``circle`` (seed 001, Fig. 8).

Seed 001 Sec. 7: "For 0 <= t <= 2 the reference velocities are equal to zero.
Between t = 2 and t = 4 they go to their final values smoothly." The exact
shape is not printed; two shapes are offered, u = (t - t0) / (t1 - t0):

* ``quintic`` (default): s = 10u^3 - 15u^4 + 6u^5. C2: s' and s'' vanish at
  both ends, so v is C2 and v_dot is C1 (continuous, no jump).
* ``cosine``: s = (1 - cos(pi u)) / 2. C1: v_dot is continuous, its
  derivative (jerk) jumps at the ends.

Both are symmetric, so the integral over the ramp is half its length.
``Ramp(t0, t1)`` returns s(t), ds/dt, d2s/dt2 and S(t) = int_0^t s, with
s = 0 before t0 and 1 after t1. t0 == t1 gives a step at t0 (no ramp).
"""
from __future__ import annotations

import numpy as np

SHAPES = ('quintic', 'cosine')


class Ramp:
    def __init__(self, t0: float, t1: float, shape: str = 'quintic'):
        if shape not in SHAPES:
            raise ValueError(f'ramp shape {shape!r} is not one of {list(SHAPES)}')
        if t1 < t0:
            raise ValueError(f'ramp_end = {t1} s must be >= ramp_start = {t0} s')
        self.t0, self.t1, self.shape = float(t0), float(t1), shape
        self.width = self.t1 - self.t0

    def _unit(self, u):
        """(s, s', s'', int_0^u s) of the unit ramp at u in [0, 1]."""
        if self.shape == 'quintic':
            s = u**3 * (10 - 15 * u + 6 * u**2)
            d1 = 30 * u**2 * (1 - u) ** 2
            d2 = 60 * u * (1 - u) * (1 - 2 * u)
            S = u**4 * (2.5 - 3 * u + u**2)
        else:
            s = 0.5 * (1 - np.cos(np.pi * u))
            d1 = 0.5 * np.pi * np.sin(np.pi * u)
            d2 = 0.5 * np.pi**2 * np.cos(np.pi * u)
            S = 0.5 * (u - np.sin(np.pi * u) / np.pi)
        return s, d1, d2, S

    def __call__(self, t):
        """(s, ds/dt, d2s/dt2, S) at t (array)."""
        t = np.asarray(t, dtype=float)
        if self.width <= 0.0:
            s = (t >= self.t0).astype(float)
            z = np.zeros_like(t)
            return s, z, z, np.maximum(t - self.t0, 0.0)
        u = np.clip((t - self.t0) / self.width, 0.0, 1.0)
        s, d1, d2, S = self._unit(u)
        inside = (t > self.t0) & (t < self.t1)
        d1 = np.where(inside, d1, 0.0) / self.width
        d2 = np.where(inside, d2, 0.0) / self.width**2
        S = S * self.width + np.maximum(t - self.t1, 0.0)
        return s, d1, d2, S
