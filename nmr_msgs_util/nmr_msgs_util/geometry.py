"""Planar geometry shared by the cores: angle wrapping, the robot-frame error and its inverse, the exact arc."""
from __future__ import annotations

import math

import numpy as np

from nmr_msgs_util.types import ReferenceSample, RobotState, TrackingError

TWO_PI = 2.0 * math.pi


def wrap_angle(angle):
    """Wrap an angle (rad) to [-pi, pi): the one angle wrap of the suite.

    A plain float: ``(angle + pi) % 2 pi - pi`` (``wrap_scalar``). An array:
    ``angle - 2 pi floor((angle + pi) / 2 pi)``, the same value up to rounding
    without numpy's slow fmod (the batch simulator wraps every step).
    """
    if isinstance(angle, (float, int)):
        return wrap_scalar(angle)
    return wrap_array(np.array(angle, dtype=float))   # a copy: never the caller's array


def quaternion_to_yaw(q) -> float:
    """Yaw of a quaternion with fields x, y, z, w (rotation about z; roll/pitch ignored): any
    geometry_msgs/Quaternion, rclpy's or a bag reader's."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def wrap_array(angle: np.ndarray) -> np.ndarray:
    """``wrap_angle`` of a float array, without its conversion (the hot paths pass arrays).

    ``angle`` itself when every |angle| < 3 rad: the formula's floor is 0 there, so it would
    return ``angle - 0.0``, the same numbers (and the check costs half the formula)."""
    if np.abs(angle).max(initial=0.0) < 3.0:
        return angle
    return angle - TWO_PI * np.floor((angle + math.pi) * (1.0 / TWO_PI))


def robot_frame_error(state: RobotState, reference: ReferenceSample) -> TrackingError:
    """p - p_ref rotated into the robot frame: seed 001 eq. (2), (3), (6).

    dx^v = cos(yaw) dx + sin(yaw) dy
    dy^v = -sin(yaw) dx + cos(yaw) dy
    dphi^v = wrap(yaw - yaw_ref)
    Works element-wise on arrays.
    """
    dx = np.asarray(state.x) - reference.x
    dy = np.asarray(state.y) - reference.y
    along, lateral = to_robot_frame(dx, dy, np.cos(state.yaw), np.sin(state.yaw))
    heading = wrap_angle(np.asarray(state.yaw) - reference.yaw)
    if np.ndim(along) == 0:
        return TrackingError(float(along), float(lateral), float(heading))
    return TrackingError(along, lateral, heading)


def to_robot_frame(dx, dy, cos_yaw, sin_yaw):
    """(dx^v, dy^v): the world-frame offset (dx, dy) (m) seen from heading yaw, given as
    (cos yaw, sin yaw), seed 001 eq. (2): dx^v = cos dx + sin dy, dy^v = cos dy - sin dx."""
    return cos_yaw * dx + sin_yaw * dy, cos_yaw * dy - sin_yaw * dx


def from_robot_frame(along, lateral, cos_yaw, sin_yaw):
    """The inverse of ``to_robot_frame``: world-frame (dx, dy) (m) of a robot-frame offset."""
    return cos_yaw * along - sin_yaw * lateral, sin_yaw * along + cos_yaw * lateral


def pose_from_robot_frame_error(reference: ReferenceSample, along: float, lateral: float, heading: float):
    """The robot pose (x, y, yaw) whose ``robot_frame_error`` against ``reference`` is
    (along, lateral, heading) (m, m, rad): yaw = yaw_ref + heading, p = p_ref + R(yaw) (along, lateral)."""
    yaw = reference.yaw + heading
    dx, dy = from_robot_frame(along, lateral, math.cos(yaw), math.sin(yaw))
    return reference.x + dx, reference.y + dy, yaw


def unicycle_step(x, y, yaw, v, omega, h):
    """Exact unicycle pose after time ``h`` (s) at constant v (m/s), omega (rad/s).

    The exact arc, written in its chord form, which is well conditioned for
    every omega including 0::

        dtheta = omega h
        x += v h sinc(dtheta/2) cos(yaw + dtheta/2)
        y += v h sinc(dtheta/2) sin(yaw + dtheta/2)
        yaw = wrap(yaw + dtheta)         # to [-pi, pi)

    identical to ``x += v/omega (sin(yaw + omega h) - sin(yaw))`` etc.
    Returns ``(x, y, yaw)``: floats for scalar input, arrays otherwise.
    """
    inputs = (x, y, yaw, v, omega, h)
    x, y, yaw, v, omega, h = (np.asarray(value, dtype=float) for value in inputs)
    dtheta = omega * h
    half = 0.5 * dtheta
    chord = v * h * np.sinc(half / np.pi)
    mid = yaw + half
    new_x = x + chord * np.cos(mid)
    new_y = y + chord * np.sin(mid)
    new_yaw = (yaw + dtheta + np.pi) % TWO_PI - np.pi
    if all(np.ndim(value) == 0 for value in inputs):
        return float(new_x), float(new_y), float(new_yaw)
    return new_x, new_y, new_yaw


def wrap_scalar(angle: float) -> float:
    """``wrap_angle`` for one float, without numpy's per-call cost: [-pi, pi)."""
    return (angle + math.pi) % TWO_PI - math.pi


def unicycle_step_scalar(x: float, y: float, yaw: float, v: float, omega: float, h: float):
    """Plain-float version of :func:`unicycle_step`."""
    dtheta = omega * h
    half = 0.5 * dtheta
    sinc = math.sin(half) / half if half != 0.0 else 1.0
    chord = v * h * sinc
    mid = yaw + half
    return (x + chord * math.cos(mid), y + chord * math.sin(mid),
            (yaw + dtheta + math.pi) % TWO_PI - math.pi)


def advance_reference(sample: ReferenceSample, h: float) -> ReferenceSample:
    """``sample`` moved by h seconds along its own arc (v, omega held constant).

    Exact for lines and circles; for other references the error is of order
    h^2 * (v_dot, v omega_dot), used only to bridge the small offset between
    a reference stamp and a state stamp.
    """
    x, y, yaw = unicycle_step(sample.x, sample.y, sample.yaw, sample.v, sample.omega, h)
    return ReferenceSample(x, y, yaw, sample.v + sample.v_dot * h, sample.omega + sample.omega_dot * h,
                           sample.v_dot, sample.omega_dot)
