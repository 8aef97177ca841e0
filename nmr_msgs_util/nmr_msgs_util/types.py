"""Plain data types shared by every pure core (no rclpy, no message types).

All quantities are SI and REP-103: x forward, y left, yaw counter-clockwise
about z, in the world frame ``odom`` unless stated otherwise.

Fields may hold Python floats or equally shaped numpy arrays, so the same
types carry one sample or a vectorised batch (reference over a time grid,
many robots at once).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np


@dataclass(frozen=True)
class RobotState:
    """What a controller knows about the robot.

    | field | unit | meaning |
    |---|---|---|
    | x, y | m | position in ``odom`` |
    | yaw | rad | heading in ``odom`` |
    | v | m/s | measured forward speed (body x) |
    | omega | rad/s | measured yaw rate |
    """

    x: float
    y: float
    yaw: float
    v: float = 0.0
    omega: float = 0.0


@dataclass(frozen=True)
class ReferenceSample:
    """A feasible reference at time t: pose, body velocities and their rates.

    Consistent with unicycle kinematics: dx/dt = v cos(yaw),
    dy/dt = v sin(yaw), dyaw/dt = omega.

    | field | unit | meaning |
    |---|---|---|
    | x, y | m | reference position in ``odom`` |
    | yaw | rad | reference heading in ``odom`` |
    | v | m/s | v_ref, forward speed |
    | omega | rad/s | omega_ref, yaw rate |
    | v_dot | m/s^2 | dv_ref/dt |
    | omega_dot | rad/s^2 | domega_ref/dt |
    """

    x: float
    y: float
    yaw: float
    v: float = 0.0
    omega: float = 0.0
    v_dot: float = 0.0
    omega_dot: float = 0.0

    def at(self, index: int) -> "ReferenceSample":
        """One sample of a vectorised reference."""
        return ReferenceSample(*(float(np.asarray(getattr(self, name))[index])
                                 for name in self.__dataclass_fields__))


@dataclass(frozen=True)
class VelocityCommand:
    """Desired body velocities sent to the velocity-controlled robot.

    v in m/s (linear.x), omega in rad/s (angular.z).
    """

    v: float
    omega: float


@dataclass(frozen=True)
class TrackingError:
    """Pose error p - p_ref expressed in the robot frame (seed 001, eq. 6).

    along_track (m): error in driving direction (seed 001's dx^v);
    lateral (m): error to the robot's left (dy^v);
    heading (rad): yaw - yaw_ref wrapped to [-pi, pi) (dphi^v, ``geometry.wrap_angle``).
    A positive lateral error means the robot is left of the reference.
    """

    along_track: float
    lateral: float
    heading: float


@dataclass(frozen=True)
class ControllerOutput:
    """Result of one ``Law.compute`` call (``nmr_controllers.interface``).

    ``diagnostics`` carries law-specific internals (sliding variables,
    observer estimates, ...) by descriptive name, for logging only.
    """

    command: VelocityCommand
    error: TrackingError
    diagnostics: Mapping[str, float] = field(default_factory=dict)
