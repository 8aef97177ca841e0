"""``make demo`` / ``ros2 run nmr_sim demo``: one closed-loop run, recorded and measured.

Starts the reference, a controller, the plant and the recorder as separate
processes on an isolated, localhost-only ROS domain; runs the scenario for
its duration; stops every process; then reads the bag back and prints the
tracking metrics and writes the plots next to the bag.
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path
from typing import Dict, Optional, Sequence

from nmr_msgs_util.errors import NmrError
from nmr_msgs_util.metrics import tracking_metrics
from nmr_msgs_util.plots import plot_run
from nmr_msgs_util.series import load_run
from nmr_sim.studies.process_runner import ProcessGroup, allocate_domain
from nmr_sim.studies.scenario import Scenario, closed_loop_nodes

PLANT = 'diff_drive_sim'


def run_scenario(scenario: Scenario, domain_id: int, log_dir: Path, timeout: float) -> Dict[str, int]:
    """Run until the plant finishes its duration; return every process's exit code.

    Raises NmrError when a node dies early or the run exceeds ``timeout`` (wall s).
    """
    with ProcessGroup(domain_id, log_dir) as group:
        for spec in closed_loop_nodes(scenario):
            group.start(spec)
        plant = group.processes[PLANT]
        deadline = time.monotonic() + timeout
        while plant.poll() is None:
            if time.monotonic() > deadline:
                raise NmrError(f'run did not finish within {timeout} s; logs in {log_dir}')
            others = {n: p for n, p in group.processes.items() if n != PLANT}
            for name, proc in others.items():
                if proc.poll() is not None:
                    raise NmrError(f'{name} exited early (code {proc.returncode}):\n'
                                   + '\n'.join(group.log(name).splitlines()[-15:]))
            time.sleep(0.05)  # polling child processes, not synchronising on ROS
        codes = group.stop_all()
    if codes[PLANT] != 0:
        raise NmrError(f'the plant failed (code {codes[PLANT]}):\n' + (log_dir / f'{PLANT}.log').read_text()[-2000:])
    return codes


def fresh_bag_dir(path: Path) -> None:
    """Remove an earlier bag at ``path`` (only if it is one) so the recorder can create it."""
    if path.exists():
        if any(f.name != 'metadata.yaml' and f.suffix != '.mcap' and f.name != 'plots' for f in path.iterdir()):
            raise NmrError(f'{path} exists and is not a bag; not overwriting it')
        shutil.rmtree(path)
    path.parent.mkdir(parents=True, exist_ok=True)


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog='demo', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--controller', default='geometric_tracker', help='controller executable')
    parser.add_argument('--trajectory', default='circle', help='reference name')
    parser.add_argument('--preset', default='mart_like', help='plant preset')
    parser.add_argument('--duration', type=float, default=20.0, help='simulated seconds')
    parser.add_argument('--rate', type=float, default=100.0, help='plant and reference rate [Hz]')
    parser.add_argument('--lockstep', action='store_true', help='lockstep sim time instead of real time')
    parser.add_argument('--bag', default='bags/demo', help='bag directory to (re)create')
    parser.add_argument('--domain', type=int, default=None, help='preferred ROS_DOMAIN_ID (default: any free one)')
    parser.add_argument('--settle', type=float, default=5.0, help='seconds excluded from steady-state metrics')
    opts = parser.parse_args(argv)
    if not 0 <= opts.settle < opts.duration:
        parser.error(f'--settle {opts.settle} must be >= 0 and shorter than --duration {opts.duration}')
    bag = Path(opts.bag)
    scenario = Scenario(controller=opts.controller, trajectory=opts.trajectory, preset=opts.preset,
                        lockstep=opts.lockstep, rate=opts.rate, duration=opts.duration, bag=str(bag))
    try:
        fresh_bag_dir(bag)
        log_dir = bag.parent / f'{bag.name}_logs'
        with allocate_domain(opts.domain) as domain:
            print(f'demo: {opts.controller} on {opts.trajectory}, plant {opts.preset}, '
                  f'{"lockstep" if opts.lockstep else "real time"}, {opts.duration} s, ROS_DOMAIN_ID={domain}')
            started = time.monotonic()
            run_scenario(scenario, domain, log_dir, timeout=opts.duration * 3 + 60)
            wall = time.monotonic() - started
        run = load_run(bag)
        metrics = tracking_metrics(run, settle_time=opts.settle)
        plots = plot_run(run, bag / 'plots', title=f'{opts.controller} / {opts.trajectory} / {opts.preset}')
    except NmrError as exc:
        print(f'demo: error: {exc}', file=sys.stderr)
        return 1
    metrics['wall_time_s'] = round(wall, 2)
    (bag / 'plots' / 'metrics.json').write_text(json.dumps(metrics, indent=2) + '\n')
    print(f'bag: {bag} ({sum(run.counts.values())} messages: '
          + ', '.join(f'{t} {n}' for t, n in sorted(run.counts.items())) + ')')
    print(f'duration {metrics["duration_s"]:.2f} s, control steps {metrics["control_steps"]}, '
          f'wall {wall:.1f} s')
    print(f'position error after {opts.settle:g} s: RMS {metrics["rms_position_error_m"] * 1000:.2f} mm, '
          f'max {metrics["max_position_error_m"] * 1000:.2f} mm; time below 1 cm {metrics["time_below_1cm_s"]:.2f} s')
    print('plots: ' + ', '.join(str(p) for p in plots))
    return 0


if __name__ == '__main__':
    sys.exit(main())
