"""``reference_trajectory``: publishes a feasible reference (thin node over nmr_sim.reference)."""
from __future__ import annotations

from typing import Optional

import time

import numpy as np
from geometry_msgs.msg import AccelStamped, PoseStamped
from nav_msgs.msg import Odometry, Path
from rclpy.node import Node, NodeNameNonExistentError
from rclpy.qos import DurabilityPolicy, QoSProfile
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger

from nmr_msgs_util import conversions as conv
from nmr_msgs_util.graph import node_of
from nmr_msgs_util.node_main import flush, run_node
from nmr_msgs_util.qos import stream_qos
from nmr_msgs_util.rematch import SelfRematchingSubscription
from nmr_msgs_util.ros_params import DataclassParameters, ParameterError, declare
from nmr_msgs_util.time_jumps import describe_jump, watch_time_jumps
from nmr_msgs_util.wait_report import WaitReport
from nmr_sim.reference import REFERENCES, Limits, Scheduled, make_reference
from nmr_sim.reference.path_topic import PathTopic

NS = 1e-9
COMMAND_TYPES = ('geometry_msgs/msg/Twist', 'geometry_msgs/msg/TwistStamped')


class ReferenceNode(Node):
    """Reference trajectory generator.

    Publishes (relative names):
      reference (nav_msgs/Odometry): p_ref(t) in odom_frame, twist (v_ref, omega_ref)
          in the reference's own body frame
      reference_accel (geometry_msgs/AccelStamped): (dv_ref/dt, domega_ref/dt), same stamps
      reference_path (nav_msgs/Path, transient-local): the whole path, once

    Samples lie on a grid of 1/rate and are published up to publish_ahead seconds
    ahead of the clock, so a controller always holds the sample of its state's stamp.
    Under use_sim_time (lockstep) reference time is the sim time (0 at the plant's
    first step) and samples are sent on every /clock tick; in real time reference
    time starts (start_on) when a controller subscribes to `reference` (a node that
    also publishes a Twist/TwistStamped: `ros2 topic echo` does not start it), at
    the first subscriber of any kind, or only on the ~/start service
    (std_srvs/Trigger, which starts it in every mode). A slow discovery thus does not
    eat the start of the trajectory.

    Time jumps: sim time going back (a looping bag, a restarted simulator) restarts
    the samples at the new time; a forward jump skips to it (no burst of samples);
    a system clock step moves reference time along with it. One log line each.

    Parameters (read-only unless noted):
      trajectory: one of line, circle, sine, mart, file, path_topic, setpoint
          (path_topic subscribes `path`, nav_msgs/Path in odom_frame: each path
          replaces the current one from the current reference state)
      <trajectory>.<name>: that trajectory's own parameters (see README)
      limits.max_speed [m/s], limits.max_accel [m/s^2], limits.max_yaw_rate [rad/s],
      limits.max_curvature [1/m]: feasibility limits checked at start-up
      rate [Hz], start_time [s] (reference rests at its start pose before it),
      loop (restart a closed bounded reference at its end), publish_ahead [s],
      path_step [s], odom_frame, reference_frame, frame_prefix,
      wait_for_subscribers (sim time: subscribers of `reference` before the first sample),
      start_on (real time: controller | subscriber | service), time_jump_threshold [s]
    """

    def __init__(self):
        super().__init__('reference_trajectory')
        ro = dict(read_only=True)
        name = declare(self, 'trajectory', 'circle', 'which reference to publish', options=sorted(REFERENCES), **ro)
        params_cls, _ = REFERENCES[name]
        params = DataclassParameters(self, params_cls, prefix=f'{name}.', read_only=True).value
        limits = DataclassParameters(self, Limits, prefix='limits.', read_only=True).value
        rate = declare(self, 'rate', 100.0, 'sample grid and publish rate', 'Hz', 0.1, 10000.0, **ro)
        start_time = declare(self, 'start_time', 0.0, 'reference time offset: rest at the start pose until then',
                             's', 0.0, 1e6, **ro)
        loop = declare(self, 'loop', False, 'restart a closed bounded reference at its end', **ro)
        self._ahead_ns = int(declare(self, 'publish_ahead', 0.05, 'publish samples this far ahead of the clock',
                                     's', 0.0, 10.0, **ro) / NS)
        self._wait_for = declare(self, 'wait_for_subscribers', 1,
                                 'sim time: reference subscribers needed before the first sample '
                                 '(controller, recorder), so none is lost', '', 0, 1000, **ro)
        path_step = declare(self, 'path_step', 0.05, 'time step of reference_path poses', 's', 1e-3, 10.0, **ro)
        self._start_on = declare(self, 'start_on', 'controller',
                                 'real time: start when a controller subscribes, at any subscriber, '
                                 'or only on the ~/start service', options=('controller', 'subscriber', 'service'),
                                 **ro)
        prefix = declare(self, 'frame_prefix', '', "prefix of the frame ids, e.g. 'robot1/'", **ro)
        self._frame = prefix + declare(self, 'odom_frame', 'odom', 'frame of the reference pose', **ro)
        self._child = prefix + declare(self, 'reference_frame', 'reference', 'body frame of the reference twist', **ro)
        try:
            self.reference = Scheduled(make_reference(name, params, limits), start_time, loop)
        except (ValueError, OSError) as exc:
            raise ParameterError(f'trajectory {name!r}: {exc}') from None

        self._period_ns = int(round(1e9 / rate))
        self._sim_time = self.get_parameter('use_sim_time').value
        self._origin_ns: Optional[int] = 0 if self._sim_time else None
        self._next_k = 0
        self._started_at = time.monotonic()
        self._waits = WaitReport(self.get_logger().info)
        # sim time (lockstep): every sample reaches a recorder that lags behind or matches late
        qos = stream_qos(self._sim_time, 50)
        self._pub = self.create_publisher(Odometry, 'reference', qos)
        self._accel_pub = self.create_publisher(AccelStamped, 'reference_accel', qos)
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._path_pub = self.create_publisher(Path, 'reference_path', latched)
        self._path_step = path_step
        self._publish_path(path_step)
        self._jumps = watch_time_jumps(self, self._on_time_jump)
        self._skip_ns = int(self.get_parameter('time_jump_threshold').value / NS)
        self.create_service(Trigger, '~/start', self._on_start)
        if isinstance(self.reference.reference, PathTopic):
            self.create_subscription(Path, 'path', self._on_path, 10)
            self.get_logger().warning(f'no path yet: holding at the start pose until a nav_msgs/Path '
                                      f'arrives on {self.resolve_topic_name("path")}')
        if self._sim_time:
            # the plant's /clock is the one lockstep stream no start gate covers (nmr_msgs_util.rematch)
            self._clock_sub = SelfRematchingSubscription(self, Clock, '/clock', self._on_clock, 10)
        else:
            self.create_timer(1.0 / rate, self._on_timer)
        self.get_logger().info(f'{name}: {params}, duration {self.reference.duration} s')

    def _publish_path(self, step: float) -> None:
        path = Path()
        path.header.frame_id = self._frame
        path.header.stamp = self.get_clock().now().to_msg()
        samples = self.reference.path(step)
        for x, y, yaw in zip(np.atleast_1d(samples.x), np.atleast_1d(samples.y), np.atleast_1d(samples.yaw)):
            pose = PoseStamped()
            pose.header.frame_id = self._frame
            pose.pose = conv.make_pose(x, y, yaw)
            path.poses.append(pose)
        self._path_pub.publish(path)

    def _k(self, now_ns: int) -> int:
        """Index of the first grid sample at or after ``now_ns``."""
        return -((self._origin_ns - now_ns) // self._period_ns)
    def _on_path(self, msg: Path) -> None:
        """trajectory:=path_topic: follow ``msg`` from the first sample not yet published."""
        if msg.header.frame_id not in ('', self._frame):
            self.get_logger().error(f'path in frame {msg.header.frame_id!r} refused: expected {self._frame!r}')
            return
        t0 = self._next_k * self._period_ns * NS - self.reference.start_time
        try:
            length, duration = self.reference.reference.replace(conv.path_to_points(msg), t0)
        except ValueError as exc:
            self.get_logger().error(f'path of {len(msg.poses)} poses refused, the current one goes on: {exc}')
            return
        self.get_logger().info(f'new path: {len(msg.poses)} poses, {length:.3f} m in {duration:.2f} s '
                               f'from t = {t0:.3f} s')
        self._publish_path(self._path_step)

    def _publish_until(self, now_ns: int) -> None:
        """Publish every grid sample with stamp <= now + publish_ahead not sent yet, from at most
        time_jump_threshold back (after a forward jump the skipped samples are stale)."""
        last_k = (now_ns + self._ahead_ns - self._origin_ns) // self._period_ns
        first_k = max(self._next_k, self._k(now_ns - self._skip_ns))
        if last_k < first_k:
            return
        ks = np.arange(first_k, last_k + 1)
        stamps = self._origin_ns + ks * self._period_ns
        samples = self.reference.sample((stamps - self._origin_ns) * NS)
        for i, stamp in enumerate(stamps):
            odom, accel = conv.reference_to_messages(int(stamp), self._frame, self._child, samples.at(i))
            self._pub.publish(odom)
            self._accel_pub.publish(accel)
        self._next_k = int(last_k) + 1

    def _on_time_jump(self, delta_ns: int) -> None:
        now = self.get_clock().now().nanoseconds
        if not self._sim_time:
            if self._origin_ns is not None:
                self._origin_ns += delta_ns
            self.get_logger().warn(f'{describe_jump(delta_ns)}: reference time goes on from where it was')
            return
        self._next_k = max(0, self._k(now))
        self.get_logger().warn(f'{describe_jump(delta_ns)}: samples restart at {now * NS:.3f} s')
        self._on_clock(Clock(clock=conv.ns_to_stamp(now)))

    def _waiting(self, what: str) -> None:
        self._waits.report(what, self._started_at, time.monotonic())

    def _on_clock(self, msg: Clock) -> None:
        # the plant re-sends /clock while it waits, so a closed gate opens on a later tick
        if self._next_k == 0 and self._pub.get_subscription_count() < self._wait_for:
            self._waiting(f'{self._wait_for} subscribers of reference (have {self._pub.get_subscription_count()})')
            return
        stamp, now = conv.stamp_to_ns(msg.clock), self.get_clock().now().nanoseconds
        if now and stamp - now > self._skip_ns:
            # a /clock of the old timeline taken after the node's clock (its own /clock reader)
            # jumped back, or a jump ahead it has not made yet (_on_time_jump will): seen on a
            # loaded machine, one stale tick published every sample from the jump's target to
            # the old time at once, and none of the new timeline for the next 25 s
            return
        self._publish_until(stamp)

    def _on_start(self, request, response):
        if self._origin_ns is None:
            self._start(self.get_clock().now().nanoseconds, 'the ~/start service')
            response.message = 'started'
        else:
            response.message = 'running already'
        response.success = True
        return response

    def _start(self, now_ns: int, why: str) -> None:
        self._origin_ns = now_ns
        self.get_logger().info(f'reference time 0 at {now_ns * NS:.3f} s: started by {why}')

    def close(self) -> None:
        """The last samples reach the controller and the recorder before the node goes."""
        flush(self, (self._pub, self._accel_pub))

    def _controller_subscribed(self) -> bool:
        """A subscriber of `reference` that also publishes a Twist/TwistStamped (a controller)."""
        for peer in self.get_subscriptions_info_by_topic(self._pub.topic_name):
            if node_of(peer) == '?':
                continue  # not named in the graph yet: it is within about a second
            try:
                published = self.get_publisher_names_and_types_by_node(peer.node_name, peer.node_namespace)
            except NodeNameNonExistentError:  # the peer left the graph between the two queries
                continue
            if any(kind in COMMAND_TYPES for _, types in published for kind in types):
                return True
        return False

    def _on_timer(self) -> None:
        now = self.get_clock().now().nanoseconds
        if self._origin_ns is None:
            if self._start_on == 'service' or self._pub.get_subscription_count() == 0:
                return self._waiting('a call of ~/start' if self._start_on == 'service'
                                     else 'a controller to subscribe to reference (or ~/start)')
            if self._start_on == 'controller' and not self._controller_subscribed():
                return self._waiting('a controller: reference has subscribers, but none publishes '
                                     'cmd_vel (start_on:=subscriber starts at any)')
            self._start(now, f'a {self._start_on}')
        self._publish_until(now)


def main(args=None) -> int:
    return run_node(ReferenceNode, args)
