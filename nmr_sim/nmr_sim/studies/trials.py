"""Gain candidates x plant draws as one batch: the tracking figures of every pair (pure).

``evaluate_chunk(problem, chunk)`` runs the chunk's C candidates on all D
plant draws of ``problem`` as ONE ``BatchPlant`` of C x D robots (robot
``c * D + d`` is candidate c on draw d) and returns per-pair figures of
shape (C, D). A chunk is any C candidates of a generation; every candidate on draw d sees the plant noise of row d
(common random numbers, ``BatchPlant(population=...)``): candidates are
compared on the same disturbance, ``compare`` shows what the search saw,
and a generation cut into chunks gives exactly the figures of one batch. It is a function of
the chunk alone (the problem is plain, picklable data), so chunks can run
anywhere (a process pool, dask) and be joined with ``join``.

Figures, after ``settle_time`` (s), for both errors:

| error | what | as |
|---|---|---|
| odometry | the law's own measurement against the reference: its feedback (``feedback``: odometry, or the ground truth of an external localisation), the pose sensor for a law with ``measurement == 'pose'`` | the controller node's ``tracking_error`` |
| truth | ground truth against the reference | ``summarise_batch`` |

each |p - p_ref| (m) at the steps the law computes: ``max`` (m), ``rms``
(m) and ``below`` (fraction of those steps with an error below
``threshold``, m).

Divergence: a robot whose law returns a non-finite command, or whose
measured error (the 'odometry' one: what the loop itself tracks) exceeds
``divergence`` (m) at any step (before the settle time too), is marked
diverged and gets a zero command from then on, so one unstable candidate
neither stops the batch nor costs it finite numbers. The ground-truth error
is not a divergence test: with miscalibrated odometry or wheel slip it
drifts away from a loop that tracks its odometry perfectly.
"""
from __future__ import annotations

import dataclasses
from typing import Callable, Dict, Mapping, NamedTuple, Optional

import numpy as np

from nmr_controllers.large_error import LargeErrorLimits
from nmr_controllers.law_table import batch_law
from nmr_sim.batch import BatchPlant, summarise_batch
from nmr_sim.plant import PlantParams
from nmr_sim.reference import make_reference

ERRORS = ('odometry', 'truth')
FIGURES = ('max', 'rms', 'below')


@dataclasses.dataclass(frozen=True)
class TuningProblem:
    """What every candidate is run on: the law, the plant and its draws, the path, the figures' rules.

    ``draws``: PlantParams field -> (D,) values replacing the nominal plant's
    (``plant_draws.draw_plants``; empty: D copies of the nominal plant).
    Units: s for times, m for ``threshold`` and ``divergence``.
    """

    law: str
    params: PlantParams
    draws: Mapping[str, np.ndarray]
    n_draws: int
    reference: str = 'mart'
    reference_params: Optional[Mapping[str, object]] = None
    duration: float = 30.0
    dt: float = 0.01
    settle_time: float = 5.0
    threshold: float = 0.01
    divergence: float = 1.0
    seed: int = 0
    feedback: str = 'odom'   # what a state-feedback law reads: 'odom' or 'ground_truth'
    #: the regime the controller node runs the law in (its defaults); None: the bare law
    large_error: Optional[LargeErrorLimits] = LargeErrorLimits()


class ChunkFigures(NamedTuple):
    """Per (candidate, draw) figures, each (C, D): ``odometry`` and ``truth`` map FIGURES to arrays;
    ``survived``: the share of the run before the pair diverged (1: it did not)."""

    odometry: Dict[str, np.ndarray]
    truth: Dict[str, np.ndarray]
    survived: np.ndarray

    @property
    def diverged(self) -> np.ndarray:
        return self.survived < 1.0

    def error(self, name: str) -> Dict[str, np.ndarray]:
        return getattr(self, name)


class _Meter:
    """Running max, mean square and count below a threshold of an (N,) error, steady steps only."""

    def __init__(self, n: int, threshold: float):
        self.threshold = threshold
        self.peak, self.square, self.below, self.steps = np.zeros(n), np.zeros(n), np.zeros(n), 0

    def add(self, error: np.ndarray) -> None:
        np.maximum(self.peak, error, out=self.peak)
        np.add(self.square, error * error, out=self.square)
        np.add(self.below, error < self.threshold, out=self.below)
        self.steps += 1

    def figures(self, shape) -> Dict[str, np.ndarray]:
        steps = max(self.steps, 1)
        return {'max': self.peak.reshape(shape), 'rms': np.sqrt(self.square / steps).reshape(shape),
                'below': (self.below / steps).reshape(shape)}


class _Trial:
    """The law under test inside the loop: measures both errors, stops diverged robots."""

    def __init__(self, law, plant: BatchPlant, problem: TuningProblem):
        self.law, self.plant = law, plant
        self.measurement = getattr(law, 'measurement', 'odom')
        self.steady_from = problem.settle_time - 1e-9 * problem.dt
        self.divergence = problem.divergence
        self.meters = {name: _Meter(plant.n, problem.threshold) for name in ERRORS}
        self.diverged = np.zeros(plant.n, dtype=bool)
        self.survived_steps = np.zeros(plant.n)   # steps computed before diverging
        self.steps = 0

    def reset(self) -> None:
        self.law.reset()

    def compute(self, t, measured, reference):
        p = self.plant
        errors = {'odometry': np.sqrt((measured.x - reference.x) ** 2 + (measured.y - reference.y) ** 2),
                  'truth': np.sqrt((p.x - reference.x) ** 2 + (p.y - reference.y) ** 2)}
        if t >= self.steady_from:
            for name, error in errors.items():
                self.meters[name].add(error)
        v, omega = self.law.compute(t, measured, reference)
        with np.errstate(invalid='ignore'):
            bad = ~((errors['odometry'] <= self.divergence) & np.isfinite(v) & np.isfinite(omega))
        np.logical_or(self.diverged, bad, out=self.diverged)
        np.add(self.survived_steps, ~self.diverged, out=self.survived_steps)
        self.steps += 1
        if self.diverged.any():
            v, omega = np.where(self.diverged, 0.0, v), np.where(self.diverged, 0.0, omega)
        return v, omega


class Chunk(NamedTuple):
    """C candidates of a generation (any of its slices): gain name -> scalar or (C,)."""

    gains: Mapping[str, object]

    @property
    def size(self) -> int:
        return candidates_of(self.gains)


def candidates_of(gains: Mapping[str, object]) -> int:
    """How many candidates a gains mapping holds: the length of its (C,) arrays (1 if none)."""
    lengths = {np.size(v) for v in gains.values() if not isinstance(v, str) and np.ndim(v) == 1}
    if len(lengths) > 1:
        raise ValueError(f'gain arrays of different lengths {sorted(lengths)}')
    return lengths.pop() if lengths else 1


def evaluate_chunk(problem: TuningProblem, chunk: Chunk,
                   progress: Optional[Callable[[int, int], None]] = None) -> ChunkFigures:
    """Figures (C, D) of the chunk's C candidates (the law's defaults for gains it does not
    name) on the problem's D draws, in one batch of C x D robots."""
    c, d = chunk.size, problem.n_draws
    per_robot = {name: value if isinstance(value, str) or np.ndim(value) == 0 else np.repeat(value, d)
                 for name, value in chunk.gains.items()}
    reference = make_reference(problem.reference, dict(problem.reference_params or {}) or None)
    start = reference.sample(np.zeros(1))
    pose = (float(start.x[0]), float(start.y[0]), float(start.yaw[0]))
    overrides = {name: np.tile(np.asarray(values, dtype=float), c) for name, values in problem.draws.items()}
    # common random numbers: candidate c on draw d sees the noise of row d, whatever c, its chunk or
    # its place in the generation, so candidates are compared on the same disturbance
    population = (np.tile(np.arange(d), c), d)
    plant = BatchPlant(problem.params, c * d, pose, seed=problem.seed, population=population, **overrides)
    trial = _Trial(batch_law(problem.law, c * d, per_robot, problem.large_error), plant, problem)
    # summarise_batch drives the loop; the trial's meters count the steps the law computes
    summarise_batch(trial, plant, reference, problem.duration, problem.dt, progress=progress,
                    feedback=problem.feedback)
    survived = np.where(trial.diverged, trial.survived_steps / max(trial.steps, 1), 1.0)
    return ChunkFigures(*(trial.meters[name].figures((c, d)) for name in ERRORS), survived.reshape(c, d))


def join(chunks) -> ChunkFigures:
    """The figures of consecutive chunks as one (sum of C, D) set."""
    chunks = list(chunks)
    stack = (lambda key, name: np.concatenate([chunk.error(name)[key] for chunk in chunks]))
    return ChunkFigures(*({key: stack(key, name) for key in FIGURES} for name in ERRORS),
                        np.concatenate([chunk.survived for chunk in chunks]))
