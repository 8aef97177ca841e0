"""Circle (constant v and omega after a smooth ramp): seed 001 Sec. 7 sims 3/4, seed 000.

Seed 001 Sec. 7: the simulation reference "is a circle with radius
v_ref,end / omega_ref,end"; both velocities are zero for t <= 2 s and go to
their final values smoothly between 2 and 4 s (Fig. 8). Sim 3 uses
omega_end = 1 rad/s with several v_end; sim 4 uses omega_end = v_end
(radius 1 m). Seed 000 tracks a circle with v = omega = 1 and no ramp: set
ramp_start = ramp_end = 0.

Interpretation: v and omega are ramped by the *same* shape s(t) (``_ramp``),
v = speed s(t), omega = yaw_rate s(t), so the curvature omega / v is constant
and the path is an exact arc of radius speed / yaw_rate traversed with arc
length speed * S(t), S = int_0^t s. Closed form (exact, also for
yaw_rate -> 0 where it degenerates to a line):

    phi = yaw_rate S(t),  yaw = yaw0 + phi,
    x = x0 + speed S cos(yaw0 + phi/2) sinc(phi/2),
    y = y0 + speed S sin(yaw0 + phi/2) sinc(phi/2),  sinc(a) = sin(a)/a.

The circle never ends (duration = inf); ``path()`` shows the ramp plus one
lap. Either sign of speed and yaw_rate is allowed.

Parameters (units): speed m/s, yaw_rate rad/s, ramp_start s, ramp_end s,
x0 m, y0 m, yaw0 rad, ramp_shape {'quintic', 'cosine'}.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nmr_msgs_util.gains import choice, gain, validate

from ._ramp import SHAPES
from .base import Limits, Reference
from .line import make_ramp


@dataclass(frozen=True)
class CircleParams:
    speed: float = gain(1.0, -10.0, 10.0, 'm/s', 'final forward speed v_ref')
    yaw_rate: float = gain(1.0, -10.0, 10.0, 'rad/s', 'final yaw rate omega_ref (radius = speed / yaw_rate)')
    ramp_start: float = gain(2.0, 0.0, 3600.0, 's', 'time the ramp starts (seed 001: 2 s)')
    ramp_end: float = gain(4.0, 0.0, 3600.0, 's', 'time the ramp ends (seed 001: 4 s; 0 = no ramp, seed 000)')
    x0: float = gain(0.0, -1e6, 1e6, 'm', 'start x')
    y0: float = gain(0.0, -1e6, 1e6, 'm', 'start y')
    yaw0: float = gain(0.0, -10.0, 10.0, 'rad', 'start heading')
    ramp_shape: str = choice('quintic', SHAPES, 'ramp shape: quintic smoothstep (C2) or cosine (C1)')

    def __post_init__(self):
        validate(self)


class Circle(Reference):
    duration = math.inf

    def __init__(self, params: CircleParams = CircleParams(), limits: Limits | None = None):
        self.params = p = params
        self.ramp = make_ramp(p.ramp_start, p.ramp_end, p.ramp_shape)
        lap = 2.0 * math.pi / abs(p.yaw_rate) if p.yaw_rate != 0.0 else 60.0
        self.window = self.ramp.t1 + lap
        self._check_feasibility(limits, 'circle')

    def _evaluate(self, t):
        p = self.params
        s, d1, _, S = self.ramp(t)
        phi = p.yaw_rate * S
        mid = p.yaw0 + 0.5 * phi
        arc = p.speed * S * np.sinc(phi / (2.0 * np.pi))
        return dict(x=p.x0 + arc * np.cos(mid), y=p.y0 + arc * np.sin(mid), yaw=p.yaw0 + phi,
                    v=p.speed * s, omega=p.yaw_rate * s, v_dot=p.speed * d1,
                    omega_dot=p.yaw_rate * d1)
