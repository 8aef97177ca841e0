"""The closed loop of N robots over T steps: one numpy call chain per step.

Exactly ``nmr_sim.core_loop.run_closed_loop`` for every robot at once: at
t_k = k dt each law sees its plant's odometry (pose and yaw rate) and the
reference of t_k; each plant integrates its command over [t_k, t_k + dt].
The reference is one ``Reference`` (all robots on the same path) or a
``ReferenceSample`` whose fields have shape (T+1,) or (T+1, N) (one path per
robot, e.g. a sweep over v_ref).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Dict, Optional

import numpy as np

from nmr_msgs_util.types import ReferenceSample
from nmr_sim.reference import Reference

from .laws import frame_error
from .plant import BatchPlant

CENTIMETRE = 0.01


@dataclass(frozen=True)
class BatchRun:
    """Arrays over steps k = 0..T and robots (shape (T+1, N); commands (T, N)); SI units.

    ``along_track``, ``lateral``, ``heading``: ground truth against the
    reference, robot frame (p - p_ref).
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    command_v: np.ndarray
    command_omega: np.ndarray
    along_track: np.ndarray
    lateral: np.ndarray
    heading: np.ndarray

    @property
    def position_error(self) -> np.ndarray:
        return np.hypot(self.along_track, self.lateral)

    def summary(self, settle_time: float = 0.0, window: float | None = None) -> Dict[str, np.ndarray]:
        """Per-robot (N,) figures: max/RMS position error after ``settle_time``,
        share of all steps below 1 cm, and the mean along-track, lateral and
        position error over the last ``window`` s (default: after settle_time)."""
        e = self.position_error
        steady = self.t >= self.t[0] + settle_time
        last = steady if window is None else self.t >= self.t[-1] - window
        return {
            'max_error_m': e[steady].max(axis=0),
            'rms_error_m': np.sqrt(np.mean(e[steady] ** 2, axis=0)),
            'share_below_1cm': np.mean(e < CENTIMETRE, axis=0),
            'steady_along_track_m': self.along_track[last].mean(axis=0),
            'steady_lateral_m': self.lateral[last].mean(axis=0),
            'steady_position_error_m': e[last].mean(axis=0),
        }


def run_batch(law, plant: BatchPlant, reference, duration: float, dt: float = 0.01,
              progress: Optional[Callable[[int, int], None]] = None) -> BatchRun:
    """Run ``law`` (a ``batch_law``) against ``plant`` for ``duration`` s in steps of ``dt``.

    ``progress(k, n)`` is called every 100 steps and at the end (for a progress bar).
    """
    n = int(round(duration / dt))
    t = np.arange(n + 1) * dt
    if isinstance(reference, Reference):
        ref = reference.sample(t)
    elif isinstance(reference, ReferenceSample):
        ref = reference
    else:
        raise TypeError('reference must be a Reference or a vectorised ReferenceSample')
    fields = [np.asarray(getattr(ref, name), dtype=float) for name in ('x', 'y', 'yaw', 'v', 'omega')]
    for a in fields:
        if a.shape[0] != n + 1 or a.ndim > 2 or (a.ndim == 2 and a.shape[1] != plant.n):
            raise ValueError(f'reference arrays must have shape ({n + 1},) or ({n + 1}, {plant.n}), got {a.shape}')
    rx, ry, ryaw, rv, rw = fields
    N = plant.n
    xs, ys, yaws = np.empty((n + 1, N)), np.empty((n + 1, N)), np.empty((n + 1, N))
    cv, cw = np.empty((n, N)), np.empty((n, N))
    law.reset()
    for k in range(n + 1):
        xs[k], ys[k], yaws[k] = plant.x, plant.y, plant.yaw
        if progress is not None and (k % 100 == 0 or k == n):
            progress(k, n)
        if k == n:
            break
        v_d, omega_d = law.compute(float(t[k]), plant.odom_x, plant.odom_y, plant.odom_yaw, plant.odom_omega,
                                   (rx[k], ry[k], ryaw[k], rv[k], rw[k]))
        cv[k], cw[k] = v_d, omega_d
        plant.step(v_d, omega_d, dt)
    col = (lambda a: a if a.ndim == 2 else a[:, None])
    along, lateral, heading = frame_error(xs, ys, yaws, col(rx), col(ry), col(ryaw))
    return BatchRun(t, xs, ys, yaws, cv, cw, along, lateral, heading)
