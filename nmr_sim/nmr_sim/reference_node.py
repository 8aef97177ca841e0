"""``reference_trajectory``: publishes a feasible reference (thin node over nmr_sim.reference)."""
from __future__ import annotations

from typing import Optional

import numpy as np
from geometry_msgs.msg import AccelStamped, PoseStamped
from nav_msgs.msg import Odometry, Path
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from rosgraph_msgs.msg import Clock

from nmr_msgs_util import conversions as conv
from nmr_msgs_util.node_main import run_node
from nmr_msgs_util.ros_params import DataclassParameters, ParameterError, declare
from nmr_sim.reference import REFERENCES, Limits, Scheduled, make_reference
from nmr_sim.reference.path_topic import PathTopic

NS = 1e-9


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
    time starts at the first tick at which `reference` has a subscriber (a
    controller), so a slow discovery does not eat the start of the trajectory.

    Parameters (read-only unless noted):
      trajectory: one of line, circle, sine, mart, file, path_topic, setpoint
          (path_topic subscribes `path`, nav_msgs/Path in odom_frame: each path
          replaces the current one from the current reference state)
      <trajectory>.<name>: that trajectory's own parameters (see README)
      limits.max_speed [m/s], limits.max_accel [m/s^2], limits.max_yaw_rate [rad/s],
      limits.max_curvature [1/m]: feasibility limits checked at start-up
      rate [Hz], start_time [s] (reference rests at its start pose before it),
      loop (restart a closed bounded reference at its end), publish_ahead [s],
      path_step [s], odom_frame, reference_frame,
      wait_for_subscribers (sim time: subscribers of `reference` before the first sample)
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
        self._frame = declare(self, 'odom_frame', 'odom', 'frame of the reference pose', **ro)
        self._child = declare(self, 'reference_frame', 'reference', 'body frame of the reference twist', **ro)
        try:
            self.reference = Scheduled(make_reference(name, params, limits), start_time, loop)
        except (ValueError, OSError) as exc:
            raise ParameterError(f'trajectory {name!r}: {exc}') from None

        self._period_ns = int(round(1e9 / rate))
        self._sim_time = self.get_parameter('use_sim_time').value
        self._origin_ns: Optional[int] = 0 if self._sim_time else None
        self._next_k = 0
        # sim time (lockstep): a history deep enough for a recorder that lags behind (see plant_node)
        depth = 1000 if self._sim_time else 50
        self._pub = self.create_publisher(Odometry, 'reference', depth)
        self._accel_pub = self.create_publisher(AccelStamped, 'reference_accel', depth)
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._path_pub = self.create_publisher(Path, 'reference_path', latched)
        self._path_step = path_step
        self._publish_path(path_step)
        if isinstance(self.reference.reference, PathTopic):
            self.create_subscription(Path, 'path', self._on_path, 10)
            self.get_logger().warning(f'no path yet: holding at the start pose until a nav_msgs/Path '
                                      f'arrives on {self.resolve_topic_name("path")}')
        if self._sim_time:
            self.create_subscription(Clock, '/clock', self._on_clock, 10)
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
        """Publish every grid sample with stamp <= now + publish_ahead not sent yet."""
        last_k = (now_ns + self._ahead_ns - self._origin_ns) // self._period_ns
        if last_k < self._next_k:
            return
        ks = np.arange(self._next_k, last_k + 1)
        stamps = self._origin_ns + ks * self._period_ns
        samples = self.reference.sample((stamps - self._origin_ns) * NS)
        for i, stamp in enumerate(stamps):
            odom, accel = conv.reference_to_messages(int(stamp), self._frame, self._child, samples.at(i))
            self._pub.publish(odom)
            self._accel_pub.publish(accel)
        self._next_k = int(last_k) + 1

    def _on_clock(self, msg: Clock) -> None:
        # the plant re-sends /clock while it waits, so a closed gate opens on a later tick
        if self._next_k == 0 and self._pub.get_subscription_count() < self._wait_for:
            return
        self._publish_until(conv.stamp_to_ns(msg.clock))

    def _on_timer(self) -> None:
        now = self.get_clock().now().nanoseconds
        if self._origin_ns is None:
            if self._pub.get_subscription_count() == 0:
                return
            self._origin_ns = now
        self._publish_until(now)


def main(args=None) -> int:
    return run_node(ReferenceNode, args)
