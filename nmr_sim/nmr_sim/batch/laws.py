"""Control laws over N robots at once, built on the laws' own numpy functions.

``batch_law(name, n, gains)`` returns an object with ``reset()`` and
``compute(t, x, y, yaw, omega, ref) -> (v_d, omega_d)`` on (N,) arrays, where
``ref`` is ``(x, y, yaw, v, omega)`` of the reference at t (scalars or (N,)).
The math is the one function each law module exports
(``geometric_law``, ``kanayama_law``), shared with the scalar ``compute``;
only the law's memory (the geometric tracker's along-track integral) lives
here. Gains are scalars or per-robot (N,) arrays, range-checked against the
gain dataclass' limits.

Only the geometric tracker and Kanayama have a batch form: the SMC and HGO
laws stay scalar (their modules are not refactored; their state machines,
clamps and observers would need their own vectorised versions).
"""
from __future__ import annotations

import dataclasses
import math
from typing import Dict, Mapping, Optional

import numpy as np

from nmr_controllers.laws.geometric import GeometricGains, geometric_law
from nmr_controllers.laws.kanayama import KanayamaGains, kanayama_law

from .plant import wrap

TWO_PI = 2.0 * math.pi


def _gain_arrays(gains_cls, n: int, gains: Optional[Mapping[str, object]]) -> Dict[str, np.ndarray]:
    gains = dict(gains or {})
    fields = {f.name: f for f in dataclasses.fields(gains_cls)}
    unknown = sorted(set(gains) - set(fields))
    if unknown:
        raise ValueError(f'unknown gain(s) {unknown} for {gains_cls.__name__}; known: {sorted(fields)}')
    defaults = gains_cls()
    out = {}
    for name, f in fields.items():
        value = np.asarray(gains.get(name, getattr(defaults, name)), dtype=float)
        if value.ndim > 1 or (value.ndim == 1 and len(value) != n):
            raise ValueError(f'gain {name} must be a scalar or have {n} values')
        low, high = f.metadata['low'], f.metadata['high']
        if not np.all(np.isfinite(value)) or value.min() < low or value.max() > high:
            raise ValueError(f'gain {name} must lie in [{low}, {high}]')
        out[name] = value if value.ndim else float(value)
    return out


def frame_error(x, y, yaw, ref_x, ref_y, ref_yaw):
    """p - p_ref in the robot frame (as ``nmr_msgs_util.geometry.robot_frame_error``), arrays."""
    dx = x - ref_x
    dy = y - ref_y
    c, s = np.cos(yaw), np.sin(yaw)
    return c * dx + s * dy, -s * dx + c * dy, wrap(yaw - ref_yaw)


class BatchGeometric:
    name = 'geometric_tracker'

    def __init__(self, n: int, gains: Optional[Mapping[str, object]] = None):
        self.n = n
        self.gains = _gain_arrays(GeometricGains, n, gains)
        self.reset()

    def reset(self) -> None:
        self._integral = np.zeros(self.n)
        self._last_t: Optional[float] = None

    def compute(self, t, x, y, yaw, omega, ref):
        g = self.gains
        along, lateral, heading = frame_error(x, y, yaw, ref[0], ref[1], ref[2])
        if self._last_t is not None and t > self._last_t:
            self._integral = self._integral + along * (t - self._last_t)
        self._last_t = t
        v_d, omega_d, _ = geometric_law(along, lateral, heading, omega, ref[3], ref[4], self._integral,
                                        g['k_x'], g['k_z'], g['alpha'], g['k_i'])
        return v_d, omega_d


class BatchKanayama:
    name = 'kanayama_tracker'

    def __init__(self, n: int, gains: Optional[Mapping[str, object]] = None):
        self.n = n
        self.gains = _gain_arrays(KanayamaGains, n, gains)

    def reset(self) -> None:
        pass

    def compute(self, t, x, y, yaw, omega, ref):
        g = self.gains
        along, lateral, heading = frame_error(x, y, yaw, ref[0], ref[1], ref[2])
        return kanayama_law(along, lateral, heading, ref[3], ref[4], g['k_x'], g['k_y'], g['k_theta'])


BATCH_LAWS = {'geometric_tracker': BatchGeometric, 'kanayama_tracker': BatchKanayama}


def batch_law(name: str, n: int, gains: Optional[Mapping[str, object]] = None):
    """The batch form of law ``name`` for ``n`` robots; ValueError for a law without one."""
    if name not in BATCH_LAWS:
        raise ValueError(f'law {name!r} has no batch form; batch laws: {sorted(BATCH_LAWS)}')
    return BATCH_LAWS[name](n, gains)
