"""``ros2 run nmr_msgs_util report BAG [BAG ...]``: metrics (JSON) and plots (PNG) of runs.

For each bag: per-topic message counts and rates (from log times), and the
tracking metrics of ``nmr_msgs_util.metrics.tracking_metrics`` for the robot
under ``--namespace`` (ground truth against the reference): RMS / max
position and heading error, time below 1 cm, settling time (the position
error stays below ``--settling-threshold`` from then on), steady-state error
(mean over the last ``--steady-window`` s), control effort (RMS v, omega),
total variation of v and omega, missed steps (ground-truth gaps larger than
1.5 nominal periods). Writes ``metrics.json`` (one entry per bag) and, per
bag, ``<label>/xy.png, errors.png, velocities.png``; with several bags also
overlay plots ``compare_*.png``, all into ``--output``.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Dict, List, Optional, Sequence

from nmr_msgs_util.conversions import NS_PER_S
from nmr_msgs_util.errors import NmrError, one_line
from nmr_msgs_util.mcap_bag import iter_raw
from nmr_msgs_util.metrics import tracking_metrics
from nmr_msgs_util.series import load_run



def topic_stats(bag: Path | str) -> Dict[str, dict]:
    """Per topic: count, first/last log time (s) and mean rate (Hz), streamed raw."""
    first: Dict[str, int] = {}
    last: Dict[str, int] = {}
    counts: Dict[str, int] = {}
    for m in iter_raw(bag):
        first.setdefault(m.topic, m.timestamp_ns)
        last[m.topic] = m.timestamp_ns
        counts[m.topic] = counts.get(m.topic, 0) + 1
    out = {}
    for topic in sorted(counts):
        span = (last[topic] - first[topic]) / NS_PER_S
        out[topic] = {'count': counts[topic], 'rate_hz': (counts[topic] - 1) / span if span > 0 else 0.0,
                      'first_s': first[topic] / NS_PER_S, 'last_s': last[topic] / NS_PER_S}
    return out


def bag_report(bag: Path | str, namespace: str = '', settle_time: float = 0.0,
               settling_threshold: float = 0.01, steady_window: float = 2.0,
               nominal_period: Optional[float] = None):
    """(report dict, RunSeries) of one bag."""
    stats = topic_stats(bag)
    if not stats:
        raise NmrError(f'{bag}: the bag has no messages')
    run = load_run(bag, namespace)
    try:
        metrics = tracking_metrics(run, settle_time=settle_time, settling_threshold=settling_threshold,
                                   steady_window=steady_window, nominal_period=nominal_period)
    except ValueError as exc:
        raise NmrError(f'{bag}: {exc}') from None
    return {'bag': str(bag), 'namespace': namespace, 'topics': stats, 'metrics': metrics}, run


def unique_labels(bags: Sequence[str]) -> List[str]:
    labels, seen = [], {}
    for b in bags:
        name = Path(b).name or str(b)
        seen[name] = seen.get(name, 0) + 1
        labels.append(name if seen[name] == 1 else f'{name}_{seen[name]}')
    return labels


def main(args: Optional[List[str]] = None) -> int:
    argv = list(sys.argv if args is None else args)
    parser = argparse.ArgumentParser(prog='report', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('bags', nargs='+', help='bag directories (several: side by side)')
    parser.add_argument('-o', '--output', help='output directory (default: <first bag>_report)')
    parser.add_argument('--namespace', default='', help='robot namespace in a multi-robot bag, e.g. /robot2')
    parser.add_argument('--labels', nargs='+', help='one label per bag (default: directory names)')
    parser.add_argument('--settle', type=float, default=0.0, metavar='S',
                        help='initial seconds excluded from RMS/max errors')
    parser.add_argument('--settling-threshold', type=float, default=0.01, metavar='M',
                        help='position error below which the run counts as settled [m]')
    parser.add_argument('--steady-window', type=float, default=2.0, metavar='S',
                        help='steady-state error: mean over the last S seconds')
    parser.add_argument('--nominal-period', type=float, default=None, metavar='S',
                        help='ground-truth period for missed steps (default: median spacing)')
    parser.add_argument('--no-plots', action='store_true', help='metrics only')
    opts = parser.parse_args(argv[1:])
    if opts.labels and len(opts.labels) != len(opts.bags):
        parser.error('give one --labels entry per bag')
    if opts.settling_threshold <= 0 or opts.steady_window <= 0 or opts.settle < 0:
        parser.error('--settling-threshold and --steady-window must be > 0, --settle >= 0')
    labels = opts.labels or unique_labels(opts.bags)
    out = Path(opts.output) if opts.output else Path(opts.bags[0]).parent / f'{Path(opts.bags[0]).name}_report'
    try:
        entries, runs = [], []
        for bag, label in zip(opts.bags, labels):
            entry, run = bag_report(bag, opts.namespace, opts.settle, opts.settling_threshold,
                                    opts.steady_window, opts.nominal_period)
            entries.append({'label': label, **entry})
            runs.append((label, run))
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise NmrError(f'cannot create {out}: {exc.strerror}') from None
        if not opts.no_plots:
            from nmr_msgs_util.plots import plot_comparison, plot_run
            for entry, (label, run) in zip(entries, runs):
                entry['plots'] = [str(p) for p in plot_run(run, out / label, title=label)]
            if len(runs) > 1:
                compare = [str(p) for p in plot_comparison(runs, out)]
                for entry in entries:
                    entry['comparison_plots'] = compare
        (out / 'metrics.json').write_text(json.dumps({'bags': entries}, indent=2) + '\n')
    except NmrError as exc:
        print(f'error: {one_line(exc)}', file=sys.stderr)
        return 2
    for entry in entries:
        m = entry['metrics']
        settled = 'never' if m['settling_time_s'] is None else f'{m["settling_time_s"]:.2f} s'
        print(f'{entry["label"]}: RMS position error {m["rms_position_error_m"] * 1000:.2f} mm, '
              f'max {m["max_position_error_m"] * 1000:.2f} mm, settled {settled}, '
              f'missed steps {m["missed_steps"]}')
    print(f'metrics: {out / "metrics.json"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
