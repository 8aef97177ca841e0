"""Sine-velocity reference of seed 000, eq. (25).

The OCR of seed 000 prints eq. (25) as

    v_i = sin(0.005 pi) + 1,   w_i = 0.1 sin(0.02 pi)

which has lost its time variable (read literally it is a constant-velocity
circle of radius ~161 m, not the "sine trajectory" the text announces).

Reading chosen here (the most natural restoration, t in seconds):

    v(t)     = v_offset + v_amplitude * sin(v_frequency * t)
             = 1 + sin(0.005 pi t)           [m/s]
    omega(t) = omega_amplitude * sin(omega_frequency * t)
             = 0.1 sin(0.02 pi t)            [rad/s]

i.e. v_frequency = 0.005 pi rad/s (period 400 s) and omega_frequency =
0.02 pi rad/s (period 100 s). Alternatives not chosen, all reachable through
the parameters: (a) frequencies in Hz, sin(2 pi 0.005 t) and sin(2 pi 0.02 t)
(v_frequency = 0.01 pi, omega_frequency = 0.04 pi); (b) t in sample steps of
the simulation (unknown step, unusable); (c) the literal constant reading
(v_amplitude = omega_amplitude = 0, v_offset = 1.0157).

Caveat of the paper's values: v = 1 + sin(0.005 pi t) reaches 0 at t = 300 s
while omega does not vanish as fast, so the curvature omega / v is unbounded
near t = 300 s. The reference is unbounded (duration = inf); the feasibility
check and ``path()`` cover [0, horizon] (default 60 s).

The reference starts moving at t = 0 (v(0) = v_offset; no ramp, as in the
paper). Yaw is closed form,
yaw = yaw0 + omega_amplitude / omega_frequency * (1 - cos(omega_frequency t)),
and x, y are integrated by 8-point Gauss-Legendre quadrature on 0.05 s
intervals (``_quadrature``), accurate to ~1e-12 m at any t (not only on the
grid).

Parameters (units): v_offset m/s, v_amplitude m/s, v_frequency rad/s,
omega_amplitude rad/s, omega_frequency rad/s, x0 m, y0 m, yaw0 rad,
horizon s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nmr_msgs_util.gains import gain, validate

from ._quadrature import Cumulative
from .base import Limits, Reference


@dataclass(frozen=True)
class SineParams:
    v_offset: float = gain(1.0, -10.0, 10.0, 'm/s', 'mean forward speed (seed 000 eq. 25: 1)')
    v_amplitude: float = gain(1.0, 0.0, 10.0, 'm/s', 'amplitude of the speed sine (seed 000: 1)')
    v_frequency: float = gain(0.005 * math.pi, 0.0, 100.0, 'rad/s', 'angular frequency of v (seed 000: 0.005 pi)')
    omega_amplitude: float = gain(0.1, 0.0, 10.0, 'rad/s', 'amplitude of the yaw-rate sine (seed 000: 0.1)')
    omega_frequency: float = gain(0.02 * math.pi, 0.0, 100.0, 'rad/s', 'angular frequency of omega (seed 000: 0.02 pi)')
    x0: float = gain(0.0, -1e6, 1e6, 'm', 'start x')
    y0: float = gain(0.0, -1e6, 1e6, 'm', 'start y')
    yaw0: float = gain(0.0, -10.0, 10.0, 'rad', 'start heading')
    horizon: float = gain(60.0, 1.0, 1e5, 's', 'span checked for feasibility and shown by path()')

    def __post_init__(self):
        validate(self)


class Sine(Reference):
    duration = math.inf

    def __init__(self, params: SineParams = SineParams(), limits: Limits | None = None):
        self.params = params
        self.window = params.horizon
        self._xy = Cumulative(self._velocity, step=0.05)
        self._check_feasibility(limits, 'sine')

    def _v(self, t):
        p = self.params
        return p.v_offset + p.v_amplitude * np.sin(p.v_frequency * t)

    def _yaw(self, t):
        p = self.params
        if p.omega_frequency == 0.0:
            return p.yaw0 + 0.0 * t
        return p.yaw0 + p.omega_amplitude / p.omega_frequency * (1.0 - np.cos(p.omega_frequency * t))

    def _velocity(self, t):
        v, yaw = self._v(t), self._yaw(t)
        return v * np.cos(yaw), v * np.sin(yaw)

    def _evaluate(self, t):
        p = self.params
        dx, dy = self._xy(t)
        return dict(x=p.x0 + dx, y=p.y0 + dy, yaw=self._yaw(t), v=self._v(t),
                    omega=p.omega_amplitude * np.sin(p.omega_frequency * t),
                    v_dot=p.v_amplitude * p.v_frequency * np.cos(p.v_frequency * t),
                    omega_dot=p.omega_amplitude * p.omega_frequency * np.cos(p.omega_frequency * t))
