"""What a real-time plant tick integrates (the elapsed time, the command while valid, zero after) and which periods it publishes."""
from nmr_sim.plant.realtime import TickSegments, periods_due, tick_period, tick_segments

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


PERIOD = 2 * MS


def test_an_on_time_tick_publishes_its_own_period():
    assert periods_due(100 * MS, 102 * MS, PERIOD, TIMEOUT) == [102 * MS]


def test_a_late_tick_publishes_every_period_its_timer_skipped():
    # the timer skipped 104 and 106 ms (the tick ran at 108.9 ms, scheduled 108): none is lost
    assert periods_due(102 * MS, 108 * MS, PERIOD, TIMEOUT) == [104 * MS, 106 * MS, 108 * MS]


def test_a_stall_beyond_the_timeout_drops_the_periods_past_it():
    stamps = periods_due(0, 2_000 * MS, PERIOD, TIMEOUT)
    assert stamps[:2] == [2 * MS, 4 * MS] and stamps[-2:] == [500 * MS, 2_000 * MS]
    assert len(stamps) == 251


def test_a_tick_not_after_the_last_period_publishes_nothing_and_off_grid_ticks_are_kept():
    assert periods_due(100 * MS, 100 * MS, PERIOD, TIMEOUT) == []
    assert periods_due(100 * MS, 99 * MS, PERIOD, TIMEOUT) == []
    assert periods_due(100 * MS, 103 * MS, PERIOD, TIMEOUT) == [102 * MS, 103 * MS]


def test_a_tick_belongs_to_the_period_before_the_timers_next_call_rounded_to_its_grid():
    # first tick at 101.2 ms, next call at 120 ms (period 20 ms): period 100 ms, the grid's origin
    assert tick_period(101_200_000, 18_800_000, 20 * MS, None) == 100 * MS
    # a later tick read 30 us off the grid, 2.5 ms late: its period is 140 ms
    assert tick_period(142_500_000, 17_530_000, 20 * MS, 100 * MS) == 140 * MS
    # a tick three periods late (rcl skipped two): the period before the next call, 200 ms
    assert tick_period(219_000_000, 1_000_000, 20 * MS, 100 * MS) == 200 * MS
    # never after the tick itself
    assert tick_period(100 * MS, 30 * MS, 20 * MS, None) == 100 * MS


def test_the_first_tick_publishes_its_own_period():
    assert periods_due(None, 100 * MS, PERIOD, TIMEOUT) == [100 * MS]
