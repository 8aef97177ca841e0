"""Shared closed-loop helper for the law tests (no ROS, no nmr_sim).

``simulate`` runs a law against an ideal velocity-controlled unicycle: the
commanded (v, omega) is held over each step and the pose is integrated
exactly (circular arc). The loop is the suite's one closed loop
(``nmr_msgs_util.closed_loop.run_steps``, also behind ``nmr_sim.core_loop``
and the batch simulator); only the plant is this file's. The law tests keep
their own plant and references, not nmr_sim's, so that they depend on
nmr_msgs_util only: nmr_sim depends on nmr_controllers, and a test dependency
back would close a cycle. Analytic / finely integrated references of the
seed papers are provided as ``reference_fn(t) -> ReferenceSample`` factories.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Dict, List

import numpy as np

from nmr_msgs_util.closed_loop import run_steps
from nmr_msgs_util.geometry import robot_frame_error, unicycle_step_scalar as unicycle_step
from nmr_msgs_util.metrics import total_variation_rate
from nmr_msgs_util.types import ReferenceSample, RobotState


@dataclass
class Run:
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    v: np.ndarray
    omega: np.ndarray
    along: np.ndarray
    lateral: np.ndarray
    heading: np.ndarray
    diagnostics: List[Dict[str, float]] = field(default_factory=list)

    def diag(self, name):
        return np.array([d.get(name, np.nan) for d in self.diagnostics])

    def position_error(self):
        return np.hypot(self.along, self.lateral)

    def total_variation_per_second(self, start_time=0.0):
        mask = self.t >= start_time
        return (total_variation_rate(self.t[mask], self.v[mask]),
                total_variation_rate(self.t[mask], self.omega[mask]))


def simulate(law, reference_fn: Callable[[float], ReferenceSample], initial_pose, duration,
             dt=0.01, pose_noise=None, seed=0) -> Run:
    """Closed loop of ``law`` on an ideal unicycle; one compute per step.

    pose_noise = (sigma_xy [m], sigma_yaw [rad]) adds seeded white noise to the
    measured pose. Laws with measurement 'odom' get the true (v, omega) the
    robot executed in the last step; 'pose' laws get zeros there.
    """
    rng = np.random.default_rng(seed)
    steps = int(round(duration / dt))
    pose = list(initial_pose)                 # true (x, y, yaw) of the unicycle
    executed = [0.0, 0.0]                     # (v, omega) it executed in the last step
    out = {k: np.empty(steps + 1) for k in ('t', 'x', 'y', 'yaw', 'v', 'omega',
                                            'along', 'lateral', 'heading')}
    diagnostics = []
    references = {}

    def measure() -> RobotState:
        mx, my, myaw = pose
        if pose_noise is not None:
            mx += rng.normal(0.0, pose_noise[0])
            my += rng.normal(0.0, pose_noise[0])
            myaw += rng.normal(0.0, pose_noise[1])
        if law.measurement == 'pose':
            return RobotState(mx, my, myaw)
        return RobotState(mx, my, myaw, *executed)

    def reference_at(i: int) -> ReferenceSample:
        references[i] = reference_fn(i * dt)
        return references[i]

    def actuate(i: int, output) -> None:
        x, y, yaw = pose
        # the true (noise-free) error for evaluation
        true_error = robot_frame_error(RobotState(x, y, yaw), references.pop(i))
        for k, val in (('t', i * dt), ('x', x), ('y', y), ('yaw', yaw), ('v', output.command.v),
                       ('omega', output.command.omega), ('along', true_error.along_track),
                       ('lateral', true_error.lateral), ('heading', true_error.heading)):
            out[k][i] = val
        diagnostics.append(dict(output.diagnostics))
        executed[:] = output.command.v, output.command.omega
        if not (math.isfinite(executed[0]) and math.isfinite(executed[1])):
            raise FloatingPointError(f'non-finite command at t={i * dt}')
        pose[:] = unicycle_step(x, y, yaw, *executed, dt)

    # one command more than steps: the record keeps the law's output at the last pose too
    run_steps(law, steps + 1, dt, measure, reference_at, lambda i: None, actuate)
    return Run(diagnostics=diagnostics, **out)


# ---------------------------------------------------------------- references
def constant_circle(v=1.0, omega=1.0, start=(0.0, 0.0, 0.0)):
    """Analytic reference with constant (v, omega) from ``start`` (seed 000 Sec. III.B: v = omega = 1)."""
    x0, y0, yaw0 = start

    def fn(t):
        x, y, yaw = unicycle_step(x0, y0, yaw0, v, omega, t)
        return ReferenceSample(x, y, yaw, v, omega, 0.0, 0.0)
    return fn


def integrated_reference(velocity_fn, duration, start=(0.0, 0.0, 0.0), fine_dt=1e-3):
    """Reference whose pose is integrated finely from velocity_fn(t) -> (v, omega, v_dot, omega_dot).

    Exact arcs with midpoint velocities on a ``fine_dt`` grid (2nd order,
    pose error ~1e-7 m for the seed references); samples are looked up on
    the grid (simulation steps are multiples of fine_dt) and linearly
    interpolated in between.
    """
    n = int(math.ceil(duration / fine_dt)) + 2
    poses = np.empty((n, 3))
    poses[0] = start
    for i in range(1, n):
        tm = (i - 0.5) * fine_dt
        v, w, _, _ = velocity_fn(tm)
        poses[i] = unicycle_step(*poses[i - 1], v, w, fine_dt)

    def fn(t):
        s = t / fine_dt
        i = min(int(math.floor(s + 1e-9)), n - 2)
        a = s - i
        p = poses[i] * (1 - a) + poses[i + 1] * a if a > 1e-9 else poses[i]
        v, w, vd, wd = velocity_fn(t)
        return ReferenceSample(float(p[0]), float(p[1]), float(p[2]), v, w, vd, wd)
    return fn


def seed001_ramp(v_end=1.0, omega_end=0.0, duration=25.0):
    """Seed 001 Sec. 7 / Fig. 8: zero for t < 2, smooth (cosine) ramp on [2, 4] to the final values.

    The OCR only says "between t=2 and t=4 they go to their final values
    smoothly"; a raised-cosine ramp is used (C^1).
    """
    def ramp(t):
        if t <= 2.0:
            return 0.0, 0.0
        if t >= 4.0:
            return 1.0, 0.0
        phase = math.pi * (t - 2.0) / 2.0
        return 0.5 * (1.0 - math.cos(phase)), 0.25 * math.pi * math.sin(phase)

    def vel(t):
        r, rd = ramp(t)
        return v_end * r, omega_end * r, v_end * rd, omega_end * rd
    return integrated_reference(vel, duration)


def seed000_sine(duration=60.0):
    """Seed 000 eq. (25), read as v_r = 1 + sin(0.005 pi t), omega_r = 0.1 sin(0.02 pi t)."""
    def vel(t):
        return (1.0 + math.sin(0.005 * math.pi * t), 0.1 * math.sin(0.02 * math.pi * t),
                0.005 * math.pi * math.cos(0.005 * math.pi * t),
                0.002 * math.pi * math.cos(0.02 * math.pi * t))
    return integrated_reference(vel, duration)

