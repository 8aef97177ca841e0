"""The steady-clock jump detector of system-time nodes (sim time uses rcl's jump callback)."""
import pytest

from nmr_msgs_util.time_jumps import BACKWARD_TOLERANCE_NS, SteadyJumpDetector, describe_jump

S = 1_000_000_000


def test_clocks_advancing_together_are_no_jump_even_when_late():
    detector = SteadyJumpDetector(S)
    assert detector.update(100 * S, 5 * S) is None  # the first reading has nothing to compare
    # a stalled process: both clocks advanced 3 s
    assert detector.update(103 * S, 8 * S) is None
    # NTP slew: 500 ppm over 0.1 s is 50 us
    assert detector.update(103 * S + 100_050_000, 8 * S + 100_000_000) is None


@pytest.mark.parametrize('step_ns', [-BACKWARD_TOLERANCE_NS - 1, -5 * S, S, 3600 * S])
def test_a_step_of_the_clock_is_reported_with_its_size(step_ns):
    detector = SteadyJumpDetector(S)
    detector.update(100 * S, 5 * S)
    assert detector.update(100 * S + 100_000_000 + step_ns, 5 * S + 100_000_000) == step_ns


def test_steps_below_the_thresholds_are_not_jumps():
    detector = SteadyJumpDetector(S)
    detector.update(0, 0)
    assert detector.update(S - 1, 0) is None
    assert detector.update(S - 1 - BACKWARD_TOLERANCE_NS + 1, 0) is None


def test_describe_jump():
    assert describe_jump(-12_340_000_000) == 'time jumped back by 12.340 s'
    assert describe_jump(2 * S) == 'time jumped forward by 2.000 s'
