"""ROS message <-> core type conversions (message types only, no rclpy).

Conventions (the topic contract of README.md, section Topics; REP-103/105):
* poses are in ``odom``; twists in the body frame (``base_link`` or the
  reference's own body frame): linear.x = v (m/s), angular.z = omega (rad/s);
* ``reference`` is nav_msgs/Odometry carrying p_ref and (v_ref, omega_ref);
  ``reference_accel`` is AccelStamped carrying (dv_ref/dt, domega_ref/dt);
* time stamps are integer nanoseconds inside the suite, so lockstep runs
  compare stamps exactly.
"""
from __future__ import annotations

import math

import numpy as np

from builtin_interfaces.msg import Time
from geometry_msgs.msg import (AccelStamped, Pose, PoseWithCovarianceStamped, TransformStamped, Twist, TwistStamped,
                               Vector3Stamped)
from nav_msgs.msg import Odometry

from nmr_msgs_util.geometry import quaternion_to_yaw
from nmr_msgs_util.types import ReferenceSample, RobotState, TrackingError, VelocityCommand

NS_PER_S = 1_000_000_000


def stamp_to_ns(stamp: Time) -> int:
    return stamp.sec * NS_PER_S + stamp.nanosec


def ns_to_stamp(ns: int) -> Time:
    sec, nanosec = divmod(int(ns), NS_PER_S)
    return Time(sec=sec, nanosec=nanosec)


def yaw_to_quaternion(yaw: float):
    """(x, y, z, w) of a rotation by ``yaw`` about z."""
    return 0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw)


def _fill_pose(pose, x: float, y: float, yaw: float) -> None:
    pose.position.x, pose.position.y, pose.position.z = float(x), float(y), 0.0
    q = pose.orientation
    q.x, q.y, q.z, q.w = yaw_to_quaternion(float(yaw))


def make_pose(x: float, y: float, yaw: float) -> Pose:
    """geometry_msgs/Pose of a planar pose."""
    pose = Pose()
    _fill_pose(pose, x, y, yaw)
    return pose


def make_odometry(stamp_ns: int, frame_id: str, child_frame_id: str, x: float, y: float,
                  yaw: float, v: float, omega: float, pose_covariance=None,
                  twist_covariance=None) -> Odometry:
    """nav_msgs/Odometry of a planar pose and body twist (covariances: 36 floats)."""
    msg = Odometry()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.header.frame_id = frame_id
    msg.child_frame_id = child_frame_id
    _fill_pose(msg.pose.pose, x, y, yaw)
    msg.twist.twist.linear.x = float(v)
    msg.twist.twist.angular.z = float(omega)
    if pose_covariance is not None:
        msg.pose.covariance = [float(c) for c in pose_covariance]
    if twist_covariance is not None:
        msg.twist.covariance = [float(c) for c in twist_covariance]
    return msg


def make_transform(stamp_ns: int, parent: str, child: str, x: float, y: float, yaw: float) -> TransformStamped:
    """geometry_msgs/TransformStamped of a planar pose: ``child`` (base_link) in ``parent`` (odom)."""
    msg = TransformStamped()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.header.frame_id = parent
    msg.child_frame_id = child
    t = msg.transform.translation
    t.x, t.y, t.z = float(x), float(y), 0.0
    q = msg.transform.rotation
    q.x, q.y, q.z, q.w = yaw_to_quaternion(float(yaw))
    return msg


def odometry_to_state(msg: Odometry) -> RobotState:
    p = msg.pose.pose
    return RobotState(p.position.x, p.position.y, quaternion_to_yaw(p.orientation),
                      msg.twist.twist.linear.x, msg.twist.twist.angular.z)


def pose_measurement_to_state(msg: PoseWithCovarianceStamped) -> RobotState:
    """A pose-only measurement as a state with unknown (zero) velocities."""
    p = msg.pose.pose
    return RobotState(p.position.x, p.position.y, quaternion_to_yaw(p.orientation))


def make_pose_measurement(stamp_ns: int, frame_id: str, x: float, y: float, yaw: float,
                          position_std: float, yaw_std: float) -> PoseWithCovarianceStamped:
    msg = PoseWithCovarianceStamped()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.header.frame_id = frame_id
    _fill_pose(msg.pose.pose, x, y, yaw)
    cov = [0.0] * 36
    cov[0] = cov[7] = position_std ** 2
    cov[35] = yaw_std ** 2
    msg.pose.covariance = cov
    return msg


def reference_to_messages(stamp_ns: int, frame_id: str, child_frame_id: str,
                          sample: ReferenceSample):
    """(Odometry, AccelStamped) for the ``reference`` and ``reference_accel`` topics."""
    odom = make_odometry(stamp_ns, frame_id, child_frame_id, sample.x, sample.y, sample.yaw,
                         sample.v, sample.omega)
    accel = AccelStamped()
    accel.header = odom.header
    accel.header.frame_id = child_frame_id
    accel.accel.linear.x = float(sample.v_dot)
    accel.accel.angular.z = float(sample.omega_dot)
    return odom, accel


def odometry_to_reference(msg: Odometry, accel: AccelStamped | None = None) -> ReferenceSample:
    s = odometry_to_state(msg)
    v_dot = accel.accel.linear.x if accel is not None else 0.0
    omega_dot = accel.accel.angular.z if accel is not None else 0.0
    return ReferenceSample(s.x, s.y, s.yaw, s.v, s.omega, v_dot, omega_dot)


def make_cmd_vel(command: VelocityCommand, stamp_ns: int, frame_id: str, stamped: bool):
    """TwistStamped (stamp = time of the state it was computed from) or Twist."""
    twist = Twist()
    twist.linear.x = float(command.v)
    twist.angular.z = float(command.omega)
    if not stamped:
        return twist
    msg = TwistStamped()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.header.frame_id = frame_id
    msg.twist = twist
    return msg


def cmd_vel_to_command(msg) -> VelocityCommand:
    twist = msg.twist if isinstance(msg, TwistStamped) else msg
    return VelocityCommand(twist.linear.x, twist.angular.z)


def make_tracking_error(error: TrackingError, stamp_ns: int, frame_id: str) -> Vector3Stamped:
    """x along track (m), y lateral (m), z heading (rad), in the robot frame."""
    msg = Vector3Stamped()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.header.frame_id = frame_id
    msg.vector.x = float(error.along_track)
    msg.vector.y = float(error.lateral)
    msg.vector.z = float(error.heading)
    return msg


def path_to_points(msg) -> np.ndarray:
    """(n, 2) array of the x, y positions of a nav_msgs/Path's poses (m)."""
    return np.array([(p.pose.position.x, p.pose.position.y) for p in msg.poses], dtype=float).reshape(-1, 2)
