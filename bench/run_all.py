"""``make bench``: every benchmark of the suite, printed as one table.

Sections (each figure with a ratio against a baseline measured in the same run):

  controller step    us per ``compute`` of every registered law      (baseline: geometric tracker)
  plant step         us per ``DiffDrivePlant.step`` (dt = 10 ms), each preset  (baseline: ideal)
  batch              robot-steps/s of ``nmr_sim.batch`` closed loops, every batch law, N = 1,000
                     and 10,000 on the MART path (baseline: the same law's per-step core loop)
  Monte Carlo        1,000 MART runs with randomised plants, per controller (ratio: to the 1 s target)
  dask               Monte Carlo (4,000 and 40,000 MART runs of one law) and sweeps of as many points, --workers 2
                     (a warm LocalCluster) against one process: the speed-up (best of 3; 40,000: of 2), and the
                     cluster's start-up
  lockstep DDS       plant + reference + geometric tracker + recorder as processes; steps/s from
                     the recorder's wall-clock log times, first to last step (start-up excluded)
                     (baseline: bench/minimal_pair.py, a plant publishing odom + /clock and a
                     controller answering cmd_vel, measured before and after the chain)
  play pacing        arrival-gap spread of a 100 Hz topic live and played back from its bag
  real time          period jitter of ground_truth at 100 Hz at the recorder, the delay from a
                     period's time to the bag, missed and late periods; the highest rate kept up
  fleet              N namespaced lockstep robots, each on its own clock, found through the
                     fleet's own Fast DDS discovery server (baseline: N = 1, the fastest of 3 runs)
  tune               every batch law tuned on harsh + MART (``tune`` defaults: 1,000 evaluations x 8
                     plant draws): evaluations per CPU second (ratio: 1,000 evaluations' CPU time
                     to the 10-minute mark), default vs tuned max error after 5 s, odometry and
                     truth (ratio: default / tuned); full bench only, about 4 CPU minutes per law

Timings are wall-clock on a shared machine: other processes make them noisy.
``--quick`` runs a reduced set (about a minute); the default takes about 5 minutes on this
project's 2 cores (the 20-robot fleet alone about 1, the dask section about 1.5) plus the tune
section (about 16 CPU minutes; ``--no-tune`` skips it).
"""
from __future__ import annotations

import argparse
import contextlib
import dataclasses
import io
import json
import os
import re
import shutil
import sys
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np

import minimal_pair

from nmr_controllers.interface import law_class, law_names
from nmr_msgs_util.bag_io import read_messages
from nmr_msgs_util.errors import NmrError
from nmr_msgs_util.types import ReferenceSample, RobotState, VelocityCommand
from nmr_sim.batch import BATCH_LAWS, BatchPlant, batch_law, monte_carlo, summarise_batch
from nmr_sim.core_loop import run_closed_loop
from nmr_sim.studies.distributed import ChunkRunner
from nmr_sim.studies.fleet import OWN_SERVER, SIMPLE, cross_talk_problems, run_fleet
from nmr_sim.studies.sweep import main as sweep_main
from nmr_sim.plant import PRESETS, DiffDrivePlant, params_from_preset
from nmr_sim.reference import make_reference
from nmr_sim.studies.process_runner import NodeSpec, ProcessGroup, allocate_domain, node_environment
from nmr_sim.studies.scenario import Scenario
from nmr_sim.studies.tune import build_parser as tune_parser, run as tune_run



class Table:
    def __init__(self):
        self.rows = []
        self.data = {}

    def add(self, section, item, value, unit, ratio=None, baseline='', key=None, **extra):
        self.rows.append((section, item, value, unit, ratio, baseline))
        self.data[key or f'{section}/{item}'] = {'value': value, 'unit': unit, 'ratio': ratio,
                                                 'baseline': baseline, **extra}
        print(f'  {section:<15} {item:<44} {_fmt(value):>12} {unit}', file=sys.stderr, flush=True)

    def print(self, header):
        print(header)
        widths = (15, 46, 12, 16, 9)
        line = '-' * (sum(widths) + 30)
        print(line)
        print(f'{"section":<15} {"item":<46} {"value":>12} {"unit":<16} {"ratio":>9}  baseline')
        print(line)
        for section, item, value, unit, ratio, baseline in self.rows:
            r = '' if ratio is None else f'{ratio:.3g} x'
            print(f'{section:<15} {item:<46} {_fmt(value):>12} {unit:<16} {r:>9}  {baseline}')
        print(line)


def _fmt(value):
    if isinstance(value, str):
        return value
    if value is None or not np.isfinite(value):
        return 'n/a'
    if abs(value) >= 1e6:
        return f'{value / 1e6:.2f} M'
    if abs(value) >= 100:
        return f'{value:,.0f}'
    return f'{value:.3g}'


def best_of(fn, number, repeat=5):
    """Lowest mean seconds per call over ``repeat`` rounds (the least disturbed one)."""
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


# ---------------------------------------------------------------- cores
def bench_controllers(t: Table, quick: bool):
    state = RobotState(0.01, -0.02, 0.03, 0.9, 0.95)
    reference = ReferenceSample(0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0)
    setpoint = ReferenceSample(0.5, 0.3, 0.2)
    times = {}
    for name in law_names():
        law = law_class(name)()
        law.reset()
        ref = setpoint if name == 'smc_stabilizer' else reference
        clock = [0.0]

        def step(law=law, ref=ref):
            clock[0] += 0.01
            law.compute(clock[0], state, ref)
        times[name] = best_of(step, 500 if quick else 2000)
    base = times['geometric_tracker']
    for name, value in times.items():
        t.add('controller', f'{name} compute', value * 1e6, 'us/step', value / base, 'geometric_tracker')


def bench_plants(t: Table, quick: bool):
    times = {}
    for preset in PRESETS:
        plant = DiffDrivePlant(params_from_preset(preset))
        commands = [VelocityCommand(0.5 + 0.1 * np.sin(k), 0.3 * np.cos(k)) for k in range(64)]
        i = [0]

        def step(plant=plant):
            i[0] += 1
            plant.step(commands[i[0] & 63], 0.01)
        times[preset] = best_of(step, 100 if quick else 300)
    for preset, value in times.items():
        substeps = '' if preset in ('ideal', 'paper_deadband') else ' (10 substeps)'
        t.add('plant', f'{preset} step, dt 10 ms{substeps}', value * 1e6, 'us/step', value / times['ideal'], 'ideal')


def bench_batch(t: Table, quick: bool):
    """Closed-loop throughput of every batch law on the MART path (mart_like, one substep per
    10 ms step, streamed summaries), against the same law's per-step core loop."""
    reference = make_reference('mart')
    params = params_from_preset('mart_like', max_substep=0.01)
    sizes = (1000,) if quick else (1000, 10000)
    for name in BATCH_LAWS:
        duration = 3.0 if quick else 5.0
        single = law_class(name)()
        started = time.perf_counter()
        run_closed_loop(single, DiffDrivePlant(params), reference, duration)
        base = round(duration / 0.01) / (time.perf_counter() - started)
        t.add('batch', f'{name}: per-step core loop, 1 robot', base, 'robot-steps/s', 1.0, 'itself')
        for n in sizes:
            d = duration if n <= 1000 else duration / 2
            pose = np.random.default_rng(0).uniform(-0.05, 0.05, (n, 3))
            best = float('inf')
            for _ in range(2):   # the better of two: the first also warms caches and allocators
                plant, law = BatchPlant(params, n, pose), batch_law(name, n)
                started = time.perf_counter()
                summarise_batch(law, plant, reference, d)
                best = min(best, time.perf_counter() - started)
            rate = n * round(d / 0.01) / best
            t.add('batch', f'  N = {n:,} robots', rate, 'robot-steps/s', rate / base, 'per-step core loop',
                  key=f'batch/{name}/{n}', target='>= 5 M robot-steps/s')


def bench_monte_carlo(t: Table, quick: bool):
    runs = 1000
    mc = monte_carlo(runs=runs, duration=None if not quick else 10.0)
    for name, d in mc['controllers'].items():
        q = d['max_error_m']
        t.add('monte carlo', f'{name}: {runs} MART runs x {mc["duration_s"]:g} s, wall', d['wall_s'], 's',
              d['wall_s'] / 1.0, 'target 1 s', key=f'monte_carlo/{name}', detail=d)
        t.add('monte carlo', '  max error p50 / p95 / p99',
              f'{q["p50"] * 1000:.1f}/{q["p95"] * 1000:.1f}/{q["p99"] * 1000:.1f}', 'mm')
        s = d['share_below_1cm']
        t.add('monte carlo', '  time below 1 cm p5 / p50 / p95',
              f'{100 * s["p5"]:.0f}/{100 * s["p50"]:.0f}/{100 * s["p95"]:.0f}', '%')
    return mc


def _sweep_wall(args, out: Path) -> float:
    """Seconds the sweep's chunks took (its own ``wall_s``: no cluster start-up, no file writing)."""
    with contextlib.redirect_stdout(io.StringIO()):
        if sweep_main(args + ['--out', str(out), '--quiet', '--no-plots']) != 0:
            raise NmrError('the benchmark sweep failed')
    return json.loads((out / 'results.json').read_text())['wall_s']


def bench_distributed(t: Table, work: Path, quick: bool):
    """Monte Carlo and a sweep in one process against ``--workers 2`` (a LocalCluster, warm: started
    before the clock and reused, as a --scheduler cluster or an iterative study reuses it), for a
    study of about 1 s and one of about 10 s in one process; best of 3 (the 10 s study: of 2; quick:
    the small study, once), alternating; the cluster's start-up separately. The speed-up grows with
    the study: each chunk pays the batch step's fixed cost (its Python and numpy calls) in full."""
    law = ['geometric_tracker']
    duration = 10.0 if quick else 30.0
    studies = ((2000, 1),) if quick else ((4000, 3), (40000, 2))
    load = os.getloadavg()
    started = time.perf_counter()
    with ChunkRunner(workers=2) as runner:
        start_up = time.perf_counter() - started
        # warm-up: every worker imports the simulator (a cluster that is reused has done so)
        monte_carlo(runs=1000, controllers=law, duration=0.5, settle_time=0.0, runner=runner, chunk_size=500)
        for runs, repeat in studies:
            args = ['--random', str(runs), '--vary', 'k_x=1:8', '--vary', 'deadband_linear=0:0.05',
                    '--vary', 'wheel_speed_noise=0.01:0.1', '--trajectory', 'mart', '--preset', 'mart_like',
                    '--controllers', law[0], '--duration', f'{duration:g}', '--window', '5']
            times = {k: [] for k in ('mc1', 'mc2', 'sw1', 'sw2', 'cpu1', 'cpu2')}
            for _ in range(repeat):
                cpu = time.process_time()
                times['mc1'].append(monte_carlo(runs=runs, controllers=law,
                                                duration=duration)['execution']['wall_s'])
                times['cpu1'].append(time.process_time() - cpu)
                e = monte_carlo(runs=runs, controllers=law, duration=duration, runner=runner)['execution']
                times['mc2'].append(e['wall_s'])
                times['cpu2'].append(max(e['chunk_cpu_s']))   # one chunk per worker
                times['sw1'].append(_sweep_wall(args, work / 'sweep1'))
                times['sw2'].append(_sweep_wall(args + ['--scheduler', runner.address], work / 'sweep2'))
            best = {k: min(v) for k, v in times.items()}
            detail = {'times_s': times, 'start_up_s': start_up, 'load_average_before': load,
                      'load_average_after': os.getloadavg()}
            label = f'{runs:,} MART runs ({law[0]}, {duration:g} s)'
            t.add('dask', f'Monte Carlo {label}: 1 process', best['mc1'], 's', 1.0, 'itself', detail=detail)
            t.add('dask', '  --workers 2 (warm LocalCluster)', best['mc2'], 's', best['mc1'] / best['mc2'],
                  '1 process (speed-up)', key=f'dask/monte_carlo/{runs}', target='>= 1.8 x')
            t.add('dask', '  CPU s: 1 process / the busier worker', f'{best["cpu1"]:.2f}/{best["cpu2"]:.2f}', 's',
                  best['cpu1'] / best['cpu2'], 'the speed-up CPU time allows')
            t.add('dask', f'sweep, {runs:,} random points: 1 process', best['sw1'], 's', 1.0, 'itself')
            t.add('dask', '  --workers 2 (warm LocalCluster)', best['sw2'], 's', best['sw1'] / best['sw2'],
                  '1 process (speed-up)', key=f'dask/sweep/{runs}', target='>= 1.8 x')
    t.add('dask', 'LocalCluster start-up (2 workers)', start_up, 's', None, '')
    t.add('dask', 'load average before / after', f'{load[0]:.2f}/{os.getloadavg()[0]:.2f}', '')


def bench_tune(t: Table, work: Path, evaluations: int):
    """``tune`` of every batch law on harsh + MART: speed and default vs tuned (its table on stderr)."""
    records = {}
    for name in BATCH_LAWS:
        argv = ['--preset', 'harsh', '--controller', name, '--trajectory', 'mart', '--evaluations',
                str(evaluations), '-o', str(work / f'tune_{name}.yaml'), '--quiet']
        with contextlib.redirect_stdout(sys.stderr):
            record = tune_run(tune_parser().parse_args(argv))
        records[name] = record
        rate = record['evaluations_per_cpu_s']
        item = f'{name}: {record["evaluations"]} evaluations x {record["settings"]["draws"]} draws'
        t.add('tune', item, rate, 'evaluations/CPU s', (1000 / rate) / 600.0, '1,000 evaluations / 10 min',
              key=f'tune/{name}')
        for error in ('odometry', 'truth'):
            default, tuned = (max(record['figures'][k][error]['max']) for k in ('default', 'tuned'))
            t.add('tune', f'  worst max {error} error, default / tuned', f'{1000 * default:.1f}/{1000 * tuned:.1f}',
                  'mm', default / tuned, 'default / tuned', key=f'tune/{name}/{error}')
    return records


# ---------------------------------------------------------------- DDS
def bench_lockstep(t: Table, work: Path, quick: bool):
    duration = 20.0 if quick else 40.0
    # baseline: the minimal two-process pair (bench/minimal_pair.py), before and after the chain
    with allocate_domain() as domain:
        env = {**os.environ, **node_environment(domain)}
        pair_steps = 2000 if quick else 4000
        floor = [minimal_pair.measure(pair_steps, 'events', env)]
        base = Scenario(controller='geometric_tracker', trajectory='circle', preset='paper_deadband',
                        lockstep=True, rate=100.0, duration=duration)
        result = run_fleet(1, base, domain, work / 'lockstep', timeout=300.0)
        # a short run too: the CPU difference per step is the steady cost, start-up excluded
        short = run_fleet(1, dataclasses.replace(base, duration=duration / 4), domain, work / 'lockstep_short',
                          timeout=300.0)
        floor.append(minimal_pair.measure(pair_steps, 'events', env))
        single = minimal_pair.measure(pair_steps, 'single', env)
    pair = float(np.mean(floor))
    r = result['robots'][0]['rate']
    steps = round(duration * 100) - round(duration / 4 * 100)
    long_cpu, short_cpu = result['robots'][0]['cpu_s'], short['robots'][0]['cpu_s']
    per_step = {name: (long_cpu[name] - short_cpu.get(name, 0.0)) / steps * 1e3 for name in long_cpu}
    chain = sum(v for name, v in per_step.items() if name != 'recorder')
    t.add('lockstep DDS', 'minimal pair (odom + clock / cmd_vel), EventsExecutor', pair, 'steps/s', None,
          f'runs before and after the chain: {floor[0]:.0f}, {floor[1]:.0f}')
    t.add('lockstep DDS', '  the same pair, SingleThreadedExecutor', single, 'steps/s', single / pair, 'pair, events')
    t.add('lockstep DDS', f'1 robot, {r["messages"]} steps, 4 processes, every step recorded', r['steps_per_s'],
          'steps/s', r['steps_per_s'] / pair, 'minimal pair', detail=r)
    t.add('lockstep DDS', '  x real time (100 Hz control)', r['steps_per_s'] / 100.0, 'x', None, '')
    for name, v in per_step.items():
        t.add('lockstep DDS', f'  CPU per step: {name}', v, 'ms', None, '', detail=per_step)
    t.add('lockstep DDS', '  implied by CPU: 1 / (plant+ref+controller)', 1e3 / chain if chain > 0 else float('nan'),
          'steps/s', r['steps_per_s'] / (1e3 / chain) if chain > 0 else None, 'measured / implied')
    t.add('lockstep DDS', '  recorded steps / simulated steps',
          result['robots'][0]['ground_truth_steps'] / (round(duration * 100) + 1), '1')
    return r['steps_per_s']


def _arrival_gaps_ms(bag: Path, topic: str) -> np.ndarray:
    """Gaps between the recorder's log times of ``topic`` (ms): when each message arrived."""
    return np.diff(np.array([m.timestamp_ns for m in read_messages(bag, [topic])], float)) * 1e-6


def bench_play_pacing(t: Table, work: Path, quick: bool):
    """A 100 Hz real-time run, then its bag played into a recorder: arrival gaps live vs played."""
    _real_time_run(100.0, 8.0 if quick else 15.0, work / 'pace_live')
    live_bag = next((work / 'pace_live').rglob('metadata.yaml')).parent
    topic = '/robot1/ground_truth'
    played_bag = work / 'pace_played'
    with allocate_domain() as domain, ProcessGroup(domain, work / 'pace_logs') as group:
        group.start(NodeSpec('nmr_msgs_util', 'record', 'recorder', arguments=('-o', str(played_bag), topic)))
        player = group.start(NodeSpec('nmr_msgs_util', 'play', 'player', arguments=(
            str(live_bag), '--topics', topic, '--wait-for-subscribers', '1', '--wait-timeout', '60')))
        if player.wait(120) != 0:
            raise NmrError('play failed: ' + group.log('player')[-300:])
        group.stop('recorder')
    live, played = _arrival_gaps_ms(live_bag, topic), _arrival_gaps_ms(played_bag, topic)
    detail = {name: {'n': len(g), 'std_ms': float(g.std()), 'p1_ms': float(np.percentile(g, 1)),
                     'p99_ms': float(np.percentile(g, 99)), 'under_1ms': int(np.sum(g < 1.0))}
              for name, g in (('live', live), ('played', played))}
    t.add('play pacing', '100 Hz arrival gap std, live', detail['live']['std_ms'], 'ms', None, '', detail=detail)
    t.add('play pacing', '100 Hz arrival gap std, played', detail['played']['std_ms'], 'ms',
          detail['played']['std_ms'] / detail['live']['std_ms'], 'played / live')
    t.add('play pacing', 'gaps under 1 ms (bursts), live / played',
          f'{detail["live"]["under_1ms"]}/{detail["played"]["under_1ms"]}', f'of {len(live)}/{len(played)}')


def _real_time_run(rate: float, duration: float, work: Path):
    base = Scenario(controller='geometric_tracker', trajectory='circle', preset='paper_deadband',
                    lockstep=False, rate=rate, duration=duration)
    with allocate_domain() as domain:
        result = run_fleet(1, base, domain, work, timeout=120.0)
    # the plant's own count: periods a late tick published after their time (none is dropped)
    done = re.search(r'in (\d+) periods \((\d+) published late',
                     (work / 'logs' / 'robot1' / 'diff_drive_sim.log').read_text())
    bag = Path(result['robots'][0]['bag'])
    log_ns, stamp_ns = [], []
    for m in read_messages(bag, ['/robot1/ground_truth']):
        log_ns.append(m.timestamp_ns)
        s = m.message.header.stamp
        stamp_ns.append(s.sec * 1_000_000_000 + s.nanosec)
    log_ns, stamp_ns = np.array(log_ns, float), np.array(stamp_ns, float)
    latency = (log_ns - stamp_ns) * 1e-6                    # ms from a period's time to the bag
    log_ns, stamp_ns = np.sort(log_ns), np.sort(stamp_ns)
    period = 1e9 / rate
    at_sub = np.abs(np.diff(log_ns) - period) * 1e-6       # ms
    span = (stamp_ns[-1] - stamp_ns[0]) * 1e-9
    expected = span * rate + 1
    missed = int(round(expected - len(stamp_ns)))
    late = int(np.sum(np.diff(stamp_ns) > 1.5 * period))
    return {'rate_hz': rate, 'samples': len(stamp_ns), 'missed': max(missed, 0), 'late_periods': late,
            'plant_periods': int(done.group(1)) if done else None,
            'plant_late': int(done.group(2)) if done else None,
            'sub_p50_ms': float(np.percentile(at_sub, 50)), 'sub_p99_ms': float(np.percentile(at_sub, 99)),
            'sub_max_ms': float(at_sub.max()), 'latency_p50_ms': float(np.percentile(latency, 50)),
            'latency_p99_ms': float(np.percentile(latency, 99)), 'latency_max_ms': float(latency.max())}


LATE_SHARE = 0.01   # periods published late that a rate may have and still count as kept up


def bench_real_time(t: Table, work: Path, quick: bool):
    """The plant's timer at 100 Hz and faster: periods missing from the bag or more than 1.5
    periods apart by stamp (each period is published, late when its tick was: none should be),
    the periods published late and the delay from a period's time to the bag. The highest rate
    is the fastest with none missed and at most ``LATE_SHARE`` published late (a plant that falls
    behind publishes every period too, ever later: 1,000 Hz here, 4-40 % late)."""
    j = _real_time_run(100.0, 8.0 if quick else 15.0, work / 'rt100')
    t.add('real time', '100 Hz period jitter p50, at subscriber', j['sub_p50_ms'], 'ms', j['sub_p50_ms'] / 10.0,
          'period 10 ms', detail=j)
    t.add('real time', '100 Hz period jitter p99, at subscriber', j['sub_p99_ms'], 'ms', j['sub_p99_ms'] / 10.0,
          'period 10 ms')
    t.add('real time', '100 Hz period to bag p50 / p99 / max', f'{j["latency_p50_ms"]:.2f}/{j["latency_p99_ms"]:.2f}/'
          f'{j["latency_max_ms"]:.1f}', 'ms')
    t.add('real time', '100 Hz missed / late (> 1.5 T) periods', f'{j["missed"]}/{j["late_periods"]}',
          f'of {j["samples"]}')
    best = 100.0
    for rate in ((250.0, 500.0) if quick else (250.0, 500.0, 1000.0)):
        r = _real_time_run(rate, 5.0, work / f'rt{int(rate)}')
        # every period in the bag, and the plant keeping up: at most LATE_SHARE of them late
        ok = r['missed'] == 0 and r['late_periods'] == 0 and (r['plant_late'] or 0) <= LATE_SHARE * r['plant_periods']
        t.add('real time', f'{rate:.0f} Hz: missed / late periods', f'{r["missed"]}/{r["late_periods"]}',
              f'of {r["samples"]}' + ('' if ok else ' FAIL'), detail=r)
        t.add('real time', f'  {rate:.0f} Hz: periods published late (tick behind)', r['plant_late'] or 0,
              f'of {r["plant_periods"]}')
        t.add('real time', f'  {rate:.0f} Hz: period to bag p50 / p99 / max',
              f'{r["latency_p50_ms"]:.2f}/{r["latency_p99_ms"]:.2f}/{r["latency_max_ms"]:.1f}', 'ms')
        if not ok:
            break
        best = rate
    t.add('real time', 'highest rate kept up, no period missed (tried)', best, 'Hz', best / 100.0, '100 Hz')


def _guarded(t: Table, section: str, run) -> None:
    """Run one DDS section; a failure becomes a table row instead of ending the benchmark."""
    try:
        run()
    except (NmrError, OSError, ValueError) as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        t.add(section, 'FAILED: ' + first[:44], float('nan'), '', None, str(exc)[-200:].replace('\n', ' '))


def bench_fleet(t: Table, work: Path, sizes, duration: float, base=None, discovery: str = OWN_SERVER):
    """N robots through the fleet's own discovery server (or ``discovery``), each figure with
    its ratio to N = 1 of the same run (``base``: its row, else the first size's); the fleet's
    CPU per step and what it gives on free cores (other users' load does not count in it);
    memory, UDP traffic and the load average."""
    scaling = []
    for n in sizes:
        scenario = Scenario(controller='geometric_tracker', trajectory='circle', preset='paper_deadband',
                            lockstep=True, rate=100.0, duration=duration)
        # N = 1 steps for well under a second: the fastest of 3 runs is the baseline (one run had
        # given 722 steps/s where others gave 1,200-1,300, and every ratio of that bench with it)
        results = []
        for attempt in range(3 if n == 1 else 1):
            with allocate_domain() as domain:
                results.append(run_fleet(n, scenario, domain, work / f'fleet{n}_{attempt}', timeout=120.0 + 30.0 * n,
                                         discovery=discovery))
        result = max(results, key=lambda r: r['aggregate_steps_per_s'])
        problems = [p for r in results for p in cross_talk_problems(r)]
        agg, cpu_bound = result['aggregate_steps_per_s'], result['cpu_bound_steps_per_s']
        row = {'robots': n, 'processes': result['processes'], 'discovery': result['discovery'],
               'runs_steps_per_s': [r['aggregate_steps_per_s'] for r in results],
               'aggregate_steps_per_s': agg, 'span_steps_per_s': result['span_steps_per_s'],
               'stepping_s': result['stepping_s'], 'cpu_ms_per_step': result['cpu_ms_per_step'],
               'cpu_bound_steps_per_s': cpu_bound, 'per_robot_mean': result['per_robot_steps_per_s_mean'],
               'per_robot_min': result['per_robot_steps_per_s_min'], 'wall_s': result['wall_s'],
               'first_step_after_s': result['first_step_after_s'],
               'wave_first_step_spread_s': result['wave_first_step_spread_s'], 'cross_talk': problems,
               'plants_stopped_after_done': result['plants_stopped_after_done'],
               **{k: result[k] for k in ('cpu_s_by_process', 'peak_pss_mb', 'min_mem_available_mb',
                                         'host_busy_cores', 'udp', 'load_average_start', 'load_average_end')}}
        scaling.append(row)
        base = base or row
        how = 'server' if result['discovery']['ROS_DISCOVERY_SERVER'] else 'simple'
        t.add('fleet', f'N = {n:>2} ({result["processes"]} processes, {how}), all robots stepping', agg, 'steps/s',
              agg / base['aggregate_steps_per_s'], 'N = 1', target='>= 0.5 x at N = 20')
        t.add('fleet', f'N = {n:>2}, first to last step ({result["waves"]} wave(s), start-up of later waves in it)',
              result['span_steps_per_s'], 'steps/s', result['span_steps_per_s'] / base['span_steps_per_s'], 'N = 1')
        t.add('fleet', f'N = {n:>2}, CPU {result["cpu_ms_per_step"]:.1f} ms/step: on free cores', cpu_bound, 'steps/s',
              cpu_bound / base['cpu_bound_steps_per_s'], 'N = 1')
        t.add('fleet', f'N = {n:>2}, per robot (mean / min)',
              f'{result["per_robot_steps_per_s_mean"]:.0f}/{result["per_robot_steps_per_s_min"]:.0f}', 'steps/s')
        stopped = len(result['plants_stopped_after_done'])
        t.add('fleet', f'N = {n:>2}, cross-talk / wall incl. start-up / hung plants',
              f'{"none" if not problems else len(problems)} / {result["wall_s"]:.0f} s / {stopped}', '')
        t.add('fleet', f'N = {n:>2}, first step after / first to last robot stepping per wave',
              f'{result["first_step_after_s"]:.0f} s / '
              + ', '.join(f'{s:.1f}' for s in result['wave_first_step_spread_s']) + ' s', '')
        t.add('fleet', f'N = {n:>2}, peak PSS / UDP datagrams / load avg',
              f'{result["peak_pss_mb"]:.0f} MB / {result["udp"]["OutDatagrams"] / 1e3:.0f} k / '
              f'{result["load_average_start"][0]:.1f}', '')
    return scaling


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--quick', action='store_true', help='reduced set, about a minute')
    parser.add_argument('--no-dds', action='store_true', help='cores and batch only (no node processes)')
    parser.add_argument('--no-dask', action='store_true', help='skip the dask section (one process vs --workers 2)')
    parser.add_argument('--only-dask', action='store_true', help='the dask section alone')
    parser.add_argument('--fleet', default=None, help='comma-separated fleet sizes (default 1,5,10,20; quick 1,3; '
                        'add 50 for 201 processes); every size through its own Fast DDS discovery server')
    parser.add_argument('--fleet-duration', type=float, default=None, help='simulated s per fleet robot')
    parser.add_argument('--fleet-simple-discovery', action='store_true',
                        help='fleets with simple discovery instead of a discovery server (the comparison)')
    parser.add_argument('--no-tune', action='store_true', help='skip the tune section (about 16 CPU minutes)')
    parser.add_argument('--tune-evaluations', type=int, default=1000, help='candidate evaluations per law in the tune section')
    parser.add_argument('--json', default=None, help='also write all figures to this JSON file')
    parser.add_argument('--keep', default=None, help='keep bags and logs in this directory')
    opts = parser.parse_args(argv)
    sizes = [int(n) for n in (opts.fleet or ('1,3' if opts.quick else '1,5,10,20')).split(',')]
    fleet_duration = opts.fleet_duration or (5.0 if opts.quick else 6.0)
    cores = os.cpu_count()
    try:
        affinity = len(os.sched_getaffinity(0))
    except AttributeError:
        affinity = cores
    load = os.getloadavg()
    t = Table()
    started = time.monotonic()
    work = Path(opts.keep) if opts.keep else Path(tempfile.mkdtemp(prefix='nmr_bench_'))
    work.mkdir(parents=True, exist_ok=True)
    extra = {}
    try:
        print('running benchmarks ...', file=sys.stderr)
        if not opts.only_dask:
            bench_controllers(t, opts.quick)
            bench_plants(t, opts.quick)
            bench_batch(t, opts.quick)
            extra['monte_carlo'] = bench_monte_carlo(t, opts.quick)
            if not (opts.quick or opts.no_tune):
                extra['tune'] = bench_tune(t, work, opts.tune_evaluations)
        if not opts.no_dask:
            _guarded(t, 'dask', lambda: bench_distributed(t, work, opts.quick))
        if not opts.no_dds and not opts.only_dask:
            for section, run in (('lockstep DDS', lambda: bench_lockstep(t, work, opts.quick)),
                                 ('real time', lambda: bench_real_time(t, work, opts.quick)),
                                 ('play pacing', lambda: bench_play_pacing(t, work, opts.quick))):
                _guarded(t, section, run)
            extra['fleet'] = []
            for n in sizes:
                _guarded(t, 'fleet', lambda n=n: extra['fleet'].extend(
                    bench_fleet(t, work, [n], fleet_duration, base=(extra['fleet'] or [None])[0],
                                discovery=SIMPLE if opts.fleet_simple_discovery else OWN_SERVER)))
    finally:
        if not opts.keep:
            shutil.rmtree(work, ignore_errors=True)
    header = (f'nmr benchmarks: {cores} CPU cores ({affinity} usable), load average at start '
              f'{load[0]:.1f}/{load[1]:.1f}/{load[2]:.1f}, total {time.monotonic() - started:.0f} s'
              f'{" (--quick)" if opts.quick else ""}; wall-clock figures, noisy on a shared machine')
    t.print(header)
    if opts.json:
        Path(opts.json).write_text(json.dumps({'header': header, 'figures': t.data, **extra}, indent=1,
                                              default=float) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
