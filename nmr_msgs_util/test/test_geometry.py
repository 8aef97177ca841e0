"""Closed-form checks of the shared planar geometry."""
import math

import numpy as np
import pytest

from nmr_msgs_util.geometry import (advance_reference, from_robot_frame, pose_from_robot_frame_error, robot_frame_error,
                                    to_robot_frame, wrap_angle)
from nmr_msgs_util.types import ReferenceSample, RobotState


@pytest.mark.parametrize('angle, wrapped', [(0.0, 0.0), (math.pi, -math.pi), (-math.pi, -math.pi),
                                            (3 * math.pi / 2, -math.pi / 2), (7.0, 7.0 - 2 * math.pi)])
def test_wrap_angle(angle, wrapped):
    assert float(wrap_angle(angle)) == pytest.approx(wrapped, abs=1e-12)


def test_robot_frame_error_by_hand():
    # robot at (1, 2) facing +y (yaw = pi/2), reference at (0, 2) facing +x:
    # world error p - p_ref = (1, 0); in the robot frame (x forward = +y world,
    # y left = -x world): along = 0, lateral = -1; heading = pi/2 - 0.
    e = robot_frame_error(RobotState(1.0, 2.0, math.pi / 2), ReferenceSample(0.0, 2.0, 0.0))
    assert (e.along_track, e.lateral, e.heading) == pytest.approx((0.0, -1.0, math.pi / 2), abs=1e-12)


def test_robot_frame_error_vectorised_matches_scalar():
    rng = np.random.default_rng(1)
    x, y, yaw, rx, ry, ryaw = rng.normal(size=(6, 50))
    batch = robot_frame_error(RobotState(x, y, yaw), ReferenceSample(rx, ry, ryaw))
    for i in (0, 17, 49):
        one = robot_frame_error(RobotState(x[i], y[i], yaw[i]), ReferenceSample(rx[i], ry[i], ryaw[i]))
        assert (batch.along_track[i], batch.lateral[i], batch.heading[i]) == pytest.approx(
            (one.along_track, one.lateral, one.heading), abs=1e-12)


def test_advance_reference_is_exact_on_a_circle():
    # circle of radius 2 about the origin, counter-clockwise at v = 1: omega = 0.5
    start = ReferenceSample(2.0, 0.0, math.pi / 2, 1.0, 0.5)
    for h in (0.01, 0.3, -0.2, 4.0):
        s = advance_reference(start, h)
        angle = 0.5 * h
        assert (s.x, s.y) == pytest.approx((2 * math.cos(angle), 2 * math.sin(angle)), abs=1e-12)
        assert float(wrap_angle(s.yaw - (math.pi / 2 + angle))) == pytest.approx(0.0, abs=1e-12)


def test_pose_from_robot_frame_error_inverts_robot_frame_error():
    reference = ReferenceSample(1.0, -2.0, 2.5)
    pose = pose_from_robot_frame_error(reference, 0.04, -0.08, -0.02)
    e = robot_frame_error(RobotState(*pose), reference)
    assert (e.along_track, e.lateral, e.heading) == pytest.approx((0.04, -0.08, -0.02), abs=1e-12)
    c, s = math.cos(0.7), math.sin(0.7)
    assert from_robot_frame(*to_robot_frame(0.3, -0.5, c, s), c, s) == pytest.approx((0.3, -0.5), abs=1e-12)
