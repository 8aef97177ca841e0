"""The HGO output-feedback SMC (``nmr_controllers.laws.hgo_smc``) over N robots.

The same observer, guard, warm-up saturation and control law as
``HgoSmcTracker.compute``, on (N,) arrays: per coordinate q in (x, y, yaw)
the two states (q-hat, d-hat) advance by the exact transition of
``observer_transition`` (first-order hold of the measurement, model rate at
the mid-step heading of the previous command), then the 'corrected' SMC law
runs on the estimate. All robots share the step times, so a gap above
``max_dt`` re-initialises all of them; the divergence guard acts per robot.

Differences from the scalar law, both outside what the batch can produce:
no non-finite-measurement branch (the batch plant's pose sensor is finite) and
no diagnostics. Like the node it reads the pose sensor alone
(``BatchPlant.measure_pose``, noisy when the plant's pose noise is set).
"""
from __future__ import annotations

from typing import Dict, Mapping, Optional, Tuple

import numpy as np

from nmr_controllers.laws.hgo_smc import HgoSmcGains, observer_transition
from nmr_controllers.laws.smc_tracker import corrected_law

from .laws import ReferenceStep, frame_error, gain_arrays
from .plant import wrap


class BatchHgoSmc:
    name = 'hgo_smc_tracker'
    measurement = 'pose'

    def __init__(self, n: int, gains: Optional[Mapping[str, object]] = None):
        self.n = n
        self.gains = gain_arrays(HgoSmcGains, n, gains)
        self._transitions: Dict[float, Tuple[np.ndarray, ...]] = {}
        self.reset()

    def reset(self) -> None:
        self._q: Optional[np.ndarray] = None   # (3, N) estimates x, y, yaw (unwrapped)
        self._d = np.zeros((3, self.n))        # (3, N) unmodelled-rate estimates
        self._z_prev = None
        self._last_t: Optional[float] = None
        self._start_t = np.zeros(self.n)
        self._command = (np.zeros(self.n), np.zeros(self.n))
        self.resets = np.zeros(self.n, dtype=int)

    def _transition(self, dt: float):
        """(phi00, phi01, phi10, phi11, prev0, prev1, now0, now1, f0, f1), each (N,) or scalar,
        from ``observer_transition`` once per distinct (h/eps, h/eps^2) and dt."""
        key = round(dt, 12)
        hit = self._transitions.get(key)
        if hit is None:
            g = self.gains
            a_1 = np.broadcast_to(np.asarray(g['h']) / np.asarray(g['epsilon']), (self.n,))
            a_2 = np.broadcast_to(np.asarray(g['h']) / np.asarray(g['epsilon']) ** 2, (self.n,))
            pairs, index = np.unique(np.column_stack((a_1, a_2)), axis=0, return_inverse=True)
            table = np.array([self._coefficients(*observer_transition(p1, p2, dt)) for p1, p2 in pairs])
            hit = tuple(table[index.ravel(), j] for j in range(table.shape[1]))
            self._transitions[key] = hit
        return hit

    @staticmethod
    def _coefficients(phi, gamma_prev, gamma_now, gamma_f):
        return (phi[0, 0], phi[0, 1], phi[1, 0], phi[1, 1], gamma_prev[0], gamma_prev[1],
                gamma_now[0], gamma_now[1], gamma_f[0], gamma_f[1])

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
        q = self._q
        z = np.stack((measured[0], measured[1], q[2] + wrap(measured[2] - q[2])))
        z_prev, self._z_prev = self._z_prev, z
        if dt <= 0.0 or dt > g['max_dt']:
            if dt > g['max_dt']:
                self._initialise(t, z)
            return
        p00, p01, p10, p11, prev0, prev1, now0, now1, f0, f1 = self._transition(dt)
        v, omega = self._command
        mid = q[2] + 0.5 * omega * dt
        f = np.stack((v * np.cos(mid), v * np.sin(mid), omega))
        # z_prev, kept unwrapped next to the previous estimate, is within a step's turn of z:
        # the scalar law's re-wrapping of it next to z is the identity here
        d = self._d
        q_new = p00 * q + p01 * d + prev0 * z_prev + now0 * z + f0 * f
        d_new = p10 * q + p11 * d + prev1 * z_prev + now1 * z + f1 * f
        self._q, self._d = q_new, d_new
        # the guard; written as "not <=" so that NaN (every comparison false) counts as bad
        with np.errstate(invalid='ignore'):
            bad = ~((np.abs(z - q_new).max(axis=0) <= g['divergence_threshold'])
                    & (np.abs(d_new).max(axis=0) <= g['rate_threshold']))
        if bad.any():
            self._initialise(t, z, bad)
            self.resets += bad

    def compute(self, t, pose, reference: ReferenceStep):
        """``pose``: the plant's ``measure_pose()`` (this law's ``measurement`` is 'pose')."""
        g = self.gains
        measured = np.stack((pose.x, pose.y, pose.yaw))
        self._observe(t, measured)
        self._last_t = t
        # the unwrapped yaw estimate: frame_error wraps the heading error itself
        e = frame_error(self._q[0], self._q[1], self._q[2], reference.x, reference.y, reference.yaw,
                        ref_cos=reference.cos_yaw, ref_sin=reference.sin_yaw)
        v, omega, _ = corrected_law(e, reference, g['k_1'], g['k_2'], g['boundary_layer'],
                                    g['min_denominator'], e.cos_heading, e.sin_heading)
        warm = (t - self._start_t) < g['warmup']
        v_lim = np.where(warm, g['v_max_peaking'], g['v_max'])
        w_lim = np.where(warm, g['omega_max_peaking'], g['omega_max'])
        v = np.minimum(np.maximum(v, -v_lim), v_lim)
        omega = np.minimum(np.maximum(omega, -w_lim), w_lim)
        self._command = (v, omega)
        return v, omega
