"""Tracking metrics of a run (pure numpy over ``nmr_msgs_util.series``).

Errors are ground truth against the reference at the same stamps; the
position error is the Euclidean distance |p - p_ref| (m), the heading error
wrap(yaw - yaw_ref) (rad). ``settle_time`` (s) excludes the initial
transient from the steady-state figures.
"""
from __future__ import annotations

from typing import Dict

import numpy as np

from nmr_msgs_util.series import RunSeries, tracking_errors

CENTIMETRE = 0.01


def _total_variation_rate(t: np.ndarray, u: np.ndarray) -> float:
    """sum |du| per second of run: the chatter measure."""
    span = t[-1] - t[0] if len(t) > 1 else 0.0
    return float(np.abs(np.diff(u)).sum() / span) if span > 0 else 0.0


def tracking_metrics(run: RunSeries, settle_time: float = 0.0) -> Dict[str, float]:
    t, error = tracking_errors(run)
    if len(t) < 2:
        raise ValueError('ground truth and reference do not overlap in time')
    position = np.hypot(error.along_track, error.lateral)
    heading = np.abs(error.heading)
    dt = np.diff(t, append=t[-1])
    steady = t >= t[0] + settle_time
    if not steady.any():
        raise ValueError(f'settle_time {settle_time} s is longer than the run')
    cmd = run.cmd_vel
    return {
        'duration_s': float(t[-1] - t[0]),
        'samples': int(len(t)),
        'control_steps': int(len(cmd)),
        'rms_position_error_m': float(np.sqrt(np.mean(position[steady] ** 2))),
        'max_position_error_m': float(position[steady].max()),
        'final_position_error_m': float(position[-1]),
        'rms_heading_error_rad': float(np.sqrt(np.mean(heading[steady] ** 2))),
        'max_heading_error_rad': float(heading[steady].max()),
        'time_below_1cm_s': float(dt[position < CENTIMETRE].sum()),
        'settle_time_s': float(settle_time),
        'control_effort_v': float(np.sqrt(np.mean(cmd.v ** 2))),
        'control_effort_omega': float(np.sqrt(np.mean(cmd.omega ** 2))),
        'total_variation_v_per_s': _total_variation_rate(cmd.t, cmd.v),
        'total_variation_omega_per_s': _total_variation_rate(cmd.t, cmd.omega),
    }
