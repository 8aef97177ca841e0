"""Weighted residuals of a model against records, with the Jacobian from the same batch.

The residual of a candidate is, per record and axis, (simulated - measured)
odometry twist times the axis weight 1/s_axis, s_axis the standard
deviation of the measured axis over all records (m/s, rad/s: the two axes
count alike), on each record's fitted samples (``Experiment.fit_from``). ``residual(x)`` simulates
x and its forward finite-difference neighbours x + h_i e_i (backward at the
upper bound) as p + 1 robots of one batch and keeps the Jacobian for
``jacobian(x)``, so scipy's ``least_squares`` pays one simulation per
evaluation (forward rather than central differences: half the robots, and
Gauss-Newton steps need no more).
"""
from __future__ import annotations

from typing import Callable, Dict, List, Optional, Sequence

import numpy as np

from .experiment import Experiment
from .model import Coordinate, to_fields
from .simulate import Candidates, Prediction, shifted, whole_steps

Evaluate = Callable[[Candidates], List[Prediction]]
STEP = 0.01          # relative finite-difference step (of |x|, at least a tenth of the coordinate's scale)
SCALE_FLOOR = 1e-3   # m/s, rad/s: weight floor of an axis that hardly moves
DIVERGED = 1e3       # m/s, rad/s: a simulated speed beyond this is a diverged candidate (an unstable
                     # digital PI loop): clipped, so its cost is large but finite


class Objective:
    """Residuals of ``coords`` (fitted on top of fixed fields) at a fixed dead time; see the module
    docstring. ``evaluate(candidates)`` returns the records' predictions of candidate field arrays."""

    def __init__(self, coords: Sequence[Coordinate], experiments: Sequence[Experiment], evaluate: Evaluate,
                 inertia: float, fixed: Optional[Dict[str, float]] = None):
        self.coords = tuple(coords)
        self.experiments = list(experiments)
        self.evaluate = evaluate
        self.inertia = inertia
        self.fixed = dict(fixed or {})
        self.masks = [e.fitted for e in self.experiments]
        self.measured = {axis: np.concatenate([getattr(e, axis)[m] for e, m in zip(self.experiments, self.masks)])
                         for axis in ('v', 'omega')}
        self.size = sum(len(values) for values in self.measured.values())
        self.weight = {axis: 1.0 / max(float(np.std(values)), SCALE_FLOOR) for axis, values in self.measured.items()}
        self.scales = np.array([c.scale for c in self.coords])
        self.lower = np.array([c.lower for c in self.coords])
        self.upper = np.array([c.upper for c in self.coords])
        self._cache: Dict[bytes, tuple] = {}
        self.evaluations = 0

    def candidates(self, x: np.ndarray, varied: Optional[Candidates] = None) -> Candidates:
        """Field arrays of coordinate vectors x (M, p), plus the fixed fields, ``varied`` (field ->
        (M,) values) replacing fixed ones."""
        fields = to_fields(self.coords, x, self.inertia)
        m = len(np.atleast_2d(x))
        fields.update({name: np.full(m, value) for name, value in self.fixed.items()})
        fields.update(varied or {})
        return fields

    def simulated(self, x: np.ndarray, varied: Optional[Candidates] = None) -> Dict[str, np.ndarray]:
        """Per axis the simulated odometry of candidates x (M, p) on the kept samples, (M, n_axis)."""
        self.evaluations += 1
        return self.kept(self.evaluate(self.candidates(x, varied)))

    def kept(self, predictions, shifts=None) -> Dict[str, np.ndarray]:
        """Per axis the kept samples (M, n_axis) of per-record predictions, each record shifted by
        ``shifts`` (per record, samples) if given."""
        if shifts is not None:
            predictions = [tuple(shifted(a, np.full(len(a), s)) for a in p) for p, s in zip(predictions, shifts)]
        return {axis: np.concatenate([p[i][:, m] for p, m in zip(predictions, self.masks)], axis=1)
                for i, axis in enumerate(('v', 'omega'))}

    def residuals(self, simulated: Dict[str, np.ndarray]) -> np.ndarray:
        """Weighted residual vectors (M, n) of simulated axes (M, n_axis): v samples, then omega."""
        return np.concatenate([(np.nan_to_num(np.clip(simulated[a], -DIVERGED, DIVERGED)) - self.measured[a])
                               * self.weight[a] for a in ('v', 'omega')], axis=1)

    def delay_costs(self, x: np.ndarray, delays: np.ndarray) -> np.ndarray:
        """Per axis the cost (2, M, D) of candidates x (M, p) at each dead time of ``delays`` (D,).
        On records with a uniform step that every dead time divides, one simulation: the dead
        time's steps shift the output (see ``simulate``); otherwise one per dead time."""
        x = np.atleast_2d(x)
        return np.stack([self.axis_costs(r) for r in self._shifted_residuals(x, np.atleast_1d(delays))], axis=2)

    def axis_costs(self, residuals: np.ndarray) -> np.ndarray:
        """Per axis (v, omega) the cost (2, M) of weighted residual vectors (M, n)."""
        split = len(self.measured['v'])
        return np.stack((np.sum(residuals[:, :split] ** 2, axis=1), np.sum(residuals[:, split:] ** 2, axis=1)))

    def delay_residuals(self, x: np.ndarray, delays: np.ndarray) -> np.ndarray:
        """Weighted residuals (D, n) of one candidate x (p,) at each dead time of ``delays`` (D,)."""
        return np.array([r[0] for r in self._shifted_residuals(np.atleast_2d(x), np.atleast_1d(delays))])

    def _stencil(self, x: np.ndarray) -> tuple:
        """x and its p forward finite-difference neighbours x + h_i e_i (backward where that
        would pass the upper bound), as rows, and the signed steps h_i."""
        h = STEP * np.maximum(np.abs(x), 0.1 * self.scales)
        h = np.where(x + h <= self.upper, h, -h)
        return np.vstack((x[None], x + np.diag(h))), h

    @staticmethod
    def _difference(r: np.ndarray, h: np.ndarray) -> tuple:
        """(residual (n,), Jacobian (n, p)) of the stencil's residual rows."""
        return r[0], ((r[1:1 + len(h)] - r[0]) / h[:, None]).T

    def _evaluate_with_jacobian(self, x: np.ndarray) -> tuple:
        key = x.tobytes()
        if key not in self._cache:
            points, h = self._stencil(x)
            self._cache = {key: self._difference(self.residuals(self.simulated(points)), h)}
        return self._cache[key]

    def delay_profile(self, x: np.ndarray, delays: np.ndarray, others: Optional[np.ndarray] = None,
                      free: Optional[np.ndarray] = None) -> tuple:
        """For each dead time of ``delays`` (D,) the Gauss-Newton prediction of the best cost over
        the coordinates (dead time and lag trade off: a grid at fixed x would stay put) and the
        step to it, and for the candidates ``others`` (E, p) the Gauss-Newton prediction of their
        best cost over their ``free`` (E, p) coordinates (x's Jacobian; none free: their cost) at
        each dead time: (costs (D,), steps (D, p), other costs (E, D)). One simulation on
        uniform records."""
        stencil, h = self._stencil(x)
        others = np.zeros((0, len(x))) if others is None else np.atleast_2d(others)
        free = np.zeros(others.shape, dtype=bool) if free is None else np.atleast_2d(free)
        costs, steps, other_costs = [], [], []
        for r in self._shifted_residuals(np.vstack((stencil, others)), delays):
            r0, jacobian = self._difference(r[:len(stencil)], h)
            step, *_ = np.linalg.lstsq(jacobian, -r0, rcond=None)
            costs.append(float(np.sum((r0 + jacobian @ step) ** 2)))
            steps.append(step)
            gram = jacobian.T @ jacobian
            other_costs.append([_predicted(gram, jacobian.T @ row, float(row @ row), mask)
                                for row, mask in zip(r[len(stencil):], free)])
        return np.array(costs), np.array(steps), np.array(other_costs).reshape(len(delays), len(others)).T

    def _shifted_residuals(self, x: np.ndarray, delays: np.ndarray):
        """Weighted residuals (M, n) of candidates x (M, p) at each dead time, one per yield. On
        uniform records a dead time is whole steps (a shift of the output, see ``simulate``) plus
        a remainder: one simulation of x per distinct remainder."""
        steps = [e.uniform_dt() for e in self.experiments]
        if None in steps or len(set(steps)) > 1:
            for delay in delays:
                yield self.residuals(self.simulated(x, {'command_delay': np.full(len(x), delay)}))
            return
        whole = whole_steps(delays, steps[0])
        remainders, which = np.unique(np.round(delays - whole * steps[0], 9), return_inverse=True)
        self.evaluations += 1
        m = len(x)
        predictions = self.evaluate(self.candidates(np.tile(x, (len(remainders), 1)),
                                                    {'command_delay': np.repeat(remainders, m)}))
        for j in range(len(delays)):
            rows = slice(which[j] * m, (which[j] + 1) * m)
            part = [(v[rows], omega[rows]) for v, omega in predictions]
            yield self.residuals(self.kept(part, [whole[j]] * len(part)))

    def residual(self, x: np.ndarray) -> np.ndarray:
        return self._evaluate_with_jacobian(np.asarray(x, dtype=float))[0]

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        return self._evaluate_with_jacobian(np.asarray(x, dtype=float))[1]

    def costs(self, x: np.ndarray, varied: Optional[Candidates] = None) -> np.ndarray:
        """Sum of squared weighted residuals of each candidate x (M, p) (with ``varied`` fields), one batch."""
        return np.sum(self.residuals(self.simulated(np.atleast_2d(x), varied)) ** 2, axis=1)


def _predicted(gram: np.ndarray, gradient: np.ndarray, cost: float, free: np.ndarray) -> float:
    """The Gauss-Newton cost of a residual r (cost = r.r, gradient = J^T r, gram = J^T J) after
    the best step in the ``free`` (p,) columns of J (normal equations: p is a handful)."""
    if not free.any():
        return cost
    g = gradient[free]
    try:
        step = np.linalg.solve(gram[np.ix_(free, free)], -g)
    except np.linalg.LinAlgError:
        return cost
    return max(cost + float(g @ step), 0.0)
