"""The suite's own plant (``nmr_sim.batch.BatchPlant``) driven open-loop by recorded commands.

Every candidate parameter set of a fit (the optimum, its finite-difference
neighbours, a dead-time grid) is one robot of one batch, so a Jacobian costs
about one simulation; the fits of several problems can share that batch too
(``simulate_jobs``, ``pool``). Records that share one step length (lockstep
bags) run in one batch, padded with zero commands to the longest; otherwise
each record runs in its own batch, as do plants whose shared settings
(``inner_loop``, ``max_substep``, ``wheel_limit_mode``) differ. The prediction
is noise-free (``wheel_speed_noise`` = 0): the plant's wheel disturbance is
additive on the measured speeds and stays in the residuals, where the fit
measures it.
"""
from __future__ import annotations

from typing import Dict, List, Sequence, Tuple

import numpy as np

from nmr_sim.batch import BatchPlant
from nmr_sim.batch.plant import NUMERIC, SHARED
from nmr_sim.plant import PlantParams

from .experiment import Experiment

Prediction = Tuple[np.ndarray, np.ndarray]          # odometry (v, omega), each (M, K) for M candidates
Candidates = Dict[str, np.ndarray]                  # numeric PlantParams field -> (M,) values
Job = Tuple[PlantParams, Candidates, Sequence[Experiment]]   # M candidates on a base plant, driven by records


def _count(candidates: Candidates) -> int:
    return len(next(iter(candidates.values()))) if candidates else 1


def whole_steps(delay: np.ndarray, step: float) -> np.ndarray:
    """How many whole steps of ``step`` s each dead time (s) holds (a rounding error under 1 ns is not a step short)."""
    return np.floor(np.asarray(delay, dtype=float) / step + 1e-9).astype(int)


def shifted(values: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """Each row of (N, K) ``values`` ``steps`` (N,) samples later, at rest (0) before."""
    if np.all(steps == steps[0]):   # one shift for all rows: a slice
        out = np.zeros_like(values)
        s = min(int(steps[0]), values.shape[1])
        out[:, s:] = values[:, :values.shape[1] - s]
        return out
    k = np.arange(values.shape[1])[None, :] - steps[:, None]
    return np.where(k >= 0, np.take_along_axis(values, np.maximum(k, 0), axis=1), 0.0)


def _run(base: PlantParams, candidates: Candidates, dt: np.ndarray, v_cmd: np.ndarray,
         omega_cmd: np.ndarray) -> Prediction:
    """Robots of one batch: commands (N, K) over steps dt (K,); odometry twist (N, K) at each step's end.

    On a uniform step the whole steps of each robot's ``command_delay`` are a shift of its output
    (the robot starts at rest, and the delay line holds rest before the first command): the plant
    runs only the remainder, so equal remainders keep its delay line shared."""
    n, steps = v_cmd.shape
    shift = np.zeros(n, dtype=int)
    if 'command_delay' in candidates and np.ptp(dt) == 0.0:
        delay = np.broadcast_to(candidates['command_delay'], (n,))
        shift = whole_steps(delay, dt[0])
        candidates = {**candidates, 'command_delay': np.maximum(delay - shift * dt[0], 0.0)}
    plant = BatchPlant(base, n, **candidates, wheel_speed_noise=0.0)
    v, omega = np.empty((n, steps)), np.empty((n, steps))
    # a fit tries candidates that diverge (a PI loop far too stiff): their odometry overflows to
    # inf/nan, which the objective clips to DIVERGED; numpy's warnings about it are not the user's
    with np.errstate(over='ignore', invalid='ignore'):
        for k in range(steps):
            plant.step(v_cmd[:, k], omega_cmd[:, k], dt[k])
            v[:, k], omega[:, k] = plant.odometry_twist()
    return (shifted(v, shift), shifted(omega, shift)) if shift.any() else (v, omega)


def _run_blocks(blocks: Sequence[Tuple[PlantParams, Candidates, Experiment]]) -> List[Prediction]:
    """One batch of blocks (base, candidates, record) that share their settings and step length
    (or a single block); each block's fields: its candidates, else its base's."""
    longest = max(len(e.v_cmd) for _, _, e in blocks)
    counts = [_count(c) for _, c, _ in blocks]
    varying = sorted({name for _, c, _ in blocks for name in c} | {
        name for name in NUMERIC if len({getattr(b, name) for b, _, _ in blocks}) > 1})
    merged = {name: np.concatenate([np.broadcast_to(np.asarray(c.get(name, getattr(b, name)), dtype=float), (k,))
                                    for (b, c, _), k in zip(blocks, counts)]) for name in varying}

    def commands(field: str) -> np.ndarray:
        return np.concatenate([np.repeat(np.pad(getattr(e, field), (0, longest - len(e.v_cmd)))[None], k, axis=0)
                               for (_, _, e), k in zip(blocks, counts)])
    first = blocks[0][2]
    dt = first.dt if len(blocks) == 1 else np.full(longest, first.uniform_dt())
    v, omega = _run(blocks[0][0], merged, dt, commands('v_cmd'), commands('omega_cmd'))
    edges = np.cumsum([0] + counts)
    return [(v[a:b, :len(e.v_cmd)], omega[a:b, :len(e.v_cmd)]) for a, b, (_, _, e) in zip(edges, edges[1:], blocks)]


def simulate_jobs(jobs: Sequence[Job]) -> List[List[Prediction]]:
    """Per job (base, candidates, records): per record the odometry twist (v, omega), each
    (M, K_e), of the job's M candidate plants (``base`` with the candidates' fields) driven by
    that record's commands. Blocks that share the plant settings and one uniform step run as one batch."""
    blocks = [(base, candidates, e) for base, candidates, experiments in jobs for e in experiments]
    groups: Dict[tuple, list] = {}
    for i, (base, _, e) in enumerate(blocks):
        step = e.uniform_dt()
        key = tuple(getattr(base, name) for name in SHARED) + ((step,) if step is not None else (None, i))
        groups.setdefault(key, []).append(i)
    flat: List[Prediction] = [None] * len(blocks)
    for members in groups.values():
        for i, prediction in zip(members, _run_blocks([blocks[i] for i in members])):
            flat[i] = prediction
    out, i = [], 0
    for _, _, experiments in jobs:
        out.append(flat[i:i + len(experiments)])
        i += len(experiments)
    return out


def simulate(base: PlantParams, candidates: Candidates, experiments: Sequence[Experiment]) -> List[Prediction]:
    """``simulate_jobs`` of one job: per record (v, omega), each (M, K_e)."""
    return simulate_jobs([(base, candidates, experiments)])[0]
