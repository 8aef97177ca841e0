"""The plant's signal path, each stage once, on floats (one robot) or numpy arrays (N robots).

``DiffDrivePlant`` (floats, one robot) and ``nmr_sim.batch.BatchPlant``
((2, N) arrays: rows (v, omega) on the body side, (left, right) on the
wheel side) call these same functions in this order::

    command (v_d, omega_d)
      -> deadband(value, d)                      seed 001 Sec. 7
      -> command_delay: dead_time.DelayLine      the command in effect command_delay ago
      -> rate_limit(current, target, a_max h)    acceleration limit, mid-substep value
      -> wheel_setpoints(v, omega, r, b)         w_R,L = (v +- omega b/2) / r
      -> limit_wheel_speeds(left, right, w_max)  'scale' (keeps omega/v) or 'clip'
      -> wheel loop: wheel_loop(...)             'first_order' or 'pi' (pi_torque), both
                                                 through wheel_ode: J w' = drive - friction
      -> + Gauss-Markov disturbance: gauss_markov(h, sigma, T)
      -> wheels_to_body(left, right, maps, row)  v = r (w_R + w_L)/2, omega = r (w_R - w_L)/b
      -> advance_arc(position, heading, ...)     the exact arc of truth and odometry
      -> odom_delay: dead_time.DelayLine         odometry shows the motion of odom_delay ago

A function picks ``math`` for plain floats and numpy for arrays
(``nmr_controllers.laws.elementwise``), so the scalar plant keeps its speed
and the batch plant its vectorisation, with the same floating-point result
for the same numbers. The functions on the plants' per-substep path take that
namespace as ``f`` (each plant picks it once: ``LoopConstants.f``); the others
pick it from their arguments, or take ``f`` optionally. Conditions are written
as ``select`` (``where``) over both outcomes, so one body serves one robot and
N; on arrays, a branch no element takes is skipped where that gives the same
numbers. Units: m/s, rad/s for body velocities, rad/s for wheel speeds, m for r
and b, s for h.
"""
from __future__ import annotations

import math
from typing import NamedTuple, Sequence, Tuple

import numpy as np

from nmr_controllers.laws.elementwise import elementwise


def deadband(value, width, f=None):
    """Body velocity deadband of seed 001, Sec. 7: ``value - width sign(value)`` if
    ``|value| > width`` else 0 (written sign(value) max(|value| - width, 0): the same
    floating-point result). ``width = 0`` returns ``value`` unchanged; a float for floats."""
    f = f or elementwise(value, width)
    return f.sign(value) * f.maximum(abs(value) - width, 0.0)


def rate_limit(current, target, max_delta, f=None):
    """``current`` moved towards ``target`` by at most ``max_delta`` (>= 0; inf jumps to the
    target): the acceleration limit with ``max_delta = a_max h``."""
    f = f or elementwise(current, target, max_delta)
    return current + f.clip(target - current, max_delta)


def wheel_setpoints(v, omega, r, b):
    """(v m/s, omega rad/s) -> (w_L, w_R) rad/s: w_R,L = (v +- omega b/2) / r."""
    half = 0.5 * omega * b
    return (v - half) / r, (v + half) / r


def limit_wheel_speeds(left, right, limit, scale: bool, f=None):
    """Motor limit |w| <= ``limit`` (> 0) on both wheel setpoints: ``scale`` (both by one
    factor, keeping the curvature omega/v) or clip each on its own."""
    f = f or elementwise(left, right, limit)
    if not scale:
        return f.clip(left, limit), f.clip(right, limit)
    factor = limit / f.maximum(f.maximum(abs(left), abs(right)), limit)   # 1 unless the peak > limit
    return left * factor, right * factor


class BodyMaps(NamedTuple):
    """Body velocities as linear maps of the wheel speeds: v = v_left w_L + v_right w_R and
    omega = omega_left w_L + omega_right w_R; floats, (N,) arrays for N robots, or (2, N)
    arrays for both rows of N robots at once."""

    v_left: object
    v_right: object
    omega_left: object
    omega_right: object


def body_maps(r, b, slip_left, slip_right, odom_scale_error, odom_track_error) -> Tuple[BodyMaps, BodyMaps]:
    """The rows (ground truth, with slip; odometry, with the calibration errors) of ``BodyMaps``
    of wheel radius r (m), track b (m), slips and odometry errors (floats or (N,)): truth uses
    (1 - slip) r and b, odometry r (1 + scale error) and b (1 + track error)."""
    r_left, r_right = r * (1.0 - slip_left), r * (1.0 - slip_right)
    r_odom, b_odom = r * (1.0 + odom_scale_error), b * (1.0 + odom_track_error)
    return (BodyMaps(0.5 * r_left, 0.5 * r_right, -r_left / b, r_right / b),
            BodyMaps(0.5 * r_odom, 0.5 * r_odom, -r_odom / b_odom, r_odom / b_odom))


def wheels_to_body(left, right, maps: Sequence[BodyMaps], row: int):
    """(w_L, w_R) rad/s -> (v m/s, omega rad/s) through ``maps[row]`` (rows of ``body_maps``: 0 truth,
    1 odometry; or one row of (2, N) maps for both): v = r (w_R + w_L)/2, omega = r (w_R - w_L)/b."""
    v_left, v_right, omega_left, omega_right = maps[row]
    return v_left * left + v_right * right, omega_left * left + omega_right * right


def exp_integrals(a, h):
    """For dw/dt = alpha - a w (a >= 0) over h: exp(-a h), phi1 = int_0^h exp(-a s) ds and
    phi2 = int_0^h phi1(s) ds (a series below a h = 1e-3, exact at a = 0)."""
    x = a * h
    if not isinstance(x, np.ndarray):   # plain floats: only the branch taken is evaluated
        if x < 1e-3:
            return math.exp(-x), _series1(x, h), _series2(x, h)
        phi1 = -math.expm1(-x) / a
        return math.exp(-x), phi1, (h - phi1) / a
    small = x < 1e-3   # arrays: each branch only if some element takes it
    if small.all():
        return np.exp(-x), _series1(x, h), _series2(x, h)
    if not small.any():   # then a > 0 everywhere: no division by zero
        phi1 = -np.expm1(-x) / a
        return np.exp(-x), phi1, (h - phi1) / a
    with np.errstate(divide='ignore', invalid='ignore'):
        phi1 = np.where(small, _series1(x, h), -np.expm1(-x) / a)
        phi2 = np.where(small, _series2(x, h), (h - phi1) / a)
    return np.exp(-x), phi1, phi2


def _series1(x, h):
    return h * (1.0 - x / 2.0 + x * x / 6.0 - x ** 3 / 24.0 + x ** 4 / 120.0)


def _series2(x, h):
    return h * h * (0.5 - x / 6.0 + x * x / 24.0 - x ** 3 / 120.0 + x ** 4 / 720.0)


def linear_ode(w0, alpha, a, h):
    """dw/dt = alpha - a w over h: (w(h), integral of w over [0, h])."""
    decay, phi1, phi2 = exp_integrals(a, h)
    return w0 * decay + alpha * phi1, w0 * phi1 + alpha * phi2


def gauss_markov(h, sigma, correlation_time):
    """(decay, kick) of the exact discrete Gauss-Markov disturbance n' = -n/T + white noise of
    stationary std sigma: n_{k+1} = decay n_k + kick N(0, 1)."""
    f = elementwise(h, sigma, correlation_time)
    return (f.exp(-h / correlation_time),
            sigma * f.sqrt(-f.expm1(-2.0 * h / correlation_time)))


def wheel_ode(w0, drive, a, friction, h, integrals, frictional, f):
    """A wheel over h: dw/dt = drive - friction sign(w) - a w, with stiction (floats or arrays).

    ``drive`` (rad/s^2) = (loop stiffness w_sp + torque) / J, ``friction`` (rad/s^2, >= 0) =
    Coulomb torque / J, ``a`` (1/s) = (stiffness + viscous) / J; ``integrals`` =
    ``exp_integrals(a, h)`` (or None: computed here; callers cache them per step length);
    ``frictional = False`` promises friction = 0 everywhere (the plain linear ODE); ``f`` the
    ``elementwise`` namespace of the values. A wheel
    at rest stays there while |drive| <= friction; one that decelerates through zero stops
    at that instant t0 and starts again from rest for h - t0 if |drive| > friction (without
    friction that is the same ODE, so crossing needs no mask). Returns (w(h), the integral
    of w over [0, h]).
    """
    decay, phi1, phi2 = exp_integrals(a, h) if integrals is None else integrals
    if not frictional:
        return w0 * decay + drive * phi1, w0 * phi1 + drive * phi2
    at_rest = w0 == 0.0
    resting = f.any(at_rest)
    direction = f.select(at_rest, f.sign(drive), f.sign(w0)) if resting else f.sign(w0)
    alpha = drive - friction * direction
    w1, area = w0 * decay + alpha * phi1, w0 * phi1 + alpha * phi2
    crossed = w1 * direction < 0.0
    if f.any(crossed):
        w1, area = _stop_at_zero(crossed, w0, drive, alpha, a, friction, h, w1, area, f)
    if resting:
        held = at_rest & (abs(drive) <= friction)
        w1, area = f.select(held, 0.0, w1), f.select(held, 0.0, area)
    return w1, area


def _stop_at_zero(crossed, w0, drive, alpha, a, friction, h, w1, area, f):
    """``wheel_ode`` for the wheels that decelerate through zero (``crossed``; on arrays only
    those are computed): stopped at t0, then from rest for h - t0 if the drive beats friction."""
    scalar = not isinstance(crossed, np.ndarray)
    index = None if scalar else np.nonzero(crossed)

    def pick(value):
        shape = getattr(value, 'shape', ())
        if scalar or shape == ():
            return value
        if shape == crossed.shape:
            return value[index]
        if shape == crossed.shape[1:]:   # one value per robot for both wheels
            return value[index[1:]]
        return np.broadcast_to(value, crossed.shape)[index]

    w0, drive, alpha, a, friction = pick(w0), pick(drive), pick(alpha), pick(a), pick(friction)
    t0 = f.minimum(f.maximum(_zero_crossing(w0, alpha, a, f), 0.0), h)
    _, before = linear_ode(w0, alpha, a, t0)
    moves = abs(drive) > friction
    restart, after = linear_ode(0.0 * w0, drive - friction * f.sign(drive), a, h - t0)
    stopped, stopped_area = f.select(moves, restart, 0.0), before + f.select(moves, after, 0.0)
    if scalar:
        return stopped, stopped_area
    w1, area = w1.copy(), area.copy()
    w1[index], area[index] = stopped, stopped_area
    return w1, area


def _zero_crossing(w0, alpha, a, f):
    """When w0 reaches zero under dw/dt = alpha - a w (alpha against w0): t0 = log1p(x)/a with
    x = -a w0/alpha, written (-w0/alpha) log1p(x)/x, which tends to -w0/alpha as a -> 0."""
    x = -a * w0 / alpha
    small = abs(x) < 1e-9
    if not f.any(small):
        return (-w0 / alpha) * (f.log1p(x) / x)
    safe_x = f.select(small, 1.0, x)
    return (-w0 / alpha) * f.select(small, 1.0 - 0.5 * x, f.log1p(safe_x) / safe_x)


def pi_torque(error, integral, h, kp, ki, max_torque, f):
    """The digital PI wheel loop's torque for one substep h: Kp e + Ki (integral + e h),
    saturated at ``max_torque`` (> 0; 0 = off) with conditional-integration anti-windup (a
    saturated loop that would wind further keeps its integral); ``f`` the ``elementwise``
    namespace of the values. Returns (torque N m, integral)."""
    grown = integral + error * h
    torque = kp * error + ki * grown
    saturated = (max_torque > 0.0) & (abs(torque) > max_torque)
    integral = f.select(saturated & (torque * error > 0.0), integral, grown)
    torque = f.select(saturated, f.clip(kp * error + ki * integral, max_torque), torque)
    return torque, integral


class LoopConstants(NamedTuple):
    """A wheel loop's rates, from PlantParams values (floats or per-robot arrays); see ``wheel_loop``."""

    f: type               # the elementwise namespace of these values, and of the plant's state
    pi: bool              # 'pi' loop (else 'first_order')
    frictional: bool      # any Coulomb friction (else wheel_ode's plain linear ODE)
    stiffness: object     # N m s/rad: J / tau of the 'first_order' loop (0 for 'pi' and tau = 0)
    drive_gain: object    # 1/s: stiffness / J
    inverse_inertia: object
    a: object             # 1/s: (stiffness + viscous) / J
    friction: object      # rad/s^2: Coulomb torque / J
    kp: object
    ki: object
    max_torque: object


def loop_constants(inner_loop: str, inertia, time_constant, viscous, coulomb, kp, ki, max_torque) -> LoopConstants:
    """``LoopConstants`` of ``inner_loop`` ('first_order' or 'pi') for these parameters."""
    f = elementwise(inertia, time_constant, coulomb)
    pi = inner_loop == 'pi'
    stiffness = 0.0 * inertia if pi else f.select(time_constant > 0.0, inertia / f.select(
        time_constant > 0.0, time_constant, 1.0), 0.0)
    frictional = bool(f.any(coulomb > 0.0))
    return LoopConstants(f, pi, frictional, stiffness, stiffness / inertia, 1.0 / inertia, (stiffness + viscous) / inertia,
                         coulomb / inertia, kp, ki, max_torque)


def wheel_loop(c: LoopConstants, w, integral, setpoint, h, integrals=None, effort=True):
    """One substep h of the wheel loop ``c`` at wheel setpoint ``setpoint`` (rad/s), from wheel
    speed ``w`` (rad/s) and PI integral ``integral`` (rad; unused by 'first_order'):
    returns (w(h), mean wheel speed over h, integral, drive torque N m; None unless
    ``effort``). ``integrals``: ``exp_integrals(c.a, h)``, if the caller caches it."""
    if c.pi:
        torque, integral = pi_torque(setpoint - w, integral, h, c.kp, c.ki, c.max_torque, c.f)
        w1, area = wheel_ode(w, torque * c.inverse_inertia, c.a, c.friction, h, integrals, c.frictional, c.f)
    else:
        w1, area = wheel_ode(w, c.drive_gain * setpoint, c.a, c.friction, h, integrals, c.frictional, c.f)
        torque = c.stiffness * (setpoint - w1) if effort else None
    return w1, area * (1.0 / h), integral, torque


#: substeps between re-anchorings of a carried heading (cos + i sin) to its yaw angle: the
#: rounding drift of the products in between stays below 1e-13 rad
REANCHOR = 256


def unit_heading(yaw):
    """cos(yaw) + i sin(yaw) (floats or arrays)."""
    f = elementwise(yaw)
    return f.complex(f.cos(yaw), f.sin(yaw))


def advance_arc(position, heading, yaw, v, omega, h, f):
    """The exact arc at constant v (m/s), omega (rad/s) over h (s) from ``position`` (x + i y, m),
    ``heading`` (cos yaw + i sin yaw) and ``yaw`` (rad), in chord form (well conditioned at
    omega = 0): position += v h sinc(omega h/2) e^{i (yaw + omega h/2)}. Returns the new
    (position, heading, yaw), yaw wrapped to [-pi, pi); floats or arrays (``f``: their
    ``elementwise`` namespace).

    The half-angle rotation cos(half) + i sin(half) and sinc(half) = sin(half)/half come from
    polynomials while every |half| < 0.05 (first omitted term of the sinc series < 1.1e-16;
    cos = sqrt(1 - sin^2), exact to an ulp there): no libm call, which at 10,000 robots costs
    more than the rest of the arc. Otherwise from sin and cos.
    """
    half = omega * (0.5 * h)
    if f.peak(half) < 0.05:
        q = half * half
        sinc = 1.0 - q * (1.0 / 6.0 - q * (1.0 / 120.0 - q * (1.0 / 5040.0)))
        sin = half * sinc
        rotation = f.complex(f.sqrt(1.0 - sin * sin), sin)
    else:
        sin = f.sin(half)
        sinc = f.select(half != 0.0, sin / f.select(half != 0.0, half, 1.0), 1.0)
        rotation = f.complex(f.cos(half), sin)
    mid = heading * rotation
    return position + (v * sinc * h) * mid, mid * rotation, f.wrap(yaw + (half + half))
