"""Straight line with the smooth speed ramp of seed 001 (Sec. 7, Fig. 8).

The reference starts at rest at (x0, y0, yaw0) and drives along the fixed
heading yaw0. Speed profile (seed 001 Fig. 8, "for 0 <= t <= 2 the reference
velocities are equal to zero; between t = 2 and t = 4 they go to their final
values smoothly"; the curve's formula is not printed, see ``_ramp``):

    v(t) = speed * s((t - ramp_start) / (ramp_end - ramp_start))

with s the quintic smoothstep (C2, default) or the cosine ramp (C1). With
``length > 0`` the reference decelerates with the mirrored ramp (same width)
so that it travels exactly ``length`` metres and then rests: it is bounded.
``length = 0`` means an endless line (duration = inf). ``ramp_end = 0``
(with ramp_start = 0) means no ramp: v = speed from t = 0 (a bounded line
then stops abruptly, which the feasibility check rejects).
Negative ``speed`` drives backwards along -yaw0 (yaw stays yaw0).
omega = omega_dot = 0 throughout. Pose is closed form (exact).

Parameters (units): speed m/s, ramp_start s, ramp_end s, length m,
x0 m, y0 m, yaw0 rad, ramp_shape {'quintic', 'cosine'}.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nmr_msgs_util.gains import choice, gain, validate

from ._ramp import SHAPES, Ramp
from .base import Limits, Reference


@dataclass(frozen=True)
class LineParams:
    speed: float = gain(0.5, -10.0, 10.0, 'm/s', 'final forward speed (negative: reverse)')
    ramp_start: float = gain(2.0, 0.0, 3600.0, 's', 'time the speed ramp starts (seed 001: 2 s)')
    ramp_end: float = gain(4.0, 0.0, 3600.0, 's', 'time the ramp reaches speed (seed 001: 4 s; 0 = no ramp)')
    length: float = gain(0.0, 0.0, 1e6, 'm', 'distance after which it stops smoothly (0 = endless)')
    x0: float = gain(0.0, -1e6, 1e6, 'm', 'start x')
    y0: float = gain(0.0, -1e6, 1e6, 'm', 'start y')
    yaw0: float = gain(0.0, -10.0, 10.0, 'rad', 'heading of the line')
    ramp_shape: str = choice('quintic', SHAPES, 'ramp shape: quintic smoothstep (C2) or cosine (C1)')

    def __post_init__(self):
        validate(self)


def make_ramp(ramp_start: float, ramp_end: float, shape: str) -> Ramp:
    """Ramp from the (ramp_start, ramp_end) parameters; ramp_end = 0 means none."""
    if ramp_end == 0.0:
        if ramp_start != 0.0:
            raise ValueError(f'ramp_end = 0 (no ramp) needs ramp_start = 0, got {ramp_start} s')
        return Ramp(0.0, 0.0, shape)
    if ramp_end <= ramp_start:
        raise ValueError(f'ramp_end = {ramp_end} s must be > ramp_start = {ramp_start} s '
                         '(or ramp_end = 0 for no ramp)')
    return Ramp(ramp_start, ramp_end, shape)


class Line(Reference):
    def __init__(self, params: LineParams = LineParams(), limits: Limits | None = None):
        self.params = p = params
        self.up = make_ramp(p.ramp_start, p.ramp_end, p.ramp_shape)
        self.down = None
        self.duration = math.inf
        if p.length > 0.0:
            if p.speed == 0.0:
                raise ValueError('line: length > 0 needs a non-zero speed')
            cruise = p.length / abs(p.speed) - self.up.width
            if cruise < 0.0:
                raise ValueError(
                    f'line: length = {p.length} m is shorter than the ramps need '
                    f'({abs(p.speed) * self.up.width:.4g} m at speed {p.speed} m/s)')
            t_stop = self.up.t1 + cruise
            self.down = Ramp(t_stop, t_stop + self.up.width, p.ramp_shape)
            self.duration = t_stop + self.up.width
        self.window = max(60.0, self.up.t1 + 10.0)
        self._check_feasibility(limits, 'line')

    def _evaluate(self, t):
        p = self.params
        s, d1, d2, S = self.up(t)
        if self.down is not None:
            s2, e1, e2, S2 = self.down(t)
            s, d1, d2, S = s - s2, d1 - e1, d2 - e2, S - S2
        dist = p.speed * S
        zero = np.zeros_like(t)
        return dict(x=p.x0 + dist * math.cos(p.yaw0), y=p.y0 + dist * math.sin(p.yaw0),
                    yaw=zero + p.yaw0, v=p.speed * s, omega=zero, v_dot=p.speed * d1,
                    omega_dot=zero)
