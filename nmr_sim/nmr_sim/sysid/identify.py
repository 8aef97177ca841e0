"""The identification result: the plant file's values, their uncertainty and the fit per axis.

``identify(experiments, base)`` fits the models (``fit.fit_models``; many records
side by side: ``identify_many``) and then (the prediction, the noise and R^2 on the
whole records; the covariance and the per-axis dead times on the fit's pieces of them):

* the plant file values: ``base`` (wheel radius, track width, inertia, wheel
  speed limit: not identifiable from command -> odometry, given by the user)
  plus every fitted field, the model's other fields at their off/zero values,
  and the wheel-speed disturbance;
* noise: the odometry residual (measured - noise-free simulation) is the
  plant's wheel-speed disturbance seen through the odometry map:
  std(v) = r_o sigma / sqrt 2 and std(omega) = sqrt 2 r_o sigma / b_o
  (r_o = r (1 + odom_scale_error), b_o = b (1 + odom_track_error)), so
  ``wheel_speed_noise`` sigma is the mean of the excited axes' estimates; its
  correlation time T from the residual's lag-1 autocorrelation rho over the
  step dt: rho = exp(-dt / T);
* uncertainty (one std per field): the Gauss-Newton covariance
  s^2 (J^T J)^-1 of the fitted coordinates, s^2 the weighted residual variance
  inflated by (1 + rho) / (1 - rho) for the coloured residual (fewer
  independent samples), of the coordinates and the dead time together (they
  trade off), mapped to the fields by their Jacobian; the dead time's std at
  least its grid's rounding, step / sqrt 12; the noise's its sampling error
  sigma / sqrt(2 n_eff);
* per axis (v m/s, omega rad/s): R^2 and RMS of the noise-free prediction, the
  residual std, the static gain (steady odometry / command above the deadband:
  first-order loop 1 / (1 + tau viscous / J), a PI loop 1, times the odometry
  gains), the axis' own best dead time on the refinement grid, and its deadband
  and acceleration limit.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Dict, List, Sequence, Tuple

import numpy as np

from nmr_sim.plant import PlantParams

from .experiment import Experiment
from .fit import REFINE, ModelFit, Problem, fit_models
from .model import LAG, MODELS, field_jacobian
from .pool import fit_many
from .starts import delay_grid

AXES = ('v', 'omega')
AXIS_FIELDS = {'v': ('deadband_linear', 'accel_limit_v'), 'omega': ('deadband_angular', 'accel_limit_omega')}
MIN_MOTION = {'v': 0.01, 'omega': 0.02}   # m/s, rad/s: a command axis that moves less was not excited


@dataclass(frozen=True)
class Identification:
    """One identified plant: ``fields`` (PlantParams field -> value, the plant file), ``std``
    (fitted field -> one std), ``axes`` (axis -> figures, see the module docstring), the
    cost of each model tried, and per record the noise-free prediction (v, omega)."""

    inner_loop: str
    fields: Dict[str, object]
    std: Dict[str, float]
    axes: Dict[str, Dict[str, float]]
    model_costs: Dict[str, float]
    predictions: List[Tuple[np.ndarray, np.ndarray]]
    experiments: List[Experiment]

    @property
    def params(self) -> PlantParams:
        return PlantParams(**self.fields)


def excited_axes(experiments: Sequence[Experiment]) -> Tuple[str, ...]:
    """The command axes that moved (peak |command| above ``MIN_MOTION``)."""
    return tuple(axis for axis in AXES
                 if max(float(np.max(np.abs(getattr(e, f'{axis}_cmd')), initial=0.0)) for e in experiments)
                 > MIN_MOTION[axis])


def problem_of(experiments: Sequence[Experiment], base: PlantParams) -> Problem:
    """The fit problem of records on a base plant (geometry, inertia, substep = dead-time step)."""
    return Problem(list(experiments), base, excited_axes(experiments))


def identify(experiments: Sequence[Experiment], base: PlantParams, try_pi: bool = True) -> Identification:
    """Fit and assemble one plant (see the module docstring)."""
    problem = problem_of(experiments, base)
    return _result(problem, *fit_models(problem, try_pi))


def identify_many(cases: Sequence[Tuple[Sequence[Experiment], PlantParams]], try_pi: bool = True) -> List[Identification]:
    """``identify`` of independent (records, base) cases, their simulations shared (``pool``)."""
    problems = [problem_of(e, b) for e, b in cases]
    fits = fit_many(problems, lambda p: fit_models(p, try_pi))
    return [_result(problem, *fitted) for problem, fitted in zip(problems, fits)]


def _result(problem: Problem, fit: ModelFit, costs: Dict[str, float]) -> Identification:
    whole = problem.objective(fit.inner_loop, fit.coords, fit.delay, whole=True)
    x = fit.x
    raw = whole.evaluate(whole.candidates(x[None]))
    simulated = whole.kept(raw)
    predictions = [(v[0], omega[0]) for v, omega in raw]
    fields = _plant_fields(problem.base, fit)
    residual = {axis: whole.measured[axis] - simulated[axis][0] for axis in AXES}
    noise, noise_std, rho = _noise(fields, residual, problem.excited, _step(problem.experiments))
    fields.update(noise)
    # the fit's residuals at the dead times around its own (one simulation): the dead time's
    # column of the covariance and each axis' own best dead time
    delays = delay_grid(fit.delay, problem.step, REFINE, REFINE)
    profile = fit.objective.delay_residuals(fit.x, delays)
    std = _coordinate_std(fit, rho, delays, profile, problem.step)
    std.update(noise_std)
    axes = _axes(problem, fit, whole, residual, fields, delays, fit.objective.axis_costs(profile))
    return Identification(fit.inner_loop, fields, std, axes, dict(costs), predictions, list(problem.experiments))


def _step(experiments: Sequence[Experiment]) -> float:
    return float(np.median(np.concatenate([e.dt for e in experiments])))


def _plant_fields(base: PlantParams, fit: ModelFit) -> Dict[str, object]:
    """The base plant with the fit's fields; the model's unfitted fields off (0), no odometry delay."""
    fields = dataclasses.asdict(base)
    for c in MODELS['first_order'] + MODELS['pi']:
        fields[c.field] = 0.0
    fields.update(fit.fields, inner_loop=fit.inner_loop, odom_delay=0.0)
    if fit.inner_loop == 'pi':
        fields[LAG] = 0.0
    return fields


def _lag1(values: np.ndarray) -> float:
    """Lag-1 autocorrelation in [0, 0.999] (0 for a constant)."""
    if len(values) < 3 or np.std(values) == 0.0:
        return 0.0
    return float(np.clip(np.corrcoef(values[:-1], values[1:])[0, 1], 0.0, 0.999))


def _noise(fields, residual, excited, dt: float):
    """(wheel noise fields, their std, the residual's lag-1 correlation) from the residuals."""
    r_odom = fields['wheel_radius'] * (1.0 + fields['odom_scale_error'])
    b_odom = fields['track_width'] * (1.0 + fields['odom_track_error'])
    per_axis = {'v': math.sqrt(2.0) / r_odom, 'omega': b_odom / (math.sqrt(2.0) * r_odom)}
    sigmas = [per_axis[a] * float(np.std(residual[a])) for a in excited]
    rhos = [_lag1(residual[a]) for a in excited]
    sigma = float(np.mean(sigmas)) if sigmas else 0.0
    rho = float(np.mean(rhos)) if rhos else 0.0
    correlation_time = float(np.clip(-dt / math.log(max(rho, 1e-3)), 1e-4, 100.0))
    samples = sum(len(residual[a]) for a in excited) * (1.0 - rho) / (1.0 + rho)
    values = {'wheel_speed_noise': min(sigma, 100.0), 'wheel_noise_correlation_time': correlation_time}
    return values, {'wheel_speed_noise': sigma / math.sqrt(2.0 * max(samples, 1.0))}, rho


def _coordinate_std(fit: ModelFit, rho: float, delays: np.ndarray, profile: np.ndarray, step: float) -> Dict[str, float]:
    """One std per fitted field and the dead time: the Gauss-Newton covariance of the coordinates
    and the dead time together (on the fit's own pieces of the records, whose Jacobian the fit
    has; the dead time's column a central difference of ``profile``, the residuals at the grid
    ``delays`` around the fit's, one-sided at the grid's end), mapped to the fields. Dead time
    and loop trade off: a covariance at the fitted dead time gave harsh's pi_kp a std 1.6x too
    small over 8 noise seeds (0.8x with it) and the dead time only its grid's rounding,
    ``step`` / sqrt 12 (2.9 ms against errors of 10-30 ms; now ~15 ms), which stays its floor."""
    objective = fit.objective
    r, jacobian = objective.residual(fit.x), objective.jacobian(fit.x)
    here = int(np.argmin(np.abs(delays - fit.delay)))
    lo, hi = max(here - 1, 0), min(here + 1, len(delays) - 1)
    jacobian = np.column_stack((jacobian, (profile[hi] - profile[lo]) / (delays[hi] - delays[lo])))
    n, p = jacobian.shape
    variance = float(r @ r) / max(n - p, 1) * (1.0 + rho) / (1.0 - rho)
    covariance = variance * np.linalg.pinv(jacobian.T @ jacobian)
    f = field_jacobian(fit.coords, fit.x, objective.inertia)
    field_cov = f @ covariance[:-1, :-1] @ f.T
    std = {c.field: float(math.sqrt(max(field_cov[i, i], 0.0))) for i, c in enumerate(fit.coords)}
    std['command_delay'] = max(float(math.sqrt(max(covariance[-1, -1], 0.0))), step / math.sqrt(12.0))
    return std


def _static_gain(fields, axis: str) -> float:
    loop = 1.0 / (1.0 + fields[LAG] * fields['viscous_friction'] / fields['wheel_inertia']) \
        if fields['inner_loop'] == 'first_order' else 1.0
    gain = loop * (1.0 + fields['odom_scale_error'])
    return gain if axis == 'v' else gain / (1.0 + fields['odom_track_error'])


def _axes(problem: Problem, fit: ModelFit, whole, residual, fields, delays: np.ndarray,
          costs: np.ndarray) -> Dict[str, Dict[str, float]]:
    """``costs`` (axis, delay): the fit's cost per axis at each of ``delays``, on its pieces."""
    out = {}
    for i, axis in enumerate(AXES):
        if axis not in problem.excited:
            continue
        measured = whole.measured[axis]
        total = float(np.sum((measured - measured.mean()) ** 2))
        deadband, limit = AXIS_FIELDS[axis]
        out[axis] = {'r2': 1.0 - float(np.sum(residual[axis] ** 2)) / total if total > 0.0 else 1.0,
                     'rms': float(np.sqrt(np.mean(residual[axis] ** 2))), 'noise_std': float(np.std(residual[axis])),
                     'static_gain': _static_gain(fields, axis), 'dead_time': float(delays[int(np.argmin(costs[i]))]),
                     'deadband': float(fields[deadband]), 'accel_limit': float(fields[limit])}
    return out
