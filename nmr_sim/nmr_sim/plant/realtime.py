"""How much simulated time a real-time plant tick integrates, and with which command; pure.

A real robot keeps moving with its last command while its software is late,
until its own cmd_vel watchdog stops it. A plant process that was held up (a
stop of 0.3 s, a slow machine) must do the same: integrate the time that
actually elapsed, the last command while it is younger than ``timeout``, zero
after that. At most ``timeout`` of the gap is integrated in all (the robot
then stands still anyway, and minutes of substeps would stall the node again);
the rest is dropped and reported.

The plant publishes on its timer's grid, one state per period stamped with the
period's scheduled time (``tick_period``, ``periods_due``). A tick that comes late, past one or
more periods its timer then skipped, publishes each of those periods in turn,
late but not lost: a subscriber sees a burst, the bag every period. Only periods
beyond ``timeout`` of a stall are dropped (one state at the tick's own period
after them).
"""
from __future__ import annotations

from typing import List, NamedTuple, Optional


class TickSegments(NamedTuple):
    held_ns: int     # integrate with the last command
    zero_ns: int     # then with a zero command (the command timed out)
    dropped_ns: int  # not integrated (beyond ``timeout``)


def tick_segments(last_tick_ns: int, now_ns: int, command_ns: Optional[int], timeout_ns: int) -> TickSegments:
    """Split the interval (last_tick, now] of a real-time tick.

    ``command_ns``: receive time of the command in use (None: no command yet).
    A negative interval (a clock that went back) integrates nothing.
    """
    elapsed = max(0, now_ns - last_tick_ns)
    total = min(elapsed, timeout_ns)
    valid_until = -1 if command_ns is None else command_ns + timeout_ns
    held = min(max(valid_until - last_tick_ns, 0), total)
    return TickSegments(held, total - held, elapsed - total)


def tick_period(now_ns: int, until_next_ns: int, period_ns: int, grid_ns: Optional[int]) -> int:
    """The period (ns) a timer tick at ``now_ns`` belongs to: the timer's next call time minus
    one period (rcl keeps its next call on its grid, skipping the periods it missed), never
    after ``now_ns``. Read with some microseconds of error, so rounded to the grid through
    ``grid_ns`` (the first tick's period; None: this is the first tick)."""
    raw = now_ns + until_next_ns - period_ns
    if grid_ns is not None:
        raw = grid_ns + round((raw - grid_ns) / period_ns) * period_ns
    return min(now_ns, raw)


def periods_due(last_ns: Optional[int], scheduled_ns: int, period_ns: int, timeout_ns: int) -> List[int]:
    """Stamps (ns) a tick scheduled at ``scheduled_ns`` publishes after the period ``last_ns``
    (None: the first tick, which publishes its own period): every period of (last, scheduled]
    while within ``timeout`` of ``last``, then ``scheduled`` itself if it lies beyond (the
    interval up to it is then integrated up to the timeout, ``tick_segments``). Nothing for a
    tick that is not after ``last``."""
    if last_ns is None:
        return [scheduled_ns]
    if scheduled_ns <= last_ns:
        return []
    reach = min(scheduled_ns, last_ns + timeout_ns)
    stamps = list(range(last_ns + period_ns, reach + 1, period_ns))
    if not stamps or stamps[-1] != scheduled_ns:
        stamps.append(scheduled_ns)
    return stamps
