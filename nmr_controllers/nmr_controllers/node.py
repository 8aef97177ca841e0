"""The one controller node every law runs in (thin: messages and parameters only)."""
from __future__ import annotations

import dataclasses
import math
import time
from typing import Optional

from geometry_msgs.msg import AccelStamped, PoseWithCovarianceStamped, Twist, TwistStamped, Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from nmr_controllers.interface import law_class
from nmr_controllers.large_error import LargeErrorLimits, LargeErrorRegime
from nmr_controllers.limits import CommandLimiter, CommandLimits
from nmr_msgs_util import conversions as conv
from nmr_msgs_util.graph import TypeMismatchWatch
from nmr_msgs_util.node_main import flush
from nmr_msgs_util.qos import stream_qos
from nmr_msgs_util.reference_buffer import ReferenceBuffer
from nmr_msgs_util.reference_pairing import ReferencePairing
from nmr_msgs_util.ros_params import DataclassParameters, declare, parameters_help
from nmr_msgs_util.time_jumps import describe_jump, watch_time_jumps
from nmr_msgs_util.types import RobotState, VelocityCommand
from nmr_msgs_util.wait_report import WaitReport

NS = 1e-9
NODE_NAME = 'controller'  # every law: `ros2 param set /controller ...` works whichever runs
ZERO = VelocityCommand(0.0, 0.0)


class ControllerNode(Node):
    """Outer-loop pose controller: one node for every law of nmr_controllers.

    Node name: ``controller`` for every law (``-r __node:=...`` renames it).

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

    Safety: a state or reference more than input_timeout old (or in the future)
    stops the robot (zero command) and resets the law; so does a jump of the
    node's clock (bag --loop, restarted simulator, paused player) or of the
    input stamps by more than time_jump_threshold. A cmd_vel subscriber of the
    other type (Twist vs TwistStamped) is named once in a warning. SIGINT/SIGTERM
    in real time while commanding: one last zero command, acknowledged by the
    robot (up to 1 s) before the node goes (in lockstep the plant holds the robot
    between its stamps).

    Parameters (the law's gains are listed below):
      rate [Hz] control rate in real time (read-only)
      lockstep [bool] compute once per odom stamp, with the reference of
              that stamp, instead of on a timer (read-only)
      input_timeout [s] zero command when the state or reference is older
      time_jump_threshold [s] forward clock step counted as a jump (read-only)
      max_linear [m/s], max_angular [rad/s], max_linear_accel [m/s^2],
      max_angular_accel [rad/s^2]: command saturation
      max_position_error [m], max_heading_error [rad], max_linear_correction [m/s],
      max_angular_correction [rad/s]: the large-error regime of the tracking laws
              (nmr_controllers.large_error; 0 = off)
      stamped_cmd_vel [bool] (read-only), base_frame, frame_prefix (read-only),
      wait_for_subscribers (lockstep: cmd_vel subscribers before the first command),
      measurement ('odom' | 'pose': which input the law gets; default: the law's own),
      use_reference_accel (pair reference with reference_accel of the same stamp,
              when a reference_accel publisher exists)
    """

    @classmethod
    def help(cls, law_name: str) -> str:
        """``--help``: the node's topics and parameters, then this law's gains."""
        law = law_class(law_name)
        regime = f'\n{parameters_help(LargeErrorLimits, "Large-error regime")}' if _tracks_path(law) else ''
        return (f'{law_name}: {(law.__doc__ or "").strip().splitlines()[0]}\n\n{cls.__doc__}\n'
                f'{parameters_help(law.Gains, f"Gains of {law_name}")}\n'
                f'{parameters_help(CommandLimits, "Command limits")}{regime}')

    def __init__(self, law_name: str):
        super().__init__(NODE_NAME)
        cls = law_class(law_name)
        self._gains = DataclassParameters(self, cls.Gains, on_change=self._set_gains)
        self.law = cls(self._gains.value)
        self._limits = DataclassParameters(self, CommandLimits, on_change=self._set_limits)
        self._limiter = CommandLimiter(self._limits.value)
        self._regime = self.law
        if _tracks_path(cls):
            # far off (hot swap, restart, stall) the law sees a bounded error and asks for a bounded correction
            self._large_error = DataclassParameters(self, LargeErrorLimits, on_change=self._set_large_error)
            self._regime = LargeErrorRegime(self.law, self._large_error.value)
        rate = self._declare_parameters(cls)
        self._state: Optional[RobotState] = None
        self._state_stamp: Optional[int] = None
        self._dropped: Optional[tuple] = None  # the last out-of-order (stamp, state)
        self._tick_stamp: Optional[int] = None
        self._last_computed: Optional[int] = None
        self._stopped = True
        self._stop_told = False  # a stop was logged: say so when commands resume
        self._references = ReferenceBuffer()
        self._pairing = ReferencePairing()
        self._unpaired_told = 0
        self._waiting_since: Optional[float] = None
        self._waits = WaitReport(lambda text: self.get_logger().info(f'lockstep: {text}'))
        self._create_interfaces()
        self._jumps = watch_time_jumps(self, self._on_time_jump)
        self._jump_threshold_ns = int(self.get_parameter('time_jump_threshold').value / NS)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0, self._cmd_types.check, clock=steady)
        if self._lockstep:
            # sim time stands still while the plant waits for us: poll the gate on the wall clock
            self.create_timer(0.05, self._lockstep_poll, clock=steady)
        else:
            self.create_timer(1.0 / rate, self._on_timer)
        self.get_logger().info(f'{law_name}: {self._gains.value}, {"lockstep" if self._lockstep else f"{rate} Hz"}')

    def _declare_parameters(self, cls) -> float:
        """The node's own parameters (the law's gains and the limits are declared apart); returns the rate."""
        rate = declare(self, 'rate', 100.0, 'control rate in real time', 'Hz', 0.1, 2000.0, read_only=True)
        self._period = 1.0 / rate  # the limiter's dt when the time since the last command is unknown
        self._lockstep = declare(self, 'lockstep', False,
                                 'compute once per odom stamp (lockstep sim time) instead of on a timer',
                                 read_only=True)
        self._timeout_ns = int(declare(self, 'input_timeout', 0.5, 'zero command when an input is older',
                                       's', 0.001, 60.0) / NS)
        self._stamped = declare(self, 'stamped_cmd_vel', True, 'publish TwistStamped (else Twist)',
                                read_only=True)
        prefix = declare(self, 'frame_prefix', '', "prefix of the frame ids, e.g. 'robot1/'", read_only=True)
        self._base_frame = prefix + declare(self, 'base_frame', 'base_link', 'robot body frame id',
                                            read_only=True)
        self._use_accel = declare(self, 'use_reference_accel', True,
                                  'pair each reference with its reference_accel (dv_ref/dt, domega_ref/dt) '
                                  'when one is published; false: take them as zero', read_only=True)
        self._wait_for = declare(self, 'wait_for_subscribers', 1,
                                 'lockstep: cmd_vel subscribers (plant, recorder) needed before the first command',
                                 '', 0, 1000, read_only=True)
        # a state-feedback law may also be fed the noisy pose alone (to compare with output feedback)
        self._pose_only = declare(self, 'measurement', cls.measurement,
                                  "input: 'odom' (pose and velocity) or 'pose' (pose_measurement only)",
                                  options=('odom', 'pose'), read_only=True) == 'pose'
        return rate

    def _create_interfaces(self) -> None:
        # lockstep: every command and error reaches a recorder that lags behind or matches late
        qos = stream_qos(self._lockstep, 10)
        cmd_type = TwistStamped if self._stamped else Twist
        self._cmd_pub = self.create_publisher(cmd_type, 'cmd_vel', qos)
        self._cmd_types = TypeMismatchWatch(self, self._cmd_pub, cmd_type,
                                            f'set stamped_cmd_vel:={str(not self._stamped).lower()} on this node')
        self._error_pub = self.create_publisher(Vector3Stamped, 'tracking_error', qos)
        if self._pose_only:
            self.create_subscription(PoseWithCovarianceStamped, 'pose_measurement', self._on_pose, 10)
        else:
            self.create_subscription(Odometry, 'odom', self._on_odom, 10)
        self.create_subscription(Odometry, 'reference', self._on_reference, 50)
        self._accel_sub = self.create_subscription(AccelStamped, 'reference_accel', self._on_accel, 50)

    # -- parameters -------------------------------------------------------
    def _set_gains(self, gains) -> None:
        self.law.gains = gains

    def _set_limits(self, limits) -> None:
        self._limiter.limits = limits

    def _set_large_error(self, limits) -> None:
        self._regime.limits = limits

    # -- time jumps ---------------------------------------------------------
    def _on_time_jump(self, delta_ns: int) -> None:
        self._restart(describe_jump(delta_ns), self.get_clock().now().nanoseconds)

    def _restart(self, why: str, around: int) -> None:
        """Zero command and a fresh law; keep only the inputs stamped within input_timeout of ``around``
        (those of the new timeline, which may arrive before the jump of /clock)."""
        self.get_logger().warn(f'{why}: commanding zero velocity, restarting {type(self.law).__name__}')
        self._stop(None)
        self._stop_told = True
        low, high = around - self._timeout_ns, around + self._timeout_ns
        if self._state_stamp is not None and not low <= self._state_stamp <= high:
            self._state = self._state_stamp = self._tick_stamp = None
        self._last_computed = None
        dropped, self._dropped = self._dropped, None
        if dropped is not None and low <= dropped[0] <= high:
            # the new timeline's first state came before /clock jumped, and was refused as out of order
            self._state_stamp = None
            self._on_state(*dropped)
        self._references.retain(low, high)
        self._pairing.retain(low, high)

    def _regressed(self, stamp: int, newest: Optional[int]) -> bool:
        return newest is not None and newest - stamp > self._jump_threshold_ns

    # -- inputs -------------------------------------------------------------
    def _accept_state(self, stamp: int, state: RobotState) -> bool:
        if self._regressed(stamp, self._state_stamp):
            self._restart(f'state stamps went back by {(self._state_stamp - stamp) * NS:.3f} s '
                          '(restarted source or looping bag)', stamp)
        elif self._state_stamp is not None and stamp < self._state_stamp:
            self.get_logger().warn(f'dropping out-of-order state stamped {stamp * NS:.3f} s',
                                   throttle_duration_sec=1.0)
            self._dropped = (stamp, state)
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
        newest = self._references.newest_stamp()
        if self._regressed(stamp, newest):
            self.get_logger().warn(f'reference stamps went back by {(newest - stamp) * NS:.3f} s: '
                                   'dropping the references of the old timeline')
            self._references.retain(stamp - self._timeout_ns, stamp + self._timeout_ns)
            self._pairing.retain(stamp - self._timeout_ns, stamp + self._timeout_ns)
        # lockstep waits for the accel of each stamp (deterministic), but only while
        # someone publishes reference_accel; real time uses the reference at once
        wait = self._lockstep and self._use_accel and self._accel_sub.get_publisher_count() > 0
        self._add_references(self._pairing.add_reference(stamp, msg, wait))

    def _on_accel(self, msg: AccelStamped) -> None:
        if self._use_accel:
            self._add_references(self._pairing.add_accel(conv.stamp_to_ns(msg.header.stamp), msg))

    def _add_references(self, entries) -> None:
        if self._pairing.unpaired > self._unpaired_told:
            self._unpaired_told = self._pairing.unpaired
            self.get_logger().warn(f'{self._pairing.unpaired} references without reference_accel so far: using '
                                   'zero dv/dt, domega/dt for them', throttle_duration_sec=5.0)
        for stamp, msg, accel in entries:
            sample = conv.odometry_to_reference(msg, accel)
            # refuse a non-finite sample (it would saturate the command, see _on_state): the
            # buffer extrapolates the last good one until it is older than input_timeout
            if not _finite(sample):
                self.get_logger().warn(f'dropping non-finite reference stamped {stamp * NS:.3f} s: {sample}',
                                       throttle_duration_sec=1.0)
                continue
            self._references.add(stamp, sample)
        if entries and self._lockstep:
            self._try_lockstep()

    # -- control ------------------------------------------------------------
    def _lockstep_blocker(self) -> Optional[str]:
        """What the next lockstep command waits for, or None when it can be computed."""
        tick = self._tick_stamp
        if tick is None or self._state is None:
            return 'the first state on ' + ('pose_measurement' if self._pose_only else 'odom')
        if tick == self._last_computed:
            return f'the state after {tick * NS:.3f} s'
        subscribers = self._cmd_pub.get_subscription_count()
        if self._last_computed is None and subscribers < self._wait_for:
            return f'{self._wait_for} cmd_vel subscribers (have {subscribers})'
        newest = self._references.newest_stamp()
        if newest is None or newest < tick:
            accel = ' and reference_accel' if self._accel_sub.get_publisher_count() and self._use_accel else ''
            return f'reference{accel} stamped {tick * NS:.3f} s (newest: ' + \
                ('none' if newest is None else f'{newest * NS:.3f} s') + ')'
        return None

    def _try_lockstep(self) -> None:
        blocker = self._lockstep_blocker()
        if blocker is None:
            self._waiting_since = None
            self._last_computed = self._tick_stamp
            self._compute(self._tick_stamp)
        elif self._waiting_since is None:
            self._waiting_since = time.monotonic()

    def _lockstep_poll(self) -> None:
        self._try_lockstep()
        if self._waiting_since is not None:
            self._waits.report(self._lockstep_blocker(), self._waiting_since, time.monotonic())

    def _fresh(self, stamp: Optional[int], now: int) -> bool:
        # a stamp in the future is as wrong as a stale one (a clock that went back)
        return stamp is not None and -self._timeout_ns <= now - stamp <= self._timeout_ns

    def _on_timer(self) -> None:
        now = self.get_clock().now().nanoseconds
        if not self._fresh(self._state_stamp, now):
            self._stop('no fresh state')
        elif not self._fresh(self._references.newest_stamp(), now):
            self._stop('no fresh reference')
        else:
            self._compute(self._state_stamp)

    def _compute(self, stamp: int) -> None:
        found = self._references.at(stamp)
        if found is None:
            self._stop('no reference near the state stamp')
            return
        reference, _ = found
        output = self._regime.compute(stamp * NS, self._state, reference)
        if not _finite(output.command):
            # the limiter clips NaN to full saturation: never send it
            self._stop('non-finite law output')
            return
        if not self._limiter.started:
            # a law started against a moving robot (hot swap, restart) ramps from the
            # robot's measured motion, not from standstill
            self._limiter.reset(VelocityCommand(self._state.v, self._state.omega))
        command = self._limiter.limit_at(output.command, stamp, self._period)
        if self._stop_told:
            self.get_logger().info('inputs fresh again: commanding')
        self._stopped = self._stop_told = False
        self._cmd_pub.publish(conv.make_cmd_vel(command, stamp, self._base_frame, self._stamped))
        self._error_pub.publish(conv.make_tracking_error(output.error, stamp, self._base_frame))

    def close(self) -> None:
        """Stopped (SIGINT/SIGTERM, see node_main): a robot still moving gets a zero command
        now rather than after its own cmd_vel timeout; the last commands and errors reach the
        robot and the recorder before the node goes."""
        if not self._stopped and not self._lockstep:
            self._stop('shutting down')
        flush(self, (self._cmd_pub, self._error_pub))

    def _stop(self, why: Optional[str]) -> None:
        """Zero command; the law restarts from scratch when inputs return (``why`` is logged once)."""
        if not self._stopped:
            if why:
                self.get_logger().warn(f'{why}: commanding zero velocity')
                self._stop_told = True
            self.law.reset()
            self._stopped = True
        self._limiter.reset()
        stamp = self.get_clock().now().nanoseconds
        self._cmd_pub.publish(conv.make_cmd_vel(ZERO, stamp, self._base_frame, self._stamped))


def _tracks_path(law) -> bool:
    """A tracking law runs in the large-error regime; a set-point law (``tracks_path = False``) does not."""
    return getattr(law, 'tracks_path', True)


def _finite(values) -> bool:
    """Every field of a (dataclass) sample of floats is finite."""
    return all(math.isfinite(getattr(values, f.name)) for f in dataclasses.fields(values))
