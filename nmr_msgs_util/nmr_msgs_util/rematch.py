"""A subscription that re-creates itself while its publisher, in the graph, never reaches it.

Seen with Fast DDS 2.14 through a discovery server, 50 lockstep robots on 2 cores: one
reference node's ``/clock`` reader never received its plant's ``/clock``, for 6 minutes, while
the plant re-sent it at 10 Hz and a reader created in another process then matched the same
writer at once and received it. ``/clock`` is the one lockstep stream no start gate covers (a
plant waits for the matched readers of its state topics, a reference for those of its
samples), so that robot waited for ever. A re-created reader has a new GUID: discovery matches
it afresh.
"""
from __future__ import annotations

import time
from typing import Callable

from rclpy.clock import Clock, ClockType

CHECK_S = 1.0     # s between checks (steady time)
REMATCH_S = 5.0   # s with a publisher in the graph and no sample ever, before re-creating


class SelfRematchingSubscription:
    """``node.create_subscription(msg_type, topic, callback, qos)``, re-created while no sample
    has arrived yet and the graph shows a publisher of its topic, once that has lasted
    ``after_s`` (logged), again each ``after_s``; watched no more from its first sample on (a
    later silence is a publisher that paused or ended, not a missed match)."""

    def __init__(self, node, msg_type, topic: str, callback: Callable, qos, after_s: float = REMATCH_S):
        self._node, self._after_s = node, after_s
        self._args = (msg_type, topic, self._on_message, qos)
        self._callback = callback
        self._heard = False
        self._subscribe()
        self._timer = node.create_timer(CHECK_S, self._check, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _subscribe(self) -> None:
        self.subscription = self._node.create_subscription(*self._args)
        self._since = time.monotonic()

    def _on_message(self, msg) -> None:
        if not self._heard:
            self._heard = True
            self._node.destroy_timer(self._timer)
        self._callback(msg)

    def _check(self) -> None:
        if self._heard:
            return
        topic = self.subscription.topic_name
        publishers = self._node.count_publishers(topic)
        if publishers == 0:
            self._since = time.monotonic()   # nobody to hear yet: not a missed match
            return
        if time.monotonic() - self._since < self._after_s:
            return
        self._node.destroy_subscription(self.subscription)
        self._subscribe()
        self._node.get_logger().info(
            f'{topic}: no sample in {self._after_s:.0f} s from its {publishers} publisher(s) in the graph: '
            'subscription re-created, in case discovery missed the match (or the publisher has not started)')
