"""The large-error regime every tracking law runs in: what a law is shown and may ask for far off.

The tracking laws are local: their gains are set for errors of centimetres,
on a robot that executes what it is told. Started against a moving robot a
metre off (a hot swap, a restart, a stall), they ask for several rad/s of
correction. A real robot's inner loop cannot follow that: on ``mart_like``
the wheel setpoints are rate limited (2 rad/s^2, 1 m/s^2) behind an 80 ms lag
and 10-30 ms of transport delay. Reversing a 3 rad/s command then takes 3 s,
the law over-corrects, and every law at its default gains limit-cycles 1-3 m
off, swapped in or started fresh (measured on the core loop with 30 ms of
command delay; the same loop without the plant's rate limits converges, with
or without lag and delay). A loop with a rate limit a only follows a
correction of gain K without overshoot while the correction stays below
about a / K, so the correction itself must be bounded, not only the command.

Two bounds, both inactive in normal tracking (0 switches one off):

* the error the law sees: a position error longer than
  ``max_position_error`` is shortened to it (same direction), a heading
  error beyond ``max_heading_error`` is clipped. The law gets a *virtual
  reference* that differs from the real one by that shift (pose only: the
  reference's velocities and their rates are kept as feedforward), so the
  law's own computation, observer and memory are untouched, whatever its
  form;
* the correction it may ask for: ``|v - v_ref| <= max_linear_correction``,
  ``|omega - omega_ref| <= max_angular_correction``.

Below both bounds the law's command is its own, bit for bit (the wrapper
passes the real reference and the unchanged command). The reported tracking
error is always the real one.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from nmr_msgs_util.gains import gain, validate
from nmr_msgs_util.geometry import from_robot_frame, robot_frame_error
from nmr_msgs_util.types import ControllerOutput, ReferenceSample, RobotState, TrackingError, VelocityCommand


@dataclass(frozen=True)
class LargeErrorLimits:
    max_position_error: float = gain(0.1, 0.0, 100.0, 'm',
                                     'position error shown to the law at most (longer: shortened); 0 = off')
    max_heading_error: float = gain(0.3, 0.0, math.pi, 'rad',
                                    'heading error shown to the law at most (larger: clipped); 0 = off')
    max_linear_correction: float = gain(0.5, 0.0, 100.0, 'm/s', 'largest |v - v_ref| commanded; 0 = off')
    max_angular_correction: float = gain(1.0, 0.0, 100.0, 'rad/s', 'largest |omega - omega_ref| commanded; 0 = off')

    def __post_init__(self):
        validate(self)


#: every bound off: the law exactly as published (the paper cases)
OFF = LargeErrorLimits(0.0, 0.0, 0.0, 0.0)


def bounded_error(error: TrackingError, limits: LargeErrorLimits) -> TrackingError:
    """``error`` with its position part shortened to ``max_position_error`` and its
    heading clipped to ``max_heading_error`` (a bound of 0 leaves its part alone)."""
    along, lateral, heading = error.along_track, error.lateral, error.heading
    distance = math.hypot(along, lateral)
    if 0.0 < limits.max_position_error < distance:
        scale = limits.max_position_error / distance
        along, lateral = along * scale, lateral * scale
    if limits.max_heading_error > 0.0:
        heading = _clip(heading, limits.max_heading_error)
    return TrackingError(along, lateral, heading)


def virtual_reference(state: RobotState, reference: ReferenceSample, error: TrackingError) -> ReferenceSample:
    """The reference with its pose moved so that ``robot_frame_error(state, result)`` is
    ``error``: p_ref = p - R(yaw) (along, lateral), yaw_ref = yaw - heading; velocities kept."""
    dx, dy = from_robot_frame(error.along_track, error.lateral, math.cos(state.yaw), math.sin(state.yaw))
    return dataclasses.replace(reference, x=state.x - dx, y=state.y - dy, yaw=state.yaw - error.heading)


def _clip(value: float, bound: float) -> float:
    return max(-bound, min(bound, value))


def bounded_correction(command: VelocityCommand, reference: ReferenceSample,
                       limits: LargeErrorLimits) -> VelocityCommand:
    """``command`` within ``max_*_correction`` of (v_ref, omega_ref) (a bound of 0: not limited)."""
    v, omega = command.v, command.omega
    if limits.max_linear_correction > 0.0:
        v = reference.v + _clip(v - reference.v, limits.max_linear_correction)
    if limits.max_angular_correction > 0.0:
        omega = reference.omega + _clip(omega - reference.omega, limits.max_angular_correction)
    if v == command.v and omega == command.omega:
        return command
    return VelocityCommand(v, omega)


class LargeErrorRegime:
    """A ``Law`` (``interface``) that runs ``law`` under ``limits``; see the module docstring.

    ``law`` keeps its own gains, measurement and memory (``reset`` resets it);
    ``limits`` may be replaced at any time.
    """

    def __init__(self, law, limits: LargeErrorLimits = LargeErrorLimits()):
        self.law = law
        self.limits = limits

    @property
    def measurement(self) -> str:
        return getattr(self.law, 'measurement', 'odom')

    def reset(self) -> None:
        self.law.reset()

    def compute(self, t: float, state: RobotState, reference: ReferenceSample) -> ControllerOutput:
        error = robot_frame_error(state, reference)
        shown = bounded_error(error, self.limits)
        if shown != error:
            reference_shown = virtual_reference(state, reference, shown)
        else:
            reference_shown = reference
        output = self.law.compute(t, state, reference_shown)
        command = bounded_correction(output.command, reference, self.limits)
        if reference_shown is reference and command is output.command:
            return output
        return ControllerOutput(command, error, {**output.diagnostics, 'large_error_regime': 1.0})
