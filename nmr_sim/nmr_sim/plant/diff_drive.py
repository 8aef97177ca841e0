"""Differential-drive robot with a non-ideal inner velocity loop ("I + Delta").

Signal path of ``step(command, dt)`` (seed 001 Sec. 2, 7; see ``params``), each stage a
function of ``signal_path`` shared with the batch plant::

    (v_d, omega_d) -> deadband(d_v, d_omega) -> accel (rate) limit
      -> wheel setpoints w_R = (v + omega b/2)/r, w_L = (v - omega b/2)/r
      -> max_wheel_speed ('scale' or 'clip')
      -> per-wheel loop ('first_order' or 'pi', friction, stiction)
      -> + wheel speed disturbance (Gauss-Markov, seeded)
      -> true pose:  ground speeds (1 - slip) r w, exact arc
      -> odometry:   encoder speeds w with r (1 + odom_scale_error),
                     b (1 + odom_track_error), exact arc

``dt`` is split into ``n = ceil(dt / max_substep)`` equal substeps. Within a
substep the wheel ODE is solved exactly for the substep's setpoint (the
rate-limited setpoint's midpoint value; a ramp is linear in time, so this is
exact for the ideal loop) and the pose is advanced by the exact arc at the
substep's *mean* wheel speeds (exact distance and heading; the lateral error
of a varying speed is O(h^3)). An ideal loop with the setpoint at its target
and no noise has constant velocities over the whole ``dt``: then one exact
arc is taken, so results do not depend on ``max_substep``.

Randomness: ``seed`` seeds a ``numpy.random.SeedSequence`` spawning two
generators, one for the process noise and one for ``measure_pose()``, so
calling ``measure_pose()`` never changes the true trajectory. No draws are
made while the corresponding noise std is 0. Same seed + same calls ->
bit-identical results.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List, Optional, Tuple

import numpy as np

from nmr_msgs_util.geometry import unicycle_step_scalar, wrap_scalar
from nmr_msgs_util.types import VelocityCommand

from .params import PlantParams
from .signal_path import deadband, gauss_markov, limit_wheel_speeds, linear_ode, rate_limit, wheel_setpoints, wheels_to_body


@dataclass(frozen=True)
class PlantState:
    """Plant output after the last ``step`` (all SI, REP-103).

    | field | unit | meaning |
    |---|---|---|
    | time | s | simulated time since reset |
    | x, y, yaw | m, m, rad | true pose (ground truth), yaw in [-pi, pi) |
    | v, omega | m/s, rad/s | true body velocities (incl. slip) |
    | odom_x, odom_y, odom_yaw | m, m, rad | odometry pose from the encoder speeds |
    | odom_v, odom_omega | m/s, rad/s | odometry body velocities |
    | wheel_position | rad | (left, right) encoder angles, not wrapped |
    | wheel_velocity | rad/s | (left, right) measured wheel speeds |
    | wheel_effort | N m | (left, right) drive torque: 'pi': the saturated PI torque; 'first_order': the P-loop torque (J/tau)(w_sp - w), for tau = 0 the torque holding the speed against friction |
    """

    time: float
    x: float
    y: float
    yaw: float
    v: float
    omega: float
    odom_x: float
    odom_y: float
    odom_yaw: float
    odom_v: float
    odom_omega: float
    wheel_position: Tuple[float, float]
    wheel_velocity: Tuple[float, float]
    wheel_effort: Tuple[float, float]


def _sign(value: float) -> float:
    return 1.0 if value > 0.0 else (-1.0 if value < 0.0 else 0.0)


def _wheel_ode(w0: float, w_sp: float, stiffness: float, torque: float, inertia: float,
               coulomb: float, viscous: float, h: float) -> Tuple[float, float]:
    """J dw/dt = stiffness (w_sp - w) + torque - coulomb sign(w) - viscous w, with stiction.

    Returns (w(h), integral of w over [0, h]).
    """
    drive_at_rest = stiffness * w_sp + torque
    if w0 == 0.0:
        if abs(drive_at_rest) <= coulomb:
            return 0.0, 0.0
        direction = _sign(drive_at_rest)
    else:
        direction = 1.0 if w0 > 0.0 else -1.0
    a = (stiffness + viscous) / inertia
    alpha = (drive_at_rest - coulomb * direction) / inertia
    w1, integral = linear_ode(w0, alpha, a, h)
    if coulomb > 0.0 and w1 * direction < 0.0:
        # decelerated through zero: friction stops the wheel at t0
        if a * h > 1e-12:
            w_inf = alpha / a
            t0 = -math.log(w_inf / (w_inf - w0)) / a
        else:
            t0 = -w0 / alpha
        t0 = min(max(t0, 0.0), h)
        _, integral = linear_ode(w0, alpha, a, t0)
        w1, rest = _wheel_ode(0.0, w_sp, stiffness, torque, inertia, coulomb, viscous, h - t0)
        integral += rest
    return w1, integral


class DiffDrivePlant:
    """Pure differential-drive plant core; see the module docstring."""

    _fast_path = True   # tests switch it off to exercise the substep loop in the ideal case

    def __init__(self, params: PlantParams, initial_pose=(0.0, 0.0, 0.0), seed: int = 0):
        if not isinstance(params, PlantParams):
            raise TypeError('params must be a PlantParams')
        self.params = params
        self._initial_pose = self._check_pose(initial_pose)
        self._seed = int(seed)
        self.reset()

    # ------------------------------------------------------------------ setup
    @staticmethod
    def _check_pose(pose) -> Tuple[float, float, float]:
        values = tuple(float(value) for value in pose)
        if len(values) != 3 or not all(math.isfinite(value) for value in values):
            raise ValueError(f'initial_pose must be three finite numbers (x, y, yaw), got {pose!r}')
        return values[0], values[1], wrap_scalar(values[2])

    def reset(self, initial_pose=None, seed: Optional[int] = None) -> None:
        """Back to rest at ``initial_pose`` (default: the previous one), time 0,
        odometry = truth, generators re-seeded with ``seed`` (default: the previous one)."""
        if initial_pose is not None:
            self._initial_pose = self._check_pose(initial_pose)
        if seed is not None:
            self._seed = int(seed)
        process, measurement = np.random.SeedSequence(self._seed).spawn(2)
        self._rng_process = np.random.default_rng(process)
        self._rng_measure = np.random.default_rng(measurement)
        self._time = 0.0
        self._time_carry = 0.0     # Kahan compensation of the time sum
        self._x, self._y, self._yaw = self._initial_pose
        self._ox, self._oy, self._oyaw = self._initial_pose
        self._set_v = 0.0          # rate-limited body setpoint
        self._set_omega = 0.0
        self._w = [0.0, 0.0]       # loop wheel speeds (left, right), rad/s
        self._noise = [0.0, 0.0]   # wheel speed disturbance, rad/s
        self._integral = [0.0, 0.0]
        self._effort = [0.0, 0.0]
        self._position = [0.0, 0.0]

    # --------------------------------------------------------------- helpers
    def _wheel_setpoints(self, v: float, omega: float) -> Tuple[float, float]:
        p = self.params
        left, right = wheel_setpoints(v, omega, p.wheel_radius, p.track_width)
        if p.max_wheel_speed > 0.0:
            return limit_wheel_speeds(left, right, p.max_wheel_speed, p.wheel_limit_mode == 'scale')
        return left, right

    def _body(self, left: float, right: float, truth: bool) -> Tuple[float, float]:
        """Body velocities from wheel speeds: ground truth (slip) or odometry (calibration)."""
        p = self.params
        if truth:
            left = (1.0 - p.slip_left) * left
            right = (1.0 - p.slip_right) * right
            r, b = p.wheel_radius, p.track_width
        else:
            r = p.wheel_radius * (1.0 + p.odom_scale_error)
            b = p.track_width * (1.0 + p.odom_track_error)
        return wheels_to_body(left, right, r, b)

    def _advance_poses(self, mean_left: float, mean_right: float, h: float) -> None:
        v, omega = self._body(mean_left, mean_right, True)
        self._x, self._y, self._yaw = unicycle_step_scalar(self._x, self._y, self._yaw, v, omega, h)
        v, omega = self._body(mean_left, mean_right, False)
        self._ox, self._oy, self._oyaw = unicycle_step_scalar(self._ox, self._oy, self._oyaw, v, omega, h)
        self._position[0] += mean_left * h
        self._position[1] += mean_right * h

    def _advance_time(self, dt: float) -> None:
        corrected = dt - self._time_carry
        total = self._time + corrected
        self._time_carry = (total - self._time) - corrected
        self._time = total

    def _ideal_effort(self) -> None:
        p = self.params
        for i in (0, 1):
            w = self._w[i]
            self._effort[i] = p.coulomb_friction * _sign(w) + p.viscous_friction * w

    # ------------------------------------------------------------------ step
    def step(self, command: VelocityCommand, dt: float) -> None:
        """Advance by ``dt`` (s) with ``command`` held constant (zero-order hold)."""
        v_cmd = float(command.v)
        omega_cmd = float(command.omega)
        dt = float(dt)
        if not (math.isfinite(v_cmd) and math.isfinite(omega_cmd)):
            raise ValueError(f'non-finite velocity command v={v_cmd!r}, omega={omega_cmd!r}')
        if not math.isfinite(dt) or dt <= 0.0:
            raise ValueError(f'dt must be finite and > 0, got {dt!r}')
        p = self.params
        d_v, d_w = p.deadband_linear, p.deadband_angular
        # [a command delay line (command_delay) would act here, before the deadband, as in BatchPlant]
        target_v = deadband(v_cmd, d_v) if d_v > 0.0 else v_cmd   # deadband(v, 0) is v
        target_omega = deadband(omega_cmd, d_w) if d_w > 0.0 else omega_cmd

        ideal_loop = p.inner_loop == 'first_order' and p.velocity_time_constant == 0.0
        noisy = p.wheel_speed_noise > 0.0
        if (self._fast_path and ideal_loop and not noisy
                and (p.accel_limit_v <= 0.0 or self._set_v == target_v)
                and (p.accel_limit_omega <= 0.0 or self._set_omega == target_omega)):
            # constant velocities over the whole dt: one exact arc
            self._set_v, self._set_omega = target_v, target_omega
            self._w = list(self._wheel_setpoints(target_v, target_omega))
            self._advance_poses(self._w[0], self._w[1], dt)
            self._ideal_effort()
            self._advance_time(dt)
            return

        n = max(1, math.ceil(dt / p.max_substep - 1e-9))
        h = dt / n
        if noisy:
            decay, kick = gauss_markov(h, p.wheel_speed_noise, p.wheel_noise_correlation_time)
        for _ in range(n):
            sp = self._wheel_setpoints(*self._rate_limited_setpoint(target_v, target_omega, h))
            if ideal_loop:
                means = list(sp)
                self._w = list(self._wheel_setpoints(self._set_v, self._set_omega))
                self._ideal_effort()
            elif p.inner_loop == 'first_order':
                means = self._first_order_loop(sp, h)
            else:
                means = self._pi_loop(sp, h)
            if noisy:
                normals = self._rng_process.standard_normal(2).tolist()
                for i in (0, 1):
                    n0 = self._noise[i]
                    n1 = n0 * decay + kick * normals[i]
                    self._noise[i] = n1
                    means[i] += 0.5 * (n0 + n1)
            self._advance_poses(means[0], means[1], h)
        self._advance_time(dt)

    def _rate_limited_setpoint(self, target_v: float, target_omega: float, h: float) -> Tuple[float, float]:
        """Body setpoint over one substep h: rate-limited towards the target; returns its mid-substep
        value (v m/s, omega rad/s), keeps the end value."""
        p = self.params
        v0, w0 = self._set_v, self._set_omega
        if p.accel_limit_v > 0.0:
            v1 = rate_limit(v0, target_v, p.accel_limit_v * h)
            v_mid = 0.5 * (v0 + v1)
        else:
            v1 = v_mid = target_v
        if p.accel_limit_omega > 0.0:
            w1 = rate_limit(w0, target_omega, p.accel_limit_omega * h)
            w_mid = 0.5 * (w0 + w1)
        else:
            w1 = w_mid = target_omega
        self._set_v, self._set_omega = v1, w1
        return v_mid, w_mid

    def _first_order_loop(self, sp: Tuple[float, float], h: float) -> List[float]:
        """The 'first_order' wheel loop over h: J dw/dt = (J/tau)(w_sp - w) - friction; mean wheel speeds."""
        p = self.params
        inertia, coulomb, viscous = p.wheel_inertia, p.coulomb_friction, p.viscous_friction
        stiffness = inertia / p.velocity_time_constant
        w = self._w
        left, left_integral = _wheel_ode(w[0], sp[0], stiffness, 0.0, inertia, coulomb, viscous, h)
        right, right_integral = _wheel_ode(w[1], sp[1], stiffness, 0.0, inertia, coulomb, viscous, h)
        w[0], w[1] = left, right
        self._effort[0], self._effort[1] = stiffness * (sp[0] - left), stiffness * (sp[1] - right)
        return [left_integral / h, right_integral / h]

    def _pi_loop(self, sp: Tuple[float, float], h: float) -> List[float]:
        """The 'pi' wheel loop over h: digital PI torque, saturation with anti-windup, friction;
        mean wheel speeds."""
        p = self.params
        kp, ki, t_max = p.pi_kp, p.pi_ki, p.max_torque
        means = [0.0, 0.0]
        for i in (0, 1):
            error = sp[i] - self._w[i]
            integ = self._integral[i] + error * h
            torque = kp * error + ki * integ
            if t_max > 0.0 and abs(torque) > t_max:
                if torque * error > 0.0:   # saturated and winding up: hold the integral
                    integ = self._integral[i]
                    torque = kp * error + ki * integ
                torque = min(max(torque, -t_max), t_max)
            self._integral[i] = integ
            w_end, integral = _wheel_ode(self._w[i], sp[i], 0.0, torque, p.wheel_inertia,
                                         p.coulomb_friction, p.viscous_friction, h)
            self._w[i] = w_end
            means[i] = integral / h
            self._effort[i] = torque
        return means

    # --------------------------------------------------------------- outputs
    @property
    def state(self) -> PlantState:
        left = self._w[0] + self._noise[0]
        right = self._w[1] + self._noise[1]
        v, omega = self._body(left, right, True)
        odom_v, odom_omega = self._body(left, right, False)
        return PlantState(
            time=self._time, x=self._x, y=self._y, yaw=self._yaw, v=v, omega=omega,
            odom_x=self._ox, odom_y=self._oy, odom_yaw=self._oyaw,
            odom_v=odom_v, odom_omega=odom_omega,
            wheel_position=(self._position[0], self._position[1]),
            wheel_velocity=(left, right),
            wheel_effort=(self._effort[0], self._effort[1]))

    def measure_pose(self) -> Tuple[float, float, float]:
        """True pose + N(0, pose_noise_position) on x, y and N(0, pose_noise_yaw) on yaw (wrapped)."""
        p = self.params
        if p.pose_noise_position == 0.0 and p.pose_noise_yaw == 0.0:
            return self._x, self._y, self._yaw
        n = self._rng_measure.standard_normal(3).tolist()
        return (self._x + p.pose_noise_position * float(n[0]),
                self._y + p.pose_noise_position * float(n[1]),
                wrap_scalar(self._yaw + p.pose_noise_yaw * float(n[2])))
