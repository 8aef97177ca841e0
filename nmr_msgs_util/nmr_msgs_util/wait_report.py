"""When a blocked node says what it waits for; pure (the node passes its log function and times).

A lockstep chain that stalls is silent unless each node names what it lacks: the
plant a cmd_vel of its stamp, the controller the reference of its tick, the
reference its subscribers. The rule, once for all of them: a line after
``after_s`` of waiting, then one every ``every_s`` while the same wait lasts.
"""
from __future__ import annotations

from typing import Callable, Optional


class WaitReport:
    """``report(what, since, now)`` logs 'waiting for <what>' when due; times in seconds (monotonic)."""

    def __init__(self, log: Callable[[str], None], after_s: float = 1.0, every_s: float = 5.0):
        self._log, self.after_s, self.every_s = log, after_s, every_s
        self._last: Optional[float] = None

    def report(self, what: str, since: float, now: float) -> bool:
        """True if a line was logged: waiting longer than ``after_s`` and none since ``every_s``
        (a wait that began after the last line is a new one)."""
        if now - since <= self.after_s:
            return False
        if self._last is not None and self._last >= since and now - self._last < self.every_s:
            return False
        self._last = now
        self._log(f'waiting for {what}')
        return True
