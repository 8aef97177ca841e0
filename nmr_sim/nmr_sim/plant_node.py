"""``diff_drive_sim``: the simulated non-ideal robot as a ROS node (thin)."""
from __future__ import annotations

import dataclasses
import math
import time
from typing import Optional

from geometry_msgs.msg import PoseWithCovarianceStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock as RclClock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from nmr_msgs_util import conversions as conv
from nmr_msgs_util.errors import Completed, FatalError
from nmr_msgs_util.graph import TypeMismatchWatch, followed_type, node_of, type_name
from nmr_msgs_util.node_main import RUN_END_FLUSH_S, ends_run, flush, run_node
from nmr_msgs_util.qos import stream_qos
from nmr_msgs_util.ros_params import ParameterError, declare
from nmr_msgs_util.time_jumps import describe_jump, watch_time_jumps
from nmr_msgs_util.types import VelocityCommand
from nmr_msgs_util.wait_report import WaitReport
from nmr_sim.plant import DiffDrivePlant, PlantParams, PRESETS, params_from_preset
from nmr_sim.plant.realtime import periods_due, tick_period, tick_segments

try:  # every real Jazzy install has tf2_msgs; PyPI has no wheel of it
    from tf2_msgs.msg import TFMessage
except ImportError:
    TFMessage = None

NS = 1e-9
ZERO = VelocityCommand(0.0, 0.0)
DEFAULT_PRESET = 'mart_like'  # the non-ideal "I + Delta" robot of the seed papers
RETRANSMIT_S = 0.1
RESUBSCRIBE_S = 0.01  # s from dropping the cmd_vel subscription of one type to creating the other's
REAL_TIME_DEPTH = 100  # in real time: 0.2 s at 500 Hz (a depth of 10 lost samples to a recorder held up 20 ms)
# odometry covariance: small on the measured axes, large on the unobservable ones (REP-105 style)
ODOM_POSE_COV = [1e-4, 0, 0, 0, 0, 0, 0, 1e-4, 0, 0, 0, 0, 0, 0, 1e6, 0, 0, 0,
                 0, 0, 0, 1e6, 0, 0, 0, 0, 0, 0, 1e6, 0, 0, 0, 0, 0, 0, 1e-3]
ODOM_TWIST_COV = [1e-4, 0, 0, 0, 0, 0, 0, 1e6, 0, 0, 0, 0, 0, 0, 1e6, 0, 0, 0,
                  0, 0, 0, 1e6, 0, 0, 0, 0, 0, 0, 1e6, 0, 0, 0, 0, 0, 0, 1e-3]


class PlantNode(Node):
    """Simulated differential-drive robot behind a non-ideal inner velocity loop.

    Subscribes: cmd_vel (geometry_msgs/TwistStamped; Twist if stamped_cmd_vel:=false;
                in real time the plant follows the type its publishers use, e.g.
                teleop_twist_keyboard's Twist, and says so)
                initialpose (geometry_msgs/PoseWithCovarianceStamped, RViz's
                "2D Pose Estimate"): real time only, puts the robot there at rest
    Publishes:  odom (nav_msgs/Odometry, odom -> base_link, with covariance; wheel odometry)
                ground_truth (nav_msgs/Odometry, true pose and velocity)
                wheel_states (sensor_msgs/JointState: left/right position, velocity, effort)
                pose_measurement (geometry_msgs/PoseWithCovarianceStamped, noisy pose only)
                /tf (tf2_msgs/TFMessage odom -> base_link, where tf2_msgs is installed)
                /clock (rosgraph_msgs/Clock) in lockstep mode

    Time modes (time_mode):
      real_time  integrate on a wall timer at `rate` the time that really elapsed
                 (a late tick too, up to cmd_vel_timeout), with the latest command,
                 one state per period stamped on the timer's grid (a late tick
                 publishes the periods its timer skipped, late, none lost);
                 a command older than cmd_vel_timeout stops the robot. A jump of
                 the node's clock stops the robot and restarts the integration.
      lockstep   own /clock: publish the state stamped t, wait for the command
                 stamped t, integrate to t + 1/rate. No answer within
                 lockstep_timeout (wall s) ends the node with an error; so does
                 another /clock publisher (remap /clock per loop).
    Bad commands (non-finite, |v| > max_command_linear, |omega| > max_command_angular)
    are rejected with a warning and replaced by a stop.

    Parameters: preset (ideal | paper_deadband | mart_like | harsh; default mart_like)
    and every plant parameter of nmr_sim.plant.PlantParams (explicit values override
    the preset), plus rate [Hz], time_mode, duration [s], cmd_vel_timeout [s],
    stamped_cmd_vel, seed, initial_pose [x m, y m, yaw rad], pose_measurement_rate [Hz],
    max_command_linear [m/s], max_command_angular [rad/s], lockstep_timeout [s],
    startup_timeout [s], lockstep_wait_for [topics], odom_frame, base_frame,
    frame_prefix, publish_tf, time_jump_threshold [s]. All read-only.
    """

    def __init__(self):
        super().__init__('diff_drive_sim')
        params, preset = self._declare_plant_parameters()
        pose, seed, pose_rate = self._declare_node_parameters()
        self.plant = DiffDrivePlant(params, tuple(pose), seed)
        self._position_std, self._yaw_std = params.pose_noise_position, params.pose_noise_yaw
        self._dt_ns = int(round(1e9 / self._rate))
        self._pose_every = 0 if pose_rate == 0 else (1 if self._mode == 'lockstep'
                                                     else max(1, round(self._rate / pose_rate)))
        self._command = ZERO
        self._command_ns: Optional[int] = None  # receive time (real time) of the command in use
        self._timed_out = False
        self._steps = 0
        self._create_publishers()
        self._create_inputs()
        if self._mode == 'lockstep':
            self._start_lockstep()
        else:
            self._start_real_time()
        self.get_logger().info(f'preset {preset}, {self._mode} at {self._rate} Hz, seed {seed}')

    # -- set-up -------------------------------------------------------------------
    def _declare_plant_parameters(self):
        """The preset and every PlantParams field (explicit values override the preset)."""
        preset = declare(self, 'preset', DEFAULT_PRESET, 'plant preset; explicit parameters override it',
                         options=sorted(PRESETS), read_only=True)
        base = params_from_preset(preset)
        values = {}
        for f in dataclasses.fields(PlantParams):
            m = f.metadata
            values[f.name] = declare(self, f.name, getattr(base, f.name), m['description'], m['unit'],
                                     m.get('low'), m.get('high'), m.get('options', ()), read_only=True)
        try:
            return PlantParams(**values), preset
        except ValueError as exc:
            raise ParameterError(f'parameter {exc}') from None

    def _declare_node_parameters(self):
        """Rates, modes, limits and frames; returns (initial pose, seed, pose_measurement rate)."""
        ro = dict(read_only=True)
        self._rate = declare(self, 'rate', 100.0, 'integration and publish rate', 'Hz', 1.0, 10000.0, **ro)
        self._mode = declare(self, 'time_mode', 'real_time', 'real_time: wall timer; lockstep: own /clock',
                             options=('real_time', 'lockstep'), **ro)
        self._duration = declare(self, 'duration', 0.0, 'simulated time after which the node exits; 0 = run forever',
                                 's', 0.0, 1e7, **ro)
        self._cmd_timeout_ns = int(declare(self, 'cmd_vel_timeout', 0.5, 'stop the robot when the last command is older',
                                           's', 0.001, 60.0, **ro) / NS)
        self._stamped = declare(self, 'stamped_cmd_vel', True, 'cmd_vel is TwistStamped (else Twist)', **ro)
        seed = declare(self, 'seed', 0, 'seed of every noise source', '', 0, 2 ** 31 - 1, **ro)
        pose = declare(self, 'initial_pose', [0.0, 0.0, 0.0], 'initial [x, y, yaw] in odom', '[m, m, rad]', **ro)
        pose_rate = declare(self, 'pose_measurement_rate', 20.0, 'rate of pose_measurement (lockstep: every step); 0 = off',
                            'Hz', 0.0, 10000.0, **ro)
        self._max_v = declare(self, 'max_command_linear', 10.0, 'larger |v| commands are rejected', 'm/s', 0.0, 1e3, **ro)
        self._max_w = declare(self, 'max_command_angular', 20.0, 'larger |omega| commands are rejected', 'rad/s', 0.0, 1e3, **ro)
        self._lockstep_timeout = declare(self, 'lockstep_timeout', 5.0, 'lockstep: longest wait for a command',
                                         's', 0.01, 3600.0, **ro)
        self._startup_timeout = declare(self, 'startup_timeout', 60.0, 'lockstep: longest wait for a controller',
                                        's', 0.01, 3600.0, **ro)
        self._wait_for = _subscriber_counts(declare(
            self, 'lockstep_wait_for', ['odom'],
            "lockstep: 'topic' or 'topic:count' subscribers needed before the first step", **ro))
        prefix = declare(self, 'frame_prefix', '', "prefix of the frame ids, e.g. 'robot1/'", **ro)
        self._odom_frame = prefix + declare(self, 'odom_frame', 'odom', 'world (odometry) frame id', **ro)
        self._base_frame = prefix + declare(self, 'base_frame', 'base_link', 'robot body frame id', **ro)
        self._publish_tf = declare(self, 'publish_tf', True, 'broadcast odom -> base_link on /tf (needs tf2_msgs)', **ro)
        if len(pose) != 3 or not all(math.isfinite(p) for p in pose):
            raise ParameterError(f'parameter initial_pose={list(pose)} must be 3 finite numbers [x, y, yaw]')
        if self._mode == 'lockstep' and not self._stamped:
            raise ParameterError('parameter stamped_cmd_vel=false: lockstep needs stamped commands')
        return pose, seed, pose_rate

    def _create_publishers(self) -> None:
        # lockstep: a recorder that lags behind or matches late still gets every step (nmr_msgs_util.qos)
        qos = stream_qos(self._mode == 'lockstep', REAL_TIME_DEPTH)
        self._odom_pub = self.create_publisher(Odometry, 'odom', qos)
        self._truth_pub = self.create_publisher(Odometry, 'ground_truth', qos)
        self._wheels_pub = self.create_publisher(JointState, 'wheel_states', qos)
        # reliable (lockstep must not lose a tick); best-effort subscribers match it too
        self._pose_pub = self.create_publisher(PoseWithCovarianceStamped, 'pose_measurement', qos)
        self._state_publishers = {'odom': self._odom_pub, 'ground_truth': self._truth_pub,
                                  'wheel_states': self._wheels_pub, 'pose_measurement': self._pose_pub}
        unknown = sorted(set(self._wait_for) - set(self._state_publishers))
        if unknown:
            raise ParameterError(f'parameter lockstep_wait_for: {unknown} are not topics of this node; '
                                 f'choose from {sorted(self._state_publishers)}')
        self._tf_pub = None
        if self._publish_tf and TFMessage is not None:
            self._tf_pub = self.create_publisher(TFMessage, '/tf', 100)  # as tf2_ros' TransformBroadcaster
        elif self._publish_tf:
            self.get_logger().info('tf2_msgs is not importable (no PyPI wheel): odom -> base_link is not '
                                   'broadcast on /tf; a Jazzy install has it')

    def _create_inputs(self) -> None:
        cmd_type = TwistStamped if self._stamped else Twist
        self._cmd_sub = self.create_subscription(cmd_type, 'cmd_vel', self._on_cmd, 10)
        hint = ('lockstep needs a TwistStamped controller (lockstep:=true)' if self._mode == 'lockstep'
                else 'following the type of its publishers (stamped_cmd_vel:=' f'{str(not self._stamped).lower()}'
                ' sets it from the start)')
        self._cmd_types = TypeMismatchWatch(self, self._cmd_sub, cmd_type, hint)
        self._resubscribe = None  # the one-shot timer of a cmd_vel type change under way
        self.create_subscription(PoseWithCovarianceStamped, 'initialpose', self._on_initial_pose, 1)
        self.create_timer(1.0, self._check_graph, clock=RclClock(clock_type=ClockType.STEADY_TIME))

    def _start_lockstep(self) -> None:
        self._clock_pub = self.create_publisher(Clock, '/clock', 10)
        self._unnamed_checks = 0  # checks that saw another /clock publisher without its name
        self._sim_ns = 0
        self._published_at: Optional[float] = None
        self._started_at = time.monotonic()
        self._waits = WaitReport(lambda text: self.get_logger().info(f'lockstep: {text}'))
        self.create_timer(RETRANSMIT_S, self._lockstep_watchdog)

    def _start_real_time(self) -> None:
        self._last_tick_ns: Optional[int] = None
        self._grid_ns = 0  # the timer's grid origin: the first tick's period (again after a clock jump)
        self._late = 0  # periods published late, by a tick after the one scheduled: reported when done
        self._start_ns = self.get_clock().now().nanoseconds
        self._jumps = watch_time_jumps(self, self._on_time_jump)
        self._timer = self.create_timer(1.0 / self._rate, self._on_tick)

    # -- graph --------------------------------------------------------------------
    @ends_run
    def _check_graph(self) -> None:
        """Once a second: cmd_vel publishers of the other type, a second /clock."""
        if self._resubscribe is not None:   # (real time) between the two halves of a type change
            return
        types = self._cmd_types.check()
        if self._mode == 'lockstep':
            self._check_clock_owner()
            return
        if types is None:
            return
        # real time: follow the type that is published, the configured one when both are
        configured, other = (TwistStamped, Twist) if self._stamped else (Twist, TwistStamped)
        msg_type = followed_type(types, configured, other)
        wanted = type_name(msg_type)
        if wanted != self._cmd_types.own_type:
            why = 'the type its publishers use' if types[wanted] else 'its configured type (no publishers left)'
            # The events executor lets go of a destroyed subscription only once the callback has
            # returned: one of the other type on the same topic, created in the same callback,
            # failed in rmw_fastrtps ('incompatible type', then rcl's 'invalid allocator').
            self.destroy_subscription(self._cmd_sub)
            self._resubscribe = self.create_timer(RESUBSCRIBE_S, lambda: self._resubscribe_cmd(msg_type, why),
                                                  clock=RclClock(clock_type=ClockType.STEADY_TIME))

    def _resubscribe_cmd(self, msg_type, why: str) -> None:
        """The second half of a cmd_vel type change: the subscription of the new type."""
        self.destroy_timer(self._resubscribe)
        self._resubscribe = None
        self._cmd_sub = self.create_subscription(msg_type, 'cmd_vel', self._on_cmd, 10)
        self._cmd_types.set_endpoint(self._cmd_sub, msg_type)
        self.get_logger().info(f'cmd_vel: now subscribed as {type_name(msg_type)}, {why}')

    def _check_clock_owner(self) -> None:
        topic = self._clock_pub.topic_name
        if self.count_publishers(topic) <= 1:
            return
        me = self.get_fully_qualified_name()
        others = sorted({node_of(p) for p in self.get_publishers_info_by_topic(topic)} - {me, '?'})
        self._unnamed_checks = 0 if others else self._unnamed_checks + 1
        if not others and self._unnamed_checks < 3:
            return  # the graph does not know the other node's name yet: the next checks will
        text = (f'{", ".join(others) or "another node"} also publishes {topic}: two clocks in one loop '
                'corrupt both; remap /clock per loop (the launch file does for a namespace) or use '
                'another ROS_DOMAIN_ID')
        if self._published_at is None:
            raise FatalError(f'lockstep: {text}')
        self.get_logger().error(text, throttle_duration_sec=10.0)

    # -- commands -------------------------------------------------------------
    def _valid(self, command: VelocityCommand) -> bool:
        ok = (math.isfinite(command.v) and math.isfinite(command.omega)
              and abs(command.v) <= self._max_v and abs(command.omega) <= self._max_w)
        if not ok:
            self.get_logger().warn(f'rejected cmd_vel v={command.v}, omega={command.omega}: stopping',
                                   throttle_duration_sec=1.0)
        return ok

    @ends_run
    def _on_cmd(self, msg) -> None:
        command = conv.cmd_vel_to_command(msg)
        command = command if self._valid(command) else ZERO
        if self._mode == 'lockstep':
            if conv.stamp_to_ns(msg.header.stamp) == self._sim_ns and self._published_at is not None:
                self._advance(command)
            return
        if self._timed_out:
            self.get_logger().info('cmd_vel resumed')
            self._timed_out = False
        self._command = command
        self._command_ns = self.get_clock().now().nanoseconds

    def _on_initial_pose(self, msg: PoseWithCovarianceStamped) -> None:
        if self._mode == 'lockstep':
            self.get_logger().warn('initialpose ignored in lockstep: a lockstep run starts at initial_pose')
            return
        if msg.header.frame_id not in ('', self._odom_frame):
            self.get_logger().warn(f'initialpose in frame {msg.header.frame_id!r} ignored: '
                                   f'give it in {self._odom_frame!r}')
            return
        pose = conv.pose_measurement_to_state(msg)
        x, y, yaw = pose.x, pose.y, pose.yaw
        if not all(math.isfinite(v) for v in (x, y, yaw)):
            self.get_logger().warn(f'initialpose ({x}, {y}, {yaw}) is not finite: ignored')
            return
        self.plant.reset(initial_pose=(x, y, yaw))
        self.get_logger().info(f'initialpose: robot put at x={x:.3f} m, y={y:.3f} m, yaw={yaw:.3f} rad, at rest')

    # -- publishing -------------------------------------------------------------
    def _publish_state(self, stamp_ns: int, measure_pose: bool = True) -> None:
        """odom first, then pose_measurement (the inputs of the laws: in lockstep each step's critical
        path starts here; pose_measurement first had cost a geometric chain 6 % of its steps/s),
        then ground_truth, wheel_states and tf."""
        s = self.plant.state
        self._odom_pub.publish(conv.make_odometry(
            stamp_ns, self._odom_frame, self._base_frame, s.odom_x, s.odom_y, s.odom_yaw,
            s.odom_v, s.odom_omega, ODOM_POSE_COV, ODOM_TWIST_COV))
        if measure_pose:
            self._publish_pose_measurement(stamp_ns)
        self._truth_pub.publish(conv.make_odometry(
            stamp_ns, self._odom_frame, self._base_frame, s.x, s.y, s.yaw, s.v, s.omega))
        wheels = JointState()
        wheels.header.stamp = conv.ns_to_stamp(stamp_ns)
        wheels.header.frame_id = self._base_frame
        wheels.name = ['left_wheel_joint', 'right_wheel_joint']
        wheels.position = [float(w) for w in s.wheel_position]
        wheels.velocity = [float(w) for w in s.wheel_velocity]
        wheels.effort = [float(w) for w in s.wheel_effort]
        self._wheels_pub.publish(wheels)
        if self._tf_pub is not None:
            self._tf_pub.publish(TFMessage(transforms=[conv.make_transform(
                stamp_ns, self._odom_frame, self._base_frame, s.odom_x, s.odom_y, s.odom_yaw)]))

    def _publish_pose_measurement(self, stamp_ns: int) -> None:
        if self._pose_every and self._steps % self._pose_every == 0:
            x, y, yaw = self.plant.measure_pose()
            self._pose_pub.publish(conv.make_pose_measurement(
                stamp_ns, self._odom_frame, x, y, yaw, self._position_std, self._yaw_std))

    def _flush(self) -> None:
        flush(self, (self._odom_pub, self._truth_pub, self._wheels_pub, self._pose_pub), RUN_END_FLUSH_S)

    # -- real time ----------------------------------------------------------------
    def _on_time_jump(self, delta_ns: int) -> None:
        self.get_logger().warn(f'{describe_jump(delta_ns)}: robot stopped (pose kept), integration '
                               'restarts at the new time')
        self._command, self._command_ns, self._last_tick_ns = ZERO, None, None
        self._start_ns += delta_ns  # `duration` counts simulated time, not the jump

    @ends_run
    def _on_tick(self) -> None:
        """Every period since the last one published, each stamped with its scheduled time
        (plant.realtime.periods_due): a late tick catches up the periods its timer skipped."""
        now = self.get_clock().now().nanoseconds
        first = self._last_tick_ns is None
        scheduled = tick_period(now, self._timer.time_until_next_call(), self._dt_ns, None if first else self._grid_ns)
        if first:
            self._grid_ns = scheduled
        stamps = periods_due(self._last_tick_ns, scheduled, self._dt_ns, self._cmd_timeout_ns)
        self._late += max(0, len(stamps) - 1)
        for stamp in stamps:
            if not first:
                self._integrate(self._last_tick_ns, stamp)
                self._steps += 1
            self._last_tick_ns = stamp
            self._publish_state(stamp)
        if stamps and self._duration and (stamps[-1] - self._start_ns) * NS >= self._duration:
            self._flush()
            raise Completed(f'simulated {self._duration} s in {self._steps + 1} periods '
                            f'({self._late} published late, by a tick behind its timer)')

    def _integrate(self, last_ns: int, now_ns: int) -> None:
        """The elapsed interval: the command while it is valid, then zero (see plant.realtime)."""
        held, zero, dropped = tick_segments(last_ns, now_ns, self._command_ns, self._cmd_timeout_ns)
        if held:
            self.plant.step(self._command, held * NS)
        if zero:
            if self._command != ZERO:
                self.get_logger().warn('cmd_vel timed out: stopping the robot')
                self._command, self._timed_out = ZERO, True
            self.plant.step(ZERO, zero * NS)
        if dropped:
            self.get_logger().warn(f'tick {(now_ns - last_ns) * NS:.3f} s late: integrated '
                                   f'{(held + zero) * NS:.3f} s (cmd_vel_timeout), dropped the rest',
                                   throttle_duration_sec=1.0)

    # -- lockstep ----------------------------------------------------------------
    def _publish_step(self) -> None:
        # the controller's inputs first (they start the critical path), /clock last: the
        # reference node publishes ahead of the clock, so it is off the critical path
        self._publish_state(self._sim_ns)
        self._clock_pub.publish(Clock(clock=conv.ns_to_stamp(self._sim_ns)))
        self._published_at = time.monotonic()

    def _advance(self, command: VelocityCommand) -> None:
        self.plant.step(command, self._dt_ns * NS)
        self._steps += 1
        self._sim_ns += self._dt_ns
        if self._duration and self._sim_ns * NS >= self._duration - 1e-12:
            self._clock_pub.publish(Clock(clock=conv.ns_to_stamp(self._sim_ns)))
            self._publish_state(self._sim_ns, measure_pose=False)
            self._flush()
            raise Completed(f'simulated {self._sim_ns * NS:.3f} s in {self._steps} lockstep steps')
        self._publish_step()

    def _start_blocker(self) -> Optional[str]:
        """What the first lockstep step waits for, or None when it can start."""
        if self._cmd_sub.get_publisher_count() == 0:
            return 'a cmd_vel publisher (a controller with lockstep:=true)'
        # matched DDS readers, not the graph's subscriber count: a subscription can be
        # in the graph before its data path exists (seen with 80 processes)
        short = [f'{topic} ({self._state_publishers[topic].get_subscription_count()}/{n})'
                 for topic, n in self._wait_for.items()
                 if self._state_publishers[topic].get_subscription_count() < n]
        return f'subscribers on {", ".join(short)}' if short else None

    def _cmd_publishers(self) -> str:
        peers = self.get_publishers_info_by_topic(self._cmd_sub.topic_name)
        return ', '.join(sorted(node_of(p) for p in peers)) or 'none'

    @ends_run
    def _lockstep_watchdog(self) -> None:
        now = time.monotonic()
        if self._published_at is None:
            blocker = self._start_blocker()
            if blocker is None:
                self._publish_step()
            elif now - self._started_at > self._startup_timeout:
                raise FatalError(f'lockstep: never started: no {blocker} within {self._startup_timeout} s')
            else:
                self._waits.report(blocker, self._started_at, now)
            return
        waited = now - self._published_at
        if waited > self._lockstep_timeout:
            raise FatalError(
                f'lockstep: no cmd_vel stamped {self._sim_ns * NS:.3f} s within {self._lockstep_timeout} s '
                f'(cmd_vel publishers: {self._cmd_publishers()}); a lockstep controller answers an odom stamp '
                'once it holds the reference of that stamp: its log says what it waits for')
        if waited > self._waits.after_s:  # (the graph query only then)
            self._waits.report(f'cmd_vel stamped {self._sim_ns * NS:.3f} s (publishers: {self._cmd_publishers()})',
                               self._published_at, now)
        if waited > RETRANSMIT_S:
            # the reference node may have missed this tick while it was being discovered;
            # only /clock is re-sent, so recorded state topics hold each stamp once
            self._clock_pub.publish(Clock(clock=conv.ns_to_stamp(self._sim_ns)))


def _subscriber_counts(entries) -> dict:
    counts = {}
    for entry in entries:
        topic, _, count = entry.partition(':')
        if not topic or (count and not count.isdigit()):
            raise ParameterError(f"parameter lockstep_wait_for: {entry!r} is not 'topic' or 'topic:count'")
        counts[topic] = int(count or 1)
    return counts


def main(args=None) -> int:
    return run_node(PlantNode, args)
