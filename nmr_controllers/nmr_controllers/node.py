"""The one controller node every law runs in (thin: messages and parameters only)."""
from __future__ import annotations

import dataclasses
import math
from typing import Dict, Optional

from geometry_msgs.msg import AccelStamped, PoseWithCovarianceStamped, Twist, TwistStamped, Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from nmr_controllers.interface import law_class
from nmr_controllers.limits import CommandLimiter, CommandLimits
from nmr_msgs_util.reference_buffer import ReferenceBuffer
from nmr_msgs_util import conversions as conv
from nmr_msgs_util.ros_params import DataclassParameters, declare
from nmr_msgs_util.types import RobotState, VelocityCommand

NS = 1e-9
PAIRING_WINDOW = 64  # stamps a reference waits for its reference_accel (and vice versa)
ZERO = VelocityCommand(0.0, 0.0)


class ControllerNode(Node):
    """Outer-loop pose controller: one node for every law of nmr_controllers.

    Subscribes (relative names):
      odom (nav_msgs/Odometry)        measured state (state-feedback laws)
      pose_measurement (geometry_msgs/PoseWithCovarianceStamped)
                                      pose only (output-feedback laws, e.g. HGO)
      In lockstep each stamp of the law's input is one tick to answer.
      reference (nav_msgs/Odometry), reference_accel (geometry_msgs/AccelStamped)
    Publishes:
      cmd_vel (geometry_msgs/TwistStamped; Twist if stamped_cmd_vel:=false),
              stamped with the time of the state it was computed from
      tracking_error (geometry_msgs/Vector3Stamped): x along track [m],
              y lateral [m], z heading [rad], robot frame, p - p_ref

    Parameters: the law's gains (see `--help` of each law in the README),
      rate [Hz] control rate in real time (read-only)
      lockstep [bool] compute once per odom stamp, with the reference of
              that stamp, instead of on a timer (read-only)
      input_timeout [s] zero command when the state or reference is older
      max_linear [m/s], max_angular [rad/s], max_linear_accel [m/s^2],
      max_angular_accel [rad/s^2]: command saturation
      stamped_cmd_vel [bool] (read-only), base_frame (read-only),
      wait_for_subscribers (lockstep: cmd_vel subscribers before the first command),
      measurement ('odom' | 'pose': which input the law gets; default: the law's own),
      use_reference_accel (pair reference with reference_accel of the same stamp)
    """

    def __init__(self, law_name: str):
        super().__init__(law_name)
        cls = law_class(law_name)
        self._gains = DataclassParameters(self, cls.Gains, on_change=self._set_gains)
        self.law = cls(self._gains.value)
        self._limits = DataclassParameters(self, CommandLimits, on_change=self._set_limits)
        self._limiter = CommandLimiter(self._limits.value)
        rate = declare(self, 'rate', 50.0, 'control rate in real time', 'Hz', 0.1, 2000.0, read_only=True)
        self._period = 1.0 / rate  # the limiter's dt when the time since the last command is unknown
        self._lockstep = declare(self, 'lockstep', False,
                                 'compute once per odom stamp (lockstep sim time) instead of on a timer',
                                 read_only=True)
        self._timeout_ns = int(declare(self, 'input_timeout', 0.5, 'zero command when an input is older',
                                       's', 0.001, 60.0) / NS)
        self._stamped = declare(self, 'stamped_cmd_vel', True, 'publish TwistStamped (else Twist)',
                                read_only=True)
        self._base_frame = declare(self, 'base_frame', 'base_link', 'robot body frame id', read_only=True)
        self._use_accel = declare(self, 'use_reference_accel', True,
                                  'pair each reference with its reference_accel (dv_ref/dt, domega_ref/dt); '
                                  'false: take them as zero', read_only=True)
        self._wait_for = declare(self, 'wait_for_subscribers', 1,
                                 'lockstep: cmd_vel subscribers (plant, recorder) needed before the first command',
                                 '', 0, 1000, read_only=True)

        # a state-feedback law may also be fed the noisy pose alone (to compare with output feedback)
        self._pose_only = declare(self, 'measurement', cls.measurement,
                                  "input: 'odom' (pose and velocity) or 'pose' (pose_measurement only)",
                                  options=('odom', 'pose'), read_only=True) == 'pose'
        self._state: Optional[RobotState] = None
        self._state_stamp: Optional[int] = None
        self._tick_stamp: Optional[int] = None
        self._last_computed: Optional[int] = None
        self._last_stamp: Optional[int] = None  # stamp of the last published command
        self._stopped = True
        self._references = ReferenceBuffer()
        self._accels: Dict[int, AccelStamped] = {}  # accels whose reference has not arrived
        self._pending: Dict[int, Odometry] = {}  # references waiting for their accel

        # lockstep: a history deep enough for a recorder that lags behind (see plant_node)
        depth = 1000 if self._lockstep else 10
        self._cmd_pub = self.create_publisher(TwistStamped if self._stamped else Twist, 'cmd_vel', depth)
        self._error_pub = self.create_publisher(Vector3Stamped, 'tracking_error', depth)
        if self._pose_only:
            self.create_subscription(PoseWithCovarianceStamped, 'pose_measurement', self._on_pose, 10)
        else:
            self.create_subscription(Odometry, 'odom', self._on_odom, 10)
        self.create_subscription(Odometry, 'reference', self._on_reference, 50)
        self.create_subscription(AccelStamped, 'reference_accel', self._on_accel, 50)
        if self._lockstep:
            # sim time stands still while the plant waits for us: poll the gate on the wall clock
            self.create_timer(0.05, self._try_lockstep, clock=Clock(clock_type=ClockType.STEADY_TIME))
        else:
            self.create_timer(1.0 / rate, self._on_timer)
        self.get_logger().info(f'{law_name}: {self._gains.value}, {"lockstep" if self._lockstep else f"{rate} Hz"}')

    # -- parameters -------------------------------------------------------
    def _set_gains(self, gains) -> None:
        self.law.gains = gains

    def _set_limits(self, limits) -> None:
        self._limiter.limits = limits

    # -- inputs -------------------------------------------------------------
    def _accept_state(self, stamp: int, state: RobotState) -> bool:
        if self._state_stamp is not None and stamp < self._state_stamp:
            self.get_logger().warn(f'dropping out-of-order state stamped {stamp * NS:.3f} s',
                                   throttle_duration_sec=1.0)
            return False
        self._state, self._state_stamp = state, stamp
        return True

    def _on_state(self, stamp: int, state: RobotState) -> None:
        """The law's own input; in lockstep its stamp is the tick to answer."""
        # a NaN/Inf state would reach the law and come out of the limiter as a saturated
        # command: refuse it, so the last good state goes stale and the robot is stopped
        if not _finite(state):
            self.get_logger().warn(f'dropping non-finite state stamped {stamp * NS:.3f} s: {state}',
                                   throttle_duration_sec=1.0)
            return
        if self._accept_state(stamp, state) and self._lockstep:
            self._tick_stamp = stamp
            self._try_lockstep()

    def _on_odom(self, msg: Odometry) -> None:
        self._on_state(conv.stamp_to_ns(msg.header.stamp), conv.odometry_to_state(msg))

    def _on_pose(self, msg: PoseWithCovarianceStamped) -> None:
        self._on_state(conv.stamp_to_ns(msg.header.stamp), conv.pose_measurement_to_state(msg))

    def _on_reference(self, msg: Odometry) -> None:
        stamp = conv.stamp_to_ns(msg.header.stamp)
        accel = self._accels.pop(stamp, None)
        if accel is None and self._use_accel:
            # reference and reference_accel of one stamp arrive in either order: pair them.
            # Lockstep waits for the pair (deterministic); real time uses the reference at
            # once and adds its accel when that arrives.
            self._pending[stamp] = msg
            if len(self._pending) > PAIRING_WINDOW:
                self.get_logger().warn('reference without reference_accel: using zero dv/dt, domega/dt '
                                       '(set use_reference_accel:=false if none is published)',
                                       throttle_duration_sec=5.0)
                oldest = min(self._pending)
                if self._lockstep:
                    self._add_reference(oldest, self._pending[oldest], None)
                del self._pending[oldest]
            if self._lockstep:
                return
        self._add_reference(stamp, msg, accel)

    def _on_accel(self, msg: AccelStamped) -> None:
        stamp = conv.stamp_to_ns(msg.header.stamp)
        reference = self._pending.pop(stamp, None)
        if reference is not None:
            self._add_reference(stamp, reference, msg)
            return
        self._accels[stamp] = msg
        if len(self._accels) > PAIRING_WINDOW:
            self._accels.pop(min(self._accels))

    def _add_reference(self, stamp: int, msg: Odometry, accel: Optional[AccelStamped]) -> None:
        sample = conv.odometry_to_reference(msg, accel)
        # refuse a non-finite sample (it would saturate the command, see _on_state): the
        # buffer extrapolates the last good one until it is older than input_timeout
        if not _finite(sample):
            self.get_logger().warn(f'dropping non-finite reference stamped {stamp * NS:.3f} s: {sample}',
                                   throttle_duration_sec=1.0)
            return
        self._references.add(stamp, sample)
        if self._lockstep:
            self._try_lockstep()

    # -- control ------------------------------------------------------------
    def _try_lockstep(self) -> None:
        tick = self._tick_stamp
        if tick is None or tick == self._last_computed or self._state is None:
            return
        if self._last_computed is None and self._cmd_pub.get_subscription_count() < self._wait_for:
            return
        newest = self._references.newest_stamp()
        if newest is None or newest < tick:
            return  # the reference of this stamp has not arrived yet
        self._last_computed = tick
        self._compute(tick)

    def _on_timer(self) -> None:
        now = self.get_clock().now().nanoseconds
        if self._state is None or now - self._state_stamp > self._timeout_ns:
            self._stop('no fresh state')
            return
        newest = self._references.newest_stamp()
        if newest is None or now - newest > self._timeout_ns:
            self._stop('no fresh reference')
            return
        self._compute(self._state_stamp)

    def _compute(self, stamp: int) -> None:
        found = self._references.at(stamp)
        if found is None:
            self._stop('no reference near the state stamp')
            return
        reference, _ = found
        output = self.law.compute(stamp * NS, self._state, reference)
        if not _finite(output.command):
            # the limiter clips NaN to full saturation: never send it
            self._stop('non-finite law output')
            return
        # dt = 0 made the limiter skip its rate limit: after a stop (limiter at zero, stamp
        # unknown) the first command jumped to full saturation, and a timer tick that found
        # no newer state did the same. Use one control period then.
        dt = None if self._last_stamp is None else (stamp - self._last_stamp) * NS
        if dt is None or dt <= 0.0:
            dt = self._period
        command = self._limiter.limit(output.command, dt)
        self._last_stamp = stamp
        self._stopped = False
        self._cmd_pub.publish(conv.make_cmd_vel(command, stamp, self._base_frame, self._stamped))
        self._error_pub.publish(conv.make_tracking_error(output.error, stamp, self._base_frame))

    def _stop(self, why: str) -> None:
        """Zero command; the law restarts from scratch when inputs return."""
        if not self._stopped:
            self.get_logger().warn(f'{why}: commanding zero velocity')
            self.law.reset()
            self._stopped = True
        self._limiter.reset(ZERO)
        self._last_stamp = None
        stamp = self.get_clock().now().nanoseconds
        self._cmd_pub.publish(conv.make_cmd_vel(ZERO, stamp, self._base_frame, self._stamped))


def _finite(values) -> bool:
    """Every field of a (dataclass) sample of floats is finite."""
    return all(math.isfinite(getattr(values, f.name)) for f in dataclasses.fields(values))
