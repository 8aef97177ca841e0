"""``ros2 run nmr_sim excite -o BAG``: drive a robot with an identification excitation, record it.

The command (steps, chirp, PRBS on v, omega and both at once, within amplitude and
acceleration limits, at rest at both ends) is ``nmr_sim.sysid.excitation``'s; this node
only publishes it on cmd_vel and records cmd_vel, odom, wheel_states, ground_truth and
pose_measurement (those that are published; ``identify`` fits the pose sensor's noise
from it) to a rosbag2 MCAP bag with the suite's recorder (``nmr_msgs_util.record``).
Every command published is written to the bag as it is sent.

Real time (default): waits for an odom publisher and the recorder, then publishes at
--rate on the node's clock against any robot (--twist for a Twist robot).
Lockstep (--lockstep, or use_sim_time with a /clock publisher): answers each odom stamp
with the command of that time, stamped with it, as the controllers do; against
``diff_drive_sim -p time_mode:=lockstep -p duration:=<the same --duration>``.
At the end of the signal, on SIGINT or SIGTERM: a zero command (the robot stops), the bag
closed (metadata written), exit 0. Relative topic names: ``--ros-args -r __ns:=/robot1``.
"""
from __future__ import annotations

import argparse
import faulthandler
import sys
import time
from typing import List, Optional

from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType

from nmr_msgs_util import conversions as conv
from nmr_msgs_util.errors import FatalError, NmrError
from nmr_msgs_util.graph import TypeMismatchWatch, node_of, type_name
from nmr_msgs_util.node_main import ends_run, flush, run, spin, spin_while
from nmr_msgs_util.qos import stream_qos
from nmr_msgs_util.record import Recorder
from nmr_msgs_util.types import VelocityCommand
from nmr_msgs_util.wait_report import WaitReport
from nmr_sim.sysid.excitation import AXES, MIX, SIGNALS, excitation

NS = 1e-9
POLL_S = 0.05          # s, wall-clock period of the start-up checks
DRAIN_S = 0.3          # recording goes on this long after the last command
SETTLE_S = 0.5         # the recorded topics' publishers unchanged this long before the start
ZERO = VelocityCommand(0.0, 0.0)


class ExciteNode(Recorder):
    """Publishes an identification excitation on cmd_vel and records the robot's answer.

    Publishes:  cmd_vel (geometry_msgs/TwistStamped, Twist with --twist)
    Subscribes: odom (nav_msgs/Odometry): waited for; in lockstep each stamp is answered
    Records:    cmd_vel, odom and --topics (default wheel_states, ground_truth, pose_measurement) to --output
    """

    def __init__(self, opts: argparse.Namespace):
        if not 0.0 < opts.rate <= 10000.0:
            raise NmrError(f'--rate {opts.rate} Hz must be in (0, 10000]')
        axes = [a.strip() for a in opts.axes.split(',') if a.strip()]
        try:
            self._excitation = excitation(opts.signal, opts.duration, 1.0 / opts.rate, opts.max_linear,
                                          opts.max_angular, opts.max_linear_accel, opts.max_angular_accel,
                                          axes, opts.seed, opts.hold, opts.rest)
        except ValueError as exc:
            raise NmrError(str(exc)) from None
        if opts.lockstep and opts.twist:
            raise NmrError('--twist: lockstep needs stamped commands (TwistStamped)')
        super().__init__(opts.output, [opts.odom, *opts.topics], None, False, node_name='excite',
                         use_sim_time=opts.lockstep)
        self._opts = opts
        self._msg_type = Twist if opts.twist else TwistStamped
        self._lockstep: Optional[bool] = None        # decided when the inputs are there
        self._cmd_pub = None
        self._last_sent: Optional[VelocityCommand] = None
        self._start_ns: Optional[int] = None           # stamp or clock time of sample 0
        self._pending: Optional[int] = None            # lockstep: the odom stamp to answer
        self._answered: Optional[int] = None
        self.finished = False
        self._odom_sub = self.create_subscription(Odometry, opts.odom, self._on_odom, 10)
        self._waits = WaitReport(lambda text: self.get_logger().info(text))
        self._waiting_since = time.monotonic()
        self._present: tuple = ((), 0.0)   # the recorded topics with a publisher, and since when
        self._watch: Optional[TypeMismatchWatch] = None
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._start_timer = self.create_timer(POLL_S, self._poll, clock=steady)
        self.create_timer(1.0, self._check_types, clock=steady)
        self.get_logger().info(f'{opts.signal} on {",".join(axes)} for {opts.duration} s at {opts.rate} Hz, '
                               f'seed {opts.seed}, recording to {opts.output}')

    # -- start-up ---------------------------------------------------------------
    def _input_blocker(self) -> Optional[str]:
        """What publishing waits for on the input side, or None: odom and the recorder."""
        odom = self._odom_sub.topic_name
        if self.count_publishers(odom) == 0:
            return f'an odom publisher on {odom}'
        present = [t for t in self._topics if self.count_publishers(t) > 0]
        unmatched = [t for t in present if t not in self._recorded or self._recorded[t].get_publisher_count() == 0]
        if self._odom_sub.get_publisher_count() == 0:
            unmatched.insert(0, f'{odom} (excite)')
        if unmatched:
            return f'the recorder to match {", ".join(unmatched)}'
        # a robot's publishers are discovered one by one: one found after the start would miss
        # its first samples (a lockstep plant steps as soon as it is answered)
        now = time.monotonic()
        if tuple(present) != self._present[0]:
            self._present = (tuple(present), now)
        if now - self._present[1] < SETTLE_S:
            return f'the publishers of {", ".join(present)} to settle ({SETTLE_S} s)'
        return None

    def _create_command_publisher(self) -> None:
        topic = self.resolve_topic_name(self._opts.cmd_vel)
        others = sorted(node_of(p) for p in self.get_publishers_info_by_topic(topic))
        if others:
            raise FatalError(f'{", ".join(others)} already publish(es) {topic}: the robot would follow '
                             'both; stop it or remap cmd_vel')
        self._lockstep = self._opts.lockstep or (self.get_parameter('use_sim_time').value
                                                 and self.count_publishers('/clock') > 0)
        self._cmd_pub = self.create_publisher(self._msg_type, self._opts.cmd_vel, stream_qos(self._lockstep, 10))
        self.record_published(self._cmd_pub, type_name(self._msg_type))
        hint = 'run excite with --twist' if self._msg_type is TwistStamped else 'run excite without --twist'
        self._watch = TypeMismatchWatch(self, self._cmd_pub, self._msg_type, hint)
        self.get_logger().info(f'publishing {topic} [{type_name(self._msg_type)}], '
                               f'{"lockstep: answering each odom stamp" if self._lockstep else "real time"}')

    def _blocker(self) -> Optional[str]:
        """What the first command waits for, or None; creates cmd_vel once the inputs are there."""
        if self._cmd_pub is None:
            blocker = self._input_blocker()
            if blocker:
                return blocker
            self._create_command_publisher()
        topic = self._cmd_pub.topic_name
        own = type_name(self._msg_type)
        listed = sum(s.topic_type == own for s in self.get_subscriptions_info_by_topic(topic))
        matched = self._cmd_pub.get_subscription_count()
        if matched == 0 or matched < listed:  # the robot, not only a monitor that came first
            return f'{topic} subscribers to match ({matched} of {max(listed, 1)})'
        if self._lockstep and self._pending is None:
            return f'the first odom stamp on {self._odom_sub.topic_name}'
        return None

    def _check_types(self) -> None:
        if self._watch is not None:
            self._watch.check()  # a robot that takes the other type: say which option to use

    @ends_run
    def _poll(self) -> None:
        blocker = self._blocker()
        if blocker:
            self._waits.report(blocker, self._waiting_since, time.monotonic())
            return
        self._start_timer.cancel()
        if self._lockstep:
            self._answer(self._pending)
        else:
            self._start_ns = self.get_clock().now().nanoseconds
            self.create_timer(1.0 / self._opts.rate, self._on_tick)
        self.get_logger().info('excitation started')

    # -- commanding ---------------------------------------------------------------
    def _publish(self, command: VelocityCommand, stamp_ns: int) -> None:
        msg = conv.make_cmd_vel(command, stamp_ns, self._opts.frame_id, self._msg_type is TwistStamped)
        self._cmd_pub.publish(msg)
        self.write_published(self._cmd_pub, msg)
        self._last_sent = command

    def _command(self, stamp_ns: int) -> None:
        v, omega, last = self._excitation.command_at((stamp_ns - self._start_ns) * NS)
        self._publish(VelocityCommand(v, omega), stamp_ns)
        if last:
            self.finished = True
            self.get_logger().info(f'excitation done: {self._opts.duration} s')

    def _on_tick(self) -> None:
        if not self.finished:
            self._command(self.get_clock().now().nanoseconds)

    def _on_odom(self, msg: Odometry) -> None:
        stamp = conv.stamp_to_ns(msg.header.stamp)
        if self._answered is not None and stamp <= self._answered:
            return  # a stamp answered already (or older): the plant does not wait for it
        self._pending = stamp
        if self._lockstep and self._start_ns is not None and not self.finished:
            self._answer(stamp)

    def _answer(self, stamp: int) -> None:
        if self._start_ns is None:
            self._start_ns = stamp
        self._answered = stamp
        self._command(stamp)

    def stop_robot(self, why: str) -> None:
        """A zero command unless the last one was zero (lockstep: stamped with the newest odom)."""
        if self._cmd_pub is None or self._last_sent == ZERO:
            return
        stamp = self._pending if self._lockstep and self._pending is not None \
            else self.get_clock().now().nanoseconds
        self._publish(ZERO, stamp)
        flush(self, (self._cmd_pub,))   # the robot has the zero command before the node goes
        self.get_logger().info(f'{why}: zero command sent, robot stopped')

    def close(self) -> None:
        self.stop_robot('stopping')
        super().close()


def _spin(node: ExciteNode, signals: List[int]) -> None:
    """Spin until the excitation ends or SIGINT/SIGTERM, stop the robot, take its last samples."""
    executor = spin(node, signals, lambda: node.finished)
    node.stop_robot('interrupted' if signals else 'excitation done')
    drain = time.monotonic() + DRAIN_S  # the robot's last samples, already on their way
    spin_while(executor, lambda: not signals and time.monotonic() < drain)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='excite', description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('-o', '--output', required=True, help='new bag directory to create')
    p.add_argument('--signal', choices=(*SIGNALS, MIX), default=MIX, help='excitation (default: mix = all three)')
    p.add_argument('--duration', type=float, default=60.0, help='s, a multiple of 1/rate (default 60)')
    p.add_argument('--max-linear', type=float, default=0.5, help='m/s, largest |v| (default 0.5)')
    p.add_argument('--max-angular', type=float, default=1.5, help='rad/s, largest |omega| (default 1.5)')
    p.add_argument('--max-linear-accel', type=float, default=1.0, help='m/s^2, largest |dv/dt| (default 1)')
    p.add_argument('--max-angular-accel', type=float, default=3.0, help='rad/s^2, largest |domega/dt| (default 3)')
    p.add_argument('--axes', default=','.join(AXES), help='comma list of v,omega,combined (default all)')
    p.add_argument('--seed', type=int, default=0, help='step order and PRBS state (default 0)')
    p.add_argument('--hold', type=float, default=1.0, help='s a step holds after its ramp (default 1)')
    p.add_argument('--rest', type=float, default=0.5, help='s at zero after each step and segment (default 0.5)')
    p.add_argument('--rate', type=float, default=100.0,
                   help="Hz, command rate (real time) and sample rate; lockstep: the plant's rate (default 100)")
    p.add_argument('--twist', action='store_true', help='publish geometry_msgs/Twist (for Twist robots)')
    p.add_argument('--lockstep', action='store_true',
                   help='answer each odom stamp (diff_drive_sim time_mode:=lockstep); sets use_sim_time')
    p.add_argument('--cmd-vel', default='cmd_vel', metavar='TOPIC', help='command topic (default cmd_vel)')
    p.add_argument('--odom', default='odom', metavar='TOPIC', help='odometry topic (default odom)')
    p.add_argument('--topics', nargs='*', default=['wheel_states', 'ground_truth', 'pose_measurement'],
                   metavar='TOPIC', help='also recorded when published (default: wheel_states ground_truth '
                   'pose_measurement)')
    p.add_argument('--frame-id', default='base_link', help='frame id of TwistStamped (default base_link)')
    return p


def main(args: Optional[List[str]] = None) -> int:
    argv = list(sys.argv if args is None else args)
    cut = argv.index('--ros-args') if '--ros-args' in argv else len(argv)
    opts = parser().parse_args(argv[1:cut])
    faulthandler.enable()  # as run_node: a hung node killed with SIGABRT logs its Python stack
    return run([argv[0]] + argv[cut:], lambda: ExciteNode(opts), _spin)


if __name__ == '__main__':
    sys.exit(main())
