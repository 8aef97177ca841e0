"""``identify``: fit a robot's inner velocity loop from rosbag2 bags, write a plant parameters file.

  ros2 run nmr_sim identify BAG [BAG ...] -o plant.yaml [--report DIR]
  ros2 run nmr_sim diff_drive_sim --ros-args --params-file plant.yaml
  ros2 run nmr_sim tune --plant plant.yaml --controller LAW -o gains.yaml

Reads cmd_vel (Twist or TwistStamped) and odometry from each bag (excite bags,
``ros2 bag record`` bags, closed-loop bags; namespaced ones: --odom-topic /
--cmd-topic when a bag holds several) and fits, on the suite's own plant
driven by the recorded commands (``nmr_sim.sysid``): the dead time, the wheel
loop (a first-order lag, or a PI loop, a second-order model, when it fits
better), Coulomb and viscous friction, the deadbands, the acceleration limits,
the odometry's static gains and the wheel-speed noise; from a pose sensor in
the bags (``pose_measurement``, --pose-topic) its noise, against the bag's
ground truth if it has one, else from the sensor's covariance
(``nmr_sim.sysid.pose_noise``; what the HGO tracker is tuned against). Several
bags are one joint fit. The wheel radius, track width, wheel inertia and motor limit are
not identifiable from command -> odometry: give them (--wheel-radius ...).

Writes -o FILE (``preset: ideal`` plus every PlantParams field, a ROS 2
parameters file for diff_drive_sim and tune), its sibling
``<stem>.uncertainty.json`` (each fitted field's value and std, R^2 and RMS
per axis; tune draws plants from it) and with --report DIR the plots of
measured vs simulated v and omega with the residuals, and the summary.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path
from typing import Optional, Sequence

from nmr_msgs_util.errors import NmrError, one_line
from nmr_msgs_util.params_file import write_parameters
from nmr_sim.plant import PlantParams, params_from_preset
from nmr_sim.studies.cli import OneLineErrorParser
from nmr_sim.studies.identify_report import plot_fits, summary, write_uncertainty
from nmr_sim.sysid.identify import identify
from nmr_sim.sysid.pose_noise import pooled, read_pose_noise
from nmr_sim.sysid.records import read_record

DEFAULTS = PlantParams()


def build_parser() -> argparse.ArgumentParser:
    p = OneLineErrorParser(prog='identify', description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('bags', nargs='+', metavar='BAG', help='rosbag2 bag directories (one joint fit)')
    p.add_argument('-o', '--output', required=True, metavar='FILE', help='plant parameters file to write (YAML)')
    p.add_argument('--report', metavar='DIR', help='also write plots and the summary to DIR')
    p.add_argument('--odom-topic', metavar='TOPIC', help='odometry topic (default: the Odometry topic named odom)')
    p.add_argument('--cmd-topic', metavar='TOPIC', help='command topic (default: the Twist[Stamped] topic named cmd_vel)')
    p.add_argument('--pose-topic', metavar='TOPIC',
                   help='pose sensor topic (default: the PoseWithCovarianceStamped topic named pose_measurement, if any)')
    p.add_argument('--wheel-radius', type=float, default=DEFAULTS.wheel_radius, metavar='M',
                   help=f'wheel radius r, m (default {DEFAULTS.wheel_radius})')
    p.add_argument('--track-width', type=float, default=DEFAULTS.track_width, metavar='M',
                   help=f'track width b, m (default {DEFAULTS.track_width})')
    p.add_argument('--wheel-inertia', type=float, default=DEFAULTS.wheel_inertia, metavar='KG_M2',
                   help=f'inertia per wheel J, kg m^2 (default {DEFAULTS.wheel_inertia}): friction and PI gains scale with it')
    p.add_argument('--max-wheel-speed', type=float, default=0.0, metavar='RAD_S',
                   help='motor limit on |wheel speed|, rad/s (default 0 = off)')
    p.add_argument('--step', type=float, default=0.01, metavar='S',
                   help='substep of the fitted plant and resolution of the dead time, s (default 0.01)')
    p.add_argument('--first-order-only', action='store_true', help='do not try the PI (second-order) loop')
    return p


def base_plant(opts) -> PlantParams:
    """The plant the fit starts from: the user's geometry, inertia, motor limit and substep."""
    try:
        return params_from_preset('ideal', wheel_radius=opts.wheel_radius, track_width=opts.track_width,
                                  wheel_inertia=opts.wheel_inertia, max_wheel_speed=opts.max_wheel_speed,
                                  max_substep=opts.step)
    except ValueError as exc:
        raise NmrError(str(exc)) from None


def run(opts) -> int:
    base = base_plant(opts)
    output = Path(opts.output)
    records = [read_record(bag, opts.odom_topic, opts.cmd_topic) for bag in opts.bags]
    # before the fit (tens of seconds): a wrong --pose-topic fails at once
    pose = pooled([n for n in (read_pose_noise(bag, opts.pose_topic) for bag in opts.bags) if n is not None])
    result = identify(records, base, try_pi=not opts.first_order_only)
    if pose is not None:
        result = dataclasses.replace(result, fields={**result.fields, **pose[0]}, std={**result.std, **pose[1]})
    sources = [str(Path(b)) for b in opts.bags]
    text = summary(result) + '\n' + (pose[2] if pose else
                                     'pose sensor: none in the bags (pose_noise_* stay 0; set them for a pose-feedback law)')
    write_parameters(output, {'preset': 'ideal', **result.fields},
                     f'plant identified by nmr_sim identify from {", ".join(sources)}\n'
                     f'uncertainty: {output.stem}.uncertainty.json')
    uncertainty = write_uncertainty(output.with_name(output.stem + '.uncertainty.json'), result, sources)
    print(text)
    print(f'wrote {output} and {uncertainty}')
    if opts.report:
        report = Path(opts.report)
        plots = plot_fits(result, report)
        (report / 'summary.txt').write_text(text + '\n')
        print(f'report: {len(plots)} plot(s) and summary.txt in {report}')
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = build_parser()
    opts = parser.parse_args(argv)
    try:
        return run(opts)
    except NmrError as exc:
        parser.error(one_line(exc))


if __name__ == '__main__':
    sys.exit(main())
