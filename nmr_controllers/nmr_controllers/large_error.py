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

One body for one robot and for N: ``bounded_error``, ``shown_reference`` and
``bounded_correction`` run on floats or (N,) arrays (``laws.elementwise``),
row by row (a row within both bounds keeps its own reference and command bit
for bit). ``LargeErrorRegime`` wraps a one-robot law (the node, the core loop),
``BatchLargeErrorRegime`` a batch law (``batch``: sweeps, Monte Carlo, tune),
so what is tuned on the batch is what the node runs.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from nmr_msgs_util.gains import gain, validate
from nmr_msgs_util.geometry import from_robot_frame, robot_frame_error
from nmr_msgs_util.types import ControllerOutput, ReferenceSample, RobotState, VelocityCommand

from nmr_controllers.batch import ReferenceStep, frame_error
from nmr_controllers.laws.elementwise import elementwise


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


def bounded_error(along, lateral, heading, limits: LargeErrorLimits):
    """``(along, lateral, heading, moved)``: the robot-frame error (m, m, rad; floats or (N,)
    arrays) with its position part shortened to ``max_position_error`` (same direction) and
    its heading clipped to ``max_heading_error`` (a bound of 0 leaves its part alone);
    ``moved``: which rows were bounded (a bool or a bool array). Unbounded rows are exact."""
    f = elementwise(along, heading)
    moved = False
    bound = limits.max_position_error
    if bound > 0.0:
        distance = f.sqrt(along * along + lateral * lateral)
        moved = distance > bound
        scale = f.select(moved, bound / f.maximum(distance, bound), 1.0)   # x * 1.0 is x
        along, lateral = along * scale, lateral * scale
    if limits.max_heading_error > 0.0:
        moved = moved | (abs(heading) > limits.max_heading_error)
        heading = f.clip(heading, limits.max_heading_error)
    return along, lateral, heading, moved


def shown_pose(x, y, yaw, cos_yaw, sin_yaw, along, lateral, heading):
    """The reference pose whose robot-frame error from (x, y, yaw) is (along, lateral, heading):
    p_ref = p - R(yaw) (along, lateral), yaw_ref = yaw - heading."""
    dx, dy = from_robot_frame(along, lateral, cos_yaw, sin_yaw)
    return x - dx, y - dy, yaw - heading


def bounded_correction(v, omega, v_ref, omega_ref, limits: LargeErrorLimits):
    """``(v, omega)`` within ``max_*_correction`` of (v_ref, omega_ref) (a bound of 0: not
    limited); floats or (N,) arrays, rows within the bounds unchanged."""
    f = elementwise(v, omega)
    return (_within(v, v_ref, limits.max_linear_correction, f),
            _within(omega, omega_ref, limits.max_angular_correction, f))


def _within(value, ref, bound: float, f):
    if bound <= 0.0:
        return value
    correction = value - ref
    return f.select(abs(correction) > bound, ref + f.copysign(bound, correction), value)


class _Regime:
    """``law`` under ``limits``: ``law`` keeps its own gains, measurement and memory (``reset``
    resets it); ``limits`` may be replaced at any time."""

    def __init__(self, law, limits: LargeErrorLimits = LargeErrorLimits()):
        self.law = law
        self.limits = limits

    @property
    def measurement(self) -> str:
        return getattr(self.law, 'measurement', 'odom')

    def reset(self) -> None:
        self.law.reset()


class LargeErrorRegime(_Regime):
    """A ``Law`` (``interface``) that runs ``law`` under ``limits``; see the module docstring."""

    def compute(self, t: float, state: RobotState, reference: ReferenceSample) -> ControllerOutput:
        error = robot_frame_error(state, reference)
        along, lateral, heading, moved = bounded_error(error.along_track, error.lateral, error.heading,
                                                       self.limits)
        shown = reference
        if moved:
            x, y, yaw = shown_pose(state.x, state.y, state.yaw, math.cos(state.yaw), math.sin(state.yaw),
                                   along, lateral, heading)
            shown = dataclasses.replace(reference, x=x, y=y, yaw=yaw)
        output = self.law.compute(t, state, shown)
        v, omega = bounded_correction(output.command.v, output.command.omega, reference.v, reference.omega,
                                      self.limits)
        if not moved and v == output.command.v and omega == output.command.omega:
            return output
        return ControllerOutput(VelocityCommand(v, omega), error,
                                {**output.diagnostics, 'large_error_regime': 1.0})


class BatchLargeErrorRegime(_Regime):
    """A batch law (``batch``) run under ``limits``, row by row: ``LargeErrorRegime`` for N robots.

    The error is taken from what the law reads (its odometry, or the pose sensor for a
    law whose ``measurement`` is 'pose'), as the node takes it from its state input.
    """

    @property
    def n(self) -> int:
        return self.law.n

    def compute(self, t, measured, reference: ReferenceStep):
        cos_yaw, sin_yaw = getattr(measured, 'cos_yaw', None), getattr(measured, 'sin_yaw', None)
        if cos_yaw is None:   # a pose sensor carries no (cos, sin)
            cos_yaw, sin_yaw = np.cos(measured.yaw), np.sin(measured.yaw)
        e = frame_error(measured.x, measured.y, measured.yaw, reference.x, reference.y, reference.yaw,
                        cos_yaw, sin_yaw, reference.cos_yaw, reference.sin_yaw)
        along, lateral, heading, moved = bounded_error(e.along_track, e.lateral, e.heading, self.limits)
        shown = reference
        if np.any(moved):
            x, y, yaw = shown_pose(measured.x, measured.y, measured.yaw, cos_yaw, sin_yaw, along, lateral, heading)
            yaw = np.where(moved, yaw, reference.yaw)
            shown = reference._replace(x=np.where(moved, x, reference.x), y=np.where(moved, y, reference.y),
                                       yaw=yaw, cos_yaw=np.where(moved, np.cos(yaw), reference.cos_yaw),
                                       sin_yaw=np.where(moved, np.sin(yaw), reference.sin_yaw))
        v, omega = self.law.compute(t, measured, shown)
        return bounded_correction(v, omega, reference.v, reference.omega, self.limits)
