"""Closed "MART-robot" test trajectory of seed 001 (Sec. 9, Fig. 16).

Facts printed in seed 001 (the figure itself is not recoverable from the
OCR): total time 30 s, total length approximately 12 m, the maximum distance
from the start (4 m) is reached after 13 s, the finish is at the start,
the velocity profile is smooth, starting and ending at zero velocity, and the
radius of curvature varies along the path.

Design (an interpretation; the exact Fig. 16 shape is unknown):

* Shape: a smooth convex oval given by its curvature as a function of arc
  length s in [0, L], with phi = 2 pi s / L,

      kappa(s) = sign * (2 pi / L) * (1 + a cos(2 phi)),
      heading(s) = yaw0 + sign * (phi + a/2 sin(2 phi)).

  A pure second harmonic closes the curve exactly for every a (Jacobi-Anger:
  int_0^{2pi} exp(i(phi + a/2 sin 2phi)) dphi = 0), the heading turns by
  exactly 2 pi, and curvature, heading and all derivatives are periodic, so
  the end pose equals the start pose and the reference can loop. The start
  (phi = 0) is one tip of the oval (maximum curvature), s = L/2 the opposite
  tip, which is the farthest point from the start. a is solved (bisection)
  so that this distance equals ``farthest_distance``.
* Time law: s(t) = L sigma(h(t/T)) with sigma(u) = u - sin(2 pi u)/(2 pi)
  (cosine-bump speed, zero speed and zero acceleration at both ends) and the
  time warp h(tau) = tau + beta tau (1 - tau), beta chosen so that
  h(farthest_time / T) = 1/2: the far tip is reached at ``farthest_time``.
* x, y from Gauss-Legendre quadrature of (cos, sin)(heading) over s
  (``_quadrature``), ~1e-12 m. yaw is continuous (not wrapped).

Measured with the defaults (L = 12 m, D = 4 m, T = 30 s, t_far = 13 s; see
nmr_sim/test/test_reference_cases.py): a = 0.1459, length 12.000 m, closure ~1e-14 m
(heading turns exactly 2 pi), farthest distance 4.000 m at t = 13.00 s, peak
v = 0.834 m/s (at t = 12.28 s), peak |omega| = 0.498 rad/s, radius of
curvature between 1.667 m (tips) and 2.236 m (flanks).

Parameters (units): length m, farthest_distance m, duration s,
farthest_time s, x0 m, y0 m, yaw0 rad, direction {'ccw', 'cw'}.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nmr_msgs_util.gains import choice, gain, validate

from ._quadrature import Cumulative
from .base import Limits, Reference


@dataclass(frozen=True)
class MartParams:
    length: float = gain(12.0, 0.1, 1e4, 'm', 'total path length (seed 001: ~12 m)')
    farthest_distance: float = gain(4.0, 0.01, 1e4, 'm', 'largest distance from the start (seed 001: 4 m)')
    duration: float = gain(30.0, 0.1, 1e5, 's', 'total time (seed 001: 30 s)')
    farthest_time: float = gain(13.0, 0.01, 1e5, 's', 'time the farthest point is reached (seed 001: 13 s)')
    x0: float = gain(0.0, -1e6, 1e6, 'm', 'start x')
    y0: float = gain(0.0, -1e6, 1e6, 'm', 'start y')
    yaw0: float = gain(0.0, -10.0, 10.0, 'rad', 'start heading')
    direction: str = choice('ccw', ('ccw', 'cw'), 'turning direction: counter-clockwise or clockwise')

    def __post_init__(self):
        validate(self)


class Mart(Reference):
    def __init__(self, params: MartParams = MartParams(), limits: Limits | None = None):
        self.params = p = params
        self.L, self.duration = p.length, p.duration
        self.window = p.duration
        self.sign = 1.0 if p.direction == 'ccw' else -1.0
        tau_f = p.farthest_time / p.duration
        if not 0.0 < tau_f < 1.0:
            raise ValueError(f'mart: farthest_time = {p.farthest_time} s must lie inside (0, duration = {p.duration} s)')
        self.beta = (0.5 - tau_f) / (tau_f * (1.0 - tau_f))
        if abs(self.beta) >= 1.0:
            raise ValueError(f'mart: farthest_time = {p.farthest_time} s is too far from duration/2 '
                             f'for a monotonic time law (need 1/3 < t_far/T < 2/3 roughly)')
        self.a = self._solve_shape(p.farthest_distance)
        self._check_feasibility(limits, 'mart')

    # shape ------------------------------------------------------------------
    def _heading(self, s, a=None):
        a = self.a if a is None else a
        phi = 2.0 * np.pi * s / self.L
        return self.params.yaw0 + self.sign * (phi + 0.5 * a * np.sin(2.0 * phi))

    def _curvature(self, s):
        phi = 2.0 * np.pi * s / self.L
        k = self.sign * 2.0 * np.pi / self.L
        return k * (1.0 + self.a * np.cos(2.0 * phi)), -k * self.a * 4.0 * np.pi / self.L * np.sin(2.0 * phi)

    def _solve_shape(self, distance):
        def far(a):
            q = Cumulative(lambda s: (np.cos(self._heading(s, a)), np.sin(self._heading(s, a))),
                           step=self.L / 400.0)
            dx, dy = q(np.array([0.5 * self.L]))
            return math.hypot(dx[0], dy[0])
        lo, hi = 0.0, 0.95
        f_lo, f_hi = far(lo) - distance, far(hi) - distance
        if f_lo > 0.0 or f_hi < 0.0:
            raise ValueError(f'mart: farthest_distance = {distance} m is not reachable with length '
                             f'{self.L} m (range [{far(lo):.4g}, {far(hi):.4g}] m)')
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if far(mid) < distance:
                lo = mid
            else:
                hi = mid
        a = 0.5 * (lo + hi)
        self._xy = Cumulative(lambda s: (np.cos(self._heading(s, a)), np.sin(self._heading(s, a))),
                              step=self.L / 600.0)
        return a

    # time law ----------------------------------------------------------------
    def _time_law(self, t):
        """(s, ds/dt, d2s/dt2)."""
        T, b = self.duration, self.beta
        tau = t / T
        h = tau + b * tau * (1.0 - tau)
        h1, h2 = 1.0 + b * (1.0 - 2.0 * tau), -2.0 * b
        w = 2.0 * np.pi * h
        sig, sig1, sig2 = h - np.sin(w) / (2.0 * np.pi), 1.0 - np.cos(w), 2.0 * np.pi * np.sin(w)
        return (self.L * sig, self.L / T * sig1 * h1,
                self.L / T**2 * (sig2 * h1**2 + sig1 * h2))

    def _evaluate(self, t):
        s, v, v_dot = self._time_law(t)
        s = np.clip(s, 0.0, self.L)
        kappa, dkappa = self._curvature(s)
        dx, dy = self._xy(s)
        p = self.params
        return dict(x=p.x0 + dx, y=p.y0 + dy, yaw=self._heading(s), v=v, omega=kappa * v,
                    v_dot=v_dot, omega_dot=dkappa * v**2 + kappa * v_dot)
