"""``sweep``: grid or random sweeps over gains x perturbations on the batch simulator.

Every point of the sweep is one robot of a batch (``nmr_sim.batch``), so a
sweep of hundreds of points runs in seconds. Axes (``--vary NAME=SPEC``):

  v_ref                  reference speed, m/s (circle: yaw rate = v_ref / --radius; line: speed)
  <gain>                 a gain of a selected controller, e.g. k_x, k_z, alpha, k_i (geometric),
                         k_x, k_y, k_theta (Kanayama); applied to every selected law that has it
  <plant parameter>      a numeric nmr_sim.plant.PlantParams field, e.g. deadband_linear,
                         velocity_time_constant, coulomb_friction, wheel_speed_noise
  initial_along, initial_lateral, initial_heading
                         initial pose error (m, m, rad) in the reference's start frame

SPEC: 'a,b,c' (values), 'lo:hi:n' (n points, linear; 'lo:hi:n:log' logarithmic) or,
with --random N, 'lo:hi' (uniform). Without --vary: the seed 001 picture,
steady-state error against v_ref (0.05 .. 1 m/s) on a constant-radius circle
with the paper_deadband plant, geometric tracker vs Kanayama.

The points are simulated in chunks: in this process, or with --workers N on a
local dask cluster, or with --scheduler ADDRESS on a running one (see the README);
the rows are the same bit for bit.

Writes DIR/results.csv, DIR/results.json and DIR/steady_state_vs_<first axis>.png.
Steady state = mean over the last --window seconds (default: the last quarter).
"""
from __future__ import annotations

import argparse
import csv
import dataclasses
import itertools
import json
import math
import sys
import time
from pathlib import Path
from typing import Dict, List, Optional, Sequence

import numpy as np

from nmr_controllers.interface import law_class
from nmr_controllers.large_error import LargeErrorLimits
from nmr_controllers.law_table import SWEEP_DEFAULT
from nmr_msgs_util.errors import NmrError
from nmr_msgs_util.geometry import from_robot_frame
from nmr_msgs_util.plots import pyplot, save
from nmr_msgs_util.types import ReferenceSample
from nmr_sim.batch import BATCH_LAWS, BatchPlant, batch_law, summarise_batch
from nmr_sim.batch.montecarlo import PAPER_GAINS
from nmr_sim.batch.plant import NUMERIC as PLANT_FIELDS
from nmr_sim.studies.cli import OneLineErrorParser, add_batch_arguments, key_values, progress_bar
from nmr_sim.studies.distributed import ChunkRunner, chunk_slices
from nmr_sim.plant import PlantParams, params_from_preset
from nmr_sim.reference import make_reference

INITIAL = ('initial_along', 'initial_lateral', 'initial_heading')
METRICS = ('steady_position_error_m', 'steady_along_track_m', 'steady_lateral_m', 'max_error_m',
           'rms_error_m', 'share_below_1cm')


class SweepError(ValueError):
    """Bad sweep input: reported as one line."""


def parse_axis(text: str, random: bool):
    """'name=spec' -> (name, values or (lo, hi) for random sampling)."""
    name, sep, spec = text.partition('=')
    name = name.strip()
    if not sep or not name or not spec:
        raise SweepError(f"--vary {text!r}: expected NAME=SPEC, e.g. v_ref=0.05:1:20")
    try:
        if ':' in spec:
            parts = spec.split(':')
            if random and len(parts) == 2:
                lo, hi = float(parts[0]), float(parts[1])
                if not lo <= hi:
                    raise SweepError(f'--vary {text!r}: lo must be <= hi')
                return name, ('uniform', lo, hi)
            if len(parts) not in (3, 4) or (len(parts) == 4 and parts[3] != 'log'):
                raise SweepError(f"--vary {text!r}: a grid range is 'lo:hi:n' or 'lo:hi:n:log'; "
                                 "'lo:hi' (uniform) needs --random N")
            lo, hi, n = float(parts[0]), float(parts[1]), int(parts[2])
            if n < 1:
                raise SweepError(f'--vary {text!r}: n must be >= 1')
            if len(parts) == 4:
                if lo <= 0 or hi <= 0:
                    raise SweepError(f'--vary {text!r}: a log range needs lo, hi > 0')
                values = np.geomspace(lo, hi, n)
            else:
                values = np.linspace(lo, hi, n)
        else:
            values = np.array([float(v) for v in spec.split(',')])
    except ValueError as exc:
        if isinstance(exc, SweepError):
            raise
        raise SweepError(f'--vary {text!r}: not a number list or range ({exc})') from None
    if not np.all(np.isfinite(values)):
        raise SweepError(f'--vary {text!r}: values must be finite')
    return name, [float(v) for v in values]


def axis_kind(name: str, controllers: Sequence[str]) -> str:
    if name == 'v_ref':
        return 'reference'
    if name in INITIAL:
        return 'initial'
    if name in PLANT_FIELDS:
        return 'plant'
    if any(name in {f.name for f in dataclasses.fields(law_class(c).Gains)} for c in controllers):
        return 'gain'
    gains = sorted({f.name for c in controllers for f in dataclasses.fields(law_class(c).Gains)})
    raise SweepError(f'unknown axis {name!r}: not v_ref, {", ".join(INITIAL)}, a gain of '
                     f'{", ".join(controllers)} ({", ".join(gains)}) or a numeric plant parameter')


def build_points(axes: Dict[str, object], random: int, seed: int) -> Dict[str, np.ndarray]:
    """Axis name -> (N,) values: the grid (cartesian product) or ``random`` samples."""
    if random:
        rng = np.random.default_rng(seed)
        out = {}
        for name, spec in axes.items():
            if isinstance(spec, tuple):
                out[name] = rng.uniform(spec[1], spec[2], random)
            else:
                out[name] = rng.choice(np.asarray(spec), random)
        return out
    for name, spec in axes.items():
        if isinstance(spec, tuple):
            raise SweepError(f"--vary {name}: 'lo:hi' needs --random N; a grid needs 'lo:hi:n' or a list")
    grid = list(itertools.product(*axes.values()))
    return {name: np.array([p[i] for p in grid], dtype=float) for i, name in enumerate(axes)}


@dataclasses.dataclass(frozen=True)
class ReferenceSpec:
    """The sweep's reference, rebuilt wherever a chunk runs: ``trajectory`` with ``params``;
    with a v_ref axis one path per point (speed v_ref, circle yaw rate v_ref / ``radius``)."""

    trajectory: str
    params: dict
    radius: float

    def sample(self, t: np.ndarray, v_ref: Optional[np.ndarray] = None):
        """One ReferenceSample for the points, (T+1,) per field, or (T+1, N) with ``v_ref`` (N,)."""
        if v_ref is None:
            return self._make(self.params).sample(t)
        if self.trajectory not in ('circle', 'line'):
            raise SweepError(f"axis v_ref needs --trajectory circle or line, not {self.trajectory!r}")
        columns: Dict[float, ReferenceSample] = {}
        for v in np.unique(v_ref):
            params = dict(self.params, speed=float(v))
            if self.trajectory == 'circle':
                params['yaw_rate'] = float(v) / self.radius
            columns[float(v)] = self._make(params).sample(t)
        fields = ReferenceSample.__dataclass_fields__
        return ReferenceSample(*(np.column_stack([np.broadcast_to(getattr(columns[float(v)], f), t.shape)
                                                  for v in v_ref]) for f in fields))

    def _make(self, params: dict):
        try:
            return make_reference(self.trajectory, params or None)
        except ValueError as exc:
            raise SweepError(f'reference: {exc}') from None


@dataclasses.dataclass(frozen=True)
class SweepChunk:
    """One controller on points ``offset .. offset + n - 1`` of ``total``: their gains, plant
    overrides, initial poses (n, 3) and v_ref values (or None), plus the shared settings."""

    controller: str
    gains: Dict[str, object]
    params: PlantParams
    overrides: Dict[str, np.ndarray]
    pose: np.ndarray
    reference: ReferenceSpec
    v_ref: Optional[np.ndarray]
    duration: float
    dt: float
    window: float
    seed: int
    offset: int
    total: int


def run_chunk(chunk: SweepChunk, progress=None) -> Dict[str, np.ndarray]:
    """The METRICS of the chunk's points (the chunk function of ``ChunkRunner.map``)."""
    t = np.arange(int(round(chunk.duration / chunk.dt)) + 1) * chunk.dt
    plant, law = _plant_and_law(chunk)
    summary = summarise_batch(law, plant, chunk.reference.sample(t, chunk.v_ref), chunk.duration, chunk.dt,
                              settle_time=chunk.duration - chunk.window, window=chunk.window, progress=progress)
    return {m: summary[m] for m in METRICS}


def _plant_and_law(chunk: SweepChunk):
    """The chunk's BatchPlant and batch law; bad gains or plant values raise SweepError."""
    try:
        plant = BatchPlant(chunk.params, len(chunk.pose), chunk.pose, seed=chunk.seed,
                           population=(chunk.offset, chunk.total), **chunk.overrides)
        # as the controller node runs the law: in its large-error regime, default limits
        return plant, batch_law(chunk.controller, len(chunk.pose), chunk.gains, LargeErrorLimits())
    except ValueError as exc:
        raise SweepError(str(exc)) from None


def _sweep_plant(opts) -> PlantParams:
    try:
        base = params_from_preset(opts.preset, max_substep=opts.max_substep or opts.dt)
    except ValueError as exc:
        raise SweepError(str(exc)) from None
    if base.inner_loop != 'first_order':
        raise SweepError(f"preset {opts.preset!r} has inner_loop={base.inner_loop!r}; the batch "
                         "simulator supports 'first_order' only")
    return base


def _start_poses(spec: ReferenceSpec, points: Dict[str, np.ndarray], n: int) -> np.ndarray:
    """(N, 3) initial poses: the reference's start, offset by the initial_* axes in its frame."""
    start = spec.sample(np.zeros(1), points.get('v_ref'))
    x0, y0, yaw0 = (np.asarray(getattr(start, f))[0] for f in ('x', 'y', 'yaw'))
    dx, dy = from_robot_frame(points.get('initial_along', 0.0), points.get('initial_lateral', 0.0),
                              np.cos(yaw0), np.sin(yaw0))   # in the reference's start frame
    return np.column_stack(np.broadcast_arrays(x0 + dx, y0 + dy, yaw0 + points.get('initial_heading', 0.0),
                                               np.zeros(n))[:3])


def sweep_chunks(opts, axes, kinds, points, n: int, duration: float, window: float, slices) -> List[SweepChunk]:
    """Every controller x every slice of the points, in row order."""
    spec = ReferenceSpec(opts.trajectory, dict(opts.reference_params), opts.radius)
    base, pose = _sweep_plant(opts), _start_poses(spec, points, n)
    part = (lambda a, o, m: a[o:o + m] if isinstance(a, np.ndarray) else a)
    chunks = []
    for c in opts.controllers:
        fields = {f.name for f in dataclasses.fields(law_class(c).Gains)}
        gains = {**PAPER_GAINS.get(c, {}), **opts.gains.get(c, {})}   # the seed 001 comparison: Kanayama's 1990 gains
        gains.update({k: points[k] for k, kind in kinds.items() if kind == 'gain' and k in fields})
        overrides = {k: points[k] for k, kind in kinds.items() if kind == 'plant'}
        # every point's gains and plant values checked here, before any chunk leaves this process
        _plant_and_law(SweepChunk(c, gains, base, overrides, pose, spec, None, duration, opts.dt, window,
                                  opts.seed, 0, n))
        for o, m in slices:
            chunks.append(SweepChunk(c, {k: part(v, o, m) for k, v in gains.items()}, base,
                                     {k: v[o:o + m] for k, v in overrides.items()}, pose[o:o + m], spec,
                                     part(points.get('v_ref'), o, m), duration, opts.dt, window, opts.seed, o, n))
    return chunks


def run_sweep(opts, runner: Optional[ChunkRunner] = None) -> Dict[str, object]:
    """The sweep of ``opts`` (the CLI's options), its points cut into chunks run by ``runner``
    (None: this process); the rows do not depend on the chunks or where they ran."""
    controllers = opts.controllers
    for c in controllers:
        if c not in BATCH_LAWS:
            raise SweepError(f'controller {c!r} has no batch form; choose from {sorted(BATCH_LAWS)}')
    axes = dict(parse_axis(a, bool(opts.random)) for a in (opts.vary or ['v_ref=0.05:1:20']))
    kinds = {name: axis_kind(name, controllers) for name in axes}
    points = build_points(axes, opts.random, opts.seed)
    n = len(next(iter(points.values())))
    if n > opts.max_points:
        raise SweepError(f'{n} points per controller exceed --max-points {opts.max_points}')
    duration = opts.duration
    if not duration:
        v_min = float(np.min(np.abs(points['v_ref']))) if 'v_ref' in points else 1.0
        duration = 4.0 + max(30.0, 8.0 / max(v_min, 1e-3))  # 8 m of path settle the lateral error
    window = opts.window or duration / 4.0
    runner = runner or ChunkRunner()
    slices = chunk_slices(n, runner.workers, opts.chunk_size)
    chunks = sweep_chunks(opts, axes, kinds, points, n, duration, window, slices)
    started = time.perf_counter()
    summaries = runner.map(run_chunk, chunks, progress_bar('sweep', not opts.quiet))
    wall = time.perf_counter() - started
    rows: List[dict] = []
    for chunk, summary in zip(chunks, summaries):
        for i in range(len(chunk.pose)):
            row = {'controller': chunk.controller, **{k: float(points[k][chunk.offset + i]) for k in axes}}
            row.update({m: float(summary[m][i]) for m in METRICS})
            rows.append(row)
    steps = n * len(controllers) * int(round(duration / opts.dt))
    return {'config': {'controllers': list(controllers), 'trajectory': opts.trajectory, 'radius_m': opts.radius,
                       'reference_params': opts.reference_params, 'preset': opts.preset,
                       'axes': {k: (list(v) if not isinstance(v, tuple) else list(v[1:])) for k, v in axes.items()},
                       'random': opts.random, 'seed': opts.seed, 'duration_s': duration, 'window_s': window,
                       'dt_s': opts.dt, 'max_substep_s': opts.max_substep or opts.dt, 'gains': opts.gains},
            'points_per_controller': n, 'wall_s': wall, 'robot_steps_per_s': steps / wall,
            'execution': {'where': runner.describe(), 'chunks': len(chunks),
                          'points_per_chunk': [m for _, m in slices]}, 'rows': rows}


def write_outputs(result: Dict[str, object], out: Path, plots: bool) -> List[Path]:
    out.mkdir(parents=True, exist_ok=True)
    rows = result['rows']
    written = [out / 'results.csv', out / 'results.json']
    with open(written[0], 'w', newline='') as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    written[1].write_text(json.dumps(result, indent=1) + '\n')
    if plots:
        written.append(plot_sweep(result, out))
    return written


def plot_sweep(result: Dict[str, object], out: Path) -> Path:
    axes = list(result['config']['axes'])
    first, others = axes[0], axes[1:]
    fig, (top, bottom) = pyplot().subplots(2, 1, figsize=(7, 7), sharex=True)
    groups: Dict[tuple, list] = {}
    for row in result['rows']:
        groups.setdefault((row['controller'],) + tuple(row[k] for k in others), []).append(row)
    for key, group in list(groups.items())[:16]:
        group.sort(key=lambda r: r[first])
        x = [r[first] for r in group]
        label = key[0] + ''.join(f', {k}={v:g}' for k, v in zip(others, key[1:]))
        top.plot(x, [1000 * r['steady_position_error_m'] for r in group], 'o-', ms=3, label=label)
        bottom.plot(x, [1000 * r['steady_lateral_m'] for r in group], 'o-', ms=3, label=label)
    top.set_ylabel('steady |p - p_ref| [mm]')
    bottom.set_ylabel('steady lateral error [mm]')
    units = {'v_ref': 'm/s', 'initial_along': 'm', 'initial_lateral': 'm', 'initial_heading': 'rad'}
    bottom.set_xlabel(f'{first} [{units[first]}]' if first in units else first)
    c = result['config']
    top.set_title(f'{c["trajectory"]}' + (f' r = {c["radius_m"]:g} m' if c['trajectory'] == 'circle' else '')
                  + f', plant {c["preset"]}, last {c["window_s"]:.0f} s of {c["duration_s"]:.0f} s')
    return save(fig, [top, bottom], out / f'steady_state_vs_{first}.png', legend_fontsize=7)


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = OneLineErrorParser(prog='sweep', description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_batch_arguments(parser, SWEEP_DEFAULT, 'bags/sweep', 'CSV and JSON')
    parser.add_argument('--vary', action='append', metavar='NAME=SPEC', help='an axis (repeatable); see above')
    parser.add_argument('--random', type=int, default=0, metavar='N', help='N random points instead of the grid')
    parser.add_argument('--gain', action='append', metavar='LAW.NAME=VALUE', help='a fixed gain, e.g. geometric_tracker.k_x=2')
    parser.add_argument('--trajectory', default='circle', help='reference name (v_ref axis: circle or line)')
    parser.add_argument('--radius', type=float, default=1.0, help='circle radius for the v_ref axis [m]')
    parser.add_argument('--reference-param', action='append', metavar='KEY=VALUE', help='reference parameter (repeatable)')
    parser.add_argument('--preset', default='paper_deadband', help='plant preset (first_order inner loop)')
    parser.add_argument('--duration', type=float, default=0.0, help='simulated seconds (0: long enough for the slowest v_ref)')
    parser.add_argument('--window', type=float, default=0.0, help='steady-state window at the end [s] (0: last quarter)')
    parser.add_argument('--dt', type=float, default=0.01, help='control period [s]')
    parser.add_argument('--max-substep', type=float, default=0.0, help='plant substep [s] (0: = dt)')
    parser.add_argument('--seed', type=int, default=0, help='seed of noise and random sampling')
    parser.add_argument('--max-points', type=int, default=100000, help='refuse larger sweeps')
    opts = parser.parse_args(argv)
    try:
        if not opts.controllers:
            raise SweepError('--controllers: none given')
        for name, value in (('--dt', opts.dt), ('--radius', opts.radius)):
            if not (math.isfinite(value) and value > 0):
                raise SweepError(f'{name} must be > 0, got {value}')
        if opts.duration < 0 or opts.window < 0 or opts.random < 0 or opts.max_substep < 0:
            raise SweepError('--duration, --window, --random and --max-substep must be >= 0')
        opts.reference_params = key_values(opts.reference_param, '--reference-param')
        gains: Dict[str, Dict[str, float]] = {}
        for key, value in key_values(opts.gain, '--gain').items():
            law, dot, name = key.partition('.')
            if not dot or law not in opts.controllers or not isinstance(value, float):
                raise SweepError(f'--gain {key}={value}: expected LAW.NAME=NUMBER for a selected law')
            gains.setdefault(law, {})[name] = value
        opts.gains = gains
        with ChunkRunner(opts.workers, opts.scheduler) as runner:
            result = run_sweep(opts, runner)
        written = write_outputs(result, Path(opts.out), not opts.no_plots)
    except (SweepError, NmrError) as exc:
        print(f'sweep: error: {exc}', file=sys.stderr)
        return 2
    print(f'sweep: {result["points_per_controller"]} points x {len(opts.controllers)} controllers, '
          f'{result["config"]["duration_s"]:.0f} s simulated each, wall {result["wall_s"]:.2f} s '
          f'({result["robot_steps_per_s"] / 1e6:.2f} M robot-steps/s)')
    print('wrote ' + ', '.join(str(p) for p in written))
    return 0


if __name__ == '__main__':
    sys.exit(main())
