"""The batch laws by name (the names of ``nmr_controllers``' registry)."""
from __future__ import annotations

from typing import Mapping, Optional

from .hgo import BatchHgoSmc
from .laws import BatchGeometric, BatchKanayama, BatchSmc

BATCH_LAWS = {cls.name: cls for cls in (BatchGeometric, BatchKanayama, BatchSmc, BatchHgoSmc)}


def batch_law(name: str, n: int, gains: Optional[Mapping[str, object]] = None):
    """The batch form of law ``name`` for ``n`` robots; ValueError for a law without one."""
    if name not in BATCH_LAWS:
        raise ValueError(f'law {name!r} has no batch form; batch laws: {sorted(BATCH_LAWS)}')
    return BATCH_LAWS[name](n, gains)
