"""``make soak``: a long lockstep closed loop, checked for memory growth and step-rate drift.

Runs plant + reference + geometric tracker (``mart_like`` plant, circle, 100 Hz) in lockstep for
``--sim-minutes`` of simulated time (default 30: about 7-8 minutes of wall time here), with no
recorder (a 30-minute bag would be hundreds of MB). Every ``--sample`` wall seconds it reads the
resident memory of each node process (/proc) and the sim time (from /clock, through a probe node
in this process). It compares the first and the last minute: the run passes when no process grew
by more than ``--max-growth-mb`` and the step rate at the end is at least ``--min-rate-ratio`` of
the rate at the start. Exit code 0 = pass, 1 = fail, 2 = could not run.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Dict, List, Optional, Tuple

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rosgraph_msgs.msg import Clock

from nmr_msgs_util.conversions import NS_PER_S, stamp_to_ns
from nmr_msgs_util.errors import NmrError
from nmr_sim.studies.process_runner import ProcessGroup, allocate_domain
from nmr_sim.studies.scenario import Scenario, closed_loop_nodes

PLANT = 'diff_drive_sim'


def rss_mb(pid: int) -> Optional[float]:
    try:
        for line in Path(f'/proc/{pid}/status').read_text().splitlines():
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def rate(samples: List[Tuple[float, float]]) -> float:
    """Simulated seconds per wall second over (wall, sim) samples, x 100 steps/s."""
    (w0, s0), (w1, s1) = samples[0], samples[-1]
    return (s1 - s0) / (w1 - w0) * 100.0 if w1 > w0 else float('nan')


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='soak', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--sim-minutes', type=float, default=30.0, help='simulated minutes')
    parser.add_argument('--sample', type=float, default=5.0, help='wall seconds between samples')
    parser.add_argument('--window', type=float, default=60.0, help='wall seconds compared at start and end')
    parser.add_argument('--max-growth-mb', type=float, default=20.0, help='allowed RSS growth per process')
    parser.add_argument('--min-rate-ratio', type=float, default=0.8, help='end rate / start rate at least')
    parser.add_argument('--logs', default='/tmp/nmr_soak', help='node logs')
    opts = parser.parse_args(argv)
    duration = opts.sim_minutes * 60.0
    scenario = Scenario(controller='geometric_tracker', trajectory='circle', preset='mart_like',
                        lockstep=True, duration=duration)
    with allocate_domain() as domain, ProcessGroup(domain, opts.logs) as group:
        for spec in closed_loop_nodes(scenario):
            group.start(spec)
        rclpy.init(domain_id=domain)
        node = rclpy.create_node('soak_probe')
        sim = {'t': 0.0}
        node.create_subscription(Clock, '/clock', lambda m: sim.update(t=stamp_to_ns(m.clock) / NS_PER_S), 10)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        memory: Dict[str, List[Tuple[float, float]]] = {name: [] for name in group.processes}
        progress: List[Tuple[float, float]] = []
        start = time.monotonic()
        next_sample = start
        try:
            while group.processes[PLANT].poll() is None:
                executor.spin_once(timeout_sec=0.2)
                now = time.monotonic()
                if now < next_sample:
                    continue
                next_sample = now + opts.sample
                for name, proc in group.processes.items():
                    if name != PLANT and proc.poll() is not None:
                        raise NmrError(f'{name} exited with code {proc.returncode}')
                for name, proc in group.processes.items():
                    mb = rss_mb(proc.pid)
                    if mb is not None:
                        memory[name].append((now - start, mb))
                if sim['t'] > 0:
                    progress.append((now - start, sim['t']))
                print(f'\r{now - start:7.0f} s wall, {sim["t"]:8.1f} / {duration:.0f} s simulated',
                      end='', file=sys.stderr, flush=True)
        except NmrError as exc:
            print(f'\nsoak: error: {exc}', file=sys.stderr)
            return 2
        finally:
            executor.shutdown()
            node.destroy_node()
            rclpy.try_shutdown()
        wall = time.monotonic() - start
        codes = group.stop_all()
    print(file=sys.stderr)
    if codes.get(PLANT) != 0 or len(progress) < 4:
        print(f'soak: error: the run did not complete (exit codes {codes})', file=sys.stderr)
        return 2
    first = [p for p in progress if p[0] <= progress[0][0] + opts.window]
    last = [p for p in progress if p[0] >= progress[-1][0] - opts.window]
    start_rate, end_rate = rate(first), rate(last)
    ok = end_rate >= opts.min_rate_ratio * start_rate
    print(f'soak: {duration / 60:.1f} simulated minutes in {wall / 60:.1f} wall minutes')
    print(f'step rate: first {opts.window:.0f} s {start_rate:.0f} steps/s, last {opts.window:.0f} s '
          f'{end_rate:.0f} steps/s (ratio {end_rate / start_rate:.2f}, need >= {opts.min_rate_ratio})')
    print('| process | RSS first minute [MB] | RSS end [MB] | growth [MB] |')
    print('|---|---|---|---|')
    for name, series in memory.items():
        head = [mb for t, mb in series if t <= series[0][0] + opts.window]
        growth = series[-1][1] - max(head)
        ok &= growth <= opts.max_growth_mb
        print(f'| {name} | {max(head):.1f} | {series[-1][1]:.1f} | {growth:+.1f} |')
    print('soak: ' + ('pass' if ok else 'FAIL'))
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
