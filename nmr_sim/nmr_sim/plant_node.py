"""``diff_drive_sim``: the simulated non-ideal robot as a ROS node (thin)."""
from __future__ import annotations

import dataclasses
import math
import time
from typing import Optional

from geometry_msgs.msg import PoseWithCovarianceStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.duration import Duration
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from nmr_msgs_util import conversions as conv
from nmr_msgs_util.errors import Completed, FatalError
from nmr_msgs_util.node_main import run_node
from nmr_msgs_util.ros_params import ParameterError, declare
from nmr_msgs_util.types import VelocityCommand
from nmr_sim.plant import DiffDrivePlant, PlantParams, PRESETS, params_from_preset

NS = 1e-9
ZERO = VelocityCommand(0.0, 0.0)
RETRANSMIT_S = 0.1
FLUSH_TIMEOUT_S = 1.0  # longest wait for subscribers to acknowledge the final samples
LOCKSTEP_DEPTH = 1000  # history of the state publishers in lockstep (see __init__)
# odometry covariance: small on the measured axes, large on the unobservable ones (REP-105 style)
ODOM_POSE_COV = [1e-4, 0, 0, 0, 0, 0, 0, 1e-4, 0, 0, 0, 0, 0, 0, 1e6, 0, 0, 0,
                 0, 0, 0, 1e6, 0, 0, 0, 0, 0, 0, 1e6, 0, 0, 0, 0, 0, 0, 1e-3]
ODOM_TWIST_COV = [1e-4, 0, 0, 0, 0, 0, 0, 1e6, 0, 0, 0, 0, 0, 0, 1e6, 0, 0, 0,
                  0, 0, 0, 1e6, 0, 0, 0, 0, 0, 0, 1e6, 0, 0, 0, 0, 0, 0, 1e-3]


class PlantNode(Node):
    """Simulated differential-drive robot behind a non-ideal inner velocity loop.

    Subscribes: cmd_vel (geometry_msgs/TwistStamped; Twist if stamped_cmd_vel:=false)
    Publishes:  odom (nav_msgs/Odometry, odom -> base_link, with covariance; wheel odometry)
                ground_truth (nav_msgs/Odometry, true pose and velocity)
                wheel_states (sensor_msgs/JointState: left/right position, velocity, effort)
                pose_measurement (geometry_msgs/PoseWithCovarianceStamped, noisy pose only)
                /clock (rosgraph_msgs/Clock) in lockstep mode

    Time modes (time_mode):
      real_time  integrate on a wall timer at `rate`, with the latest command;
                 a command older than cmd_vel_timeout stops the robot.
      lockstep   own /clock: publish the state stamped t, wait for the command
                 stamped t, integrate to t + 1/rate. No answer within
                 lockstep_timeout (wall s) ends the node with an error.
    Bad commands (non-finite, |v| > max_command_linear, |omega| > max_command_angular)
    are rejected with a warning and replaced by a stop.

    Parameters: preset (ideal | paper_deadband | mart_like | harsh) and every plant
    parameter of nmr_sim.plant.PlantParams (explicit values override the preset),
    plus rate [Hz], time_mode, duration [s], cmd_vel_timeout [s], stamped_cmd_vel,
    seed, initial_pose [x m, y m, yaw rad], pose_measurement_rate [Hz],
    max_command_linear [m/s], max_command_angular [rad/s], lockstep_timeout [s],
    startup_timeout [s], lockstep_wait_for [topics], odom_frame, base_frame. All read-only.
    """

    def __init__(self):
        super().__init__('diff_drive_sim')
        preset = declare(self, 'preset', 'ideal', 'plant preset; explicit parameters override it',
                         options=sorted(PRESETS), read_only=True)
        base = params_from_preset(preset)
        values = {}
        for f in dataclasses.fields(PlantParams):
            m = f.metadata
            values[f.name] = declare(self, f.name, getattr(base, f.name), m['description'], m['unit'],
                                     m.get('low'), m.get('high'), m.get('options', ()), read_only=True)
        try:
            params = PlantParams(**values)
        except ValueError as exc:
            raise ParameterError(f'parameter {exc}') from None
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
        self._odom_frame = declare(self, 'odom_frame', 'odom', 'world (odometry) frame id', **ro)
        self._base_frame = declare(self, 'base_frame', 'base_link', 'robot body frame id', **ro)
        if len(pose) != 3 or not all(math.isfinite(p) for p in pose):
            raise ParameterError(f'parameter initial_pose={list(pose)} must be 3 finite numbers [x, y, yaw]')
        if self._mode == 'lockstep' and not self._stamped:
            raise ParameterError('parameter stamped_cmd_vel=false: lockstep needs stamped commands')

        self.plant = DiffDrivePlant(params, tuple(pose), seed)
        self._position_std, self._yaw_std = params.pose_noise_position, params.pose_noise_yaw
        self._dt_ns = int(round(1e9 / self._rate))
        self._pose_every = 0 if pose_rate == 0 else (1 if self._mode == 'lockstep'
                                                     else max(1, round(self._rate / pose_rate)))
        self._command = ZERO
        self._command_ns: Optional[int] = None  # receive time (real time) of the command in use
        self._steps = 0

        # Lockstep runs as fast as plant and controller answer, and nothing waits for a slower
        # recorder: a reliable KEEP_LAST writer drops its oldest unacknowledged sample when its
        # history is full, so a depth of 10 lost ground_truth stamps in the bag under load.
        # Keep LOCKSTEP_DEPTH steps of backlog instead (a few MiB).
        depth = LOCKSTEP_DEPTH if self._mode == 'lockstep' else 10
        self._odom_pub = self.create_publisher(Odometry, 'odom', depth)
        self._truth_pub = self.create_publisher(Odometry, 'ground_truth', depth)
        self._wheels_pub = self.create_publisher(JointState, 'wheel_states', depth)
        # reliable (lockstep must not lose a tick); best-effort subscribers match it too
        self._pose_pub = self.create_publisher(PoseWithCovarianceStamped, 'pose_measurement', depth)
        self._cmd_sub = self.create_subscription(TwistStamped if self._stamped else Twist, 'cmd_vel',
                                                 self._on_cmd, 10)
        self._state_publishers = {'odom': self._odom_pub, 'ground_truth': self._truth_pub,
                                  'wheel_states': self._wheels_pub, 'pose_measurement': self._pose_pub}
        unknown = sorted(set(self._wait_for) - set(self._state_publishers))
        if unknown:
            raise ParameterError(f'parameter lockstep_wait_for: {unknown} are not topics of this node; '
                                 f'choose from {sorted(self._state_publishers)}')
        if self._mode == 'lockstep':
            self._clock_pub = self.create_publisher(Clock, '/clock', 10)
            self._sim_ns = 0
            self._published_at: Optional[float] = None
            self._started_at = time.monotonic()
            self.create_timer(RETRANSMIT_S, self._lockstep_watchdog)
        else:
            self._last_tick_ns: Optional[int] = None
            self._start_ns = self.get_clock().now().nanoseconds
            self.create_timer(1.0 / self._rate, self._on_tick)
        self.get_logger().info(f'preset {preset}, {self._mode} at {self._rate} Hz, seed {seed}')

    # -- commands -------------------------------------------------------------
    def _valid(self, command: VelocityCommand) -> bool:
        ok = (math.isfinite(command.v) and math.isfinite(command.omega)
              and abs(command.v) <= self._max_v and abs(command.omega) <= self._max_w)
        if not ok:
            self.get_logger().warn(f'rejected cmd_vel v={command.v}, omega={command.omega}: stopping',
                                   throttle_duration_sec=1.0)
        return ok

    def _on_cmd(self, msg) -> None:
        command = conv.cmd_vel_to_command(msg)
        command = command if self._valid(command) else ZERO
        if self._mode == 'lockstep':
            if conv.stamp_to_ns(msg.header.stamp) == self._sim_ns and self._published_at is not None:
                self._advance(command)
            return
        self._command = command
        self._command_ns = self.get_clock().now().nanoseconds

    # -- publishing -------------------------------------------------------------
    def _publish_state(self, stamp_ns: int) -> None:
        s = self.plant.state
        self._odom_pub.publish(conv.make_odometry(
            stamp_ns, self._odom_frame, self._base_frame, s.odom_x, s.odom_y, s.odom_yaw,
            s.odom_v, s.odom_omega, ODOM_POSE_COV, ODOM_TWIST_COV))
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

    def _publish_pose_measurement(self, stamp_ns: int) -> None:
        if self._pose_every and self._steps % self._pose_every == 0:
            x, y, yaw = self.plant.measure_pose()
            self._pose_pub.publish(conv.make_pose_measurement(
                stamp_ns, self._odom_frame, x, y, yaw, self._position_std, self._yaw_std))

    def _flush(self) -> None:
        """Before exiting: let subscribers (the recorder) acknowledge the last samples, which
        were otherwise lost now and then when the node was destroyed right after publishing."""
        deadline = time.monotonic() + FLUSH_TIMEOUT_S  # one bound for all (a dead reader never acks)
        for pub in (self._odom_pub, self._truth_pub, self._wheels_pub, self._pose_pub):
            pub.wait_for_all_acked(Duration(seconds=max(0.0, deadline - time.monotonic())))

    # -- real time ----------------------------------------------------------------
    def _on_tick(self) -> None:
        now = self.get_clock().now().nanoseconds
        if self._last_tick_ns is not None:
            # the real elapsed time, bounded so a stalled process does not jump
            dt = min(now - self._last_tick_ns, 5 * self._dt_ns) * NS
            stale = self._command_ns is None or now - self._command_ns > self._cmd_timeout_ns
            if stale and self._command != ZERO:
                self.get_logger().warn('cmd_vel timed out: stopping the robot')
                self._command = ZERO
            self.plant.step(self._command, dt)
            self._steps += 1
        self._last_tick_ns = now
        self._publish_pose_measurement(now)
        self._publish_state(now)
        if self._duration and (now - self._start_ns) * NS >= self._duration:
            self._flush()
            raise Completed(f'simulated {self._duration} s')

    # -- lockstep ----------------------------------------------------------------
    def _publish_step(self) -> None:
        # the controller's inputs first (they start the critical path), /clock last: the
        # reference node publishes ahead of the clock, so it is off the critical path
        self._publish_pose_measurement(self._sim_ns)
        self._publish_state(self._sim_ns)
        self._clock_pub.publish(Clock(clock=conv.ns_to_stamp(self._sim_ns)))
        self._published_at = time.monotonic()

    def _advance(self, command: VelocityCommand) -> None:
        self.plant.step(command, self._dt_ns * NS)
        self._steps += 1
        self._sim_ns += self._dt_ns
        if self._duration and self._sim_ns * NS >= self._duration - 1e-12:
            self._clock_pub.publish(Clock(clock=conv.ns_to_stamp(self._sim_ns)))
            self._publish_state(self._sim_ns)
            self._flush()
            raise Completed(f'simulated {self._sim_ns * NS:.3f} s in {self._steps} lockstep steps')
        self._publish_step()

    def _lockstep_watchdog(self) -> None:
        now = time.monotonic()
        if self._published_at is None:
            # matched DDS readers, not the graph's subscriber count: a subscription can be
            # in the graph before its data path exists (seen with 80 processes)
            if self._cmd_sub.get_publisher_count() > 0 and all(
                    self._state_publishers[topic].get_subscription_count() >= n
                    for topic, n in self._wait_for.items()):
                self._publish_step()
            elif now - self._started_at > self._startup_timeout:
                raise FatalError(f'lockstep: no cmd_vel publisher or too few subscribers on {self._wait_for} '
                                 f'after {self._startup_timeout} s')
            return
        waited = now - self._published_at
        if waited > self._lockstep_timeout:
            raise FatalError(f'lockstep: no cmd_vel stamped {self._sim_ns * NS:.3f} s within '
                             f'{self._lockstep_timeout} s; is the controller running with lockstep:=true?')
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
