"""Monte Carlo robustness runs: one batch per controller, the same random plants for each.

Each run draws its plant perturbations uniformly from ``PERTURBATIONS``
(field -> (low, high), replacing the preset's value) and an initial pose
error uniformly from +-``initial_error`` (x m, y m, yaw rad) around the
reference's start pose. Every controller sees the same draws (common random
numbers), so differences are the controllers', not the sample's.

The runs are simulated in chunks of robots (``Chunk``, ``run_chunk``), in this
process or on a dask cluster (``nmr_sim.studies.distributed``): the draws are
made once for all runs and sliced, and each chunk's plant draws its noise as
its rows of the whole population, so the figures are the same bit for bit
however the runs are chunked. Each law runs as the controller node runs it, in
its large-error regime at the default limits (``nmr_controllers.large_error``;
on these draws it leaves the figures unchanged to the printed digit).
"""
from __future__ import annotations

import dataclasses
import time
from typing import Callable, Dict, Mapping, Optional, Sequence

import numpy as np

from nmr_controllers.large_error import LargeErrorLimits
from nmr_controllers.law_table import batch_law, batch_names
from nmr_controllers.laws.kanayama import KANAYAMA_1990
from nmr_sim.plant import PlantParams, params_from_preset
from nmr_sim.reference import make_reference
from nmr_sim.studies.distributed import ChunkRunner, chunk_slices

from .loop import summarise_batch
from .plant import BatchPlant

PERTURBATIONS: Dict[str, tuple] = {
    'deadband_linear': (0.0, 0.05),          # m/s
    'deadband_angular': (0.0, 0.1),          # rad/s
    'velocity_time_constant': (0.02, 0.15),  # s
    'coulomb_friction': (0.0, 4.0),          # N m
    'viscous_friction': (0.0, 1.0),          # N m s/rad
    'wheel_speed_noise': (0.0, 0.1),         # rad/s
}
INITIAL_ERROR = (0.05, 0.05, 0.05)          # m, m, rad
PERCENTILES = (5, 50, 95, 99)
#: every tracker with a batch form (the stabiliser drives to a set-point, not along the path)
CONTROLLERS = batch_names()
#: gains used where ``gains`` names none: the laws as the papers compare them (Kanayama's 1990 set)
PAPER_GAINS: Dict[str, Dict[str, object]] = {'kanayama_tracker': dataclasses.asdict(KANAYAMA_1990)}


def draw_perturbations(runs: int, seed: int, perturbations: Mapping[str, tuple] = PERTURBATIONS,
                       initial_error: Sequence[float] = INITIAL_ERROR):
    """(field -> (runs,) array, (runs, 3) initial pose offsets), reproducible from ``seed``."""
    rng = np.random.default_rng(seed)
    draws = {name: rng.uniform(low, high, runs) for name, (low, high) in perturbations.items()}
    offsets = rng.uniform(-1.0, 1.0, (runs, 3)) * np.asarray(initial_error, dtype=float)
    return draws, offsets


@dataclasses.dataclass(frozen=True)
class Chunk:
    """One controller on robots ``offset .. offset + n - 1`` of a population of ``total`` runs:
    their slices of the draws (``pose`` (n, 3), ``draws`` field -> (n,)) and everything else
    a worker needs to rebuild the run (plain data, picklable)."""

    controller: str
    gains: Optional[Mapping[str, object]]
    reference: str
    reference_params: Optional[dict]
    params: PlantParams
    duration: float
    dt: float
    settle_time: float
    seed: int
    offset: int
    total: int
    pose: np.ndarray
    draws: Dict[str, np.ndarray]


def run_chunk(chunk: Chunk, progress: Optional[Callable[[int, int], None]] = None) -> Dict[str, object]:
    """Max error and share below 1 cm of the chunk's robots, its wall and CPU time (s)."""
    started, cpu = time.perf_counter(), time.process_time()
    n = len(chunk.pose)
    plant = BatchPlant(chunk.params, n, chunk.pose, seed=chunk.seed, population=(chunk.offset, chunk.total),
                       **chunk.draws)
    law = batch_law(chunk.controller, n, chunk.gains, LargeErrorLimits())   # as the node runs it
    s = summarise_batch(law, plant, make_reference(chunk.reference, chunk.reference_params), chunk.duration,
                        chunk.dt, chunk.settle_time, progress=progress)
    return {'max_error_m': s['max_error_m'], 'share_below_1cm': s['share_below_1cm'],
            'wall_s': time.perf_counter() - started, 'cpu_s': time.process_time() - cpu}


def monte_carlo(runs: int = 1000, controllers: Sequence[str] = CONTROLLERS,
                reference: str = 'mart', reference_params: Optional[dict] = None, preset: str = 'mart_like',
                duration: Optional[float] = None, dt: float = 0.01, max_substep: Optional[float] = None,
                seed: int = 0, settle_time: float = 5.0,
                perturbations: Mapping[str, tuple] = PERTURBATIONS,
                initial_error: Sequence[float] = INITIAL_ERROR,
                gains: Optional[Mapping[str, Mapping[str, object]]] = None,
                progress: Optional[Callable[[float, int], None]] = None,
                runner: Optional[ChunkRunner] = None, chunk_size: int = 0) -> Dict[str, object]:
    """Distributions per controller of max position error (after ``settle_time``) and
    share of time below 1 cm, over ``runs`` randomised plants.

    ``max_substep`` (default ``dt``: one substep per control step) trades
    fidelity for speed; the preset's own is 1 ms. The runs are cut into chunks
    (``chunk_size`` robots, 0: one per worker of ``runner``, an entered
    ``nmr_sim.studies.distributed.ChunkRunner``; None: this process), each a
    batch; the figures do not depend on the chunks or where they ran.
    ``progress(done, total)`` counts chunks. Per controller: wall time (summed over
    its chunks: worker seconds), throughput, percentiles and the per-run values
    (``per_run``: max error and share below 1 cm, run order = draw order);
    ``execution``: where it ran, the chunks (and the CPU seconds of each), the total wall time.
    ``gains``: law -> gains; a law it does not name runs with ``PAPER_GAINS``, else its defaults.
    """
    if runs < 1:
        raise ValueError('runs must be >= 1')
    ref = make_reference(reference, reference_params)
    if duration is None:
        duration = ref.duration if np.isfinite(getattr(ref, 'duration', np.inf)) else 30.0
    params = params_from_preset(preset, max_substep=max_substep or dt)
    draws, offsets = draw_perturbations(runs, seed, perturbations, initial_error)
    start = ref.sample(np.zeros(1))
    pose = np.column_stack([float(start.x[0]), float(start.y[0]), float(start.yaw[0])]) + offsets
    runner = runner or ChunkRunner()
    slices = chunk_slices(runs, runner.workers, chunk_size)
    chunks = [Chunk(name, {**PAPER_GAINS, **(gains or {})}.get(name), reference, reference_params, params, duration, dt, settle_time,
                    seed, offset, runs, pose[offset:offset + n], {k: v[offset:offset + n] for k, v in draws.items()})
              for name in controllers for offset, n in slices]
    started = time.perf_counter()
    results = runner.map(run_chunk, chunks, progress)
    wall = time.perf_counter() - started
    steps = runs * round(duration / dt)
    out: Dict[str, object] = {'runs': runs, 'reference': reference, 'preset': preset, 'duration_s': duration,
                              'dt_s': dt, 'max_substep_s': max_substep or dt, 'seed': seed,
                              'settle_time_s': settle_time,
                              'perturbations': {k: list(v) for k, v in perturbations.items()},
                              'initial_error': list(initial_error), 'controllers': {},
                              'execution': {'where': runner.describe(), 'chunks': len(chunks),
                                            'robots_per_chunk': [n for _, n in slices], 'wall_s': wall,
                                            'chunk_cpu_s': [r['cpu_s'] for r in results],
                                            'robot_steps_per_s': steps * len(controllers) / wall}}
    for i, name in enumerate(controllers):
        out['controllers'][name] = _distributions(results[i * len(slices):(i + 1) * len(slices)], steps)
    return out


def _distributions(parts: Sequence[Dict[str, object]], steps: int) -> Dict[str, object]:
    """One controller's figures from its chunks' results (in run order)."""
    errors = np.concatenate([p['max_error_m'] for p in parts])
    shares = np.concatenate([p['share_below_1cm'] for p in parts])
    wall = sum(p['wall_s'] for p in parts)
    return {
        'wall_s': wall,
        'robot_steps_per_s': steps / wall,
        'max_error_m': {f'p{q}': float(np.percentile(errors, q)) for q in PERCENTILES},
        'share_below_1cm': {f'p{q}': float(np.percentile(shares, q)) for q in PERCENTILES},
        'mean_share_below_1cm': float(shares.mean()),
        'per_run': {'max_error_m': errors.tolist(), 'share_below_1cm': shares.tolist()},
    }
