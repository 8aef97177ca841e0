"""Many robots over DDS in one ROS domain: /robot1 ... /robotN, each a full closed loop.

Each robot is the ``nmr_sim.studies.scenario`` node set (reference, controller,
plant, optional recorder) under its own namespace, with its own reference
(a circle shifted by ``spacing`` metres per robot), initial pose and seed.
All topics are relative, so the namespace separates them; the one absolute
name, ``/clock``, is remapped per robot (``-r /clock:=/robotK/clock`` on
every node of robot K), so in lockstep every plant owns its own sim clock and
the robots step independently, each as fast as its own chain allows. (rclpy's
time source honours the remap; checked in tests/test_fleet_dds.py.)

The recorder of each robot writes its own bag ``<bag_dir>/robotK`` with
*wall-clock* log times (``wall_clock_bag``), so the lockstep step rate can be
read from the bag: steps / (last - first ground_truth log time), start-up and
discovery excluded.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import signal
import sys
import time
from contextlib import ExitStack
from pathlib import Path
from typing import Dict, List, Optional, Sequence

import numpy as np
from ament_index_python.packages import get_package_share_directory

from nmr_msgs_util.bag_io import read_messages
from nmr_msgs_util.errors import NmrError
from nmr_msgs_util.metrics import tracking_metrics
from nmr_msgs_util.series import load_run
from nmr_sim.studies.process_runner import NodeSpec, ProcessGroup, allocate_domain
from nmr_sim.studies.scenario import Scenario, closed_loop_nodes

PLANT = 'diff_drive_sim'
PLANT_DONE = ']: done: simulated '  # node_main's log line of a Completed plant
PLANT_EXIT_GRACE_S = 15.0  # after that line, for its own clean exit


def robot_namespace(k: int) -> str:
    return f'/robot{k}'


def robot_scenario(base: Scenario, k: int, spacing: float = 5.0, bag_dir: Optional[Path] = None) -> Scenario:
    """Robot k (1-based) of a fleet: namespace /robotk, reference and start shifted by
    (k - 1) * spacing in x, a small robot-specific initial lateral offset, seed base.seed + k."""
    dx = (k - 1) * spacing
    ref_params = dict(base.reference_parameters)
    ref_params[f'{base.trajectory}.x0'] = float(ref_params.get(f'{base.trajectory}.x0', 0.0)) + dx
    x0, y0, yaw0 = base.initial_pose
    return dataclasses.replace(
        base, namespace=robot_namespace(k), seed=base.seed + k,
        initial_pose=(x0 + dx, y0 + 0.002 * k, yaw0),
        reference_parameters=ref_params,
        bag=str(bag_dir / f'robot{k}') if bag_dir is not None else None)


def robot_nodes(s: Scenario, own_clock: bool = True, wall_clock_bag: bool = True) -> List[NodeSpec]:
    """The scenario's nodes with /clock remapped into the robot's namespace."""
    specs = []
    for spec in closed_loop_nodes(s):
        if own_clock and s.namespace:
            spec = dataclasses.replace(spec, remappings=tuple(spec.remappings) + (('/clock', f'{s.namespace}/clock'),))
        if wall_clock_bag and spec.executable == 'record':
            spec = dataclasses.replace(spec, parameters={**spec.parameters, 'use_sim_time': False})
        specs.append(spec)
    return specs


def bag_step_rate(bag: Path, topic: str) -> Dict[str, float]:
    """Messages on ``topic`` and their rate over the wall-clock log times of the bag."""
    stamps = np.array([m.timestamp_ns for m in read_messages(bag, [topic])], dtype=float)
    if len(stamps) < 2:
        raise NmrError(f'{bag}: fewer than 2 messages on {topic}')
    stamps.sort()
    span = (stamps[-1] - stamps[0]) * 1e-9
    return {'messages': int(len(stamps)), 'first_s': stamps[0] * 1e-9, 'last_s': stamps[-1] * 1e-9,
            'wall_s': span, 'steps_per_s': (len(stamps) - 1) / span if span > 0 else float('nan')}


def _metrics(run, settle_time: float) -> Dict[str, float]:
    try:
        return tracking_metrics(run, settle_time=settle_time)
    except ValueError:  # a short real-time run: less overlap of reference and state than settle_time
        return tracking_metrics(run, settle_time=0.0)


def _stop_all_at_once(groups, timeout: float = 20.0, abort_wait: float = 2.0) -> None:
    """Stop every live process of every group together: one SIGINT each, a shared deadline
    for a clean exit, then SIGABRT (a node's faulthandler logs where it hangs) and SIGKILL
    to what is left, so the groups' own stop_all only reaps. (A second SIGINT would cut a
    clean shutdown short; and one group after the other, each with its own deadline, took
    minutes when several nodes hung in Fast DDS's endpoint teardown.)"""
    procs = [p for g in groups for p in g.processes.values() if p.poll() is None]
    for sig, wait in ((signal.SIGINT, timeout), (signal.SIGABRT, abort_wait), (signal.SIGKILL, 0.0)):
        for proc in procs:
            if proc.poll() is None:
                try:
                    os.killpg(proc.pid, sig)
                except ProcessLookupError:
                    pass
        deadline = time.monotonic() + wait
        while any(p.poll() is None for p in procs) and time.monotonic() < deadline:
            time.sleep(0.05)  # waiting for child processes to exit
        procs = [p for p in procs if p.poll() is None]
        if not procs:
            return


def _plant_done(group: ProcessGroup) -> bool:
    """The plant logged its Completed line (node_main: "done: simulated ..."): it has
    simulated its duration and flushed its last samples to the recorder, even if it then
    hangs in rclpy's destroy_node (seen in Fast DDS 2.14 with 80 processes)."""
    return PLANT_DONE in group.log(PLANT)


def _cpu_seconds(pid: int) -> Optional[float]:
    """User + system CPU seconds of a live process (Linux /proc), None if unavailable."""
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    except (OSError, IndexError):
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def _fleet_base(base: Scenario, n: int) -> Scenario:
    """Discovery of 4 n participants on one host takes long on a loaded machine: give the
    plants' first lockstep step time (the plant's own default is 60 s) and the first answers,
    while discovery is still going on, more than the default 5 s."""
    if not base.lockstep:
        return base
    return dataclasses.replace(base, plant_parameters={
        'startup_timeout': max(60.0, 20.0 * n), 'lockstep_timeout': max(5.0, 10.0 * n),
        **base.plant_parameters})


def _fleet_environment(n: int) -> Dict[str, str]:
    """The Fast DDS profile for more than 32 processes per domain (unless the caller set one)."""
    if 4 * n > 32 and 'FASTRTPS_DEFAULT_PROFILES_FILE' not in os.environ:
        return {'FASTRTPS_DEFAULT_PROFILES_FILE': str(
            Path(get_package_share_directory('nmr_sim')) / 'config' / 'fastdds_many_participants.xml')}
    return {}


def _sample_cpu(groups, cpu: List[Dict[str, float]]) -> None:
    for k, g in enumerate(groups):
        for name, proc in g.processes.items():
            seconds = _cpu_seconds(proc.pid)
            if seconds is not None:
                cpu[k][name] = seconds


def _check_alive(groups) -> None:
    """NmrError naming the first node that exited early (a plant may exit once done)."""
    for k, g in enumerate(groups, 1):
        for name, proc in g.processes.items():
            if proc.poll() is not None and (name != PLANT or (proc.returncode != 0 and not _plant_done(g))):
                raise NmrError(f'robot{k}/{name} exited early (code {proc.returncode}):\n'
                               + '\n'.join(g.log(name).splitlines()[-15:]))


def _wait_until_done(groups, timeout: float, work_dir: Path) -> List[Dict[str, float]]:
    """Poll until every plant is done; returns the CPU seconds per robot and process.

    A plant is done when it exits, or when it logged completion but has not exited
    PLANT_EXIT_GRACE_S later: hung in its DDS teardown (it is stopped with the rest)."""
    n = len(groups)
    deadline = time.monotonic() + timeout
    cpu: List[Dict[str, float]] = [{} for _ in groups]
    done = [False] * n
    done_logged_at: List[Optional[float]] = [None] * n
    next_log_check = 0.0
    while not all(done):
        _sample_cpu(groups, cpu)
        if time.monotonic() > deadline:
            raise NmrError(f'fleet of {n} did not finish within {timeout} s '
                           f'(robots not done: {[k + 1 for k in range(n) if not done[k]]}); '
                           f'logs in {work_dir / "logs"}')
        _check_alive(groups)
        now = time.monotonic()
        check_logs = now >= next_log_check
        for k, g in enumerate(groups):
            if done_logged_at[k] is None and check_logs and _plant_done(g):
                done_logged_at[k] = now
            done[k] = done[k] or g.processes[PLANT].poll() is not None or (
                done_logged_at[k] is not None and now - done_logged_at[k] > PLANT_EXIT_GRACE_S)
        if check_logs:
            next_log_check = now + 0.5
        time.sleep(0.05)  # polling child processes, not synchronising on ROS
    return cpu


def _plants_stopped_after_done(groups, codes, work_dir: Path) -> List[int]:
    """Robots whose plant completed and was then stopped by a signal (its data is all there);
    NmrError for a plant that failed."""
    hung_in_shutdown = []
    for k, (g, c) in enumerate(zip(groups, codes), 1):
        if c[PLANT] != 0:
            if c[PLANT] < 0 and _plant_done(g):
                hung_in_shutdown.append(k)
                continue
            raise NmrError(f'robot{k}: the plant failed (code {c[PLANT]}):\n'
                           + (work_dir / 'logs' / f'robot{k}' / f'{PLANT}.log').read_text()[-2000:])
    return hung_in_shutdown


def _evaluate_bag(s: Scenario, settle_time: float) -> Dict[str, object]:
    """One robot's recorded figures: step rate, metrics, lanes and foreign topics."""
    bag, ns = Path(s.bag), s.namespace
    topics = {m.topic for m in read_messages(bag)}
    run = load_run(bag, ns)
    return {
        'bag': str(bag),
        'foreign_topics': sorted(t for t in topics if not t.startswith(ns + '/')),
        'rate': bag_step_rate(bag, f'{ns}/ground_truth'),
        'metrics': _metrics(run, min(settle_time, s.duration / 2)),
        'x_range': [float(run.ground_truth.x.min()), float(run.ground_truth.x.max())],
        'reference_x_range': [float(run.reference.x.min()), float(run.reference.x.max())],
        'ground_truth_steps': len(run.ground_truth),
    }


def _aggregate_rates(robots: List[Dict[str, object]]) -> Dict[str, float]:
    rates = [r['rate'] for r in robots]
    first, last = min(r['first_s'] for r in rates), max(r['last_s'] for r in rates)
    total = sum(r['messages'] - 1 for r in rates)
    return {
        'per_robot_steps_per_s_mean': float(np.mean([r['steps_per_s'] for r in rates])),
        'per_robot_steps_per_s_min': float(np.min([r['steps_per_s'] for r in rates])),
        'aggregate_steps_per_s': total / (last - first) if last > first else float('nan'),
    }


def run_fleet(n: int, base: Scenario, domain_id: int, work_dir: Path, timeout: float = 300.0,
              spacing: float = 5.0, record: bool = True, own_clock: bool = True,
              settle_time: float = 5.0) -> Dict[str, object]:
    """Start n robots, wait until every plant has finished its duration, stop everything and
    evaluate each robot's bag: step rate, tracking metrics and the cross-talk checks.

    Discovery stays localhost-only; above 32 processes per domain the Fast DDS profile
    ``share/nmr_sim/config/fastdds_many_participants.xml`` is loaded (unless the caller set
    FASTRTPS_DEFAULT_PROFILES_FILE), without which processes 33+ never discover each other.

    Raises NmrError when a node dies early or the run exceeds ``timeout`` wall seconds.
    """
    if n < 1:
        raise NmrError('a fleet needs at least one robot')
    if base.duration <= 0:
        raise NmrError('a fleet run needs a finite duration')
    work_dir = Path(work_dir)
    base = _fleet_base(base, n)
    scenarios = [robot_scenario(base, k, spacing, work_dir / 'bags' if record else None) for k in range(1, n + 1)]
    started = time.monotonic()
    with ExitStack() as stack:
        env = _fleet_environment(n)
        groups = [stack.enter_context(ProcessGroup(domain_id, work_dir / 'logs' / f'robot{k}', env))
                  for k in range(1, n + 1)]
        # on any exit: stop every robot's processes at once (runs before the groups' own
        # stop_all, which then only reaps), instead of one group after the other
        stack.callback(_stop_all_at_once, groups)
        for group, s in zip(groups, scenarios):
            for spec in robot_nodes(s, own_clock):
                group.start(spec)
        cpu = _wait_until_done(groups, timeout, work_dir)
        _stop_all_at_once(groups)
        codes = [g.stop_all() for g in groups]
    wall = time.monotonic() - started
    hung_in_shutdown = _plants_stopped_after_done(groups, codes, work_dir)
    robots = [{'namespace': s.namespace, 'exit_codes': codes[k], 'cpu_s': cpu[k],
               **(_evaluate_bag(s, settle_time) if record else {})} for k, s in enumerate(scenarios)]
    result: Dict[str, object] = {'robots_n': n, 'lockstep': base.lockstep, 'rate_hz': base.rate,
                                 'duration_s': base.duration, 'wall_s': wall, 'robots': robots,
                                 'plants_stopped_after_done': hung_in_shutdown}
    if record:
        result.update(_aggregate_rates(robots))
    return result


def cross_talk_problems(result: Dict[str, object], spacing: float = 5.0, radius_margin: float = 2.5) -> List[str]:
    """Human-readable problems: foreign topics in a bag, a robot or reference outside its own
    lane (x within (k - 1) spacing +- radius_margin), or an unconverged robot."""
    problems = []
    for k, r in enumerate(result['robots'], 1):
        centre = (k - 1) * spacing
        if r['foreign_topics']:
            problems.append(f'{r["namespace"]}: bag has foreign topics {r["foreign_topics"]}')
        for what in ('x_range', 'reference_x_range'):
            lo, hi = r[what]
            if lo < centre - radius_margin or hi > centre + radius_margin:
                problems.append(f'{r["namespace"]}: {what} [{lo:.2f}, {hi:.2f}] outside its lane at x = {centre:g}')
        if r['metrics']['max_position_error_m'] > 0.1:
            problems.append(f'{r["namespace"]}: max position error {r["metrics"]["max_position_error_m"]:.3f} m')
    return problems


def _terminate(signum, frame) -> None:
    raise KeyboardInterrupt  # unwinds run_fleet, whose exit stops every process


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog='fleet', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('-n', '--robots', type=int, default=3, help='number of robots')
    parser.add_argument('--controller', default='geometric_tracker')
    parser.add_argument('--trajectory', default='circle')
    parser.add_argument('--preset', default='paper_deadband')
    parser.add_argument('--duration', type=float, default=10.0, help='simulated seconds per robot')
    parser.add_argument('--rate', type=float, default=100.0, help='step rate [Hz] (lockstep: sim time)')
    parser.add_argument('--real-time', action='store_true', help='real time instead of lockstep')
    parser.add_argument('--domain', type=int, default=None, help='preferred ROS_DOMAIN_ID (default: any free one)')
    parser.add_argument('--out', default='bags/fleet', help='work directory (bags, logs, fleet.json)')
    opts = parser.parse_args(argv)
    base = Scenario(controller=opts.controller, trajectory=opts.trajectory, preset=opts.preset,
                    lockstep=not opts.real_time, rate=opts.rate, duration=opts.duration)
    # SIGTERM (a CI timeout, `timeout`) must stop the robots too, not orphan 4 n processes
    signal.signal(signal.SIGTERM, _terminate)
    try:
        with allocate_domain(opts.domain) as domain:
            result = run_fleet(opts.robots, base, domain, Path(opts.out),
                               timeout=opts.duration * 5 + 30 * opts.robots)
    except NmrError as exc:
        print(f'fleet: error: {exc}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print('fleet: interrupted; every robot process stopped', file=sys.stderr)
        return 130
    problems = cross_talk_problems(result)
    Path(opts.out, 'fleet.json').write_text(json.dumps(result, indent=1, default=str) + '\n')
    print(f'fleet: {opts.robots} robots, wall {result["wall_s"]:.1f} s, per robot '
          f'{result["per_robot_steps_per_s_mean"]:.0f} steps/s, all robots {result["aggregate_steps_per_s"]:.0f} steps/s')
    print('cross-talk: ' + ('none' if not problems else '; '.join(problems)))
    if result['plants_stopped_after_done']:
        print(f'note: the plants of robots {result["plants_stopped_after_done"]} completed but hung in '
              'their DDS shutdown and were stopped by a signal')
    return 0 if not problems else 1


if __name__ == '__main__':
    sys.exit(main())
