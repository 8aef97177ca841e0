"""The closed loop over the pure cores, one step at a time (no rclpy).

Exactly what the lockstep node chain computes, without DDS: at t_k = k dt
the law sees the plant's measurement and the reference of t_k, and the
plant integrates its command over [t_k, t_k + dt] (the one step order,
``nmr_msgs_util.closed_loop.run_steps``, shared with the batch simulator
``nmr_sim.batch.loop``). Used by tests, the paper scenarios and benchmarks.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Optional

import numpy as np

from nmr_msgs_util.closed_loop import run_steps
from nmr_msgs_util.geometry import robot_frame_error
from nmr_msgs_util.types import ReferenceSample, RobotState
from nmr_sim.plant import DiffDrivePlant
from nmr_sim.reference import Reference


CENTIMETRE = 0.01


@dataclass(frozen=True)
class LoopRun:
    """A closed-loop run: arrays over the steps k = 0..n (commands: k = 0..n-1), SI units;
    shape (n+1,) for one robot (``run_closed_loop``), (n+1, N) for N (``run_batch``).

    ``along_track``, ``lateral``, ``heading``: ground truth against the
    reference in the robot frame (p - p_ref). ``v``, ``omega`` (true body
    velocities) and ``reference`` (the sampled reference): one robot only
    (``None`` from a batch).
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
    v: Optional[np.ndarray] = None
    omega: Optional[np.ndarray] = None
    reference: Optional[ReferenceSample] = None

    @property
    def position_error(self) -> np.ndarray:
        return np.sqrt(self.along_track ** 2 + self.lateral ** 2)   # np.hypot is 3x slower

    def after(self, t0: float) -> np.ndarray:
        """Mask of the steps at or after t0 (s)."""
        return self.t >= t0

    def summary(self, settle_time: float = 0.0, window: float | None = None) -> Dict[str, np.ndarray]:
        """Per-robot figures (shape (N,) for a batch): max/RMS position error after
        ``settle_time``, share of all steps below 1 cm, and the mean along-track,
        lateral and position error over the last ``window`` s (default: after settle_time)."""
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


def _measurement(plant: DiffDrivePlant, source: str) -> RobotState:
    s = plant.state
    if source == 'odom':
        return RobotState(s.odom_x, s.odom_y, s.odom_yaw, s.odom_v, s.odom_omega)
    if source == 'pose':
        return RobotState(*plant.measure_pose())
    return RobotState(s.x, s.y, s.yaw, s.v, s.omega)


def run_closed_loop(law, plant: DiffDrivePlant, reference: Reference, duration: float,
                    dt: float = 0.01, measurement: str | None = None) -> LoopRun:
    """Run ``law`` against ``plant`` on ``reference`` for ``duration`` s.

    ``measurement``: 'odom' (wheel odometry), 'truth' or 'pose' (noisy pose
    only); default: 'pose' for laws with ``measurement == 'pose'``, else 'odom'.
    """
    source = measurement or ('pose' if getattr(law, 'measurement', 'odom') == 'pose' else 'odom')
    if source not in ('odom', 'truth', 'pose'):
        raise ValueError(f"measurement={source!r} is not one of 'odom', 'truth', 'pose'")
    n = int(round(duration / dt))
    t = np.arange(n + 1) * dt
    ref = reference.sample(t)
    truth = np.empty((n + 1, 5))
    commands = np.empty((n, 2))

    def observe(k: int) -> None:
        s = plant.state
        truth[k] = (s.x, s.y, s.yaw, s.v, s.omega)

    def actuate(k: int, out) -> None:
        commands[k] = (out.command.v, out.command.omega)
        plant.step(out.command, dt)

    run_steps(law, n, dt, lambda: _measurement(plant, source), ref.at, observe, actuate)
    error = robot_frame_error(RobotState(truth[:, 0], truth[:, 1], truth[:, 2]), ref)
    return LoopRun(t, truth[:, 0], truth[:, 1], truth[:, 2], commands[:, 0], commands[:, 1],
                   error.along_track, error.lateral, error.heading, truth[:, 3], truth[:, 4], ref)
