"""``tune``: search a law's gains on the batch simulator, robust over the plant's uncertainty.

  ros2 run nmr_sim tune --plant plant.yaml --controller LAW --trajectory mart -o gains.yaml
  ros2 run nmr_controllers LAW --ros-args --params-file gains.yaml

The plant: --plant FILE (a parameters file, e.g. from identify: preset + PlantParams
fields) or --preset NAME. Its uncertainty: FILE's sibling <stem>.uncertainty.json
(or --uncertainty FILE): draw 0 is the nominal plant, draws 1..N-1 normal samples
(std from the file, clipped to each field's range). Without one: the nominal plant
with a --spread relative std on the inner-loop fields (said in the output).

Every candidate runs on all --draws plants (a generation x draws is one batch of
robots); its cost is the --robust statistic over the draws (worst, pNN, mean) of
the --objective of the --error after --settle-time:

  max         largest |p - p_ref| (m)
  rms         RMS |p - p_ref| (m)
  time-below  fraction of the time with |p - p_ref| < --threshold (maximised)

  --error odometry: what the controller measures (its tracking_error: its --feedback,
  odometry or ground truth, or the pose sensor for a pose-feedback law); truth: ground truth.

Stability is a constraint: a candidate whose measured error passes --divergence
(m) or whose command is not finite on ANY draw loses against every other.
Search: differential evolution (scipy) over the law's default search box (log scale
for rates), --gain NAME=LOW:HIGH[:log|:lin] adds or narrows a gain, --fix NAME=VALUE
holds one; the defaults are a member of the first generation; --seed makes a run
repeatable. --workers N / --scheduler ADDRESS spread each generation's chunks over
dask workers, with the same results. Writes -o FILE (every gain of the law, for the
controller node's --params-file) and prints default vs tuned figures (nominal / median /
worst draw).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path
from typing import Dict, Optional, Sequence

from nmr_controllers.law_table import batch_names
from nmr_msgs_util.errors import NmrError, one_line
from nmr_msgs_util.params_file import write_parameters
from nmr_sim.plant import PRESETS
from nmr_sim.reference import make_reference
from nmr_sim.studies.cli import OneLineErrorParser, key_values, progress_bar
from nmr_sim.studies.distributed import ChunkRunner
from nmr_sim.studies.plant_draws import default_spread, draw_plants, load_plant, read_uncertainty, sibling_uncertainty
from nmr_sim.studies.search_space import BOXES, law_defaults, parse_box, parse_fix, search_space
from nmr_sim.studies.trials import ERRORS, TuningProblem
from nmr_sim.studies.tuning import OBJECTIVES, check_rule, compare, tune
from nmr_sim.studies.tune_report import comparison_table, figures_json, gains_comment


class _Formatter(argparse.RawDescriptionHelpFormatter):
    """The description as written; every option that has a default says it."""

    def _get_help_string(self, action):
        if action.default is None or action.default is False or action.default == [] \
                or action.default is argparse.SUPPRESS:
            return action.help
        return f'{action.help} (default: %(default)s)'


def _boxes() -> str:
    lines = ['default search boxes (LOW:HIGH, scale):']
    for law, box in BOXES.items():
        lines.append(f'  {law}: ' + ', '.join(f'{name} {low:g}:{high:g} {scale}' for name, (low, high, scale)
                                               in box.items()))
    return '\n'.join(lines)


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineErrorParser(prog='tune', description=__doc__, epilog=_boxes(), formatter_class=_Formatter)
    plant = parser.add_mutually_exclusive_group(required=True)
    plant.add_argument('--plant', metavar='FILE', help='plant parameters file (preset + PlantParams fields)')
    plant.add_argument('--preset', choices=sorted(PRESETS), help='a plant preset instead of a file')
    add = parser.add_argument
    add('--uncertainty', metavar='FILE', help='uncertainty JSON (default: the plant file\'s <stem>.uncertainty.json)')
    add('--spread', type=float, default=0.1, help='relative std of the inner-loop fields without an uncertainty file')
    add('--draws', type=int, default=8, help='plant draws per candidate (draw 0: the nominal plant)')
    add('--controller', required=True, help=f'law with a batch form: {", ".join(batch_names())}')
    add('--trajectory', default='mart', help='reference name (mart: the MART figure path)')
    add('--reference-param', action='append', default=[], metavar='KEY=VALUE', help='reference parameter (repeatable)')
    add('--duration', type=float, default=0.0, help='simulated seconds (0: the path duration, else 30)')
    add('--dt', type=float, default=0.01, help='control period [s]')
    add('--max-substep', type=float, default=0.0, help="plant substep [s] (0: the plant's own)")
    add('--objective', choices=OBJECTIVES, default='max', help='figure to minimise (time-below: to maximise)')
    add('--error', choices=ERRORS, default='odometry', help='error the objective measures')
    add('--feedback', choices=('odom', 'ground_truth'), default='odom',
        help="what a state-feedback law reads: odometry, or ground truth (external localisation)")
    add('--robust', default='worst', help='statistic over the draws: worst, mean or pNN (e.g. p90, p50)')
    add('--settle-time', type=float, default=5.0, help='figures count after this time [s]')
    add('--threshold', type=float, default=0.01, help='error bound of time-below [m]')
    add('--divergence', type=float, default=1.0, help='measured error that counts as diverged [m]')
    add('--gain', action='append', default=[], metavar='NAME=LOW:HIGH[:log|:lin]', help='search box of a gain (repeatable)')
    add('--fix', action='append', default=[], metavar='NAME=VALUE', help='hold a gain at a value (repeatable)')
    add('--evaluations', type=int, default=1000, help='candidate evaluations (each on every draw)')
    add('--population', type=int, default=0, help='candidates per generation (0: about sqrt(evaluations))')
    add('--seed', type=int, default=0, help='seed of the search, the draws and the plant noise')
    add('--workers', type=int, default=0, metavar='N',
        help='evaluate each generation on a local dask cluster of N worker processes (0: this process)')
    add('--scheduler', metavar='ADDRESS', help='... on the dask cluster at ADDRESS (tcp://HOST:8786)')
    add('--chunk-candidates', type=int, default=0, metavar='C',
        help='candidates per chunk (0: one chunk per worker); results do not depend on it')
    add('-o', '--out', required=True, metavar='FILE', help='gains parameters file to write')
    add('--json', metavar='FILE', help='also write the run (settings, gains, figures per draw) as JSON')
    add('--quiet', action='store_true', help='no progress bar')
    return parser


def _check_numbers(opts) -> None:
    positive = {'--dt': opts.dt, '--threshold': opts.threshold, '--divergence': opts.divergence}
    for name, value in positive.items():
        if not (math.isfinite(value) and value > 0):
            raise NmrError(f'{name} must be > 0, got {value}')
    for name, value in {'--duration': opts.duration, '--max-substep': opts.max_substep,
                        '--settle-time': opts.settle_time, '--spread': opts.spread}.items():
        if not (math.isfinite(value) and value >= 0):
            raise NmrError(f'{name} must be >= 0, got {value}')
    if opts.draws < 1 or opts.evaluations < 1 or opts.population < 0 or opts.chunk_candidates < 0:
        raise NmrError('--draws and --evaluations must be >= 1, --population and --chunk-candidates >= 0')


def _reference(opts):
    params = key_values(opts.reference_param, '--reference-param')
    try:
        reference = make_reference(opts.trajectory, params or None)
    except (TypeError, ValueError) as exc:
        raise NmrError(f'--trajectory {opts.trajectory}: {exc}') from None
    duration = opts.duration or (reference.duration if math.isfinite(getattr(reference, 'duration', math.inf))
                                 else 30.0)
    if opts.settle_time >= duration:
        raise NmrError(f'--settle-time {opts.settle_time} s leaves nothing of a {duration:g} s run')
    return params, duration


def _uncertainty(opts, params):
    """(field -> std, a sentence saying where the spread comes from)."""
    path = opts.uncertainty or (sibling_uncertainty(opts.plant) if opts.plant else None)
    if path is not None:
        return read_uncertainty(path), f'uncertainty from {path}'
    stds = default_spread(params, opts.spread)
    return stds, (f'no uncertainty file: default spread, std {100 * opts.spread:g} % of '
                  f'{", ".join(sorted(stds)) or "no field"}')


def build_problem(opts):
    """(TuningProblem, SearchSpace, note on the draws) from the parsed options; NmrError if bad."""
    _check_numbers(opts)
    check_rule(opts.objective, opts.error, opts.robust)
    params = load_plant(opts.plant, opts.preset)
    if opts.max_substep:
        params = dataclasses.replace(params, max_substep=opts.max_substep)
    stds, note = _uncertainty(opts, params)
    draws = draw_plants(params, stds, opts.draws, opts.seed)
    reference_params, duration = _reference(opts)
    space = search_space(opts.controller, [parse_box(text, opts.controller) for text in opts.gain],
                         dict(parse_fix(text) for text in opts.fix))
    problem = TuningProblem(opts.controller, params, draws, opts.draws, opts.trajectory, reference_params,
                            duration, opts.dt, opts.settle_time, opts.threshold, opts.divergence, opts.seed,
                            opts.feedback)
    return problem, space, note


def _bar(label: str, enabled: bool):
    """``progress(done, budget)`` drawing ``progress_bar``, each value once (its end line once)."""
    show, last = progress_bar(label, enabled), [None]

    def progress(done: float, budget: float) -> None:
        value = (round(done), round(budget))
        if value != last[0]:
            last[0] = value
            show(*value)
    return progress


def run(opts) -> Dict[str, object]:
    """Tune, compare default vs tuned, write the gains file (and JSON); the run as a dict."""
    problem, space, note = build_problem(opts)
    with ChunkRunner(opts.workers, opts.scheduler) as runner:
        result = tune(problem, space, opts.objective, opts.error, opts.robust, opts.evaluations, opts.population,
                      opts.seed, opts.chunk_candidates, runner, _bar(f'tune {opts.controller}', not opts.quiet))
        figures = compare(problem, {'default': law_defaults(opts.controller), 'tuned': result.gains}, runner)
        where = runner.describe()
    source = opts.plant or f'preset {opts.preset}'
    settings = {'controller': opts.controller, 'plant': source, 'draws': opts.draws, 'draw_note': note,
                'feedback': opts.feedback, 'ran_on': where, 'trajectory': opts.trajectory,
                'duration_s': problem.duration, 'objective': opts.objective,
                'error': opts.error, 'robust': opts.robust, 'settle_time_s': opts.settle_time,
                'threshold_m': opts.threshold, 'divergence_m': opts.divergence, 'seed': opts.seed,
                'searched': {d.name: [d.low, d.high, d.scale] for d in space.dimensions},
                'fixed': dict(space.fixed)}
    run_record = {'settings': settings, 'default_gains': law_defaults(opts.controller), 'tuned_gains': result.gains,
                  'cost': result.cost, 'evaluations': result.evaluations, 'population': result.population,
                  'history': result.history, 'wall_s': result.wall_s, 'cpu_s': result.cpu_s,
                  'evaluations_per_cpu_s': result.evaluations / max(result.cpu_s, 1e-9),
                  'figures': {label: figures_json(f) for label, f in figures.items()}}
    write_parameters(opts.out, result.gains, gains_comment(run_record))
    if opts.json:
        Path(opts.json).write_text(json.dumps(run_record, indent=1) + '\n')
    print(comparison_table(run_record, figures))
    print(f'wrote {opts.out}' + (f', {opts.json}' if opts.json else ''))
    return run_record


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = build_parser()
    opts = parser.parse_args(argv)
    try:
        run(opts)
    except NmrError as exc:
        parser.error(one_line(exc))
    return 0


if __name__ == '__main__':
    sys.exit(main())
