"""``make tune-demo``: from a robot's bag to tuned gains, on the suite's own ``harsh`` plant.

The workflow a user runs on a real robot, with the simulated ``harsh`` robot
(underdamped PI wheel loop, torque saturation, stick-slip friction, deadband,
slip, miscalibrated odometry, noise) standing in for it:

1. **excite**: ``diff_drive_sim`` (harsh, lockstep) driven by ``excite --lockstep``
   for ``--excite-duration`` s, recorded to a bag;
2. **identify**: that bag -> ``plant.yaml`` (+ ``plant.uncertainty.json``);
3. **tune**: every batch law on ``plant.yaml`` along the MART path -> ``gains_<law>.yaml``;
4. **verify** over DDS in lockstep on the harsh plant, MART path: every law with its
   default gains and with ``--params-file gains_<law>.yaml``, each run recorded;
5. **report** from those bags: the error each controller can measure (its own
   ``tracking_error``: odometry against the reference, the pose sensor for the HGO
   tracker) and the true error (ground truth), max after ``--settle-time`` s,
   default vs tuned.

Each step is the suite's own command line, printed before it runs. Outputs in
``--out``: the bags, the parameters files, ``report.json`` and ``report.txt``.
"""
from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
from pathlib import Path
from typing import Dict, List, Optional, Sequence

import numpy as np

from nmr_msgs_util.bag_io import read_messages
from nmr_msgs_util.conversions import NS_PER_S, stamp_to_ns
from nmr_msgs_util.errors import NmrError
from nmr_msgs_util.metrics import tracking_metrics
from nmr_msgs_util.series import load_run
from nmr_sim.batch import BATCH_LAWS
from nmr_sim.plant import params_from_preset
from nmr_sim.reference import make_reference
from nmr_sim.studies.demo import fresh_bag_dir, run_scenario
from nmr_sim.studies.process_runner import NodeSpec, ProcessGroup, allocate_domain, executable_path
from nmr_sim.studies.scenario import Scenario

PRESET = 'harsh'
MART_DURATION = float(make_reference('mart').duration)   # s: the whole figure path


def _command(args: List[str], log: Path) -> None:
    """Run one of the suite's command-line tools, printing it first; NmrError if it fails."""
    print('$ ' + ' '.join(args), flush=True)
    with open(log, 'w') as out:
        code = subprocess.run(args, stdout=out, stderr=subprocess.STDOUT).returncode
    if code != 0:
        raise NmrError(f'{Path(args[0]).name} failed (code {code}):\n' + log.read_text()[-2000:])


def excite_plant(out: Path, duration: float, domain: int) -> Path:
    """Step 1: the harsh plant in lockstep, driven and recorded by excite."""
    bag = out / 'excite'
    fresh_bag_dir(bag)
    plant = NodeSpec('nmr_sim', 'diff_drive_sim', 'diff_drive_sim',
                     {'preset': PRESET, 'time_mode': 'lockstep', 'duration': duration})
    excite = [str(executable_path('nmr_sim', 'excite')), '--lockstep', '--duration', f'{duration:g}', '-o', str(bag)]
    print(f'$ ros2 run nmr_sim diff_drive_sim --ros-args -p preset:={PRESET} -p time_mode:=lockstep '
          f'-p duration:={duration:g} &', flush=True)
    with ProcessGroup(domain, out / 'logs' / 'excite') as group:
        group.start(plant)
        print('$ ' + ' '.join(excite), flush=True)
        code = subprocess.run(excite, env=group.env, stdout=open(group.log_dir / 'excite.log', 'w'),
                              stderr=subprocess.STDOUT, timeout=30 * duration + 120).returncode
        codes = group.stop_all()
    if code != 0 or codes['diff_drive_sim'] != 0:
        raise NmrError(f'excite exited {code}, the plant {codes["diff_drive_sim"]}; logs in {group.log_dir}')
    return bag


def geometry_arguments(p) -> List[str]:
    """What identify cannot see in a bag and a user reads off the robot: radius, track, inertia, motor limit."""
    return ['--wheel-radius', f'{p.wheel_radius:g}', '--track-width', f'{p.track_width:g}',
            '--wheel-inertia', f'{p.wheel_inertia:g}', '--max-wheel-speed', f'{p.max_wheel_speed:g}']


def identify_and_tune(out: Path, bag: Path, laws: Sequence[str], evaluations: int, draws: int) -> Dict[str, Path]:
    """Steps 2 and 3: plant.yaml from the bag, then gains_<law>.yaml per law."""
    plant = out / 'plant.yaml'
    _command([str(executable_path('nmr_sim', 'identify')), str(bag), '-o', str(plant), '--report',
              str(out / 'identify_report'), *geometry_arguments(params_from_preset(PRESET))], out / 'identify.log')
    gains = {}
    for law in laws:
        gains[law] = out / f'gains_{law}.yaml'
        _command([str(executable_path('nmr_sim', 'tune')), '--plant', str(plant), '--controller', law,
                  '--trajectory', 'mart', '--evaluations', str(evaluations), '--draws', str(draws), '--quiet',
                  '-o', str(gains[law]), '--json', str(out / f'tune_{law}.json')], out / f'tune_{law}.log')
    return gains


def measured_error(bag: Path, settle: float) -> np.ndarray:
    """|p - p_ref| (m) of the controller's own ``tracking_error`` (what it measures: odometry, or
    the pose sensor of the HGO tracker) stamped ``settle`` s or more after the reference's start."""
    stamps, errors, start = [], [], None
    for m in read_messages(bag, ['/tracking_error', '/reference']):
        t = stamp_to_ns(m.message.header.stamp) / NS_PER_S
        if m.topic == '/reference':
            start = t if start is None else min(start, t)
        else:
            stamps.append(t)
            errors.append(math.hypot(m.message.vector.x, m.message.vector.y))
    if start is None or not errors:
        raise NmrError(f'{bag}: no reference or tracking_error messages')
    errors = np.array(errors)[np.array(stamps) - start >= settle]
    if not len(errors):
        raise NmrError(f'{bag}: no tracking_error after the settle time')
    return errors


def verify(out: Path, gains: Dict[str, Path], settle: float, domain: int) -> Dict[str, Dict[str, float]]:
    """Steps 4 and 5: each law, default and tuned, over DDS in lockstep on harsh; figures from the bags."""
    figures: Dict[str, Dict[str, float]] = {}
    for law, path in gains.items():
        for kind, params_file in (('default', None), ('tuned', path)):
            bag = out / 'runs' / f'{law}_{kind}'
            fresh_bag_dir(bag)
            scenario = Scenario(controller=law, trajectory='mart', preset=PRESET, lockstep=True,
                                duration=MART_DURATION, bag=str(bag),
                                controller_params_file=str(params_file) if params_file else None)
            print(f'$ ros2 launch nmr_sim closed_loop.launch.py controller:={law} trajectory:=mart '
                  f'preset:={PRESET} lockstep:=true bag:={bag}'
                  + (f'  # controller --params-file {params_file}' if params_file else ''), flush=True)
            run_scenario(scenario, domain, out / 'logs' / bag.name, timeout=900.0)
            measured = measured_error(bag, settle)
            truth = tracking_metrics(load_run(bag), settle_time=settle)
            figures[f'{law}/{kind}'] = {'measured_max_m': float(measured.max()),
                                        'measured_rms_m': float(np.sqrt(np.mean(measured ** 2))),
                                        'true_max_m': truth['max_position_error_m'],
                                        'true_rms_m': truth['rms_position_error_m']}
    return figures


def report(figures: Dict[str, Dict[str, float]], laws: Sequence[str]) -> str:
    """default vs tuned per law (mm), the improvement, and the best tuned law."""
    lines = [f'harsh plant, MART path, lockstep over DDS; max error after the settle time [mm]',
             f'{"law":<18} {"measured default":>17} {"tuned":>8} {"x better":>9}   {"true default":>13} {"tuned":>8}']
    best = min(laws, key=lambda law: figures[f'{law}/tuned']['measured_max_m'])
    for law in laws:
        d, t = figures[f'{law}/default'], figures[f'{law}/tuned']
        lines.append(f'{law:<18} {d["measured_max_m"] * 1e3:17.1f} {t["measured_max_m"] * 1e3:8.1f} '
                     f'{d["measured_max_m"] / t["measured_max_m"]:9.1f}   {d["true_max_m"] * 1e3:13.1f} '
                     f'{t["true_max_m"] * 1e3:8.1f}')
    lines.append(f'best tuned law: {best}, its own tracking error at most '
                 f'{figures[f"{best}/tuned"]["measured_max_m"] * 1e3:.1f} mm (target <= 40 mm)')
    return '\n'.join(lines)


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog='tune_demo', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--out', default='bags/tune_demo', help='directory for bags, parameters files and the report')
    parser.add_argument('--laws', default=','.join(BATCH_LAWS), help='comma-separated batch laws to tune')
    parser.add_argument('--excite-duration', type=float, default=60.0, help='excitation length [s]')
    parser.add_argument('--evaluations', type=int, default=1000, help="tune's candidate evaluations per law")
    parser.add_argument('--draws', type=int, default=8, help="tune's plant draws per candidate")
    parser.add_argument('--settle-time', type=float, default=5.0, help='errors count after this time [s]')
    opts = parser.parse_args(argv)
    laws = [law for law in opts.laws.split(',') if law]
    unknown = sorted(set(laws) - set(BATCH_LAWS))
    if unknown or not laws:
        parser.error(f'--laws: unknown or no batch law {unknown}; batch laws: {", ".join(BATCH_LAWS)}')
    out = Path(opts.out)
    (out / 'logs').mkdir(parents=True, exist_ok=True)
    started = time.monotonic()
    try:
        with allocate_domain() as domain:
            bag = excite_plant(out, opts.excite_duration, domain)
            gains = identify_and_tune(out, bag, laws, opts.evaluations, opts.draws)
            figures = verify(out, gains, opts.settle_time, domain)
    except NmrError as error:
        print(f'error: {error}', file=sys.stderr)
        return 2
    text = report(figures, laws)
    (out / 'report.json').write_text(json.dumps(figures, indent=2) + '\n')
    (out / 'report.txt').write_text(text + '\n')
    print(text)
    print(f'wall {time.monotonic() - started:.0f} s; report in {out}/report.txt')
    return 0


if __name__ == '__main__':
    sys.exit(main())
