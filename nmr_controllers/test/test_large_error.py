"""The large-error regime's one body on floats and on arrays, row by row."""
import math

import numpy as np

from nmr_controllers.large_error import OFF, LargeErrorLimits, bounded_correction, bounded_error, shown_pose
from nmr_msgs_util.geometry import robot_frame_error
from nmr_msgs_util.types import ReferenceSample, RobotState

LIMITS = LargeErrorLimits()   # 0.1 m, 0.3 rad, 0.5 m/s, 1 rad/s


def test_error_beyond_the_bounds_is_shortened_and_clipped_and_the_rest_is_exact():
    along = np.array([0.6, 0.03, -0.05, 0.0])
    lateral = np.array([-0.8, 0.04, 0.0, 0.0])
    heading = np.array([0.1, -0.2, 2.0, -0.4])
    a, l, h, moved = bounded_error(along, lateral, heading, LIMITS)
    assert moved.tolist() == [True, False, True, True]
    assert np.allclose([a[0], l[0]], [0.06, -0.08], atol=1e-15)          # 1 m shortened to 0.1 m, same direction
    assert h.tolist() == [0.1, -0.2, 0.3, -0.3]
    assert (a[1:] == along[1:]).all() and (l[1:] == lateral[1:]).all()   # within the position bound: untouched
    for i in range(4):   # the float form is the same body
        scalar = bounded_error(float(along[i]), float(lateral[i]), float(heading[i]), LIMITS)
        assert scalar == (a[i], l[i], h[i], moved[i])
    off = bounded_error(along, lateral, heading, OFF)
    assert off[3] is False and all((x == y).all() for x, y in zip(off[:3], (along, lateral, heading)))


def test_the_shown_reference_has_the_bounded_error():
    state = RobotState(1.0, 2.0, 0.7)
    x, y, yaw = shown_pose(state.x, state.y, state.yaw, math.cos(0.7), math.sin(0.7), 0.06, -0.08, 0.3)
    e = robot_frame_error(state, ReferenceSample(x=x, y=y, yaw=yaw, v=0.5, omega=0.0))
    assert math.isclose(e.along_track, 0.06, abs_tol=1e-15) and math.isclose(e.lateral, -0.08, abs_tol=1e-15)
    assert math.isclose(e.heading, 0.3, abs_tol=1e-15)


def test_correction_is_bounded_around_the_reference_velocities():
    v, omega = bounded_correction(np.array([1.5, 0.6, -0.2]), np.array([-3.0, 0.2, 0.9]), 0.5, 0.1, LIMITS)
    assert v.tolist() == [1.0, 0.6, 0.0] and omega.tolist() == [-0.9, 0.2, 0.9]
    assert bounded_correction(1.5, -3.0, 0.5, 0.1, LIMITS) == (1.0, -0.9)
    assert bounded_correction(1.5, -3.0, 0.5, 0.1, OFF) == (1.5, -3.0)
