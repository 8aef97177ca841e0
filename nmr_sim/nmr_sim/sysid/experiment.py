"""One identification record: the command in effect over each odometry interval and the
odometry twist measured at its end (no rclpy, no bag IO).

Interval k runs from odometry sample k to sample k + 1 (stamps t_k, t_k+1,
s). The command in effect over it is the latest command *before* sample
k + 1 (zero before the first command): in lockstep the command stamped t_k
answers sample k and the plant holds it over [t_k, t_k+1]; in real time the
plant integrates up to each tick with the latest command it has. Commands
are compared on the clock given for them: the header stamps of TwistStamped
against the odometry stamps, or the log (receive) times of Twist against the
odometry's log times.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import List

import numpy as np


@dataclass(frozen=True)
class Experiment:
    """Arrays of one record, SI units: ``t`` (K+1,) odometry stamps from 0 (s); over interval k
    the command ``v_cmd``, ``omega_cmd`` (K,) (m/s, rad/s); at its end the odometry twist ``v``,
    ``omega`` (K,). ``source`` names the record (a bag path); samples before ``fit_from`` (s
    after ``t[0]``) are simulated but not fitted."""

    t: np.ndarray
    v_cmd: np.ndarray
    omega_cmd: np.ndarray
    v: np.ndarray
    omega: np.ndarray
    source: str = ''
    fit_from: float = 0.0

    @property
    def fitted(self) -> np.ndarray:
        """Mask (K,) of the samples that are fitted."""
        return self.t[1:] >= self.t[0] + self.fit_from - 1e-9

    @property
    def dt(self) -> np.ndarray:
        return np.diff(self.t)

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    def uniform_dt(self, tolerance: float = 1e-9):
        """The one step length (s) if every interval has it (lockstep), else None."""
        dt = self.dt
        return round(float(dt.mean()), 9) if np.ptp(dt) <= tolerance else None


def command_in_effect(sample_clock: np.ndarray, command_clock: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Per interval k, the latest of ``values`` (C, ...) whose time on ``command_clock`` (C,) is
    before sample k + 1 on ``sample_clock`` (K+1,); zero before the first command."""
    order = np.argsort(command_clock, kind='stable')
    index = np.searchsorted(command_clock[order], sample_clock[1:], side='left') - 1
    padded = np.concatenate((np.zeros((1,) + values.shape[1:]), values[order]))
    return padded[index + 1]


def make_experiment(odom_stamp: np.ndarray, odom_v: np.ndarray, odom_omega: np.ndarray,
                    odom_clock: np.ndarray, command_clock: np.ndarray, command_v: np.ndarray,
                    command_omega: np.ndarray, source: str = '') -> Experiment:
    """An ``Experiment`` from odometry samples (stamps s, twist, the times their commands are
    compared on) and commands (times, v, omega); odometry sorted by stamp, repeated stamps (a
    lockstep plant's retransmissions) kept once."""
    stamp = np.asarray(odom_stamp, dtype=float)
    order = np.argsort(stamp, kind='stable')
    keep = order[np.concatenate(([True], np.diff(stamp[order]) > 0.0))]
    commands = command_in_effect(np.asarray(odom_clock, dtype=float)[keep], np.asarray(command_clock, dtype=float),
                                 np.stack((command_v, command_omega), axis=1).astype(float))
    t = stamp[keep] - stamp[keep][0]
    return Experiment(t, commands[:, 0], commands[:, 1], np.asarray(odom_v, dtype=float)[keep][1:],
                      np.asarray(odom_omega, dtype=float)[keep][1:], source)


def pieces(e: Experiment, length: float, warmup: float) -> List[Experiment]:
    """``e`` cut into pieces of ``length`` s, each but the first preceded by ``warmup`` s that
    are simulated (from rest) but not fitted: the pieces run side by side as robots of one
    batch, so a simulation loops over length + warmup s instead of the whole record. Exact for
    the first piece; for the others the plant's state at the warm-up's start is taken as rest,
    which it forgets within a few lags (and a dead time) of the warm-up. ``length`` <= 0: [e]."""
    if length <= 0.0 or e.duration <= length + warmup:
        return [e]
    dt = float(np.median(e.dt))
    step, lead = max(1, int(round(length / dt))), int(round(warmup / dt))
    out = []
    for start in range(0, len(e.v_cmd), step):
        lo = max(0, start - lead)
        hi = min(len(e.v_cmd), start + step)
        keep = slice(lo, hi)
        fit_from = max(e.fit_from - (e.t[lo] - e.t[0]), e.t[start] - e.t[lo])
        out.append(Experiment(e.t[lo:hi + 1] - e.t[lo], e.v_cmd[keep], e.omega_cmd[keep], e.v[keep], e.omega[keep],
                              e.source, fit_from))
    return out
