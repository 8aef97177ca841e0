"""Differential-drive robot with a non-ideal inner velocity loop ("I + Delta").

Signal path of ``step(command, dt)`` (seed 001 Sec. 2, 7; see ``params``), each stage a
function of ``signal_path`` shared with the batch plant::

    (v_d, omega_d) -> deadband(d_v, d_omega) -> command_delay -> accel (rate) limit
      -> wheel setpoints w_R = (v + omega b/2)/r, w_L = (v - omega b/2)/r
      -> max_wheel_speed ('scale' or 'clip')
      -> per-wheel loop ('first_order' or 'pi', friction, stiction)
      -> + wheel speed disturbance (Gauss-Markov, seeded)
      -> true pose:  ground speeds (1 - slip) r w, exact arc
      -> odometry:   encoder speeds w with r (1 + odom_scale_error),
                     b (1 + odom_track_error), exact arc -> odom_delay

Dead time (``dead_time.DelayLine``): the command in effect at a substep is the one
of ``command_delay`` before its midpoint; the odometry group of ``state``
(odometry pose and velocities, wheel angles, speeds and efforts) is recorded at
substep ends and reported ``odom_delay`` late. Both are exact for multiples of
the substep and rounded to the nearest substep otherwise; ground truth and
``measure_pose`` are never delayed. A delayed command or odometry disables the
one-arc fast path below for the steps it affects.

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
from typing import Optional, Tuple

import numpy as np

from nmr_msgs_util.geometry import wrap_scalar
from nmr_msgs_util.types import VelocityCommand

from .dead_time import DelayLine, PlantClock
from .params import PlantParams
from .signal_path import (REANCHOR, advance_arc, body_maps, deadband, exp_integrals, gauss_markov, limit_wheel_speeds,
                          loop_constants, rate_limit, unit_heading, wheel_loop, wheel_setpoints, wheels_to_body)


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


class DiffDrivePlant:
    """Pure differential-drive plant core; see the module docstring."""

    _fast_path = True   # tests switch it off to exercise the substep loop in the ideal case

    def __init__(self, params: PlantParams, initial_pose=(0.0, 0.0, 0.0), seed: int = 0):
        if not isinstance(params, PlantParams):
            raise TypeError('params must be a PlantParams')
        self.params = p = params
        self._loop = loop_constants(p.inner_loop, p.wheel_inertia, p.velocity_time_constant, p.viscous_friction,
                                    p.coulomb_friction, p.pi_kp, p.pi_ki, p.max_torque)
        self._f = self._loop.f
        self._ideal_loop = p.inner_loop == 'first_order' and p.velocity_time_constant == 0.0
        # constant velocities over a step at a constant setpoint: one arc (unless _fast_path is off)
        self._one_arc = self._ideal_loop and p.wheel_speed_noise == 0.0 and p.odom_delay == 0.0
        self._wheel_limit, self._scale = p.max_wheel_speed, p.wheel_limit_mode == 'scale'
        self._cache = {}
        self._maps = body_maps(p.wheel_radius, p.track_width, p.slip_left, p.slip_right, p.odom_scale_error,
                               p.odom_track_error)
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
        self._clock = PlantClock()
        x, y, yaw = self._initial_pose
        self._pos = [complex(x, y), complex(x, y)]   # (truth, odometry): x + i y
        self._yaw = [yaw, yaw]
        self._reanchor()
        self._set_v = 0.0          # rate-limited body setpoint
        self._set_omega = 0.0
        self._w = [0.0, 0.0]       # loop wheel speeds (left, right), rad/s
        self._noise = [0.0, 0.0]   # wheel speed disturbance, rad/s
        self._integral = [0.0, 0.0]
        self._effort = [0.0, 0.0]
        self._position = [0.0, 0.0]
        p = self.params
        self._commands = DelayLine(p.command_delay, (0.0, 0.0)) if p.command_delay > 0.0 else None
        self._odometry = DelayLine(p.odom_delay, self._measured()) if p.odom_delay > 0.0 else None
        self._substep = p.max_substep

    def _reanchor(self) -> None:
        """Headings (cos + i sin) recomputed from the yaw angles (see ``signal_path.REANCHOR``)."""
        self._heading = [unit_heading(self._yaw[0]), unit_heading(self._yaw[1])]
        self._since_anchor = 0

    # --------------------------------------------------------------- helpers
    def _wheel_setpoints(self, v: float, omega: float) -> Tuple[float, float]:
        p = self.params
        left, right = wheel_setpoints(v, omega, p.wheel_radius, p.track_width)
        limit = self._wheel_limit
        if limit > 0.0 and (abs(left) > limit or abs(right) > limit):   # else the limit changes nothing
            return limit_wheel_speeds(left, right, limit, self._scale, self._f)
        return left, right

    def _body(self, left: float, right: float, row: int) -> Tuple[float, float]:
        """Body velocities from wheel speeds: row 0 ground truth (slip), 1 odometry (calibration)."""
        return wheels_to_body(left, right, self._maps, row)

    def _advance_poses(self, mean_left: float, mean_right: float, h: float) -> None:
        if self._since_anchor >= REANCHOR:
            self._reanchor()
        self._since_anchor += 1
        pos, heading, yaw, maps, f = self._pos, self._heading, self._yaw, self._maps, self._f
        v, omega = wheels_to_body(mean_left, mean_right, maps, 0)
        pos[0], heading[0], yaw[0] = advance_arc(pos[0], heading[0], yaw[0], v, omega, h, f)
        v, omega = wheels_to_body(mean_left, mean_right, maps, 1)
        pos[1], heading[1], yaw[1] = advance_arc(pos[1], heading[1], yaw[1], v, omega, h, f)
        self._position[0] += mean_left * h
        self._position[1] += mean_right * h

    def _ideal_effort(self) -> None:
        p, (left, right), sign = self.params, self._w, self._f.sign
        self._effort = [p.coulomb_friction * sign(left) + p.viscous_friction * left,
                        p.coulomb_friction * sign(right) + p.viscous_friction * right]

    def _constants(self, dt: float) -> tuple:
        """(substeps n, length h, wheel loop integrals, noise decay and kick, rate limits a_max h) of a
        step dt, cached per dt."""
        hit = self._cache.get(dt)
        if hit is None:
            p = self.params
            n = max(1, math.ceil(dt / p.max_substep - 1e-9))
            h = dt / n
            decay, kick = (gauss_markov(h, p.wheel_speed_noise, p.wheel_noise_correlation_time)
                           if p.wheel_speed_noise > 0.0 else (0.0, 0.0))
            integrals = None if self._ideal_loop else exp_integrals(self._loop.a, h)
            hit = self._cache[dt] = (n, h, integrals, decay, kick, p.accel_limit_v * h, p.accel_limit_omega * h)
        return hit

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
        target = (deadband(v_cmd, d_v, self._f) if d_v > 0.0 else v_cmd,   # deadband(v, 0) is v
                  deadband(omega_cmd, d_w, self._f) if d_w > 0.0 else omega_cmd)
        constants = self._constants(dt)
        h = self._substep = constants[1]
        varying = False
        if self._commands is not None:
            self._commands.push(self._clock.time, target)
            target = self._commands.at(self._clock.time + 0.5 * h)
            varying = self._commands.at(self._clock.time + dt - 0.5 * h) is not target
        if (self._fast_path and self._one_arc and not varying
                and (p.accel_limit_v <= 0.0 or self._set_v == target[0])
                and (p.accel_limit_omega <= 0.0 or self._set_omega == target[1])):
            # constant velocities over the whole dt: one exact arc
            self._set_v, self._set_omega = target
            self._w = list(self._wheel_setpoints(*target))
            self._advance_poses(self._w[0], self._w[1], dt)
            self._ideal_effort()
        else:
            self._substeps(target, constants, varying)
        self._clock.advance(dt)

    def _substeps(self, target: Tuple[float, float], constants: tuple, varying: bool) -> None:
        """n substeps of h: rate limit, wheel loop, disturbance, arcs, the dead-time lines."""
        n, h, integrals, decay, kick, max_dv, max_dw = constants
        noisy = self.params.wheel_speed_noise > 0.0
        if noisy:   # the step's draws at once: the same stream as two per substep
            normals = self._rng_process.standard_normal(2 * n).tolist()
        start, loop, w, integral = self._clock.time, self._loop, self._w, self._integral
        for k in range(n):
            if varying:
                target = self._commands.at(start + (k + 0.5) * h)
            sp = self._wheel_setpoints(*self._rate_limited_setpoint(target[0], target[1], max_dv, max_dw))
            if self._ideal_loop:
                mean_left, mean_right = sp
                w[0], w[1] = self._wheel_setpoints(self._set_v, self._set_omega)
                self._ideal_effort()
            else:
                effort = self._effort
                w[0], mean_left, integral[0], effort[0] = wheel_loop(loop, w[0], integral[0], sp[0], h, integrals)
                w[1], mean_right, integral[1], effort[1] = wheel_loop(loop, w[1], integral[1], sp[1], h, integrals)
            if noisy:
                noise = self._noise
                n0, n1 = noise
                noise[0] = n0 * decay + kick * normals[2 * k]
                noise[1] = n1 * decay + kick * normals[2 * k + 1]
                mean_left += 0.5 * (n0 + noise[0])
                mean_right += 0.5 * (n1 + noise[1])
            self._advance_poses(mean_left, mean_right, h)
            if self._odometry is not None:
                self._odometry.push(start + (k + 1) * h, self._measured())

    def _rate_limited_setpoint(self, target_v: float, target_omega: float, max_dv: float,
                               max_dw: float) -> Tuple[float, float]:
        """Body setpoint over one substep: rate-limited towards the target by at most ``max_dv``,
        ``max_dw`` (a_max h); returns its mid-substep value (v m/s, omega rad/s), keeps the end value."""
        v0, w0 = self._set_v, self._set_omega
        if max_dv > 0.0:
            v1 = rate_limit(v0, target_v, max_dv, self._f)
            v_mid = 0.5 * (v0 + v1)
        else:
            v1 = v_mid = target_v
        if max_dw > 0.0:
            w1 = rate_limit(w0, target_omega, max_dw, self._f)
            w_mid = 0.5 * (w0 + w1)
        else:
            w1 = w_mid = target_omega
        self._set_v, self._set_omega = v1, w1
        return v_mid, w_mid

    # --------------------------------------------------------------- outputs
    def _measured(self) -> Tuple[float, ...]:
        """What the encoders report now: odometry pose and velocities, wheel angles, speeds, efforts."""
        left = self._w[0] + self._noise[0]
        right = self._w[1] + self._noise[1]
        odom_v, odom_omega = self._body(left, right, 1)
        odom = self._pos[1]
        return (odom.real, odom.imag, self._yaw[1], odom_v, odom_omega, self._position[0], self._position[1],
                left, right, self._effort[0], self._effort[1])

    @property
    def state(self) -> PlantState:
        """The plant's outputs now; the odometry group as it was ``odom_delay`` ago."""
        left = self._w[0] + self._noise[0]
        right = self._w[1] + self._noise[1]
        v, omega = self._body(left, right, 0)
        m = self._measured() if self._odometry is None else self._odometry.at(self._clock.time + 0.5 * self._substep)
        truth = self._pos[0]
        return PlantState(
            time=self._clock.time, x=truth.real, y=truth.imag, yaw=self._yaw[0], v=v, omega=omega,
            odom_x=m[0], odom_y=m[1], odom_yaw=m[2], odom_v=m[3], odom_omega=m[4],
            wheel_position=(m[5], m[6]), wheel_velocity=(m[7], m[8]), wheel_effort=(m[9], m[10]))

    def measure_pose(self) -> Tuple[float, float, float]:
        """True pose + N(0, pose_noise_position) on x, y and N(0, pose_noise_yaw) on yaw (wrapped)."""
        p = self.params
        truth = self._pos[0]
        if p.pose_noise_position == 0.0 and p.pose_noise_yaw == 0.0:
            return truth.real, truth.imag, self._yaw[0]
        n = self._rng_measure.standard_normal(3).tolist()
        return (truth.real + p.pose_noise_position * float(n[0]),
                truth.imag + p.pose_noise_position * float(n[1]),
                wrap_scalar(self._yaw[0] + p.pose_noise_yaw * float(n[2])))
