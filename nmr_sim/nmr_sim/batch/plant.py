"""N differential-drive plants stepped at once (pure numpy, no per-robot loop).

``nmr_sim.plant.DiffDrivePlant`` for N robots: the same signal path, the same
substep rule, and each stage the same function of ``nmr_sim.plant.signal_path``
(and ``dead_time``), called on (2, N) arrays instead of floats::

    (v_d, omega_d) -> deadband -> command_delay -> accel (rate) limit -> wheel
      setpoints -> max_wheel_speed ('scale' or 'clip') -> wheel loop ('first_order'
      or 'pi') with Coulomb/viscous friction and stiction (exact exponential per
      substep) -> + Gauss-Markov wheel speed disturbance
      -> truth: slip, exact arc;  odometry: r, b calibration errors, exact arc
      -> odom_delay

Every numeric ``PlantParams`` field is a per-robot array of shape (N,), so a
Monte Carlo run or a tuner can randomise them (delays included). Shared by all
robots (they fix the loop structure): ``inner_loop``, ``wheel_limit_mode`` and
``max_substep``. In 'first_order', ``tau = 0`` (ideal loop) and ``tau > 0`` may be mixed.

State arrays (all shape (N,), SI units): ``x, y, yaw`` (truth), ``odom_x,
odom_y, odom_yaw`` (views of the live state: copy to keep) and, as
properties, ``v, omega, odom_v, odom_omega`` (from the measured wheel speeds
= loop speed + disturbance); ``odometry()`` is what a controller reads.

Randomness: the process noise of the robots, seeded like the single plant's
(``SeedSequence(seed).spawn(2)[0]``), drawn as standard normals (total, 2) per substep
while any robot has noise, one stream per block of 1,000 robots (``batch.noise``), of
which this plant keeps rows ``offset .. offset + N`` (``population = (offset, total)``,
default (0, N)): N robots run in chunks draw exactly what one batch of all of them would,
each chunk only its own blocks. ``population = (rows, total)`` gives each robot its row
(robots may share one: common random numbers, e.g. every gain candidate of a tuner on draw
d sees the noise of row d). For N = 1 this is the single plant's stream, so a single robot
agrees with ``DiffDrivePlant`` even with noise; ``measure_pose`` (the pose sensor of
output-feedback laws) draws (total, 3) from the second stream, as the single plant.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Dict, NamedTuple, Sequence, Union

import numpy as np

from nmr_msgs_util.geometry import wrap_angle
from nmr_sim.plant import PlantParams
from nmr_sim.batch.noise import PopulationNoise
from nmr_sim.plant.dead_time import DelayLine, PlantClock
from nmr_sim.plant.signal_path import (REANCHOR, BodyMaps, advance_arc, body_maps, deadband, exp_integrals, gauss_markov, limit_wheel_speeds,
                                      loop_constants, rate_limit, unit_heading, wheel_loop, wheel_setpoints,
                                      wheels_to_body)

SHARED = ('inner_loop', 'wheel_limit_mode', 'max_substep')
NUMERIC = tuple(f.name for f in dataclasses.fields(PlantParams)
                if f.name not in SHARED and f.type in ('float', float))


class Odometry(NamedTuple):
    """What a batch controller reads per step: odometry pose (m, m, rad), the heading's
    cos and sin (carried by the plant, so the law needs no trigonometric call) and the
    yaw rate (rad/s); each of shape (N,)."""

    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    cos_yaw: np.ndarray
    sin_yaw: np.ndarray
    omega: np.ndarray


class Pose(NamedTuple):
    """What an output-feedback batch controller reads: a measured pose (m, m, rad), each (N,)."""

    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray


def stack_params(params: Union[PlantParams, Sequence[PlantParams]], n: int | None = None,
                 **overrides) -> Dict[str, object]:
    """Per-robot parameter arrays from one ``PlantParams`` (repeated ``n`` times) or a list.

    ``overrides``: field name -> scalar or (N,) array, replacing that field for
    every robot (e.g. a Monte Carlo draw). Values are range-checked against
    the field's limits. Returns a dict of (N,) float arrays plus the shared
    string/float settings.
    """
    items = [params] if isinstance(params, PlantParams) else list(params)
    if not items or not all(isinstance(p, PlantParams) for p in items):
        raise TypeError('params must be a PlantParams or a non-empty sequence of them')
    if n is None:
        n = len(items)
    elif len(items) == 1:
        items = items * n
    elif len(items) != n:
        raise ValueError(f'{len(items)} parameter sets for {n} robots')
    for name in SHARED:
        values = {getattr(p, name) for p in items}
        if len(values) != 1:
            raise ValueError(f'{name} must be the same for every robot of a batch, got {sorted(values)}')
    out: Dict[str, object] = {name: getattr(items[0], name) for name in SHARED}
    fields = {f.name: f for f in dataclasses.fields(PlantParams)}
    for name in NUMERIC:
        out[name] = np.array([getattr(p, name) for p in items], dtype=float)
    for name, value in overrides.items():
        if name not in NUMERIC:
            raise ValueError(f'unknown or non-numeric plant parameter {name!r}; numeric: {sorted(NUMERIC)}')
        array = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
        low, high = fields[name].metadata['low'], fields[name].metadata['high']
        if not np.all(np.isfinite(array)) or array.min() < low or array.max() > high:
            raise ValueError(f'{name} values must lie in [{low}, {high}], got [{array.min()}, {array.max()}]')
        out[name] = array
    return out


def _both(value: np.ndarray) -> np.ndarray:
    """(N,) per-robot values as (2, N), one row per wheel."""
    return np.stack((value, value))


def _uniform(value):
    """A per-robot constant as one float when every robot has the same (the same numbers: numpy's
    array-by-float loops cost about half the array-by-array ones), else the array itself."""
    first = value.flat[0] if value.size else None
    if first is not None and bool((value == first).all()) and bool((np.signbit(value) == np.signbit(first)).all()):
        return float(first)
    return value


def _rows(first, second, n: int) -> np.ndarray:
    """The (2, N) array of rows ``first`` and ``second`` (each (N,) or a scalar): np.stack's result
    at a fraction of its cost."""
    out = np.empty((2, n))
    out[0], out[1] = first, second
    return out


def _rate_limited(current, target, max_delta, mask, all_on: bool, any_on: bool, f):
    """(end value, mid-substep value) of the rate limit, only where ``mask``."""
    if not any_on:
        return target, target
    end = rate_limit(current, target, max_delta, f)
    mid = 0.5 * (current + end)
    if all_on:
        return end, mid
    return np.where(mask, end, target), np.where(mask, mid, target)


def _population_rows(population, n: int):
    """(rows, total) of ``population``: (offset, total) -> rows offset .. offset + n; (index
    array (n,), total) -> those rows (robots may share one); None -> all n rows of n."""
    if population is None:
        return slice(0, n), n
    first, total = population[0], int(population[1])
    if np.ndim(first) == 0:
        offset = int(first)
        rows = slice(offset, offset + n)
        valid = offset >= 0 and offset + n <= total
    else:
        rows = np.asarray(first, dtype=int)
        valid = rows.shape == (n,) and bool(np.all((rows >= 0) & (rows < total)))
    if not valid:
        raise ValueError(f'population {population!r} does not hold {n} robots')
    return rows, total


class BatchPlant:
    """N plants; see the module docstring.

    State rows are (truth, odometry): positions complex (x + i y), headings
    carried twice, as angles (``yaw``, wrapped) and as unit complex numbers
    cos + i sin advanced by ``signal_path.advance_arc`` (no trigonometric call
    per step), re-anchored to the angles every ``REANCHOR`` substeps. The
    controllers get cos and sin with the odometry (``odometry()``). Without
    slip and odometry errors the two rows are one (the same numbers).
    """

    def __init__(self, params, n: int | None = None, initial_pose=None, seed: int = 0, population=None,
                 **overrides):
        p = stack_params(params, n, **overrides)
        self.p = p
        self.n = n = len(p['wheel_radius'])
        self.max_substep = float(p['max_substep'])
        self.scale_mode = p['wheel_limit_mode'] == 'scale'
        self._rows, self._total = _population_rows(population, n)
        pose = np.zeros((n, 3)) if initial_pose is None else np.array(
            np.broadcast_to(np.asarray(initial_pose, dtype=float), (n, 3)))
        if not np.all(np.isfinite(pose)):
            raise ValueError('initial_pose must be finite (x, y, yaw) per robot')
        pose[:, 2] = (pose[:, 2] + math.pi) % (2.0 * math.pi) - math.pi   # as DiffDrivePlant
        self._initial_pose = pose
        self._seed = int(seed)
        # per wheel (2, N), as the wheel state: no (N,) factor broadcast in the substep (-15 % for the
        # wheel loop at 1,000 robots, +7 % at 10,000)
        loop = loop_constants(p['inner_loop'], *(_both(p[name]) for name in (
            'wheel_inertia', 'velocity_time_constant', 'viscous_friction', 'coulomb_friction', 'pi_kp', 'pi_ki',
            'max_torque')))
        self._rates = loop.a   # (2, N): exp_integrals of floats would take math's exp, not numpy's
        self._loop = loop._replace(**{name: _uniform(getattr(loop, name)) for name in (
            'stiffness', 'drive_gain', 'inverse_inertia', 'a', 'friction', 'kp', 'ki', 'max_torque')})
        self._f = loop.f
        self._ideal = (p['velocity_time_constant'] == 0.0) & (p['inner_loop'] == 'first_order')
        self._all_ideal = bool(self._ideal.all())
        self._any_ideal = bool(self._ideal.any())
        self._noisy = p['wheel_speed_noise'] > 0.0
        self._any_noise = bool(self._noisy.any())
        # the body-velocity command path runs on (2, N) arrays: rows (v, omega)
        self._accel_limit = np.stack((p['accel_limit_v'], p['accel_limit_omega']))
        self._rate_limited = self._accel_limit > 0.0
        self._all_rate_limited = bool(self._rate_limited.all())
        self._any_rate_limited = bool(self._rate_limited.any())
        self._deadband_width = np.stack((p['deadband_linear'], p['deadband_angular']))
        self._any_deadband = bool((self._deadband_width > 0.0).any())
        self._command_delayed = bool((p['command_delay'] > 0.0).any())
        self._odom_delayed = bool((p['odom_delay'] > 0.0).any())
        self._cache: Dict[float, tuple] = {}
        self._body_maps(p)
        self._fast_capable = self._ideal & ~self._noisy & (p['odom_delay'] == 0.0)
        self._fast_capable_any = bool(self._fast_capable.any())
        self.reset()

    def _body_maps(self, p) -> None:
        """Wheel limits, and the body velocities of (truth, odometry) as (2, N) linear maps of the wheel speeds."""
        self._radius, self._track = _uniform(p['wheel_radius']), _uniform(p['track_width'])
        self._wheel_limit = p['max_wheel_speed']
        limited = self._wheel_limit > 0.0
        self._any_wheel_limit = bool(limited.any())
        self._all_wheel_limit = bool(limited.all())
        self._wheel_bound = _both(np.where(limited, self._wheel_limit, np.inf))   # (2, N), inf: no limit
        # one limit for every robot: the test is max |w| <= that limit (a reduction fewer)
        limits = np.unique(self._wheel_limit)
        self._one_bound = float(limits[0]) if len(limits) == 1 and limits[0] > 0.0 else None
        maps = body_maps(p['wheel_radius'], p['track_width'], p['slip_left'], p['slip_right'], p['odom_scale_error'],
                         p['odom_track_error'])
        self._maps = tuple(BodyMaps(*map(_uniform, row)) for row in maps)   # rows (truth, odometry) of (N,) maps
        # odometry that equals the truth for every robot (no slip, no calibration error) moves as the truth
        # does: then the pose state has that one row, shared by both ((1, N) arrays), else both rows at
        # once as one row of (2, N) maps
        shared = all(np.array_equal(truth, odometry) for truth, odometry in zip(*maps))
        self._pose_rows, self._odom_row = (1, 0) if shared else (2, 1)
        self._both_maps = (self._maps[0],) if shared else (BodyMaps(*(np.stack(pair) for pair in zip(*maps))),)

    def reset(self, seed: int | None = None) -> None:
        if seed is not None:
            self._seed = int(seed)
        process, measurement = np.random.SeedSequence(self._seed).spawn(2)
        self._process_noise = PopulationNoise(process, self._rows, self._total, 2)
        self._pose_noise = PopulationNoise(measurement, self._rows, self._total, 3)
        n = self.n
        start = self._initial_pose.T
        self._position = np.repeat((start[0] + 1j * start[1])[None, :], self._pose_rows, axis=0)
        self._yaw = np.repeat(start[2][None, :], self._pose_rows, axis=0)
        self._reanchor()
        self._set = np.zeros((2, n))        # rate-limited body velocity setpoint (v, omega)
        self._w = np.zeros((2, n))          # loop wheel speeds (left, right), rad/s
        self._integral = np.zeros((2, n))   # 'pi' loop integrals, rad
        self._noise = np.zeros((2, n))      # wheel speed disturbance, rad/s
        self._clock = PlantClock()
        self._substep = self.max_substep
        self._commands = DelayLine(self.p['command_delay'], np.zeros((2, n))) if self._command_delayed else None
        self._odometry = DelayLine(self.p['odom_delay'], self._measured()) if self._odom_delayed else None

    def _reanchor(self) -> None:
        self._heading = unit_heading(self._yaw)
        self._since_anchor = 0

    # ------------------------------------------------------------ helpers
    def _constants(self, dt: float):
        """Per-robot constants of one substep length (cached per dt)."""
        hit = self._cache.get(dt)
        if hit is None:
            n_sub = max(1, math.ceil(dt / self.max_substep - 1e-9))
            h = dt / n_sub
            # per wheel (2, N), as the noise state: a (N,) factor broadcast over a transposed draw costs more
            n_decay, kick = gauss_markov(h, _both(self.p['wheel_speed_noise']),
                                         _both(self.p['wheel_noise_correlation_time']))
            integrals = tuple(map(_uniform, exp_integrals(self._rates, h)))
            hit = (n_sub, h, integrals, _uniform(n_decay), _uniform(kick), self._accel_limit * h)
            self._cache[dt] = hit
        return hit

    def _setpoints(self, body):
        """Wheel setpoints (2, N) of body velocities (2, N) = (v, omega), with the motor limit."""
        sp = _rows(*wheel_setpoints(body[0], body[1], self._radius, self._track), self.n)
        if not self._any_wheel_limit or (self._f.peak(sp) <= self._one_bound if self._one_bound is not None
                                         else (abs(sp) <= self._wheel_bound).all()):
            return sp   # every wheel within its limit: limit_wheel_speeds would return it unchanged
        with np.errstate(divide='ignore', invalid='ignore'):   # robots without a limit (0) are kept below
            limited = _rows(*limit_wheel_speeds(sp[0], sp[1], self._wheel_limit, self.scale_mode, self._f), self.n)
        return limited if self._all_wheel_limit else np.where(self._wheel_limit > 0.0, limited, sp)

    def _advance_poses(self, mean, h):
        """Truth and odometry poses by the exact arc at the mean wheel speeds (2, N) over h."""
        l, r = mean[0], mean[1]
        if self._since_anchor >= REANCHOR:
            self._reanchor()
        self._since_anchor += 1
        v, omega = wheels_to_body(l, r, self._both_maps, 0)
        self._position, self._heading, self._yaw = advance_arc(self._position, self._heading, self._yaw, v, omega, h,
                                                               self._f)

    # pose views (N,)
    x = property(lambda self: self._position.real[0])
    y = property(lambda self: self._position.imag[0])
    yaw = property(lambda self: self._yaw[0])

    def heading_trig(self):
        """(cos yaw, sin yaw) of the true headings (views of the live state)."""
        return self._heading.real[0], self._heading.imag[0]

    def _measured(self) -> np.ndarray:
        """The odometry now, (7, N): x, y, yaw, cos yaw, sin yaw, omega, v."""
        v, omega = self._body(False)
        o = self._odom_row
        odom = self._position[o]
        return np.stack((odom.real, odom.imag, self._yaw[o], self._heading.real[o], self._heading.imag[o], omega, v))

    def _odometry_now(self) -> np.ndarray:
        if self._odometry is None:
            return self._measured()
        return self._odometry.at(self._clock.time + 0.5 * self._substep)

    def odometry(self) -> Odometry:
        """The controllers' input: odometry pose, its (cos, sin) and yaw rate, (N,) arrays, as they
        were ``odom_delay`` ago. Without that delay, views of the state now: a step replaces the
        state's arrays and never writes into them, so they keep these values (read-only)."""
        if self._odometry is not None:
            m = self._odometry_now()
            return Odometry(m[0].copy(), m[1].copy(), m[2].copy(), m[3].copy(), m[4].copy(), m[5].copy())
        o = self._odom_row
        odom, heading = self._position[o], self._heading[o]
        return Odometry(odom.real, odom.imag, self._yaw[o], heading.real, heading.imag, self._body(False)[1])

    def ground_truth(self) -> Odometry:
        """``odometry()`` of the true motion (external localisation: no calibration error, no delay)."""
        truth, heading = self._position[0], self._heading[0]
        return Odometry(truth.real.copy(), truth.imag.copy(), self._yaw[0].copy(), heading.real.copy(),
                        heading.imag.copy(), self._body(True)[1])

    def measure_pose(self) -> Pose:
        """A pose sensor, as ``DiffDrivePlant.measure_pose``: true pose + N(0, pose_noise_position)
        on x, y and N(0, pose_noise_yaw) on yaw (wrapped), drawn as ``standard_normal((total, 3))``
        from the measurement stream (this plant's rows of the population)."""
        p = self.p
        x, y, yaw = self.x.copy(), self.y.copy(), self.yaw.copy()
        if (p['pose_noise_position'] > 0.0).any() or (p['pose_noise_yaw'] > 0.0).any():
            noise = self._pose_noise.draw()
            x += p['pose_noise_position'] * noise[0]
            y += p['pose_noise_position'] * noise[1]
            yaw = wrap_angle(yaw + p['pose_noise_yaw'] * noise[2])
        return Pose(x, y, yaw)

    # --------------------------------------------------------------- step
    def step(self, v_cmd, omega_cmd, dt: float) -> None:
        """Advance every robot by ``dt`` (s) with its command (arrays (N,) or scalars) held."""
        dt = float(dt)
        if not math.isfinite(dt) or dt <= 0.0:
            raise ValueError(f'dt must be finite and > 0, got {dt!r}')
        command = _rows(v_cmd, omega_cmd, self.n)
        if not math.isfinite(command.sum()):
            raise ValueError('non-finite velocity command')
        target = deadband(command, self._deadband_width, self._f) if self._any_deadband else command
        constants = self._constants(dt)
        self._substep = h = constants[1]
        steady = True   # the (delayed) target is the same over the whole step, for every robot
        if self._commands is not None:
            time = self._clock.time
            self._commands.push(time, target)
            target, last = self._commands.at(time + 0.5 * h), self._commands.at(time + dt - 0.5 * h)
            steady = bool((target == last).all())
        fast = None
        if self._fast_capable_any and steady:
            fast = self._fast_capable & (~self._rate_limited | (self._set == target)).all(axis=0)
        if fast is not None and fast.all():
            w_fast = self._setpoints(target)
            self._advance_poses(w_fast, dt)
            self._set, self._w = target, w_fast
        elif fast is not None and fast.any():
            self._fast_and_substeps(fast, target, dt, constants)
        else:
            self._substeps(target, constants, steady)
        self._clock.advance(dt)

    def _fast_and_substeps(self, fast, target, dt, constants) -> None:
        """Robots with constant velocities take one exact arc over dt, the others substeps."""
        start = self._position.copy(), self._yaw, self._heading, self._since_anchor
        w_fast = self._setpoints(target)
        self._advance_poses(w_fast, dt)
        fast_state = self._position, self._yaw, self._heading
        self._position, self._yaw, self._heading, self._since_anchor = start
        self._substeps(target, constants, True)
        self._position = np.where(fast, fast_state[0], self._position)
        self._yaw = np.where(fast, fast_state[1], self._yaw)
        self._heading = np.where(fast, fast_state[2], self._heading)
        self._set = np.where(fast, target, self._set)
        self._w = np.where(fast, w_fast, self._w)

    def _substeps(self, target, constants, steady: bool) -> None:
        """Every robot through the substeps of one step: rate limit, wheel loop, disturbance, arcs,
        the dead-time lines."""
        n_sub, h, integrals, n_decay, kick, max_delta = constants
        start = self._clock.time
        for k in range(n_sub):
            if not steady:
                target = self._commands.at(start + (k + 0.5) * h)
            end, mid = _rate_limited(self._set, target, max_delta, self._rate_limited,
                                     self._all_rate_limited, self._any_rate_limited, self._f)
            self._set = end
            sp = self._setpoints(mid)
            if self._all_ideal:
                mean = sp
                self._w = self._setpoints(end)
            else:
                w_end, mean, self._integral, _ = wheel_loop(self._loop, self._w, self._integral, sp, h, integrals,
                                                                  effort=False)
                if self._any_ideal:
                    mean = np.where(self._ideal, sp, mean)
                    w_end = np.where(self._ideal, self._setpoints(end), w_end)
                self._w = w_end
            if self._any_noise:
                n0 = self._noise
                n1 = n0 * n_decay + kick * self._process_noise.draw()
                self._noise = n1
                mean = mean + 0.5 * (n0 + n1)
            self._advance_poses(mean, h)
            if self._odometry is not None:
                self._odometry.push(start + (k + 1) * h, self._measured())

    # ------------------------------------------------------------ outputs
    @property
    def wheel_velocity(self) -> np.ndarray:
        """Measured wheel speeds (2, N): loop speed + disturbance, rad/s (not delayed)."""
        return self._w + self._noise

    def _body(self, truth: bool):
        left, right = self.wheel_velocity
        return wheels_to_body(left, right, self._maps, 0 if truth else 1)

    # body velocities (N,) from the measured wheel speeds: truth (slip) and odometry (calibration, odom_delay)
    v = property(lambda self: self._body(True)[0])
    omega = property(lambda self: self._body(True)[1])
    odom_v = property(lambda self: self._odometry_now()[6])
    odom_omega = property(lambda self: self._odometry_now()[5])
    odom_x = property(lambda self: self._odometry_now()[0])
    odom_y = property(lambda self: self._odometry_now()[1])
    odom_yaw = property(lambda self: self._odometry_now()[2])

    def odometry_twist(self):
        """(odom_v m/s, odom_omega rad/s), each (N,): the odometry's velocities, as they were
        ``odom_delay`` ago (one read, for a caller that needs both every step)."""
        if self._odometry is None:
            return self._body(False)
        m = self._odometry_now()
        return m[6], m[5]
