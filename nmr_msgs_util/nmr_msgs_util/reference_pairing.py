"""Pairing of ``reference`` samples with the ``reference_accel`` of the same stamp; pure."""
from __future__ import annotations

from typing import Dict, List, Optional, Tuple

Entry = Tuple[int, object, Optional[object]]  # (stamp ns, reference, accel or None)


class ReferencePairing:
    """The two topics of one stamp arrive in either order; this matches them.

    ``add_reference(stamp, reference, wait)`` and ``add_accel(stamp, accel)``
    return the entries that are ready, as (stamp, reference, accel or None):

    * ``wait=False`` (real time, or nobody publishes ``reference_accel``): a
      reference is ready at once, with its accel if that came first, and is
      ready again, paired, when its accel arrives later;
    * ``wait=True`` (lockstep with a ``reference_accel`` publisher): it is held
      until its accel arrives (deterministic), or released without one when
      ``window`` newer references are waiting (that accel was lost).

    ``unpaired`` counts the references released or dropped without an accel
    because the window overflowed, so the node can say so.
    """

    def __init__(self, window: int = 64):
        self.window = window
        self.unpaired = 0
        self._accels: Dict[int, object] = {}      # accels whose reference has not arrived
        self._pending: Dict[int, object] = {}     # references waiting for their accel

    def add_reference(self, stamp: int, reference, wait: bool) -> List[Entry]:
        accel = self._accels.pop(stamp, None)
        if accel is not None:
            return [(stamp, reference, accel)]
        self._pending[stamp] = reference
        ready = [] if wait else [(stamp, reference, None)]
        if len(self._pending) > self.window:
            oldest = min(self._pending)
            released = self._pending.pop(oldest)
            self.unpaired += 1
            if wait:
                ready.insert(0, (oldest, released, None))
        return ready

    def add_accel(self, stamp: int, accel) -> List[Entry]:
        reference = self._pending.pop(stamp, None)
        if reference is not None:
            return [(stamp, reference, accel)]
        self._accels[stamp] = accel
        if len(self._accels) > self.window:
            self._accels.pop(min(self._accels))
        return []

    def retain(self, low: int, high: int) -> None:
        """Forget every entry stamped outside [low, high] (after a time jump)."""
        for table in (self._accels, self._pending):
            for stamp in [s for s in table if not low <= s <= high]:
                del table[stamp]
