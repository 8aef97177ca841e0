"""The one table of outer-loop laws: every other list of law names derives from it.

| column | meaning |
|---|---|
| ``name`` | registry name, ROS executable (``ros2 run nmr_controllers <name>``) and batch name |
| ``module`` | module under ``nmr_controllers.laws`` holding the law (and its batch form) |
| ``law`` | class name of the one-robot law (``Law`` protocol, ``interface``) |
| ``batch`` | class name of its N-robot form in the same module, or ``None`` |

Derived from it: the executables (``executables.py``, ``setup.py`` console
scripts), the registry (``interface.law_class`` / ``law_names``), the batch
forms (``batch_law``, ``BATCH_LAWS``) and the defaults of the sweep and Monte
Carlo studies (``batch_names()``, in table order). Adding a law: one module
under ``laws/`` and one row here.

This module imports nothing but the standard library, so ``setup.py`` can read
it before the package is installed.
"""
from __future__ import annotations

import importlib
from typing import NamedTuple, Optional, Tuple


class LawRow(NamedTuple):
    name: str
    module: str
    law: str
    batch: Optional[str]

    @property
    def executable(self) -> str:
        return self.name


LAWS: Tuple[LawRow, ...] = (
    LawRow('geometric_tracker', 'geometric', 'GeometricTracker', 'BatchGeometric'),
    LawRow('kanayama_tracker', 'kanayama', 'KanayamaTracker', 'BatchKanayama'),
    LawRow('smc_tracker', 'smc_tracker', 'SmcTracker', 'BatchSmc'),
    LawRow('hgo_smc_tracker', 'hgo_smc', 'HgoSmcTracker', 'BatchHgoSmc'),
    LawRow('smc_stabilizer', 'smc_stabilizer', 'SmcStabilizer', None),   # a set-point law: no batch form
)
ROWS = {row.name: row for row in LAWS}
#: the sweep's default pair: seed 001's comparison, the geometric tracker against Kanayama's
SWEEP_DEFAULT: Tuple[str, ...] = ('geometric_tracker', 'kanayama_tracker')


def names() -> Tuple[str, ...]:
    """Every law name, in table order."""
    return tuple(ROWS)


def batch_names() -> Tuple[str, ...]:
    """The laws with a batch form, in table order (the studies' default controllers)."""
    return tuple(row.name for row in LAWS if row.batch)


def _attribute(row: LawRow, attribute: str):
    return getattr(importlib.import_module(f'nmr_controllers.laws.{row.module}'), attribute)


def row(name: str) -> LawRow:
    """The row of law ``name``; ValueError listing the known names."""
    try:
        return ROWS[name]
    except KeyError:
        raise ValueError(f'unknown law {name!r}; known: {sorted(ROWS)}') from None


def law_class(name: str):
    """The one-robot law class of ``name``."""
    return _attribute(row(name), row(name).law)


def batch_class(name: str):
    """The N-robot form of ``name``; ValueError for a law without one."""
    r = ROWS.get(name)
    if r is None or r.batch is None:
        raise ValueError(f'law {name!r} has no batch form; batch laws: {sorted(batch_names())}')
    return _attribute(r, r.batch)


def batch_law(name: str, n: int, gains=None, large_error=None):
    """The batch form of law ``name`` for ``n`` robots (gains: name -> scalar or (N,) array).

    ``large_error``: the ``large_error.LargeErrorLimits`` it runs under, as the controller
    node runs a tracking law (``BatchLargeErrorRegime``); None: the bare law."""
    law = batch_class(name)(n, gains)
    if large_error is None:
        return law
    from nmr_controllers.large_error import BatchLargeErrorRegime   # not at import: setup.py reads this module
    return BatchLargeErrorRegime(law, large_error)
