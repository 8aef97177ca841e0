"""Jumps of a node's ROS time, either way: a pure detector and the rclpy hook of every node.

A bag played with ``--loop --clock`` sends sim time back to the bag's start, a
restarted lockstep simulator sends it back to 0, a paused player resumes with a
forward jump, and NTP can step the system clock. Any of them left a node acting
on stale or future-stamped data (a controller kept publishing its last command
because ``now - stamp`` was negative). Every nmr node therefore watches its
clock and handles a jump explicitly:

* sim time (``use_sim_time``): rcl's jump callback, any backward step or a
  forward step of at least ``time_jump_threshold``; the first ``/clock`` (time
  leaving 0) is not a jump;
* system time: rcl reports no jumps of the system clock, so a steady timer
  compares how far ROS time and the monotonic clock advanced
  (``SteadyJumpDetector``); a stalled process advances both alike, which is a
  stall, not a jump.
"""
from __future__ import annotations

import time
from typing import Callable, Optional

NS_PER_S = 1_000_000_000
BACKWARD_TOLERANCE_NS = 50_000_000  # NTP slew (<= 500 ppm) stays far below this per check
MAX_READ_NS = 1_000_000  # the two clocks read further apart than this (preempted): no verdict
CHECK_PERIOD_S = 0.1


class SteadyJumpDetector:
    """Flags a step of a clock against the monotonic clock; pure.

    ``update(clock_ns, steady_ns)`` returns the jump (ns, signed: how much more
    the clock advanced than the steady clock since the previous call) when it
    is below ``-BACKWARD_TOLERANCE_NS`` or at least ``forward_threshold_ns``,
    else None.
    """

    def __init__(self, forward_threshold_ns: int):
        self.forward_threshold_ns = forward_threshold_ns
        self._last: Optional[tuple] = None

    def update(self, clock_ns: int, steady_ns: int) -> Optional[int]:
        last, self._last = self._last, (clock_ns, steady_ns)
        if last is None:
            return None
        excess = (clock_ns - last[0]) - (steady_ns - last[1])
        if excess < -BACKWARD_TOLERANCE_NS or excess >= self.forward_threshold_ns:
            return excess
        return None


def describe_jump(delta_ns: int) -> str:
    """'time jumped back by 12.340 s' (or forward)."""
    return f'time jumped {"back" if delta_ns < 0 else "forward"} by {abs(delta_ns) / NS_PER_S:.3f} s'


def watch_time_jumps(node, on_jump: Callable[[int], None]):
    """Declare ``time_jump_threshold`` and call ``on_jump(delta_ns)`` on every jump of the node's clock.

    The callback runs in the node's executor (the ``/clock`` subscription or a timer).
    Returns the jump handle or timer: keep it as long as the node watches.
    """
    from rclpy.clock import Clock, ClockType, JumpThreshold
    from rclpy.duration import Duration
    from nmr_msgs_util.ros_params import declare

    threshold_s = declare(node, 'time_jump_threshold', 1.0,
                          'a forward step of the node clock at least this large is a time jump '
                          '(any backward step is one)', 's', 0.001, 1e6, read_only=True)
    clock = node.get_clock()
    if node.get_parameter('use_sim_time').value:
        def post(jump) -> None:
            delta = jump.delta.nanoseconds
            if clock.now().nanoseconds - delta != 0:  # time leaving 0 is the first /clock, not a jump
                on_jump(delta)

        return clock.create_jump_callback(
            JumpThreshold(min_forward=Duration(seconds=threshold_s), min_backward=Duration(nanoseconds=-1),
                          on_clock_change=False), post_callback=post)
    detector = SteadyJumpDetector(int(threshold_s * NS_PER_S))

    def check() -> None:
        # a process preempted between the two reads (a loaded machine) would look like a jump
        before = time.monotonic_ns()
        now = clock.now().nanoseconds
        after = time.monotonic_ns()
        if after - before > MAX_READ_NS:
            return
        delta = detector.update(now, (before + after) // 2)
        if delta is not None:
            on_jump(delta)

    return node.create_timer(CHECK_PERIOD_S, check, clock=Clock(clock_type=ClockType.STEADY_TIME))
