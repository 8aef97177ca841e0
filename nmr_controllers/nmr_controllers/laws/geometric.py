"""Geometric-convergence tracker of seed 001 (the MART-robot paper), eq. (12a,b).

Symbols (seed 001 notation -> meaning, unit):

| paper | here | meaning | unit |
|---|---|---|---|
| dx^v, dy^v, dphi^v | error.along_track, .lateral, .heading | p - p_ref in the robot frame, eq. (2), (6) | m, m, rad |
| dz^v | heading_measure | dphi^v + alpha dy^v sign(v_ref), Sec. 4, eq. (3') | rad |
| K_x, K_z | k_x, k_z | first-order rates of dx^v and dz^v, eq. (13a,b) | 1/s |
| alpha | alpha | desired heading error per lateral error | rad/m |
| K_i | k_i | integral gain on dx^v, Sec. 6.2 | 1/s^2 |
| omega | state.omega | the robot's *measured* yaw rate | rad/s |

Law (eq. 12a,b, with the optional integral of Sec. 6.2)::

    dv     = -K_x dx^v - (1 - cos dphi^v) v_ref - omega dy^v - K_i * int(dx^v dt)
    domega = -K_z dz^v - alpha sin(dphi^v) |v_ref| + alpha omega dx^v sign(v_ref)
    v_d = v_ref + dv,   omega_d = omega_ref + domega

Interpretations (the OCR of seed 001 is partly garbled):

* Error sign. Eq. (2) is read as dp = p - p_ref (robot minus reference);
  only with that sign do eq. (8a-c) follow from eq. (1) and (6), which we
  re-derived: d/dt dx^v = v - cos(dphi) v_ref + omega dy^v, etc.
* Which omega. Eq. (9a), (11b) contain the robot's *actual* yaw rate omega
  (eq. 8 is kinematics of the real robot), so the linearising terms of eq.
  (12) use the measured omega (``state.omega``, from odometry). Sec. 3 states
  the paper's assumption that "v, omega, x, y and phi can all be measured or
  estimated". Using the commanded omega instead would make eq. (12b)
  implicit in omega_d (singular at alpha dx^v sign(v_ref) = 1); using
  omega_ref would leave (omega - omega_ref) dy^v uncancelled.
* sign(0) = 0: while the reference stands still (v_ref = 0) the lateral
  coupling is off and dz^v = dphi^v, as eq. (3') literally gives; the lateral
  error cannot be reduced without motion anyway (Sec. 7, "compensation of
  the lateral error only starts once the MR starts moving").
* Integral term: -K_i int dx^v dt (Sec. 6.2 prints "-K_i int dx^v dt" for
  "the steady-state error of dx^v"); the critically damped choice is
  K_i = K_x^2 / 4. It is integrated with the step between successive
  ``compute`` times (rectangle rule), reset by ``reset()``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Optional

import numpy as np

from nmr_controllers.batch import ReferenceStep, gain_arrays, odometry_error
from nmr_controllers.laws.elementwise import elementwise
from nmr_msgs_util.gains import gain, validate
from nmr_msgs_util.geometry import robot_frame_error
from nmr_msgs_util.types import ControllerOutput, ReferenceSample, RobotState, VelocityCommand


@dataclass(frozen=True)
class GeometricGains:
    """Gains of eq. (12a,b); defaults are seed 001 simulations 1-2."""

    k_x: float = gain(5.0, 0.0, 1000.0, '1/s', 'K_x: decay rate of the along-track error, eq. (13a)')
    k_z: float = gain(5.0, 0.0, 1000.0, '1/s', 'K_z: decay rate of the heading measure dz, eq. (13b)')
    alpha: float = gain(1.0, 0.0, 100.0, 'rad/m', 'alpha: heading error wanted per metre of lateral error, eq. (3\')')
    k_i: float = gain(0.0, 0.0, 250000.0, '1/s^2', 'K_i: integral gain on the along-track error (critically damped: K_x^2/4)')

    def __post_init__(self):
        validate(self)


def geometric_law(along_track, lateral, heading, omega, v_ref, omega_ref, integral,
                  k_x, k_z, alpha, k_i, cos_heading=None, sin_heading=None):
    """Eq. (12a,b) on floats or equally shaped (broadcastable) numpy arrays.

    Inputs: the p - p_ref robot-frame error (m, m, rad), the measured yaw rate
    omega (rad/s), v_ref (m/s), omega_ref (rad/s), the along-track integral
    int dx^v dt (m s) and the gains. Returns ``(v_d, omega_d, dz^v)``: floats
    for scalar input, arrays otherwise. The one implementation of the law,
    used by ``GeometricTracker.compute`` and the batch simulator.
    ``cos_heading``, ``sin_heading``: cos and sin of ``heading`` if the caller
    has them already (the batch plant carries them).
    """
    f = elementwise(heading, v_ref)
    if cos_heading is None:
        cos_heading, sin_heading = f.cos(heading), f.sin(heading)
    direction = f.sign(v_ref)
    heading_measure = heading + alpha * lateral * direction
    dv = (-k_x * along_track
          - (1.0 - cos_heading) * v_ref
          - omega * lateral
          - k_i * integral)
    domega = (-k_z * heading_measure
              - alpha * sin_heading * abs(v_ref)
              + alpha * omega * along_track * direction)
    v_d = v_ref + dv
    omega_d = omega_ref + domega
    if np.ndim(v_d) == 0 and np.ndim(omega_d) == 0:
        return float(v_d), float(omega_d), float(heading_measure)
    return v_d, omega_d, heading_measure


class GeometricTracker:
    """Seed 001 eq. (12a,b) tracker; see the module docstring."""

    Gains = GeometricGains
    measurement = 'odom'

    def __init__(self, gains: GeometricGains = GeometricGains()):
        self.gains = gains
        self.reset()

    def reset(self) -> None:
        self._integral = 0.0
        self._last_t = None

    def compute(self, t: float, state: RobotState, reference: ReferenceSample) -> ControllerOutput:
        g = self.gains
        error = robot_frame_error(state, reference)
        if self._last_t is not None and t > self._last_t:
            self._integral += error.along_track * (t - self._last_t)
        self._last_t = t
        v_d, omega_d, heading_measure = geometric_law(
            error.along_track, error.lateral, error.heading, state.omega, reference.v, reference.omega,
            self._integral, g.k_x, g.k_z, g.alpha, g.k_i)
        command = VelocityCommand(v_d, omega_d)
        return ControllerOutput(command, error, {
            'heading_measure': heading_measure, 'along_track_integral': self._integral})


# ------------------------------------------------------------------ N robots

class BatchGeometric:
    """Eq. (12a,b) for N robots: ``geometric_law`` on arrays, the along-track integral per robot."""

    name = 'geometric_tracker'

    def __init__(self, n: int, gains: Optional[Mapping[str, object]] = None):
        self.n = n
        self.gains = gain_arrays(GeometricGains, n, gains)
        self.reset()

    def reset(self) -> None:
        self._integral = np.zeros(self.n)
        self._last_t: Optional[float] = None

    def compute(self, t, odometry, reference: ReferenceStep):
        g = self.gains
        e = odometry_error(odometry, reference)
        integral = 0.0   # with K_i = 0 for every robot the integral has no effect: not accumulated
        if not isinstance(g['k_i'], float) or g['k_i'] != 0.0:
            if self._last_t is not None and t > self._last_t:
                self._integral = self._integral + e.along_track * (t - self._last_t)
            integral = self._integral
        self._last_t = t
        v_d, omega_d, _ = geometric_law(e.along_track, e.lateral, e.heading, odometry.omega, reference.v,
                                        reference.omega, integral, g['k_x'], g['k_z'], g['alpha'],
                                        g['k_i'], e.cos_heading, e.sin_heading)
        return v_d, omega_d
