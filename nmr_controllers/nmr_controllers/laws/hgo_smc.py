"""Output-feedback SMC tracker of seed 000 Sec. IV: high-gain observer + sliding-mode tracker.

Only the measured pose (x, y, yaw) is used (``measurement = 'pose'``;
``state.v`` / ``state.omega`` are ignored, the base node gives zeros there).

Symbols (seed 000 notation -> meaning, unit):

| paper | here | meaning | unit |
|---|---|---|---|
| x-hat, e-tilde | x_hat, y_hat, yaw_hat | observer estimate of the pose | m, m, rad |
| (rates) | d_x, d_y, d_yaw | estimated unmodelled rate (disturbance) per coordinate | m/s, m/s, rad/s |
| h_i, i in [1,3] | h | observer gain, the same for every coordinate (paper h_i = 6) | - |
| epsilon | epsilon | high-gain parameter; observer poles scale with 1/epsilon | s |
| k_1, k_2 | k_1, k_2 | reaching gains of the corrected SMC (``smc_tracker``) | m/s, rad/s |
| (none) | v_max_peaking, omega_max_peaking, warmup | peaking saturation and its duration | m/s, rad/s, s |
| (none) | v_max, omega_max | global (Khalil) saturation after warm-up | m/s, rad/s |

Observer (per coordinate q in {x, y, yaw}, measurement z_q)::

    q-hat' = f_q(u, yaw-hat) + d_q-hat + (h/epsilon)   (z_q - q-hat)
    d_q-hat' =                           (h/epsilon^2) (z_q - q-hat)

with the known model f = (v cos yaw, v sin yaw, omega) driven by the
previously *commanded* (v, omega) (the law's own output). Characteristic
polynomial s^2 + (h/eps) s + h/eps^2: with h = 6, poles -1.27/eps and
-4.73/eps (real, no overshoot). Rate estimates: q-dot-hat = f_q + d_q-hat;
reported as v_hat = x-dot-hat cos(yaw-hat) + y-dot-hat sin(yaw-hat) and
omega_hat = yaw-dot-hat.

Interpretation of eq. (24): the OCR shows a copy of the error kinematics
(7) driven by v_j, w_j plus injections h_1/eps e~, h_2/eps e~, ... (one gain
per error coordinate, h_i = 6). Read literally that is a first-order
observer per coordinate (pose filter driven by the known inputs). We keep
that structure (model copy driven by the commanded velocities, gain h/eps)
and add Khalil's second integrator state d (gain h/eps^2) so that the
observer also estimates the rates (and removes the steady-state bias of a
first-order filter under model mismatch: slip, actuator lag). The pairing
"alpha_1 = alpha_2 = h" is our reading of "h_i = 6 for all i"; epsilon is not
given in the paper (default 0.1 s, chosen for noise rejection at 100 Hz).

Controller: the 'corrected' law of ``smc_tracker`` (eq. 20-21 re-derived for
e = p - p_ref in the robot frame) evaluated on the estimated pose
(p-hat - p_ref). It needs no velocity measurement: the omega in its v line is
the omega it commands.

Discretisation: dt = t_k - t_{k-1} from successive compute calls. The linear
part is integrated *exactly* (z interpolated linearly between successive
measurements -- first-order hold --, f held at its mid-step value; matrix
exponential of [[-h/eps, 1], [-h/eps^2, 0]] in closed form), so the
observer is stable for every epsilon > 0 and dt > 0 (discrete poles
exp(lambda dt) inside the unit circle). Forward Euler would need
dt < ~ epsilon (dt < 2 eps / 4.73 for h = 6). For epsilon << dt the exact
scheme degenerates to q-hat ~ z (no filtering; d ~ finite differences), so
useful filtering needs epsilon >~ dt. A gap dt > ``max_dt`` (or dt <= 0 on the
first call) re-initialises the observer at the measurement.

Peaking: the estimate errors of a high-gain observer peak as O(1/eps) during
its transient. The observer starts at the first measurement with d = 0, so
its initial error is zero, but any mismatch (or a reset) excites peaking.
Following Khalil (e.g. Esfandiari & Khalil 1992; Khalil, Nonlinear Systems,
Sec. 14.5) the control is saturated globally: during ``warmup`` seconds after
a (re)initialisation at |v| <= v_max_peaking, |omega| <= omega_max_peaking,
afterwards at |v| <= v_max, |omega| <= omega_max (levels chosen above the
state-feedback command over the region of interest, so they are inactive in
normal tracking). Diagnostic ``saturated`` is 1 when a limit was applied.

Divergence guard: a non-finite estimate, an innovation |z - q-hat| above
``divergence_threshold`` (m or rad) or a disturbance estimate above
``rate_threshold`` re-initialises the observer at the measurement (d = 0),
restarts the warm-up and sets diagnostics ``observer_reset`` = 1 (and
increments ``observer_resets``). A non-finite *measurement* is not fed to
the observer: the step is skipped (the estimate is kept, the next step
integrates over the longer dt) and ``measurement_rejected`` = 1.
"""
from __future__ import annotations

import cmath
import math
from dataclasses import dataclass
from typing import Dict, Mapping, Optional, Tuple

import numpy as np

from nmr_controllers.batch import ReferenceStep, frame_error, gain_arrays
from nmr_controllers.laws.elementwise import elementwise
from nmr_controllers.laws.smc_tracker import corrected_law
from nmr_msgs_util.gains import gain, validate
from nmr_msgs_util.geometry import robot_frame_error, wrap_angle
from nmr_msgs_util.types import ControllerOutput, ReferenceSample, RobotState, VelocityCommand


@dataclass(frozen=True)
class HgoSmcGains:
    """Observer and controller gains; SMC gains as ``smc_tracker`` 'corrected'."""

    epsilon: float = gain(0.1, 1e-4, 10.0, 's', 'epsilon: high-gain observer parameter (poles ~ 1/epsilon)')
    h: float = gain(6.0, 0.1, 100.0, '-', 'h: observer gains alpha_1 = alpha_2 = h (paper: h_i = 6)')
    k_1: float = gain(8.0, 1e-3, 100.0, 'm/s', 'k_1: reaching gain of sigma_1 = e_x')
    k_2: float = gain(8.0, 1e-3, 100.0, 'rad/s', 'k_2: reaching gain of sigma_2 = e_theta + atan(v_r e_y)')
    boundary_layer: float = gain(1.0, 1e-4, 10.0, 'm, rad', 'phi: width of sat(sigma/phi)')
    min_denominator: float = gain(0.1, 1e-3, 1.0, '-', 'clamp of |1 - v_r e_x/(1+(v_r e_y)^2)|')
    warmup: float = gain(0.5, 0.0, 60.0, 's', 'duration of the peaking saturation after an observer (re)start')
    v_max_peaking: float = gain(1.5, 0.0, 100.0, 'm/s', '|v| limit during warm-up')
    omega_max_peaking: float = gain(1.5, 0.0, 100.0, 'rad/s', '|omega| limit during warm-up')
    v_max: float = gain(20.0, 0.0, 1000.0, 'm/s', 'global |v| limit after warm-up (Khalil saturation)')
    omega_max: float = gain(20.0, 0.0, 1000.0, 'rad/s', 'global |omega| limit after warm-up')
    divergence_threshold: float = gain(1.0, 1e-3, 1000.0, 'm, rad', 'innovation |z - q_hat| that resets the observer')
    rate_threshold: float = gain(100.0, 1e-3, 1e6, 'm/s, rad/s', 'disturbance-estimate magnitude that resets the observer')
    max_dt: float = gain(1.0, 1e-3, 100.0, 's', 'gap between compute calls that re-initialises the observer')

    def __post_init__(self):
        validate(self)


def observer_transition(a_1: float, a_2: float, dt: float):
    """Exact discretisation of x' = A x + B z(t) + G f, A = [[-a_1, 1], [-a_2, 0]].

    B = [a_1, a_2]^T (measurement), G = [1, 0]^T (model rate). The
    measurement is interpolated linearly between z_{k-1} and z_k over the
    step (first-order hold: holding z_k alone biases the estimate by about
    v dt / 2), f is held. Returns (Phi, gamma_prev, gamma_now, gamma_f) with
    x_k = Phi x_{k-1} + gamma_prev z_{k-1} + gamma_now z_k + gamma_f f.
    Phi = exp(A dt) from Cayley-Hamilton:
    exp(A dt) = e^{s dt} [cosh(q dt) I + sinh(q dt)/q (A - s I)],
    s = tr(A)/2, q^2 = s^2 - det(A) (complex allowed);
    Psi = int_0^dt e^{As} ds = A^{-1}(Phi - I),
    int_0^dt s e^{As} ds = A^{-1}(dt Phi - Psi) (A invertible, det = a_2 > 0).
    """
    a = np.array([[-a_1, 1.0], [-a_2, 0.0]])
    s = -0.5 * a_1
    q = cmath.sqrt(s * s - a_2)
    if abs(q * dt) < 1e-8:
        shq = dt
    else:
        shq = (cmath.sinh(q * dt) / q).real
    phi = math.exp(s * dt) * (cmath.cosh(q * dt).real * np.eye(2) + shq * (a - s * np.eye(2)))
    a_inv = np.array([[0.0, -1.0], [a_2, -a_1]]) / a_2
    psi = a_inv @ (phi - np.eye(2))
    ramp = a_inv @ (dt * phi - psi) / dt
    b = np.array([a_1, a_2])
    gamma_prev = ramp @ b
    gamma_now = psi @ b - gamma_prev
    gamma_f = psi @ np.array([1.0, 0.0])
    return phi, gamma_prev, gamma_now, gamma_f


def observer_coefficients(a_1: float, a_2: float, dt: float):
    """The ten numbers of ``observer_step`` from ``observer_transition(a_1, a_2, dt)``:
    (Phi00, Phi01, Phi10, Phi11, gamma_prev0, gamma_prev1, gamma_now0, gamma_now1, gamma_f0, gamma_f1)."""
    phi, gamma_prev, gamma_now, gamma_f = observer_transition(a_1, a_2, dt)
    return (phi[0, 0], phi[0, 1], phi[1, 0], phi[1, 1], gamma_prev[0], gamma_prev[1],
            gamma_now[0], gamma_now[1], gamma_f[0], gamma_f[1])


def model_rate(v, omega, yaw):
    """The observer's known model f = (v cos yaw, v sin yaw, omega): shape (3,) or (3, N)."""
    f = elementwise(yaw)
    return np.array([v * f.cos(yaw), v * f.sin(yaw), omega])


def observer_step(q, d, z_prev, z, rate, c):
    """One exact step of the observer for every coordinate (x, y, yaw) at once.

    ``q``, ``d``: estimates (q-hat, d-hat), shape (3,) for one robot or (3, N);
    ``z_prev``, ``z``: the previous and the current measurement, the yaw of
    both unwrapped next to the estimate (``unwrap_next_to``); ``rate``: the
    model rate f held over the step (``model_rate`` at the mid-step heading);
    ``c``: ``observer_coefficients`` (floats or (N,) arrays). Returns the new
    (q-hat, d-hat): x_k = Phi x_{k-1} + gamma_prev z_{k-1} + gamma_now z_k + gamma_f f.
    """
    p00, p01, p10, p11, prev0, prev1, now0, now1, f0, f1 = c
    return (p00 * q + p01 * d + prev0 * z_prev + now0 * z + f0 * rate,
            p10 * q + p11 * d + prev1 * z_prev + now1 * z + f1 * rate)


def unwrap_next_to(measured, estimate):
    """The measurement (x, y, yaw) with its yaw moved by 2 pi k next to the estimate's (unwrapped) yaw."""
    return np.array([measured[0], measured[1], estimate[2] + wrap_angle(measured[2] - estimate[2])])


def observer_diverged(q, d, z, divergence_threshold, rate_threshold):
    """The guard: an innovation |z - q-hat| or a |d-hat| above its threshold, or a non-finite
    estimate (written as "not <=", so NaN counts as bad); a bool, or (N,) for (3, N) input."""
    with np.errstate(invalid='ignore'):
        return ~((np.abs(z - q).max(axis=0) <= divergence_threshold)
                 & (np.abs(d).max(axis=0) <= rate_threshold))


def peaking_saturation(v, omega, in_warmup, g):
    """Khalil's global saturation: |v| <= v_max_peaking, |omega| <= omega_max_peaking while
    ``in_warmup``, else v_max, omega_max (``g``: the gains as attributes or a mapping)."""
    get = g.__getitem__ if isinstance(g, dict) else (lambda name: getattr(g, name))
    f = elementwise(v, omega)
    v_lim = f.select(in_warmup, get('v_max_peaking'), get('v_max'))
    w_lim = f.select(in_warmup, get('omega_max_peaking'), get('omega_max'))
    return f.clip(v, v_lim), f.clip(omega, w_lim)


class HgoSmcTracker:
    """Seed 000 Sec. IV: HGO + corrected SMC tracker on the estimates; see the module docstring."""

    Gains = HgoSmcGains
    measurement = 'pose'

    def __init__(self, gains: HgoSmcGains = HgoSmcGains()):
        self.gains = gains
        self._resets = 0
        self.reset()

    def reset(self) -> None:
        self._q = None          # estimates (x, y, yaw-unwrapped)
        self._d = np.zeros(3)   # disturbance / unmodelled-rate estimates
        self._z_prev = None     # the previous measurement, yaw unwrapped next to the estimate
        self._last_t = None
        self._start_t = None
        self._command = (0.0, 0.0)
        self._cache = None
        self._resets = 0

    def _initialise(self, t: float, z: np.ndarray) -> None:
        self._q = z.copy()
        self._d = np.zeros(3)
        self._start_t = t

    def _coefficients(self, dt: float):
        key = round(dt, 12)
        if self._cache is None or self._cache[0] != key:
            g = self.gains
            self._cache = (key, observer_coefficients(g.h / g.epsilon, g.h / g.epsilon ** 2, dt))
        return self._cache[1]

    def _observe(self, t: float, measured: np.ndarray) -> bool:
        """Advance the observer to the measurement of ``t``; True if the guard re-initialised it."""
        g = self.gains
        if self._q is None:
            self._initialise(t, measured)
            self._z_prev = measured
            return False
        dt = t - self._last_t
        z = unwrap_next_to(measured, self._q)
        z_prev, self._z_prev = self._z_prev, z
        if dt <= 0.0 or dt > g.max_dt:
            if dt > g.max_dt:
                self._initialise(t, z)
            return False
        v, omega = self._command
        # model rate at mid-step heading (the robot drives an arc)
        rate = model_rate(v, omega, self._q[2] + 0.5 * omega * dt)
        self._q, self._d = observer_step(self._q, self._d, z_prev, z, rate, self._coefficients(dt))
        if observer_diverged(self._q, self._d, z, g.divergence_threshold, g.rate_threshold):
            self._initialise(t, z)
            self._resets += 1
            return True
        return False

    def compute(self, t: float, state: RobotState, reference: ReferenceSample) -> ControllerOutput:
        g = self.gains
        measured = np.array([state.x, state.y, state.yaw], dtype=float)
        rejected = not np.all(np.isfinite(measured))
        if rejected and self._q is None:  # nothing to estimate from yet: stand still
            return ControllerOutput(VelocityCommand(0.0, 0.0), robot_frame_error(state, reference),
                                    {'measurement_rejected': 1.0, 'observer_resets': 0.0})
        # a non-finite measurement is not fed: the estimate is kept, the step skipped (flagged)
        reset_now = False if rejected else self._observe(t, measured)
        if not rejected:
            self._last_t = t
        estimate = RobotState(float(self._q[0]), float(self._q[1]), float(wrap_angle(float(self._q[2]))))
        v, omega, diagnostics = corrected_law(robot_frame_error(estimate, reference), reference,
                                              g.k_1, g.k_2, g.boundary_layer, g.min_denominator)
        in_warmup = (t - self._start_t) < g.warmup
        v_sat, omega_sat = peaking_saturation(v, omega, in_warmup, g)
        saturated = (v_sat != v) or (omega_sat != omega)
        self._command = (v_sat, omega_sat)
        rates = model_rate(v_sat, omega_sat, float(self._q[2])) + self._d
        c, s = math.cos(self._q[2]), math.sin(self._q[2])
        diagnostics.update({
            'x_hat': estimate.x, 'y_hat': estimate.y, 'yaw_hat': estimate.yaw,
            'v_hat': float(c * rates[0] + s * rates[1]), 'omega_hat': float(rates[2]),
            'd_x': float(self._d[0]), 'd_y': float(self._d[1]), 'd_yaw': float(self._d[2]),
            'warmup': float(in_warmup), 'saturated': float(saturated),
            'observer_reset': float(reset_now), 'observer_resets': float(self._resets),
            'measurement_rejected': float(rejected),
            'v_unsaturated': v, 'omega_unsaturated': omega})
        return ControllerOutput(VelocityCommand(v_sat, omega_sat),
                                robot_frame_error(state, reference), diagnostics)


# ------------------------------------------------------------------ N robots

class BatchHgoSmc:
    """The same observer, guard, warm-up saturation and law as ``HgoSmcTracker`` on (N,) arrays.

    The functions above on (3, N) arrays; all robots share the step times, so
    a gap above ``max_dt`` re-initialises all of them, the guard acts per
    robot. No non-finite-measurement branch (the batch plant's pose sensor is
    finite) and no diagnostics. Reads the pose sensor alone
    (``BatchPlant.measure_pose``), as the node.
    """

    name = 'hgo_smc_tracker'
    measurement = 'pose'

    def __init__(self, n: int, gains: Optional[Mapping[str, object]] = None):
        self.n = n
        self.gains = gain_arrays(HgoSmcGains, n, gains)
        self._coefficient_cache: Dict[float, Tuple[np.ndarray, ...]] = {}
        self.reset()

    def reset(self) -> None:
        self._q: Optional[np.ndarray] = None   # (3, N) estimates x, y, yaw (unwrapped)
        self._d = np.zeros((3, self.n))        # (3, N) unmodelled-rate estimates
        self._z_prev = None
        self._last_t: Optional[float] = None
        self._start_t = np.zeros(self.n)
        self._command = (np.zeros(self.n), np.zeros(self.n))
        self.resets = np.zeros(self.n, dtype=int)

    def _coefficients(self, dt: float):
        """``observer_coefficients`` per robot, each (N,), once per distinct (h/eps, h/eps^2) and dt."""
        key = round(dt, 12)
        hit = self._coefficient_cache.get(key)
        if hit is None:
            g = self.gains
            a_1 = np.broadcast_to(np.asarray(g['h']) / np.asarray(g['epsilon']), (self.n,))
            a_2 = np.broadcast_to(np.asarray(g['h']) / np.asarray(g['epsilon']) ** 2, (self.n,))
            pairs, index = np.unique(np.column_stack((a_1, a_2)), axis=0, return_inverse=True)
            table = np.array([observer_coefficients(p1, p2, dt) for p1, p2 in pairs])
            hit = tuple(table[index.ravel(), j] for j in range(table.shape[1]))
            self._coefficient_cache[key] = hit
        return hit

    def _initialise(self, t: float, z: np.ndarray, mask=None) -> None:
        if mask is None:
            self._q, self._d = z.copy(), np.zeros((3, self.n))
            self._start_t = np.full(self.n, float(t))
            return
        self._q = np.where(mask, z, self._q)
        self._d = np.where(mask, 0.0, self._d)
        self._start_t = np.where(mask, float(t), self._start_t)

    def _observe(self, t: float, measured: np.ndarray) -> None:
        g = self.gains
        if self._q is None:
            self._initialise(t, measured)
            self._z_prev = measured
            return
        dt = t - self._last_t
        z = unwrap_next_to(measured, self._q)
        z_prev, self._z_prev = self._z_prev, z
        if dt <= 0.0 or dt > g['max_dt']:
            if dt > g['max_dt']:
                self._initialise(t, z)
            return
        v, omega = self._command
        rate = model_rate(v, omega, self._q[2] + 0.5 * omega * dt)
        self._q, self._d = observer_step(self._q, self._d, z_prev, z, rate, self._coefficients(dt))
        bad = observer_diverged(self._q, self._d, z, g['divergence_threshold'], g['rate_threshold'])
        if bad.any():
            self._initialise(t, z, bad)
            self.resets += bad

    def compute(self, t, pose, reference: ReferenceStep):
        """``pose``: the plant's ``measure_pose()`` (this law's ``measurement`` is 'pose')."""
        g = self.gains
        self._observe(t, np.stack((pose.x, pose.y, pose.yaw)))
        self._last_t = t
        # the unwrapped yaw estimate: frame_error wraps the heading error itself
        e = frame_error(self._q[0], self._q[1], self._q[2], reference.x, reference.y, reference.yaw,
                        ref_cos=reference.cos_yaw, ref_sin=reference.sin_yaw)
        v, omega, _ = corrected_law(e, reference, g['k_1'], g['k_2'], g['boundary_layer'],
                                    g['min_denominator'], e.cos_heading, e.sin_heading)
        self._command = peaking_saturation(v, omega, (t - self._start_t) < g['warmup'], g)
        return self._command
