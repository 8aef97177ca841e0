"""Command saturation: magnitude and rate limits on (v, omega); pure."""
from __future__ import annotations

import math
from dataclasses import dataclass

from nmr_msgs_util.gains import gain, validate
from nmr_msgs_util.types import VelocityCommand


@dataclass(frozen=True)
class CommandLimits:
    max_linear: float = gain(1.5, 0.0, 100.0, 'm/s', 'largest |v| sent on cmd_vel')
    max_angular: float = gain(3.0, 0.0, 100.0, 'rad/s', 'largest |omega| sent on cmd_vel')
    max_linear_accel: float = gain(10.0, 0.0, math.inf, 'm/s^2', 'largest |dv/dt| between commands (inf: off)')
    max_angular_accel: float = gain(30.0, 0.0, math.inf, 'rad/s^2', 'largest |domega/dt| between commands (inf: off)')

    def __post_init__(self):
        validate(self)


def _clip(value: float, bound: float) -> float:
    return max(-bound, min(bound, value))


class CommandLimiter:
    """Clips magnitude, then rate relative to the previous output.

    ``limit(command, dt)`` with dt (s) since the previous output; dt <= 0
    (first call) applies the magnitude limits only. ``reset(command)`` sets
    the previous output (e.g. to zero after a stop).
    """

    def __init__(self, limits: CommandLimits):
        self.limits = limits
        self._last = None

    def reset(self, command: VelocityCommand | None = None) -> None:
        self._last = command

    def limit(self, command: VelocityCommand, dt: float) -> VelocityCommand:
        if not (math.isfinite(command.v) and math.isfinite(command.omega)):
            raise ValueError(f'non-finite command {command}: clipping it would mean full saturation')
        lim = self.limits
        v = _clip(command.v, lim.max_linear)
        omega = _clip(command.omega, lim.max_angular)
        if self._last is not None and dt > 0.0:
            v = self._last.v + _clip(v - self._last.v, lim.max_linear_accel * dt)
            omega = self._last.omega + _clip(omega - self._last.omega, lim.max_angular_accel * dt)
        self._last = VelocityCommand(v, omega)
        return self._last
