"""Start values from the records, without simulating: the dead-time grid, deadbands from
held commands, acceleration limits from the commands' own rates.

A deadband shows as the shortfall of the settled odometry behind a held command
(Coulomb friction adds its own; the fit separates them). A plant's acceleration limit
is seen only where it is below the rate the commands themselves change at.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from .experiment import Experiment
from .model import field_range

LIMIT_FRACTIONS = (0.25, 0.5, 0.75, 0.95)   # of the commands' own rate: acceleration limits tried


def delay_grid(centre: float, step: float, below: int, above: int, max_delay: float = field_range('command_delay')[1]) -> np.ndarray:
    """Multiples of ``step`` (s) from ``below`` steps under ``centre`` to ``above`` over it, within [0, max_delay]."""
    k = int(round(centre / step))
    ks = np.arange(max(0, k - below), k + above + 1)
    return ks[ks * step <= max_delay + 1e-12] * step


def steady_deadband(experiments: Sequence[Experiment], axis: str, hold: float = 0.5) -> float:
    """A start value of an axis' deadband (m/s or rad/s): the median shortfall |command| - |odometry|
    over samples that moved while a command had been held for ``hold`` s (0 if none did)."""
    shortfall = []
    for e in experiments:
        command, measured = getattr(e, f'{axis}_cmd'), getattr(e, axis)
        changed = np.concatenate(([True], np.diff(command) != 0.0))
        since = np.cumsum(e.dt) - np.maximum.accumulate(np.where(changed, np.cumsum(e.dt) - e.dt, 0.0))
        moving = (since >= hold) & (np.abs(measured) > 0.2 * np.abs(command)) & (command != 0.0)
        shortfall.append((np.abs(command) - np.abs(measured))[moving])
    values = np.concatenate(shortfall)
    return float(max(np.median(values), 0.0)) if len(values) else 0.0


def limit_starts(experiments: Sequence[Experiment], axis: str) -> np.ndarray:
    """Inverse acceleration limits (s^2/m or s^2/rad; 0 = off) to start from: off, and fractions
    of the fastest rate (99th percentile of |du/dt|) the axis' commands change at."""
    rates = np.concatenate([np.abs(np.diff(getattr(e, f'{axis}_cmd'))) / e.dt[1:] for e in experiments])
    rates = rates[rates > 0.0]
    if not len(rates):
        return np.zeros(1)
    return np.concatenate(([0.0], 1.0 / (np.percentile(rates, 99) * np.array(LIMIT_FRACTIONS))))
