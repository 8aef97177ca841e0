"""Gain search on the batch simulator: a candidate's robust cost, differential evolution (pure).

Cost of a candidate (lower is better) from its figures on the problem's D
plant draws (``trials.evaluate_chunk``):

| ``objective`` | cost per draw |
|---|---|
| max | the largest error after the settle time (m) |
| rms | the RMS error after the settle time (m) |
| time-below | 1 - the fraction of steps after the settle time with the error below the threshold |

of the chosen ``error`` ('odometry': what the controller measures, its
``tracking_error``; 'truth': ground truth). ``robust`` reduces the D draws
to one number: 'worst' (the largest cost), 'pNN' (the NN-th percentile of
the costs, 'p50' the median) or 'mean'. Stability is a constraint: a
candidate that diverged on any draw costs ``DIVERGED`` plus the mean share
of the run it did not survive over the draws (lasting longer is better, so
a population that diverges everywhere still has a way towards stability),
more than any finite candidate.

Search: ``scipy.optimize.differential_evolution`` over the search space's
coordinates (``search_space``), vectorised: a whole generation, population x
draws, is one batch of robots, cut into chunks of ``chunk`` candidates (0:
one chunk per worker of the ``runner``) and mapped with
``runner.map(function, chunks, progress)`` (``distributed.ChunkRunner``:
this process by default, or a dask cluster; the figures are the same). The
defaults (clipped into the box) are a member of the first generation;
``seed`` fixes the search (and the plant noise through the problem's seed),
so a run is repeatable.
Budget: ``evaluations`` candidate evaluations (each on all D draws), in
whole generations of about sqrt(evaluations) candidates; no early stop
(``tol=0``), no gradient polish (it would evaluate one candidate at a time).
"""
from __future__ import annotations

import functools
import math
import re
import time
from typing import Callable, Dict, List, Mapping, NamedTuple, Optional

import numpy as np
from scipy.optimize import differential_evolution

from nmr_msgs_util.errors import NmrError
from nmr_sim.studies.distributed import ChunkRunner
from nmr_sim.studies.search_space import SearchSpace
from nmr_sim.studies.trials import ERRORS, Chunk, ChunkFigures, TuningProblem, candidates_of, evaluate_chunk, join

OBJECTIVES = ('max', 'rms', 'time-below')
DIVERGED = 1e6
MIN_POPULATION = 5     # per searched gain: scipy's differential evolution needs >= 5 members


def parse_robust(text: str) -> str:
    """'worst', 'mean' or 'pNN' (0 <= NN <= 100); NmrError otherwise."""
    match = re.fullmatch(r'p(\d+(\.\d+)?)', text)
    if text in ('worst', 'mean') or (match and 0.0 <= float(match.group(1)) <= 100.0):
        return text
    raise NmrError(f"--robust {text!r}: expected worst, mean or pNN with 0 <= NN <= 100 (e.g. p90)")


def robust_statistic(costs: np.ndarray, robust: str) -> np.ndarray:
    """(C, D) costs -> (C,): the worst, the mean or a percentile over the draws."""
    if robust == 'worst':
        return costs.max(axis=1)
    if robust == 'mean':
        return costs.mean(axis=1)
    return np.percentile(costs, float(parse_robust(robust)[1:]), axis=1)


def check_rule(objective: str, error: str, robust: str) -> tuple:
    """(objective, error, robust) if each is known; NmrError naming the bad one."""
    if objective not in OBJECTIVES:
        raise NmrError(f'objective {objective!r}: expected one of {", ".join(OBJECTIVES)}')
    if error not in ERRORS:
        raise NmrError(f'error {error!r}: expected one of {", ".join(ERRORS)}')
    return objective, error, parse_robust(robust)


def draw_costs(figures: ChunkFigures, objective: str, error: str) -> np.ndarray:
    """(C, D) cost of each candidate on each draw (lower is better; see the module docstring)."""
    values = figures.error(error)
    return 1.0 - values['below'] if objective == 'time-below' else values[objective]


def candidate_cost(figures: ChunkFigures, objective: str, error: str, robust: str) -> np.ndarray:
    """(C,) robust cost of each candidate; a diverged one costs DIVERGED + its mean share not survived."""
    costs = robust_statistic(draw_costs(figures, objective, error), robust)
    diverged = figures.diverged.any(axis=1)
    return np.where(diverged, DIVERGED + 1.0 - figures.survived.mean(axis=1), costs)


def split(gains: Mapping[str, object], size: int) -> List[Chunk]:
    """Gains of a generation of C candidates as chunks of at most ``size`` candidates (0: one)."""
    n = candidates_of(gains)
    size = size or n
    cut = (lambda value, start: value if isinstance(value, str) or np.ndim(value) == 0
           else value[start:start + size])
    return [Chunk({name: cut(value, start) for name, value in gains.items()}) for start in range(0, n, size)]


class TuneResult(NamedTuple):
    """The best candidate (every gain of the law, tuned ones rounded to 4 significant digits),
    its cost, the evaluations spent and the best cost after each generation."""

    gains: Dict[str, object]
    cost: float
    evaluations: int
    population: int
    history: List[float]
    wall_s: float
    cpu_s: float


class _Objective:
    """The vectorised function differential evolution calls: (dims, S) coordinates -> (S,) costs."""

    def __init__(self, problem: TuningProblem, space: SearchSpace, rule: tuple, chunk: int,
                 runner: ChunkRunner, progress: Optional[Callable[[float, float], None]], budget: int):
        self.problem, self.space, self.rule, self.chunk = problem, space, rule, chunk
        self.runner, self.progress, self.budget = runner, progress, budget
        self.evaluations = 0

    def _chunk_progress(self, size: int):
        """The runner's ``progress(chunks done, chunks)`` as evaluations of the budget."""
        if self.progress is None:
            return None
        done = self.evaluations
        return lambda k, n: self.progress(done + size * k / max(n, 1), self.budget)

    def __call__(self, coordinates: np.ndarray) -> np.ndarray:
        gains = {**self.space.fixed, **self.space.gains(coordinates)}
        size = candidates_of(gains)
        chunks = split(gains, self.chunk or math.ceil(size / self.runner.workers))
        results = self.runner.map(functools.partial(evaluate_chunk, self.problem), chunks,
                                  self._chunk_progress(size))
        costs = candidate_cost(join(results), *self.rule)
        self.evaluations += len(costs)
        if self.progress is not None:
            self.progress(min(self.evaluations, self.budget), self.budget)
        return costs


def population_size(dims: int, evaluations: int, population: int = 0) -> int:
    """Members per generation: ``population`` rounded up to a multiple of ``dims``, or about
    sqrt(evaluations) (>= 5 per dimension); NmrError when the budget is below one generation."""
    wanted = population or max(MIN_POPULATION * dims, round(math.sqrt(evaluations)))
    size = dims * max(MIN_POPULATION, math.ceil(wanted / dims))
    if evaluations < size:
        raise NmrError(f'--evaluations {evaluations} is below one generation of {size} candidates '
                       f'({dims} gains x >= {MIN_POPULATION})')
    return size


def rounded(value: float) -> float:
    return float(f'{value:.4g}')


def tune(problem: TuningProblem, space: SearchSpace, objective: str = 'max', error: str = 'odometry',
         robust: str = 'worst', evaluations: int = 1000, population: int = 0, seed: int = 0, chunk: int = 0,
         runner: Optional[ChunkRunner] = None,
         progress: Optional[Callable[[float, float], None]] = None) -> TuneResult:
    """Search ``space`` for the candidate of least robust cost on ``problem``; see the module docstring."""
    rule = check_rule(objective, error, robust)
    dims = len(space.dimensions)
    size = population_size(dims, evaluations, population)
    function = _Objective(problem, space, rule, chunk, runner or ChunkRunner(), progress,
                          size * (evaluations // size))
    history: List[float] = []

    def generation_done(intermediate_result) -> None:   # scipy passes an OptimizeResult by this name
        history.append(float(intermediate_result.fun))

    started, cpu = time.perf_counter(), time.process_time()
    result = differential_evolution(
        function, space.bounds(), maxiter=evaluations // size - 1, popsize=size // dims, rng=seed,
        x0=space.coordinates(space.defaults()), vectorized=True, updating='deferred', polish=False,
        init='latinhypercube', tol=0.0, callback=generation_done)
    best = {name: rounded(float(value[0])) for name, value in space.gains(result.x).items()}
    return TuneResult({**space.defaults(), **best}, float(result.fun), function.evaluations, size, history,
                      time.perf_counter() - started, time.process_time() - cpu)


def compare(problem: TuningProblem, candidates: Mapping[str, Mapping[str, object]],
            runner: Optional[ChunkRunner] = None) -> Dict[str, ChunkFigures]:
    """Label -> figures (1, D) of each gain set, each run alone (so each sees the same plant noise)."""
    labels = list(candidates)
    results = (runner or ChunkRunner()).map(functools.partial(evaluate_chunk, problem),
                                            [Chunk(candidates[k]) for k in labels])
    return dict(zip(labels, results))
