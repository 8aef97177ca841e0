"""How much simulated time a real-time plant tick integrates, and with which command; pure.

A real robot keeps moving with its last command while its software is late,
until its own cmd_vel watchdog stops it. A plant process that was held up (a
stop of 0.3 s, a slow machine) must do the same: integrate the time that
actually elapsed, the last command while it is younger than ``timeout``, zero
after that. At most ``timeout`` of the gap is integrated in all (the robot
then stands still anyway, and minutes of substeps would stall the node again);
the rest is dropped and reported.
"""
from __future__ import annotations

from typing import NamedTuple, Optional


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
