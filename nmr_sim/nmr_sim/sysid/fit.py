"""Fit the inner-loop models to records: dead time on a grid, the smooth rest by least squares.

For each model (``model.MODELS``) on the plant ``base`` (wheel radius,
track width, inertia and substep fixed):

1. start grid: the dead times from 0 to ``START_DELAYS`` (multiples of the
   fit's substep) times a few lags ('first_order': tau; 'pi': natural
   frequency and damping of the loop, at the first-order fit's other values
   and dead time), then (first order) the acceleration limits at that; each
   one batch (a dead time of whole steps is a shift of the output, see
   ``simulate``); limits that start off stay off;
2. ``scipy.optimize.least_squares`` (trust-region reflective, bounds >= 0)
   on the smooth coordinates at the best dead time;
3. ``_polish``: simpler plants (acceleration limits switched off where that
   fits better: the plant's rate limit is not continuous at 'off', a step
   shorter than a substep still moves the setpoint by half of it in that
   substep; a lag shorter than the substep tried as the ideal loop)
   and the dead time on +-``REFINE`` substeps by its Gauss-Newton profile
   (one batch), least squares again, until neither changes.

The dead time is the plant's ``command_delay``: the cmd -> odom delay a bag
shows is command delay + odometry delay, and all of it is assigned to the
command side (``odom_delay`` = 0). The PI model is fitted unless the
first-order fit is exact, and kept only when it lowers the cost by ``PI_MARGIN``.
"""
from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from typing import Callable, Optional, Sequence

import numpy as np
from scipy.optimize import least_squares

from nmr_sim.plant import PlantParams

from .starts import delay_grid, limit_starts, steady_deadband
from .experiment import Experiment, pieces
from .model import LAG, MIN_LAG, Coordinate, coordinates, from_fields, to_fields
from .objective import Objective
from .simulate import simulate

METHOD = 'dogbox'    # scipy least_squares: bounded, and robust to the rank-deficient Jacobian of an inactive limit
TOLERANCE = 1e-4     # ftol and xtol of least_squares
PIECE = 7.0          # s of record per piece of the fit's simulations
WARMUP = 3.0         # s simulated before each piece but the first (the plant forgets its start)
START_DELAYS = 1.0   # s: the start grid's dead times run from 0 to this
START_STRIDE = 4     # substeps between the start grid's dead times (``_polish`` refines by one)
REFINE = 10          # substeps either side of the dead time in each refinement
PI_MARGIN = 0.1      # relative cost reduction that makes the PI model win
TAUS = (MIN_LAG,) + tuple(0.005 * 1.6 ** np.arange(12))   # s, first-order start grid (5 ms .. 0.9 s)
PI_GRID = [(wn, zeta) for wn in (2.0, 4.0, 8.0, 16.0, 32.0) for zeta in (0.3, 0.5, 0.7, 1.0)]
LIMITS = ('accel_limit_v', 'accel_limit_omega')
EXACT = 1e-5         # weighted RMS residual of a perfect fit (the records' own rounding)
SIMPLER = 1e-3       # relative cost a simpler plant may add and still be chosen
SIGNIFICANCE = 4.0   # residual variances per parameter a simpler plant may add (see _allowance)


@dataclass(frozen=True)
class ModelFit:
    """A fitted model: its coordinates and their values ``x``, the dead time (s), the cost (sum
    of squared weighted residuals) and its objective (for the uncertainty and the report)."""

    inner_loop: str
    coords: tuple
    x: np.ndarray
    delay: float
    cost: float
    objective: Objective

    @property
    def fields(self) -> dict:
        """PlantParams field -> fitted value (floats), dead time included."""
        values = {k: float(v[0]) for k, v in to_fields(self.coords, self.x, self.objective.inertia).items()}
        return {**values, 'command_delay': self.delay}


@dataclass(frozen=True)
class Problem:
    """What every fit of a set of records shares: the records, the plant they are fitted on
    (``base``: wheel radius, track width, inertia, substep = the dead-time step; all else is
    fitted or off), the moving axes, the simulator (``simulate``, or a ``pool``'s shared batch)
    and how the records are cut for speed (``experiment.pieces``: ``piece`` s each after
    ``warmup`` s; the result's figures come from the whole records)."""

    experiments: Sequence[Experiment]
    base: PlantParams
    excited: tuple
    simulator: Callable = simulate
    piece: float = PIECE
    warmup: float = WARMUP

    @property
    def inertia(self) -> float:
        return self.base.wheel_inertia

    @property
    def step(self) -> float:
        return self.base.max_substep

    @functools.cached_property
    def pieces(self) -> list:
        return [p for e in self.experiments for p in pieces(e, self.piece, self.warmup)]

    def objective(self, loop: str, coords: Sequence[Coordinate], delay: float, whole: bool = False) -> Objective:
        """The objective of a model at a dead time, on the pieces (or the ``whole`` records)."""
        base = dataclasses.replace(self.base, inner_loop=loop)
        records = list(self.experiments) if whole else self.pieces
        return Objective(coords, records, lambda c: self.simulator(base, c, records), self.inertia,
                         {'command_delay': delay})


def start_delays(step: float) -> np.ndarray:
    """The start grid's dead times (s): every ``START_STRIDE`` substeps from 0 to ``START_DELAYS``."""
    stride = START_STRIDE * step
    return delay_grid(0.0, stride, 0, int(round(START_DELAYS / stride)))


def _least_squares(problem: Problem, loop: str, coords, x0: np.ndarray, delay: float) -> ModelFit:
    objective = problem.objective(loop, coords, delay)
    floor = 0.5 * EXACT ** 2 * objective.size

    def exact(intermediate_result) -> None:   # noise-free records: stop at a perfect fit
        if intermediate_result.cost < floor:
            raise StopIteration
    bounds = (objective.lower, objective.upper)
    result = least_squares(objective.residual, np.clip(x0, *bounds), jac=objective.jacobian, bounds=bounds, x_scale=objective.scales, method=METHOD,
                           ftol=TOLERANCE, xtol=TOLERANCE, max_nfev=40, callback=exact)
    return ModelFit(loop, tuple(coords), result.x, delay, float(2.0 * result.cost), objective)


def _simplifications(fit: ModelFit, step: float) -> list:
    """Sets of fields a simpler plant switches off: each acceleration limit, both, and for a
    first-order loop whose lag is shorter than the substep ``step`` the ideal loop (lag and friction)."""
    names = {c.field for c in fit.coords}
    present = [n for n in LIMITS if n in names]
    options = [[n] for n in present] + ([present] if len(present) > 1 else [])
    if LAG in names and fit.fields[LAG] < step:
        options += [[LAG, 'coulomb_friction', 'viscous_friction'] + o for o in [[]] + options]
    return options


def _allowance(fit: ModelFit, removed: int) -> float:
    """The cost a plant with ``removed`` fewer parameters may add and still be chosen:
    ``SIMPLER`` of the cost, or ``SIGNIFICANCE`` residual variances per parameter, the variance
    inflated by (1 + rho)/(1 - rho) for the residuals' lag-1 correlation rho (the wheel-speed
    disturbance is coloured: fewer independent samples than residuals). A limit that only
    fits the noise better does not stay."""
    r = fit.objective.residual(fit.x)
    rho = float(np.clip(np.corrcoef(r[:-1], r[1:])[0, 1], 0.0, 0.99)) if np.std(r) > 0.0 else 0.0
    variance = fit.cost / max(len(r) - len(fit.x), 1) * (1.0 + rho) / (1.0 - rho)
    return max(SIMPLER * fit.cost, SIGNIFICANCE * removed * variance)


def _polish(problem: Problem, fit: ModelFit, rounds: int = 3) -> ModelFit:
    """Rounds of one simulation each: the Gauss-Newton profile over dead times +-REFINE substeps
    around the fit's, and the simplifications (``_simplifications``) at its dead time. A
    simplification is taken when it raises the cost by at most ``_allowance``: limits that
    fit worse than none (the plant's rate limit is not continuous at 'off'), a lag too short to
    matter. Then least squares again at the best dead time, until neither changes."""
    for _ in range(rounds):
        options = _simplifications(fit, problem.step)
        names = [c.field for c in fit.coords]
        xs = np.repeat(fit.x[None], len(options), axis=0)
        for row, off in zip(xs, options):
            row[[names.index(n) for n in off]] = 0.0
        delays = delay_grid(fit.delay, problem.step, REFINE, REFINE)
        free = np.array([[n not in off for n in names] for off in options], dtype=bool).reshape(len(options), len(names))
        costs, steps, simpler = fit.objective.delay_profile(fit.x, delays, xs, free)
        here = int(np.argmin(np.abs(delays - fit.delay)))
        accepted = [i for i, o in enumerate(options) if simpler[i, here] <= fit.cost + _allowance(fit, len(o)) + 1e-12]
        off = max((options[i] for i in accepted), key=len) if accepted else []
        best = int(np.argmin(costs))
        if not off and best == here:
            break
        kept = [i for i, n in enumerate(names) if n not in off]
        x0 = fit.x + (steps[best] if best != here and not off else 0.0)
        x0 = np.clip(x0, fit.objective.lower, fit.objective.upper)[kept]
        fit = _least_squares(problem, fit.inner_loop, [fit.coords[i] for i in kept], x0, float(delays[best]))
    return fit


def _start(problem: Problem, loop: str, coords, loop_values: np.ndarray, x: np.ndarray) -> tuple:
    """A model's start (x, dead time): ``x`` with its first coordinates set to each row of
    ``loop_values`` (the wheel loop's), times the acceleration limits (``starts.limit_starts``,
    and x's own where on), times the dead times in [0, ``START_DELAYS``]; the same limit index on
    both axes: each axis costs little of the other's limit, so each keeps its own best. One batch."""
    limits = [i for i, c in enumerate(coords) if c.field in LIMITS]
    grids = [np.concatenate(([x[i]] if x[i] > 0.0 else [], limit_starts(problem.experiments, coords[i].axis)))
             for i in limits]
    levels = max([len(g) for g in grids] + [1])
    rows = len(loop_values)
    xs = np.repeat(x[None], rows * levels, axis=0)
    xs[:, :loop_values.shape[1]] = np.repeat(loop_values, levels, axis=0)
    for i, grid in zip(limits, grids):
        xs[:, i] = np.tile(np.resize(grid, levels), rows)
    delays = start_delays(problem.step)
    costs = problem.objective(loop, coords, 0.0).delay_costs(xs, delays).reshape(2, rows, levels, -1)
    per_axis = costs.min(axis=2)                                 # (2, loop row, delay): each axis' best limit
    t, d = np.unravel_index(int(np.argmin(per_axis.sum(axis=0))), per_axis.shape[1:])
    x0 = xs[t * levels].copy()
    for i in limits:
        row = 0 if coords[i].axis == 'v' else 1
        x0[i] = xs[t * levels + int(np.argmin(costs[row, t, :, d])), i]
    return x0, float(delays[d])


def _fit_from_start(problem: Problem, loop: str, coords, x0: np.ndarray, delay: float) -> ModelFit:
    """Least squares on the limits that start on, then ``_polish``."""
    kept = [i for i, c in enumerate(coords) if c.field not in LIMITS or x0[i] > 0.0]
    return _polish(problem, _least_squares(problem, loop, [coords[i] for i in kept], x0[kept], delay))


def fit_first_order(problem: Problem) -> ModelFit:
    """The first-order model from the lags ``TAUS``, the deadbands of held commands (``_start``)."""
    coords = coordinates('first_order', problem.excited)
    x = np.array([steady_deadband(problem.experiments, c.axis) if c.field.startswith('deadband')
                  else 0.0 if c.field in LIMITS else c.start for c in coords])   # limits: from the grid only
    x0, delay = _start(problem, 'first_order', coords, np.array(TAUS)[:, None], x)
    return _fit_from_start(problem, 'first_order', coords, x0, delay)


def fit_pi(problem: Problem, first: ModelFit) -> Optional[ModelFit]:
    """The PI model from the first-order fit's friction, deadbands, limits and odometry gains and
    the (natural frequency, damping) grid ``PI_GRID`` (``_start``: limits the first-order fit
    switched off are tried again); None when the first-order fit is already exact (noise-free
    records of a first-order plant)."""
    if first.cost < 0.5 * EXACT ** 2 * first.objective.size:
        return None
    coords = coordinates('pi', problem.excited)
    x = from_fields(coords, first.fields, problem.inertia)
    viscous = first.fields.get('viscous_friction', 0.0) / problem.inertia
    loop_values = np.array([[max(2.0 * zeta * wn - viscous, 0.0), wn * wn] for wn, zeta in PI_GRID])
    x0, delay = _start(problem, 'pi', coords, loop_values, x)
    return _fit_from_start(problem, 'pi', coords, x0, delay)


def fit_models(problem: Problem, try_pi: bool = True) -> tuple:
    """(the chosen ModelFit, {inner_loop: cost of each model fitted})."""
    first = fit_first_order(problem)
    costs = {'first_order': first.cost}
    chosen = first
    if try_pi:
        pi = fit_pi(problem, first)
        if pi is not None:
            costs['pi'] = pi.cost
            if pi.cost < (1.0 - PI_MARGIN) * first.cost:
                chosen = pi
    return chosen, costs
