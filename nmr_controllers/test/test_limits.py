"""CommandLimiter: magnitude, then rate; dt from stamps; seeded from the robot's motion."""
import math

import pytest

from nmr_controllers.limits import CommandLimiter, CommandLimits
from nmr_msgs_util.types import VelocityCommand as V


class approx:
    """A VelocityCommand equal to (v, omega) within 1e-12."""

    def __init__(self, v, omega):
        self.expected = (v, omega)

    def __eq__(self, command):
        return (command.v, command.omega) == pytest.approx(self.expected, abs=1e-12)

    def __repr__(self):
        return f'approx{self.expected}'


LIMITS = CommandLimits(max_linear=1.0, max_angular=2.0, max_linear_accel=10.0, max_angular_accel=20.0)


def test_first_call_clips_magnitude_only():
    lim = CommandLimiter(LIMITS)
    assert lim.limit(V(5.0, -5.0), 0.0) == V(1.0, -2.0)


def test_rate_limit_relative_to_the_previous_output():
    lim = CommandLimiter(LIMITS)
    lim.reset(V(0.0, 0.0))
    assert lim.limit(V(1.0, 2.0), 0.01) == approx(0.1, 0.2)
    assert lim.limit(V(1.0, 2.0), 0.01) == approx(0.2, 0.4)


def test_limit_at_takes_dt_from_stamps_and_one_period_when_unknown():
    lim = CommandLimiter(LIMITS)
    lim.reset(V(0.0, 0.0))
    # stamp unknown after a reset: one control period (0.02 s), never a free jump to saturation
    assert lim.limit_at(V(1.0, 0.0), 5_000_000_000, 0.02) == approx(0.2, 0.0)
    assert lim.limit_at(V(1.0, 0.0), 5_010_000_000, 0.02) == approx(0.3, 0.0)
    # the same stamp again (a timer tick with no newer state): one period too
    assert lim.limit_at(V(1.0, 0.0), 5_010_000_000, 0.02) == approx(0.5, 0.0)


def test_seeded_with_the_measured_motion_a_moving_robot_is_not_braked():
    lim = CommandLimiter(LIMITS)
    assert not lim.started
    lim.reset(V(0.8, 0.5))
    assert lim.started
    assert lim.limit_at(V(0.8, 0.5), 0, 0.01) == approx(0.8, 0.5)


def test_non_finite_command_is_refused():
    with pytest.raises(ValueError, match='non-finite'):
        CommandLimiter(LIMITS).limit(V(math.nan, 0.0), 0.01)
