"""What a real-time plant tick integrates: the elapsed time, the command while valid, zero after."""
from nmr_sim.plant.realtime import TickSegments, tick_segments

MS = 1_000_000
TIMEOUT = 500 * MS


def test_a_normal_tick_holds_the_command_over_its_period():
    assert tick_segments(1000 * MS, 1010 * MS, 1005 * MS, TIMEOUT) == TickSegments(10 * MS, 0, 0)


def test_a_stall_shorter_than_the_timeout_is_integrated_whole():
    # the process stopped 300 ms: a robot goes on with its last command meanwhile
    assert tick_segments(1000 * MS, 1300 * MS, 995 * MS, TIMEOUT) == TickSegments(300 * MS, 0, 0)


def test_the_command_expires_inside_a_late_tick():
    # command received at 1000 ms: valid to 1500 ms; the tick covers 1400..1800 ms
    assert tick_segments(1400 * MS, 1800 * MS, 1000 * MS, TIMEOUT) == TickSegments(100 * MS, 300 * MS, 0)


def test_a_long_stall_integrates_at_most_the_timeout():
    assert tick_segments(0, 10_000 * MS, 0, TIMEOUT) == TickSegments(TIMEOUT, 0, 9_500 * MS)


def test_no_command_and_backward_intervals():
    assert tick_segments(0, 20 * MS, None, TIMEOUT) == TickSegments(0, 20 * MS, 0)
    assert tick_segments(100 * MS, 50 * MS, 90 * MS, TIMEOUT) == TickSegments(0, 0, 0)
