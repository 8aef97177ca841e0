"""A short history of stamped reference samples, queried at a state's stamp; pure."""
from __future__ import annotations

import bisect
from typing import List, Optional, Tuple

from nmr_msgs_util.geometry import advance_reference
from nmr_msgs_util.types import ReferenceSample

NS = 1e-9


class ReferenceBuffer:
    """Keeps the last ``capacity`` samples by stamp (int ns).

    ``at(stamp)`` returns the sample of exactly that stamp when present,
    else the nearest earlier one advanced along its arc to the stamp (or the
    earliest one moved back), provided the gap is at most ``max_gap_ns``.
    The reference node publishes ahead of time, so in lockstep the exact
    stamp is normally present.
    """

    def __init__(self, capacity: int = 512, max_gap_ns: int = 500_000_000):
        self._stamps: List[int] = []
        self._samples: List[ReferenceSample] = []
        self.capacity, self.max_gap_ns = capacity, max_gap_ns

    def __len__(self) -> int:
        return len(self._stamps)

    def clear(self) -> None:
        self._stamps.clear()
        self._samples.clear()

    def retain(self, low: int, high: int) -> None:
        """Forget every sample stamped outside [low, high] (after a time jump)."""
        kept = [(t, s) for t, s in zip(self._stamps, self._samples) if low <= t <= high]
        self._stamps[:] = [t for t, _ in kept]
        self._samples[:] = [s for _, s in kept]

    def add(self, stamp: int, sample: ReferenceSample) -> None:
        i = bisect.bisect_left(self._stamps, stamp)
        if i < len(self._stamps) and self._stamps[i] == stamp:
            self._samples[i] = sample
            return
        self._stamps.insert(i, stamp)
        self._samples.insert(i, sample)
        if len(self._stamps) > self.capacity:
            del self._stamps[0], self._samples[0]

    def newest_stamp(self) -> Optional[int]:
        return self._stamps[-1] if self._stamps else None

    def at(self, stamp: int) -> Optional[Tuple[ReferenceSample, int]]:
        """(sample at ``stamp``, gap in ns to the sample it came from) or None."""
        if not self._stamps:
            return None
        i = bisect.bisect_right(self._stamps, stamp) - 1
        i = max(i, 0)
        gap = stamp - self._stamps[i]
        if abs(gap) > self.max_gap_ns:
            return None
        sample = self._samples[i]
        return (sample if gap == 0 else advance_reference(sample, gap * NS)), gap
