"""Tracking metrics of a run (pure numpy over ``nmr_msgs_util.series``).

Errors are ground truth against the reference at the same stamps; the
position error is the Euclidean distance |p - p_ref| (m), the heading error
wrap(yaw - yaw_ref) (rad). ``settle_time`` (s) excludes the initial
transient from the RMS and max figures.

Also measured: ``settling_time_s``, the first time (s after the start) after
which the position error stays below ``settling_threshold`` (None if it
never does); ``steady_state_*``, means over the last ``steady_window`` s;
``missed_steps``, samples missing from the ground truth (a gap larger than
1.5 nominal periods counts round(gap / period) - 1 missing steps), with the
nominal period given or the median stamp spacing.
"""
from __future__ import annotations

from typing import Dict, Optional

import numpy as np

from nmr_msgs_util.series import RunSeries, tracking_errors

CENTIMETRE = 0.01


def total_variation(*signals: np.ndarray) -> float:
    """sum |du| over the samples of every signal (their units summed, e.g. m/s + rad/s)."""
    return float(sum(np.abs(np.diff(u)).sum() for u in signals))


def total_variation_rate(t: np.ndarray, *signals: np.ndarray) -> float:
    """``total_variation`` per second of run (t in s): the chatter measure; 0 for a run of no duration."""
    span = t[-1] - t[0] if len(t) > 1 else 0.0
    return total_variation(*signals) / span if span > 0 else 0.0


def settling_time(t: np.ndarray, error: np.ndarray, threshold: float) -> Optional[float]:
    """First t after which error < threshold holds to the end (t[0] if always; None if never)."""
    above = np.flatnonzero(error >= threshold)
    if not len(above):
        return float(t[0])
    if above[-1] == len(t) - 1:
        return None
    return float(t[above[-1] + 1])


def missed_steps(stamps: np.ndarray, nominal_period: Optional[float] = None) -> Dict[str, float]:
    """Gaps in sample stamps (s) larger than 1.5 nominal periods, and the steps they miss."""
    gaps = np.diff(np.sort(stamps))
    if not len(gaps):
        return {'nominal_period_s': nominal_period, 'step_gaps': 0, 'missed_steps': 0, 'max_gap_s': 0.0}
    period = float(nominal_period) if nominal_period else float(np.median(gaps))
    if period <= 0:
        raise ValueError('nominal period must be > 0 (duplicate stamps?)')
    big = gaps[gaps > 1.5 * period]
    return {'nominal_period_s': period, 'step_gaps': int(len(big)),
            'missed_steps': int(np.sum(np.round(big / period) - 1)), 'max_gap_s': float(gaps.max())}


def tracking_metrics(run: RunSeries, settle_time: float = 0.0, settling_threshold: float = CENTIMETRE,
                     steady_window: float = 2.0, nominal_period: Optional[float] = None) -> Dict[str, float]:
    t, error = tracking_errors(run)
    if len(t) < 2:
        raise ValueError('ground truth and reference do not overlap in time')
    position = np.hypot(error.along_track, error.lateral)
    heading = np.abs(error.heading)
    dt = np.diff(t, append=t[-1])
    steady = t >= t[0] + settle_time
    if not steady.any():
        raise ValueError(f'settle_time {settle_time} s is longer than the run')
    last = t >= t[-1] - steady_window
    cmd = run.cmd_vel.until(t[-1])  # not the zero of a controller stopped after the run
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
        'total_variation_v_per_s': total_variation_rate(cmd.t, cmd.v),
        'total_variation_omega_per_s': total_variation_rate(cmd.t, cmd.omega),
        'total_variation_v': total_variation(cmd.v),
        'total_variation_omega': total_variation(cmd.omega),
        'settling_threshold_m': float(settling_threshold),
        'settling_time_s': _relative(settling_time(t, position, settling_threshold), t[0]),
        'steady_window_s': float(steady_window),
        'steady_state_position_error_m': float(position[last].mean()),
        'steady_state_heading_error_rad': float(heading[last].mean()),
        **missed_steps(run.ground_truth.t, nominal_period),
    }


def _relative(value: Optional[float], t0: float) -> Optional[float]:
    return None if value is None else float(value - t0)
