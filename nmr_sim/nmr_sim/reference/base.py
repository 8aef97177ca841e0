"""Common interface of every reference trajectory (pure numpy, no rclpy).

A ``Reference`` maps time t (s, float or 1-D array) to a ``ReferenceSample``
(x, y, yaw, v, omega, v_dot, omega_dot; SI units, REP-103) that satisfies the
unicycle kinematics dx/dt = v cos(yaw), dy/dt = v sin(yaw), dyaw/dt = omega.

Time convention (all references):

* t < 0: the reference rests at its initial pose, v = omega = v_dot =
  omega_dot = 0.
* 0 <= t <= duration: the reference proper.
* t > duration (bounded references only): it holds its final pose, again with
  all rates zero.

``Scheduled`` adds a start-time offset and optional looping on top of any
reference. ``Limits`` holds the feasibility limits checked on construction;
violations raise ``InfeasibleReference`` naming the limit, the value and the
time.
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from nmr_msgs_util.gains import gain, validate
from nmr_msgs_util.geometry import wrap_angle
from nmr_msgs_util.types import ReferenceSample

FIELDS = ('x', 'y', 'yaw', 'v', 'omega', 'v_dot', 'omega_dot')
RATE_FIELDS = ('v', 'omega', 'v_dot', 'omega_dot')


class InfeasibleReference(ValueError):
    """A requested reference violates a kinematic limit (or cannot be built)."""


@dataclass(frozen=True)
class Limits:
    """Kinematic limits every reference is checked against on construction."""

    max_speed: float = gain(2.0, 0.0, 100.0, 'm/s', 'maximum |v_ref|')
    max_accel: float = gain(2.0, 0.0, 100.0, 'm/s^2', 'maximum |dv_ref/dt| (tangential)')
    max_yaw_rate: float = gain(3.0, 0.0, 100.0, 'rad/s', 'maximum |omega_ref|')
    max_curvature: float = gain(10.0, 0.0, 1000.0, '1/m', 'maximum |omega_ref / v_ref|')

    def __post_init__(self):
        validate(self)


def as_time(t):
    """(array of t, was_scalar) with t as a float64 1-D (or 0-D) array."""
    arr = np.asarray(t, dtype=float)
    if arr.ndim > 1:
        raise ValueError(f'sample(t) takes a float or 1-D array, got shape {arr.shape}')
    return arr, arr.ndim == 0


def pack(values: dict, scalar: bool) -> ReferenceSample:
    """Build a ReferenceSample of floats (scalar) or arrays from a field dict."""
    if scalar:
        return ReferenceSample(**{k: float(np.asarray(values[k]).reshape(-1)[0]) for k in FIELDS})
    return ReferenceSample(**{k: np.asarray(values[k], dtype=float) for k in FIELDS})


class Reference(ABC):
    """Abstract reference. Subclasses implement ``_evaluate`` and set ``duration``.

    ``_evaluate(t)`` receives a 1-D array with 0 <= t <= duration and returns a
    dict of the seven field arrays. The base class handles scalars, the rest
    before t = 0 and the hold after ``duration``.
    """

    duration: float = math.inf
    #: time window (s) used by ``path()`` and the feasibility check when unbounded
    window: float = 60.0

    @abstractmethod
    def _evaluate(self, t: np.ndarray) -> dict:
        """Field arrays for 0 <= t <= duration (1-D array)."""

    def sample(self, t) -> ReferenceSample:
        arr, scalar = as_time(t)
        flat = np.atleast_1d(arr)
        clipped = np.clip(flat, 0.0, self.duration)
        values = self._evaluate(clipped)
        outside = (flat < 0.0) | (flat > self.duration)
        if np.any(outside):
            values = {k: np.array(np.broadcast_to(values[k], flat.shape), dtype=float)
                      for k in FIELDS}
            for k in RATE_FIELDS:
                values[k][outside] = 0.0
        return pack(values, scalar)

    @property
    def bounded(self) -> bool:
        return math.isfinite(self.duration)

    def time_window(self) -> float:
        """End of the span shown by ``path`` / checked for feasibility."""
        return self.duration if self.bounded else self.window

    def path(self, step: float = 0.05) -> ReferenceSample:
        """Arrays sampled every ``step`` s over [0, duration] (or [0, window])."""
        if not step > 0.0:
            raise ValueError(f'path step must be > 0, got {step}')
        end = self.time_window()
        t = np.append(np.arange(0.0, end, step), end)
        return self.sample(t)

    # ------------------------------------------------------------------ checks
    def _check_feasibility(self, limits: Limits | None, name: str | None = None,
                           max_step: float = 0.005, max_points: int = 200_000) -> None:
        """Check speed, tangential accel, yaw rate and curvature on a fine grid.

        Raises InfeasibleReference('<name>: <limit> |value| = ... exceeds ...
        at t = ... s'). Besides the analytic v_dot, velocity jumps between
        grid points (e.g. an abrupt stop) are checked against max_accel.
        """
        limits = limits or Limits()
        name = name or type(self).__name__
        end = self.time_window()
        n = int(min(max_points, max(2, math.ceil(end / max_step) + 1)))
        t = np.linspace(0.0, end, n)
        dt = t[1] - t[0] if n > 1 else max_step
        if self.bounded:
            t = np.append(t, end + max(dt, 1e-6))  # sees an abrupt final stop
        s = self.sample(t)
        v, w, vd = np.abs(s.v), np.abs(s.omega), np.abs(s.v_dot)
        moving = v > 1e-6
        curv = np.where(moving, w / np.where(moving, v, 1.0), 0.0)
        checks = [('max_speed', 'speed |v|', v, limits.max_speed, 'm/s'),
                  ('max_accel', 'tangential acceleration |v_dot|', vd, limits.max_accel, 'm/s^2'),
                  ('max_yaw_rate', 'yaw rate |omega|', w, limits.max_yaw_rate, 'rad/s'),
                  ('max_curvature', 'curvature |omega/v|', curv, limits.max_curvature, '1/m')]
        tol = 1e-9
        for key, label, values, limit, unit in checks:
            bad = np.nonzero(values > limit * (1 + tol) + tol)[0]
            if bad.size:
                i = bad[np.argmax(values[bad])]
                raise InfeasibleReference(
                    f'{name}: {label} = {values[i]:.6g} {unit} exceeds {key} = {limit:.6g} '
                    f'{unit} at t = {t[i]:.3f} s')
        if t.size > 1:
            jump = np.abs(np.diff(s.v)) / np.diff(t)
            bad = np.nonzero(jump > 1.5 * limits.max_accel + 1e-6)[0]
            if bad.size:
                i = bad[0]
                raise InfeasibleReference(
                    f'{name}: tangential acceleration (velocity jump of '
                    f'{abs(s.v[i + 1] - s.v[i]):.6g} m/s in {t[i + 1] - t[i]:.3g} s) exceeds '
                    f'max_accel = {limits.max_accel:.6g} m/s^2 at t = {t[i]:.3f} s')


class Scheduled(Reference):
    """``reference`` shifted to start at ``start_time`` (s), optionally looped.

    Before ``start_time`` the reference rests at its initial pose with zero
    rates. With ``loop=True`` the reference repeats forever; this needs a
    bounded reference whose final pose equals its initial pose (position
    within ``tolerance`` m, yaw modulo 2 pi within ``tolerance`` rad). The yaw
    is kept continuous over laps (a closed loop turning by 2 pi adds 2 pi per
    lap).
    """

    def __init__(self, reference: Reference, start_time: float = 0.0, loop: bool = False,
                 tolerance: float = 1e-6):
        if not math.isfinite(start_time):
            raise ValueError(f'start_time must be finite, got {start_time}')
        self.reference = reference
        self.start_time = float(start_time)
        self.loop = bool(loop)
        self.lap_yaw = 0.0
        if self.loop:
            if not reference.bounded or reference.duration <= 0.0:
                raise ValueError(
                    f'cannot loop {type(reference).__name__}: it is unbounded or has zero '
                    f'duration (duration = {reference.duration})')
            first, last = reference.sample(0.0), reference.sample(reference.duration)
            gap = math.hypot(last.x - first.x, last.y - first.y)
            dyaw = float(wrap_angle(last.yaw - first.yaw))
            if gap > tolerance or abs(dyaw) > tolerance:
                raise ValueError(
                    f'cannot loop {type(reference).__name__}: final pose differs from initial '
                    f'pose by {gap:.3g} m and {dyaw:.3g} rad (tolerance {tolerance:g})')
            self.lap_yaw = last.yaw - first.yaw
            self.duration = math.inf
            self.window = self.start_time + reference.duration  # one lap
        else:
            self.duration = self.start_time + reference.duration
            self.window = self.start_time + reference.window

    def sample(self, t) -> ReferenceSample:
        arr, scalar = as_time(t)
        local = np.atleast_1d(arr) - self.start_time
        laps = np.zeros_like(local)
        if self.loop:
            period = self.reference.duration
            laps = np.where(local > 0.0, np.floor(local / period), 0.0)
            local = np.where(local > 0.0, local - laps * period, local)
        s = self.reference.sample(local)
        values = {k: np.asarray(getattr(s, k), dtype=float) for k in FIELDS}
        values['yaw'] = values['yaw'] + laps * self.lap_yaw
        return pack(values, scalar)

    def _evaluate(self, t):  # pragma: no cover - sample() is overridden
        raise NotImplementedError
