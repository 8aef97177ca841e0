"""The closed loop of N robots over T steps: one numpy call chain per step.

Exactly ``nmr_sim.core_loop.run_closed_loop`` for every robot at once, on the
same step order (``nmr_msgs_util.closed_loop.run_steps``): at t_k = k dt each
law sees its plant's odometry (pose and yaw rate; the pose sensor for a law
whose ``measurement`` is 'pose') and the reference of t_k; each plant
integrates its command over [t_k, t_k + dt]. ``run_batch`` keeps every step,
``summarise_batch`` only the per-robot figures.
The reference is one ``Reference`` (all robots on the same path) or a
``ReferenceSample`` whose fields have shape (T+1,) or (T+1, N) (one path per
robot, e.g. a sweep over v_ref).
"""
from __future__ import annotations

from typing import Callable, Dict, Optional

import numpy as np

from nmr_msgs_util.closed_loop import run_steps
from nmr_msgs_util.geometry import to_robot_frame
from nmr_msgs_util.types import ReferenceSample
from nmr_sim.core_loop import CENTIMETRE, LoopRun
from nmr_sim.reference import Reference

from nmr_controllers.batch import ReferenceStep, frame_error

from .plant import BatchPlant


class _Loop:
    """The batch side of ``run_steps``: reference arrays (with cos/sin of yaw), the
    measurement, the reference step and the plant step of every robot."""

    def __init__(self, law, plant: BatchPlant, reference, duration: float, dt: float, feedback: str = 'odom'):
        n = int(round(duration / dt))
        self.n, self.dt = n, dt
        self.t = np.arange(n + 1) * dt
        if isinstance(reference, Reference):
            ref = reference.sample(self.t)
        elif isinstance(reference, ReferenceSample):
            ref = reference
        else:
            raise TypeError('reference must be a Reference or a vectorised ReferenceSample')
        fields = [np.asarray(getattr(ref, name), dtype=float) for name in ('x', 'y', 'yaw', 'v', 'omega', 'v_dot')]
        fields = [np.broadcast_to(a, (n + 1,)) if a.ndim == 0 else a for a in fields]
        for a in fields:
            if a.shape[0] != n + 1 or a.ndim > 2 or (a.ndim == 2 and a.shape[1] != plant.n):
                raise ValueError(f'reference arrays must have shape ({n + 1},) or ({n + 1}, {plant.n}), '
                                 f'got {a.shape}')
        self.rx, self.ry, self.ryaw, self.rv, self.rw, self.rv_dot = fields
        self.rcos, self.rsin = np.cos(self.ryaw), np.sin(self.ryaw)
        self.law, self.plant = law, plant
        if feedback not in ('odom', 'ground_truth'):
            raise ValueError(f"feedback must be 'odom' or 'ground_truth', got {feedback!r}")
        state = plant.odometry if feedback == 'odom' else plant.ground_truth
        self.measure = plant.measure_pose if getattr(law, 'measurement', 'odom') == 'pose' else state

    def reference_at(self, k: int) -> ReferenceStep:
        return ReferenceStep(self.rx[k], self.ry[k], self.ryaw[k], self.rcos[k], self.rsin[k], self.rv[k],
                             self.rw[k], self.rv_dot[k])

    def run(self, observe: Callable[[int], None], record: Optional[Callable[[int, np.ndarray, np.ndarray], None]]):
        """``run_steps`` over the batch; ``record(k, v_d, omega_d)`` sees each step's commands."""
        dt, plant = self.dt, self.plant

        def actuate(k: int, command) -> None:
            v_d, omega_d = command
            plant.step(v_d, omega_d, dt)
            if record is not None:
                record(k, v_d, omega_d)

        run_steps(self.law, self.n, dt, self.measure, self.reference_at, observe, actuate)

    def truth_position_error(self, k: int):
        """(along-track, lateral) error of the ground truth at step k (robot frame), every robot."""
        p = self.plant
        c, s = p.heading_trig()
        return to_robot_frame(p.x - self.rx[k], p.y - self.ry[k], c, s)   # frame_error without heading


def run_batch(law, plant: BatchPlant, reference, duration: float, dt: float = 0.01,
              progress: Optional[Callable[[int, int], None]] = None) -> LoopRun:
    """Run ``law`` (a ``batch_law``) against ``plant`` for ``duration`` s in steps of ``dt``,
    keeping every step (memory: 9 (T+1, N) float arrays; ``summarise_batch`` keeps none).

    ``progress(k, n)`` is called every 100 steps and at the end (for a progress bar).
    """
    loop = _Loop(law, plant, reference, duration, dt)
    n, N = loop.n, plant.n
    xs, ys, yaws = np.empty((n + 1, N)), np.empty((n + 1, N)), np.empty((n + 1, N))
    cos_yaw, sin_yaw = np.empty((n + 1, N)), np.empty((n + 1, N))   # the plant's, for the errors
    cv, cw = np.empty((n, N)), np.empty((n, N))

    def observe(k: int) -> None:
        xs[k], ys[k], yaws[k] = plant.x, plant.y, plant.yaw
        cos_yaw[k], sin_yaw[k] = plant.heading_trig()
        if progress is not None and (k % 100 == 0 or k == n):
            progress(k, n)

    def record(k: int, v_d, omega_d) -> None:
        cv[k], cw[k] = v_d, omega_d

    loop.run(observe, record)
    col = (lambda a: a if a.ndim == 2 else a[:, None])
    e = frame_error(xs, ys, yaws, col(loop.rx), col(loop.ry), col(loop.ryaw), cos_yaw, sin_yaw,
                    col(loop.rcos), col(loop.rsin))
    return LoopRun(loop.t, xs, ys, yaws, cv, cw, e.along_track, e.lateral, e.heading)


def summarise_batch(law, plant: BatchPlant, reference, duration: float, dt: float = 0.01,
                    settle_time: float = 0.0, window: float | None = None,
                    progress: Optional[Callable[[int, int], None]] = None,
                    feedback: str = 'odom') -> Dict[str, np.ndarray]:
    """``run_batch(...).summary(settle_time, window)`` accumulated step by step: the same
    per-robot figures in O(N) memory (a 10,000-robot, 3,000-step run would need 2 GB of history).
    ``feedback``: what a state-feedback law reads, 'odom' or 'ground_truth' (external localisation)."""
    loop = _Loop(law, plant, reference, duration, dt, feedback)
    n, N = loop.n, plant.n
    t = loop.t
    steady_from = t[0] + settle_time
    last_from = steady_from if window is None else t[-1] - window
    peak, square, below = np.zeros(N), np.zeros(N), np.zeros(N)
    along, lateral, position = np.zeros(N), np.zeros(N), np.zeros(N)
    steady_steps, last_steps = int(np.count_nonzero(t >= steady_from)), int(np.count_nonzero(t >= last_from))
    if steady_steps == 0 or last_steps == 0:
        raise ValueError(f'settle_time {settle_time} s / window {window} s leave no step of a {duration} s run')

    def observe(k: int) -> None:
        along_k, lateral_k = loop.truth_position_error(k)
        error = np.sqrt(along_k ** 2 + lateral_k ** 2)
        np.add(below, error < CENTIMETRE, out=below)
        if t[k] >= steady_from:
            np.maximum(peak, error, out=peak)
            np.add(square, error * error, out=square)
        if t[k] >= last_from:
            np.add(along, along_k, out=along)
            np.add(lateral, lateral_k, out=lateral)
            np.add(position, error, out=position)
        if progress is not None and (k % 100 == 0 or k == n):
            progress(k, n)

    loop.run(observe, None)
    return {
        'max_error_m': peak,
        'rms_error_m': np.sqrt(square / steady_steps),
        'share_below_1cm': below / (n + 1),
        'steady_along_track_m': along / last_steps,
        'steady_lateral_m': lateral / last_steps,
        'steady_position_error_m': position / last_steps,
    }
