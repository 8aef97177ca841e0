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
    the previous output (e.g. the robot's measured motion when a law starts).
    ``limit_at(command, stamp_ns, period)`` takes dt from successive stamps.
    """

    def __init__(self, limits: CommandLimits):
        self.limits = limits
        self._last = None
        self._last_stamp = None

    @property
    def started(self) -> bool:
        return self._last is not None

    def reset(self, command: VelocityCommand | None = None) -> None:
        self._last = command
        self._last_stamp = None

    def limit_at(self, command: VelocityCommand, stamp_ns: int, period: float) -> VelocityCommand:
        """``limit`` with dt from the previous call's stamp.

        dt = 0 would skip the rate limit: after a reset (stamp unknown) the first
        command then jumped to full saturation, and so did a timer tick that found no
        newer state. dt is one control ``period`` (s) then.
        """
        dt = None if self._last_stamp is None else (stamp_ns - self._last_stamp) * 1e-9
        if dt is None or dt <= 0.0:
            dt = period
        self._last_stamp = stamp_ns
        return self.limit(command, dt)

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
