"""Fixed pose for point stabilisation (seed 000 Sec. III-A stabilises to a point).

x(t) = x, y(t) = y, yaw(t) = yaw, v = omega = v_dot = omega_dot = 0 for all t.
duration = 0 (it is "finished" immediately and holds the pose forever).

Parameters (units): x m, y m, yaw rad.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nmr_msgs_util.gains import gain, validate

from .base import Limits, Reference


@dataclass(frozen=True)
class SetpointParams:
    x: float = gain(0.0, -1e6, 1e6, 'm', 'goal x')
    y: float = gain(0.0, -1e6, 1e6, 'm', 'goal y')
    yaw: float = gain(0.0, -10.0, 10.0, 'rad', 'goal heading')

    def __post_init__(self):
        validate(self)


class Setpoint(Reference):
    duration = 0.0

    def __init__(self, params: SetpointParams = SetpointParams(), limits: Limits | None = None):
        self.params = params
        self.window = 0.0

    def _evaluate(self, t):
        z = np.zeros_like(t)
        p = self.params
        return dict(x=z + p.x, y=z + p.y, yaw=z + p.yaw, v=z, omega=z, v_dot=z, omega_dot=z)
