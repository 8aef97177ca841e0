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

Discovery (``--discovery-server``, ``--simple-discovery``): by default the fleet starts
its own Fast DDS discovery server (``fast-discovery-server`` on a free localhost port,
its own process group, stopped with the robots) and every node process is its client
(ROS_DISCOVERY_SERVER); the recorders, which find their topics in the graph, and the
real-time references, which look for a controller among the graph's publishers, are
super clients (ROS_SUPER_CLIENT=TRUE). ``--discovery-server A:PORT[;B:PORT]`` uses
servers that run already (a fleet over several hosts: each host runs its share of the
robots, ``--first-robot``, against the same list). ``--simple-discovery`` is the
all-to-all simple discovery of a plain ROS 2 setup, localhost only.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from contextlib import ExitStack
from pathlib import Path
from typing import Dict, List, Optional, Sequence

import numpy as np
from ament_index_python.packages import get_package_share_directory

from nmr_msgs_util.errors import NmrError
from nmr_msgs_util.mcap_bag import bag_topics, iter_raw
from nmr_msgs_util.metrics import tracking_metrics
from nmr_msgs_util.series import load_run
from nmr_sim.studies.cli import OneLineErrorParser
from nmr_sim.studies.discovery_server import DiscoveryServer, Partitions, parse_server_list, profiles_file
from nmr_sim.studies.fleet_launch import PLANT, SERVER, WAVE_ROBOTS, Launch, plant_done, run_until_done, stop_all_at_once
from nmr_sim.studies.process_runner import NodeSpec, ProcessGroup, allocate_domain, interrupt_on_sigterm
from nmr_sim.studies.scenario import Scenario, closed_loop_nodes
from nmr_sim.studies.usage import UsageSampler

OWN_SERVER = 'server'  # run_fleet(discovery=...): start a discovery server for the run
SIMPLE = 'simple'  # simple (all-to-all) discovery
SUPER_CLIENT = {'ROS_SUPER_CLIENT': 'TRUE'}
# Robots per discovery server (41 processes). One Fast DDS 2.14 server matched 81 processes
# started together within seconds, but not 201 within 10 minutes (the plants never matched
# their recorders' readers; the same with the robots started 20 at a time), as in
# eProsima/Fast-DDS#5767 and #6359; robots only need to discover their own robot's nodes.
ROBOTS_PER_SERVER = 10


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


def introspects_graph(spec: NodeSpec) -> bool:
    """A node that looks at endpoints of topics it does not use itself: the recorder (finds
    its topics in the graph) and a real-time reference (starts when a subscriber of
    `reference` publishes cmd_vel). A discovery client only learns about the endpoints of
    its own topics, so these must be super clients."""
    return spec.executable == 'record' or (
        spec.executable == 'reference_trajectory' and not spec.parameters.get('use_sim_time'))


def robot_nodes(s: Scenario, own_clock: bool = True, wall_clock_bag: bool = True,
                super_clients: bool = False) -> List[NodeSpec]:
    """The scenario's nodes with /clock remapped into the robot's namespace; with
    ``super_clients`` (discovery through a server) the graph-introspecting ones super clients."""
    specs = []
    for spec in closed_loop_nodes(s):
        if own_clock and s.namespace:
            spec = dataclasses.replace(spec, remappings=tuple(spec.remappings) + (('/clock', f'{s.namespace}/clock'),))
        if wall_clock_bag and spec.executable == 'record':
            spec = dataclasses.replace(spec, parameters={**spec.parameters, 'use_sim_time': False})
        if super_clients and introspects_graph(spec):
            spec = dataclasses.replace(spec, env={**spec.env, **SUPER_CLIENT})
        specs.append(spec)
    return specs


def bag_step_rate(bag: Path, topic: str) -> Dict[str, float]:
    """Messages on ``topic`` and their rate over the wall-clock log times of the bag."""
    stamps = np.array([m.timestamp_ns for m in iter_raw(bag, [topic])], dtype=float)   # log times: nothing decoded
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


def _fleet_base(base: Scenario, n: int) -> Scenario:
    """Discovery of 4 n participants on one host takes long on a loaded machine: give the
    plants' first lockstep step time (the plant's own default is 60 s) and the first answers,
    while discovery is still going on, more than the default 5 s."""
    if not base.lockstep:
        return base
    return dataclasses.replace(base, plant_parameters={
        'startup_timeout': max(60.0, 20.0 * n), 'lockstep_timeout': max(5.0, 10.0 * n),
        **base.plant_parameters})


def _fleet_environment(n: int, partitions: Optional[Partitions]) -> Dict[str, str]:
    """The Fast DDS profile of the fleet's processes, unless the caller set one: for clients
    of a discovery server ``fastdds_discovery.xml``; for simple discovery of more than 32
    processes per domain ``fastdds_many_participants.xml``."""
    if 'FASTRTPS_DEFAULT_PROFILES_FILE' in os.environ:
        return {}
    if partitions is not None:
        return {'FASTRTPS_DEFAULT_PROFILES_FILE': str(profiles_file())}
    if 4 * n > 32:
        return {'FASTRTPS_DEFAULT_PROFILES_FILE': str(
            Path(get_package_share_directory('nmr_sim')) / 'config' / 'fastdds_many_participants.xml')}
    return {}


def _discovery(stack: ExitStack, discovery: str, work_dir: Path, robots: range,
               robots_per_server: int) -> tuple:
    """(Partitions, or None for simple discovery; the fleet's own servers, one per group of
    ``robots_per_server`` robots, started here)."""
    if discovery == SIMPLE:
        return None, []
    if discovery != OWN_SERVER:
        return Partitions(tuple(parse_server_list(discovery)), robots_per_server), []
    servers = [stack.enter_context(DiscoveryServer(work_dir / 'logs' / f'{SERVER}{j}.log', server_id=j))
               for j in range(-(-len(robots) // robots_per_server))]
    return Partitions(tuple((s.address, s.port) for s in servers), robots_per_server, robots.start), servers


def _discovery_summary(discovery: str, partitions: Optional[Partitions], own_servers) -> Dict[str, object]:
    return {'mode': discovery if discovery in (OWN_SERVER, SIMPLE) else 'external',
            'ROS_DISCOVERY_SERVER': partitions.monitor if partitions else None,
            'servers': len(own_servers) if own_servers else None,
            'robots_per_server': partitions.robots_per_server if partitions else None}


def _plants_stopped_after_done(groups, codes, robots: Sequence[int], work_dir: Path) -> List[int]:
    """Robots whose plant completed and was then stopped by a signal (its data is all there);
    NmrError for a plant that failed."""
    hung_in_shutdown = []
    for k, g, c in zip(robots, groups, codes):
        if c[PLANT] != 0:
            if c[PLANT] < 0 and plant_done(g):
                hung_in_shutdown.append(k)
                continue
            raise NmrError(f'robot{k}: the plant failed (code {c[PLANT]}):\n'
                           + (work_dir / 'logs' / f'robot{k}' / f'{PLANT}.log').read_text()[-2000:])
    return hung_in_shutdown


def _evaluate_bag(s: Scenario, settle_time: float) -> Dict[str, object]:
    """One robot's recorded figures: step rate, metrics, lanes, foreign topics and the
    messages per topic (of the robot's own by their relative name)."""
    bag, ns = Path(s.bag), s.namespace
    topics = {t: info.count for t, info in bag_topics(bag).items()}   # the metadata: no message decoded
    run = load_run(bag, ns)
    return {
        'bag': str(bag),
        'foreign_topics': sorted(t for t in topics if not t.startswith(ns + '/')),
        'messages': {t[len(ns) + 1:]: c for t, c in sorted(topics.items()) if t.startswith(ns + '/')},
        'rate': bag_step_rate(bag, f'{ns}/ground_truth'),
        'metrics': _metrics(run, min(settle_time, s.duration / 2)),
        'x_range': [float(run.ground_truth.x.min()), float(run.ground_truth.x.max())],
        'reference_x_range': [float(run.reference.x.min()), float(run.reference.x.max())],
        'ground_truth_steps': len(run.ground_truth),
    }


def _waves(robots: List[Dict[str, object]], wave: int) -> List[List[Dict[str, float]]]:
    """The robots' step rates (``bag_step_rate``), grouped by the wave they started in."""
    rates = [r['rate'] for r in robots]
    return [rates[i:i + wave] for i in range(0, len(rates), wave)]


def _stepping_windows(waves: List[List[Dict[str, float]]]) -> List[List[float]]:
    """[first step, last step] (wall s) of each wave, overlapping ones merged: the spans in which
    robots stepped, without the start-up of the waves after the first."""
    merged: List[List[float]] = []
    for first, last in sorted((min(r['first_s'] for r in w), max(r['last_s'] for r in w)) for w in waves):
        if merged and first <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], last)
        else:
            merged.append([first, last])
    return merged


def _aggregate_rates(robots: List[Dict[str, object]], usage: UsageSampler, wave: int) -> Dict[str, float]:
    """Steps/s of all robots while they step: every step over the waves' stepping spans (as N = 1's
    rate is its first to last step: start-up excluded, each wave's as the first's), and over the
    whole span from the first step of any robot to the last, the next waves' start-up included;
    the fleet's CPU per step while stepping: the rate the fleet would reach on the host's cores
    alone (``cpu_bound_steps_per_s``), whatever else the host runs meanwhile."""
    rates = [r['rate'] for r in robots]
    windows = _stepping_windows(_waves(robots, wave))
    stepping = sum(last - first for first, last in windows)
    span = windows[-1][1] - windows[0][0]
    total = sum(r['messages'] - 1 for r in rates)
    cpu_per_step = sum(usage.cpu_between(*w) for w in windows) / total if total else float('nan')
    return {
        'per_robot_steps_per_s_mean': float(np.mean([r['steps_per_s'] for r in rates])),
        'per_robot_steps_per_s_min': float(np.min([r['steps_per_s'] for r in rates])),
        'aggregate_steps_per_s': total / stepping if stepping > 0 else float('nan'),
        'stepping_s': stepping,
        'span_steps_per_s': total / span if span > 0 else float('nan'),
        'cpu_ms_per_step': 1e3 * cpu_per_step,
        'cpu_bound_steps_per_s': os.cpu_count() / cpu_per_step if cpu_per_step > 0 else float('nan'),
    }


def _start_up(robots: List[Dict[str, object]], wave: int, started_wall: float) -> Dict[str, object]:
    """Seconds from the fleet's start to the first robot's first step, and per wave from its
    first robot's first step to its last robot's first step: discovery within the wave."""
    waves = [[r['first_s'] for r in w] for w in _waves(robots, wave)]
    return {'first_step_after_s': min(min(w) for w in waves) - started_wall,
            'wave_first_step_spread_s': [max(w) - min(w) for w in waves]}


def _cpu_by_process(usage: UsageSampler, robots: Sequence[int]) -> tuple:
    """(CPU seconds per robot and process, CPU seconds per process name over the fleet)."""
    per_robot: List[Dict[str, float]] = [{} for _ in robots]
    totals: Dict[str, float] = {}
    for (k, name), seconds in usage.cpu.items():
        if k is not None:
            per_robot[k][name] = seconds
        name = name.split('#')[0]  # the servers together
        totals[name] = totals.get(name, 0.0) + seconds
    return per_robot, totals


def run_fleet(n: int, base: Scenario, domain_id: int, work_dir: Path, timeout: float = 300.0,
              spacing: float = 5.0, record: bool = True, own_clock: bool = True,
              settle_time: float = 5.0, discovery: str = SIMPLE, first: int = 1,
              robots_per_server: int = ROBOTS_PER_SERVER, wave: int = WAVE_ROBOTS) -> Dict[str, object]:
    """Start robots first .. first + n - 1, wait until every plant has finished its duration,
    stop everything and evaluate each robot's bag: step rate, tracking metrics and the
    cross-talk checks, with the CPU, memory and UDP traffic of the run.

    ``discovery``: OWN_SERVER (fast-discovery-servers of this run on localhost, one per
    ``robots_per_server`` robots; what the fleet command and benchmark use), SIMPLE (the default
    here, as for the single-robot benchmarks), or the ROS_DISCOVERY_SERVER list of servers that
    run already (robot k a client of server ((k - 1) // robots_per_server) mod their count, so
    hosts that share the list agree). Simple discovery stays localhost-only; above 32
    processes per domain it loads the Fast DDS profile
    ``share/nmr_sim/config/fastdds_many_participants.xml`` (unless the caller set
    FASTRTPS_DEFAULT_PROFILES_FILE), without which processes 33+ never discover each other.

    Robots start ``wave`` at a time and stop once done (fleet_launch.Launch).
    Raises NmrError when a node dies early or the run exceeds ``timeout`` wall seconds.
    """
    if n < 1 or first < 1 or robots_per_server < 1 or wave < 1:
        raise NmrError('a fleet needs at least one robot, numbered from 1')
    if base.duration <= 0:
        raise NmrError('a fleet run needs a finite duration')
    work_dir = Path(work_dir)
    base = _fleet_base(base, n)
    robots = range(first, first + n)
    scenarios = [robot_scenario(base, k, spacing, work_dir / 'bags' if record else None) for k in robots]
    started, started_wall = time.monotonic(), time.time()
    with ExitStack() as stack:
        partitions, own_servers = _discovery(stack, discovery, work_dir, robots, robots_per_server)
        env = _fleet_environment(n, partitions)
        groups = [stack.enter_context(ProcessGroup(domain_id, work_dir / 'logs' / f'robot{k}', env,
                                                   partitions.clients(k) if partitions else None))
                  for k in robots]
        launch = Launch(groups, [robot_nodes(s, own_clock, super_clients=partitions is not None)
                                 for s in scenarios], robots, wave)
        # on any exit: stop every robot's processes at once (runs before the groups' own
        # stop_all, which then only reaps, and before the servers stop), not one group after the other
        stack.callback(lambda: stop_all_at_once(groups, launch.signalled))
        usage = run_until_done(launch, timeout, work_dir, own_servers)
        stop_all_at_once(groups, launch.signalled)
        codes = [g.stop_all() for g in groups]
    wall = time.monotonic() - started
    hung_in_shutdown = _plants_stopped_after_done(groups, codes, robots, work_dir)
    cpu, cpu_totals = _cpu_by_process(usage, robots)
    result: Dict[str, object] = {
        'robots_n': n, 'first_robot': first, 'waves': launch.waves, 'lockstep': base.lockstep, 'rate_hz': base.rate,
        'duration_s': base.duration, 'processes': sum(len(g.processes) for g in groups) + len(own_servers),
        'discovery': _discovery_summary(discovery, partitions, own_servers),
        'wall_s': wall, 'cpu_s_by_process': cpu_totals, **usage.summary(),
        'robots': [{'robot': k, 'namespace': s.namespace, 'exit_codes': codes[i], 'cpu_s': cpu[i],
                    'ROS_DISCOVERY_SERVER': groups[i].env.get('ROS_DISCOVERY_SERVER'),
                    **(_evaluate_bag(s, settle_time) if record else {})}
                   for i, (k, s) in enumerate(zip(robots, scenarios))],
        'plants_stopped_after_done': hung_in_shutdown}
    if record:
        result.update({**_aggregate_rates(result['robots'], usage, wave),
                       **_start_up(result['robots'], wave, started_wall)})
    return result


def cross_talk_problems(result: Dict[str, object], spacing: float = 5.0, radius_margin: float = 2.5) -> List[str]:
    """Human-readable problems: foreign topics in a bag, a robot or reference outside its own
    lane (x within (k - 1) spacing +- radius_margin), or an unconverged robot."""
    problems = []
    for k, r in enumerate(result['robots'], 1):
        centre = (r.get('robot', k) - 1) * spacing
        if r['foreign_topics']:
            problems.append(f'{r["namespace"]}: bag has foreign topics {r["foreign_topics"]}')
        for what in ('x_range', 'reference_x_range'):
            lo, hi = r[what]
            if lo < centre - radius_margin or hi > centre + radius_margin:
                problems.append(f'{r["namespace"]}: {what} [{lo:.2f}, {hi:.2f}] outside its lane at x = {centre:g}')
        if r['metrics']['max_position_error_m'] > 0.1:
            problems.append(f'{r["namespace"]}: max position error {r["metrics"]["max_position_error_m"]:.3f} m')
    return problems


def usage_lines(result: Dict[str, object]) -> List[str]:
    """What the run cost, for people: CPU per process type and step, memory, UDP, load."""
    steps = sum(r.get('ground_truth_steps', 0) for r in result['robots']) or 1
    cpu = ', '.join(f'{name} {seconds:.1f} s ({1e3 * seconds / steps:.2f} ms/step)'
                    for name, seconds in sorted(result['cpu_s_by_process'].items(), key=lambda kv: -kv[1]))
    udp = result['udp']
    load = result['load_average_start'][0], result['load_average_end'][0]
    per_step = (f'; {result["cpu_ms_per_step"]:.2f} ms CPU per step while stepping, i.e. '
                f'{result["cpu_bound_steps_per_s"]:.0f} steps/s on {os.cpu_count()} free cores') if 'cpu_ms_per_step' in result else ''
    return [f'CPU incl. start-up (all robots): {cpu}{per_step}',
            f'host: {result["host_busy_cores"]:.2f} cores busy over {result["sampled_s"]:.0f} s, load average '
            f'{load[0]:.1f} -> {load[1]:.1f}; peak PSS of the fleet {result["peak_pss_mb"]:.0f} MB, lowest '
            f'MemAvailable {result["min_mem_available_mb"]:.0f} MB',
            f'UDP (whole host): {udp["OutDatagrams"]:,} datagrams sent, {udp["InDatagrams"]:,} received, '
            f'{udp["RcvbufErrors"]:,} dropped on full receive buffers']


def _parser() -> argparse.ArgumentParser:
    parser = OneLineErrorParser(prog='fleet', description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('-n', '--robots', type=int, default=3, help='number of robots')
    parser.add_argument('--first-robot', type=int, default=1, help='index of the first robot (/robotK, lane K)')
    parser.add_argument('--controller', default='geometric_tracker')
    parser.add_argument('--trajectory', default='circle')
    parser.add_argument('--preset', default='paper_deadband')
    parser.add_argument('--duration', type=float, default=10.0, help='simulated seconds per robot')
    parser.add_argument('--rate', type=float, default=100.0, help='step rate [Hz] (lockstep: sim time)')
    parser.add_argument('--real-time', action='store_true', help='real time instead of lockstep')
    parser.add_argument('--domain', type=int, default=None, help='preferred ROS_DOMAIN_ID (default: any free one)')
    parser.add_argument('--out', default='bags/fleet', help='work directory (bags, logs, fleet.json)')
    parser.add_argument('--wave', type=int, default=WAVE_ROBOTS,
                        help="robots started at once; the next wave once these are done")
    found = parser.add_mutually_exclusive_group()
    found.add_argument('--discovery-server', metavar='ADDRESS:PORT[;ADDRESS:PORT]', default=None,
                       help='use these running Fast DDS discovery servers (ROS_DISCOVERY_SERVER syntax, position '
                            '= server id) instead of starting them: a fleet over several hosts')
    found.add_argument('--simple-discovery', action='store_true',
                       help='no discovery server: simple (all-to-all) discovery, localhost only')
    parser.add_argument('--robots-per-server', type=int, default=ROBOTS_PER_SERVER,
                        help='robots that share a discovery server (and see each other in the graph)')
    return parser


def _report(result: Dict[str, object], problems: List[str]) -> str:
    found = result['discovery']
    how = (f'{found["servers"] or "external"} discovery server(s), {found["robots_per_server"]} robots each'
           if found['ROS_DISCOVERY_SERVER'] else 'simple discovery')
    spreads = ', '.join(f'{s:.1f}' for s in result['wave_first_step_spread_s'])
    lines = [f'fleet: {result["robots_n"]} robots ({result["processes"]} processes, {how}), wall '
             f'{result["wall_s"]:.1f} s, per robot {result["per_robot_steps_per_s_mean"]:.0f} steps/s '
             f'(min {result["per_robot_steps_per_s_min"]:.0f}), all robots {result["aggregate_steps_per_s"]:.0f} '
             f'steps/s while stepping ({result["span_steps_per_s"]:.0f} first to last step, the start-up of '
             'later waves included)',
             f'start-up: first step {result["first_step_after_s"]:.1f} s after the start; first to last robot '
             f'stepping in each of {result["waves"]} wave(s): {spreads} s', *usage_lines(result),
             'cross-talk: ' + ('none' if not problems else '; '.join(problems))]
    if found['ROS_DISCOVERY_SERVER']:
        lines.append(f'the whole fleet\'s graph (while it runs): ROS_DISCOVERY_SERVER="{found["ROS_DISCOVERY_SERVER"]}" '
                     'ROS_SUPER_CLIENT=TRUE')
    if result['plants_stopped_after_done']:
        lines.append(f'note: the plants of robots {result["plants_stopped_after_done"]} completed but hung in '
                     'their DDS shutdown and were stopped by a signal')
    return '\n'.join(lines)


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = _parser()
    opts = parser.parse_args(argv)
    discovery = SIMPLE if opts.simple_discovery else opts.discovery_server or OWN_SERVER
    try:
        if opts.discovery_server is not None:
            parse_server_list(opts.discovery_server)
    except NmrError as exc:
        parser.error(str(exc))
    if min(opts.robots, opts.first_robot, opts.robots_per_server, opts.wave) < 1:
        parser.error('--robots, --first-robot, --robots-per-server and --wave must be at least 1')
    base = Scenario(controller=opts.controller, trajectory=opts.trajectory, preset=opts.preset,
                    lockstep=not opts.real_time, rate=opts.rate, duration=opts.duration)
    interrupt_on_sigterm()  # a CI timeout or `timeout` must stop the robots too, not orphan 4 n processes
    try:
        with allocate_domain(opts.domain) as domain:
            result = run_fleet(opts.robots, base, domain, Path(opts.out), discovery=discovery,
                               first=opts.first_robot, robots_per_server=opts.robots_per_server, wave=opts.wave,
                               timeout=opts.duration * 5 + 30 * opts.robots)
    except NmrError as exc:
        print(f'fleet: error: {exc}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print('fleet: interrupted; every robot process stopped', file=sys.stderr)
        return 130
    problems = cross_talk_problems(result)
    Path(opts.out, 'fleet.json').write_text(json.dumps(result, indent=1, default=str) + '\n')
    print(_report(result, problems))
    return 0 if not problems else 1


if __name__ == '__main__':
    sys.exit(main())
