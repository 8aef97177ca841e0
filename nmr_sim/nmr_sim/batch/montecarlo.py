"""Monte Carlo robustness runs: one batch per controller, the same random plants for each.

Each run draws its plant perturbations uniformly from ``PERTURBATIONS``
(field -> (low, high), replacing the preset's value) and an initial pose
error uniformly from +-``initial_error`` (x m, y m, yaw rad) around the
reference's start pose. Every controller sees the same draws (common random
numbers), so differences are the controllers', not the sample's.
"""
from __future__ import annotations

import time
from typing import Callable, Dict, Mapping, Optional, Sequence

import numpy as np

from nmr_controllers.law_table import batch_law, batch_names
from nmr_sim.plant import params_from_preset
from nmr_sim.reference import make_reference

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


def draw_perturbations(runs: int, seed: int, perturbations: Mapping[str, tuple] = PERTURBATIONS,
                       initial_error: Sequence[float] = INITIAL_ERROR):
    """(field -> (runs,) array, (runs, 3) initial pose offsets), reproducible from ``seed``."""
    rng = np.random.default_rng(seed)
    draws = {name: rng.uniform(low, high, runs) for name, (low, high) in perturbations.items()}
    offsets = rng.uniform(-1.0, 1.0, (runs, 3)) * np.asarray(initial_error, dtype=float)
    return draws, offsets


def monte_carlo(runs: int = 1000, controllers: Sequence[str] = CONTROLLERS,
                reference: str = 'mart', reference_params: Optional[dict] = None, preset: str = 'mart_like',
                duration: Optional[float] = None, dt: float = 0.01, max_substep: Optional[float] = None,
                seed: int = 0, settle_time: float = 5.0,
                perturbations: Mapping[str, tuple] = PERTURBATIONS,
                initial_error: Sequence[float] = INITIAL_ERROR,
                gains: Optional[Mapping[str, Mapping[str, object]]] = None,
                progress: Optional[Callable[[str], Callable[[int, int], None]]] = None) -> Dict[str, object]:
    """Distributions per controller of max position error (after ``settle_time``) and
    share of time below 1 cm, over ``runs`` randomised plants.

    ``max_substep`` (default ``dt``: one substep per control step) trades
    fidelity for speed; the preset's own is 1 ms. ``progress(controller)``
    returns the ``progress(k, n)`` callback of that controller's run.
    Per controller: wall time, throughput, percentiles and the per-run values
    (``per_run``: max error and share below 1 cm, run order = draw order).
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
    out: Dict[str, object] = {'runs': runs, 'reference': reference, 'preset': preset, 'duration_s': duration,
                              'dt_s': dt, 'max_substep_s': max_substep or dt, 'seed': seed,
                              'settle_time_s': settle_time,
                              'perturbations': {k: list(v) for k, v in perturbations.items()},
                              'initial_error': list(initial_error), 'controllers': {}}
    for name in controllers:
        started = time.perf_counter()
        plant = BatchPlant(params, runs, pose, seed=seed, **draws)
        law = batch_law(name, runs, (gains or {}).get(name))
        s = summarise_batch(law, plant, ref, duration, dt, settle_time,
                            progress=progress(name) if progress is not None else None)
        wall = time.perf_counter() - started
        out['controllers'][name] = {
            'wall_s': wall,
            'robot_steps_per_s': runs * round(duration / dt) / wall,
            'max_error_m': {f'p{q}': float(np.percentile(s['max_error_m'], q)) for q in PERCENTILES},
            'share_below_1cm': {f'p{q}': float(np.percentile(s['share_below_1cm'], q)) for q in PERCENTILES},
            'mean_share_below_1cm': float(s['share_below_1cm'].mean()),
            'per_run': {'max_error_m': s['max_error_m'].tolist(), 'share_below_1cm': s['share_below_1cm'].tolist()},
        }
    return out
