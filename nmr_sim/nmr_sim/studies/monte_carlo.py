"""``monte_carlo``: robustness distributions per controller on the batch simulator.

Runs ``--runs`` randomised plants (perturbations below, uniform, replacing the
preset's values) with a random initial pose error, once per controller with
the same draws (common random numbers), and reports per controller the
percentiles of the max position error after ``--settle-time`` and of the
share of time below 1 cm.

Perturbations (field: low .. high): {perturbations}
Initial error: uniform within +-{initial_error} (x m, y m, yaw rad).

The runs are simulated in chunks of robots: in this process, or with --workers N
on a local dask cluster, or with --scheduler ADDRESS on a running one (see the
README); the figures are the same bit for bit. Wall time per controller is summed
over its chunks (worker seconds); the total is on the last line.

Writes DIR/results.json (figures and per-run values) and DIR/max_error_cdf.png.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Dict, Optional, Sequence

from nmr_msgs_util.errors import NmrError
from nmr_msgs_util.plots import pyplot, save
from nmr_sim.batch.montecarlo import CONTROLLERS, INITIAL_ERROR, PERTURBATIONS, monte_carlo
from nmr_sim.studies.cli import OneLineErrorParser, add_batch_arguments, progress_bar
from nmr_sim.studies.distributed import ChunkRunner

__doc__ = __doc__.format(
    perturbations=', '.join(f'{k} {lo:g} .. {hi:g}' for k, (lo, hi) in PERTURBATIONS.items()),
    initial_error=', '.join(f'{v:g}' for v in INITIAL_ERROR))


def table(result: Dict[str, object]) -> str:
    lines = [f'{result["runs"]} runs of {result["reference"]} ({result["duration_s"]:g} s) on {result["preset"]}, '
             f'seed {result["seed"]}; max error after {result["settle_time_s"]:g} s',
             f'{"controller":<18} {"wall s":>7} {"M steps/s":>9}  {"max error p5/p50/p95/p99 mm":>28}  '
             f'{"time < 1 cm p5/p50/p95 %":>24}']
    for name, d in result['controllers'].items():
        q, s = d['max_error_m'], d['share_below_1cm']
        errors = '/'.join(f'{1000 * q[k]:.1f}' for k in ('p5', 'p50', 'p95', 'p99'))
        shares = '/'.join(f'{100 * s[k]:.0f}' for k in ('p5', 'p50', 'p95'))
        lines.append(f'{name:<18} {d["wall_s"]:>7.2f} {d["robot_steps_per_s"] / 1e6:>9.2f}  {errors:>28}  {shares:>24}')
    e = result['execution']
    lines.append(f'{e["chunks"]} chunks on {e["where"]}: wall {e["wall_s"]:.2f} s, '
                 f'{e["robot_steps_per_s"] / 1e6:.2f} M robot-steps/s in all')
    return '\n'.join(lines)


def plot_cdf(result: Dict[str, object], path: Path) -> Path:
    import numpy as np
    fig, ax = pyplot().subplots(figsize=(7, 4.2))
    for name, d in result['controllers'].items():
        values = np.sort(np.asarray(d['per_run']['max_error_m'])) * 1000.0
        ax.step(values, np.arange(1, len(values) + 1) / len(values), where='post', label=name)
    ax.set_xlabel(f'max position error after {result["settle_time_s"]:g} s [mm]')
    ax.set_ylabel('share of runs')
    ax.set_title(f'{result["runs"]} randomised {result["preset"]} plants, {result["reference"]} path')
    return save(fig, [ax], path, legend_fontsize=None)


def main(argv: Optional[Sequence[str]] = None) -> int:
    import argparse
    parser = OneLineErrorParser(prog='monte_carlo', description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--runs', type=int, default=1000, help='randomised plants per controller')
    add_batch_arguments(parser, CONTROLLERS, 'bags/monte_carlo', 'JSON')
    parser.add_argument('--reference', default='mart', help='reference name (default: the MART figure path)')
    parser.add_argument('--preset', default='mart_like', help='plant preset the perturbations start from')
    parser.add_argument('--duration', type=float, default=0.0, help='simulated seconds (0: the path duration, else 30)')
    parser.add_argument('--settle-time', type=float, default=5.0, help='max error counted after this time [s]')
    parser.add_argument('--seed', type=int, default=0, help='seed of the draws and of the plant noise')
    opts = parser.parse_args(argv)
    if opts.runs < 1 or opts.duration < 0 or opts.settle_time < 0:
        parser.error('--runs must be >= 1, --duration and --settle-time >= 0')
    try:
        with ChunkRunner(opts.workers, opts.scheduler) as runner:
            result = monte_carlo(runs=opts.runs, controllers=opts.controllers, reference=opts.reference,
                                 preset=opts.preset, duration=opts.duration or None, seed=opts.seed,
                                 settle_time=opts.settle_time, runner=runner, chunk_size=opts.chunk_size,
                                 progress=progress_bar(f'{opts.runs} runs x {len(opts.controllers)} laws',
                                                       not opts.quiet))
    except (ValueError, NmrError) as exc:
        parser.error(str(exc).splitlines()[0])
    out = Path(opts.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / 'results.json').write_text(json.dumps(result, indent=1) + '\n')
    written = [out / 'results.json'] + ([] if opts.no_plots else [plot_cdf(result, out / 'max_error_cdf.png')])
    print(table(result))
    print('wrote ' + ', '.join(str(p) for p in written))
    return 0


if __name__ == '__main__':
    sys.exit(main())
