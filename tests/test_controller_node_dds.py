"""Reliability of the controller node over DDS: stale, out-of-order and
non-finite inputs (published by an in-test probe), a controller killed under
a real-time plant, and a plant restart under a running controller."""
from __future__ import annotations

import math
import signal
import time

import pytest
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry

from nmr_msgs_util import conversions as conv
from nmr_sim.studies.process_runner import NodeSpec
from nmr_sim.studies.scenario import Scenario, closed_loop_nodes
from ros_probe import NS, finite, stamp_s, wait_for_log

pytestmark = pytest.mark.integration

RATE = 50.0  # controller rate [Hz]
INPUT_TIMEOUT = 0.3  # s
# the first zero command after inputs stop being usable: within the input timeout, two
# control periods and a scheduling margin for a loaded 2-core machine
STOP_WITHIN = INPUT_TIMEOUT + 2.0 / RATE + 0.45  # unloaded: +0.00..0.05 s


def controller_spec(law: str = 'geometric_tracker', **parameters) -> NodeSpec:
    return NodeSpec('nmr_controllers', law, 'controller',
                    {'rate': RATE, 'input_timeout': INPUT_TIMEOUT, **parameters})


def command(msg: TwistStamped):
    return msg.twist.linear.x, msg.twist.angular.z


class Inputs:
    """The controller's inputs, published by the probe: a robot at rest at the
    origin and a reference 1 m ahead moving at 0.5 m/s (the command is v > 0)."""

    def __init__(self, probe):
        self.probe = probe
        self.odom = probe.publisher(Odometry, 'odom')
        self.reference = probe.publisher(Odometry, 'reference', 50)
        self.state_age = 0.0  # s subtracted from the state stamp
        self.reference_age = 0.0
        self.reference_x = 1.0
        self.frozen_state_stamp = None  # publish this (older) stamp instead of now

    def publish(self) -> None:
        now = self.probe.now_ns()
        state_stamp = now - int(self.state_age / NS)
        if self.frozen_state_stamp is not None:
            self.frozen_state_stamp += 1_000_000  # in order among themselves, older than the last accepted
            state_stamp = self.frozen_state_stamp
        self.odom.publish(conv.make_odometry(state_stamp, 'odom', 'base_link', 0.0, 0.0, 0.0, 0.0, 0.0))
        self.reference.publish(conv.make_odometry(now - int(self.reference_age / NS), 'odom', 'reference',
                                                  self.reference_x, 0.0, 0.0, 0.5, 0.0))


def start_controller(nodes, probe, **parameters):
    nodes.start(controller_spec(**parameters))
    inputs = Inputs(probe)
    cmds = probe.subscribe(TwistStamped, 'cmd_vel', 100)
    probe.wait_for_subscribers(inputs.odom)
    probe.wait_for_subscribers(inputs.reference)
    return inputs, cmds


def moving(ms) -> bool:
    return bool(ms) and command(ms[-1])[0] > 0.1


def phase_until_zero(probe, inputs, cmds, what: str) -> float:
    """Publish the (degraded) inputs until the controller commands zero; return how long that took."""
    cmds.clear()
    started = time.monotonic()
    assert probe.collect(cmds, lambda ms: bool(ms) and command(ms[-1]) == (0.0, 0.0), timeout=10.0,
                         every=inputs.publish), what
    took = next(r for r, m in cmds.items if command(m) == (0.0, 0.0)) - started
    # it stays at zero while the degraded inputs go on
    cmds.clear()
    probe.spin_until(lambda: False, timeout=0.4, every=inputs.publish)
    assert len(cmds) >= 10 and all(command(m) == (0.0, 0.0) for m in cmds.messages), what
    print(f'{what}: zero command {took:.3f} s after the degradation began')
    return took


def phase_recovers(probe, inputs, cmds, what: str) -> None:
    cmds.clear()
    assert probe.collect(cmds, moving, timeout=5.0, every=inputs.publish), f'{what}: no recovery'


def test_stale_and_out_of_order_inputs_give_zero_command_then_recovery(nodes, probe):
    inputs, cmds = start_controller(nodes, probe)
    phase_recovers(probe, inputs, cmds, 'fresh inputs')
    # out-of-order state: stamps older than the newest accepted one are dropped, so the
    # state goes stale -> zero command
    inputs.frozen_state_stamp = probe.now_ns() - 1_000_000_000
    assert phase_until_zero(probe, inputs, cmds, 'out-of-order state') < STOP_WITHIN
    assert wait_for_log(nodes, 'controller', 'dropping out-of-order state', probe=probe)
    assert 'no fresh state: commanding zero velocity' in nodes.log('controller')
    inputs.frozen_state_stamp = None
    phase_recovers(probe, inputs, cmds, 'after out-of-order state')
    # a stale reference (stamped 2 s ago, in order for the buffer)
    inputs.reference_age = 2.0
    assert phase_until_zero(probe, inputs, cmds, 'stale reference') < STOP_WITHIN
    assert wait_for_log(nodes, 'controller', 'no fresh reference: commanding zero velocity', probe=probe)
    inputs.reference_age = 0.0
    phase_recovers(probe, inputs, cmds, 'after stale reference')
    nodes.check_alive()


def test_non_finite_reference_is_refused(nodes, probe):
    inputs, cmds = start_controller(nodes, probe)
    phase_recovers(probe, inputs, cmds, 'fresh inputs')
    for bad in (math.nan, math.inf):
        inputs.reference_x = bad
        cmds.clear()
        took = phase_until_zero(probe, inputs, cmds, f'reference x = {bad}')
        assert took < STOP_WITHIN
        assert all(finite(*command(m)) for m in cmds.messages)
        assert wait_for_log(nodes, 'controller', 'non-finite reference', probe=probe)
        inputs.reference_x = 1.0
        phase_recovers(probe, inputs, cmds, f'after reference x = {bad}')
    nodes.check_alive()


def test_non_finite_state_is_refused(nodes, probe):
    inputs, cmds = start_controller(nodes, probe)
    phase_recovers(probe, inputs, cmds, 'fresh inputs')
    good = inputs.odom.publish

    def nan_state(msg):
        msg.pose.pose.position.y = math.nan
        good(msg)
    inputs.odom.publish = nan_state
    assert phase_until_zero(probe, inputs, cmds, 'state y = nan') < STOP_WITHIN
    assert wait_for_log(nodes, 'controller', 'non-finite state', probe=probe)
    inputs.odom.publish = good
    phase_recovers(probe, inputs, cmds, 'after non-finite state')
    nodes.check_alive()


# -- closed loop on a real-time plant -------------------------------------------------
MAX_LINEAR_ACCEL, MAX_ANGULAR_ACCEL = 3.0, 6.0


def real_time_loop(nodes, **plant):
    scenario = Scenario(lockstep=False, preset='ideal', trajectory='circle', duration=0.0,
                        plant_parameters=plant,
                        controller_parameters={'max_linear_accel': MAX_LINEAR_ACCEL,
                                               'max_angular_accel': MAX_ANGULAR_ACCEL})
    specs = closed_loop_nodes(scenario)
    for spec in specs:
        nodes.start(spec)
    return {s.name: s for s in specs}


def test_killed_controller_stops_the_robot_within_cmd_vel_timeout(nodes, probe):
    cmd_timeout, rate = 0.3, 100.0
    real_time_loop(nodes, cmd_vel_timeout=cmd_timeout)
    truth = probe.subscribe(Odometry, 'ground_truth', 200)
    cmds = probe.subscribe(TwistStamped, 'cmd_vel', 200)
    # the circle ramps up from 2 s to 4 s: wait until the robot drives, and until the
    # probe's cmd_vel reader has matched the controller (discovery of the two topics
    # completes independently: under load the kill could otherwise come first)
    assert probe.spin_until(lambda: len(cmds) >= 5 and bool(truth.messages)
                            and truth.messages[-1].twist.twist.linear.x > 0.5, timeout=30.0), \
        f'{len(truth)} ground_truth and {len(cmds)} cmd_vel messages after 30 s'
    nodes.check_alive()
    killed = probe.now_ns() * NS
    nodes.stop('controller', sig=signal.SIGKILL)
    truth.clear()
    assert probe.collect(truth, lambda ms: any(m.twist.twist.linear.x == 0.0 for m in ms), timeout=10.0)
    stop = next(m for m in truth.messages if m.twist.twist.linear.x == 0.0)
    last_cmd = max(stamp_s(m) for m in cmds.messages)  # stamped with the state it answered
    lag = stamp_s(stop) - killed
    print(f'controller SIGKILLed: robot stopped {lag:.3f} s after the kill '
          f'({stamp_s(stop) - last_cmd:.3f} s after the stamp of the last command seen)')
    # not before the timeout: the plant stops cmd_vel_timeout after receiving its last
    # command, which is stamped (with the state it answered) before it was sent
    assert stamp_s(stop) - last_cmd > cmd_timeout
    # and within the timeout + one plant period + a load margin of the kill
    assert lag < cmd_timeout + 1.0 / rate + 0.45  # unloaded: -0.03..+0.01 s
    # and stays stopped: the next 10 samples by stamp (not by arrival: a loaded probe takes them in bursts)
    def after_stop(ms):
        return [m for m in ms if stamp_s(m) > stamp_s(stop)]
    assert probe.collect(truth, lambda ms: len(after_stop(ms)) >= 10, timeout=10.0)
    assert all(m.twist.twist.linear.x == 0.0 for m in after_stop(truth.messages))
    assert nodes.processes['diff_drive_sim'].poll() is None  # the plant runs on, stopped


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_stopped_controller_stops_the_robot_at_once(nodes, probe, sig):
    """A SIGINT/SIGTERM'ed controller sends a last zero command: the robot stops long before
    its own cmd_vel timeout (2 s here), which is all a SIGKILL leaves."""
    cmd_timeout = 2.0
    real_time_loop(nodes, cmd_vel_timeout=cmd_timeout)
    truth = probe.subscribe(Odometry, 'ground_truth', 200)
    cmds = probe.subscribe(TwistStamped, 'cmd_vel', 200)
    assert probe.spin_until(lambda: len(cmds) >= 5 and bool(truth.messages)
                            and truth.messages[-1].twist.twist.linear.x > 0.5, timeout=30.0)
    signalled = probe.now_ns() * NS
    truth.clear()
    assert nodes.stop('controller', sig=sig) == 0
    assert probe.collect(truth, lambda ms: any(m.twist.twist.linear.x == 0.0 for m in ms), timeout=5.0)
    lag = stamp_s(next(m for m in truth.messages if m.twist.twist.linear.x == 0.0)) - signalled
    print(f'controller signalled ({signal.Signals(sig).name}): robot stopped {lag:.3f} s later')
    assert lag < 1.0 < cmd_timeout  # unloaded: 0.008-0.013 s; only a zero command stops it this soon
    assert 'shutting down: commanding zero velocity' in nodes.log('controller')


def test_controller_resumes_within_rate_limits_after_a_plant_restart(nodes, probe):
    specs = real_time_loop(nodes)
    cmds = probe.subscribe(TwistStamped, 'cmd_vel', 200)
    truth = probe.subscribe(Odometry, 'ground_truth', 200)
    assert probe.collect(truth, lambda ms: bool(ms) and ms[-1].twist.twist.linear.x > 0.5, timeout=30.0)
    # the plant goes away: the controller stops (zero commands)
    nodes.stop('diff_drive_sim')
    del nodes.processes['diff_drive_sim']
    cmds.clear()
    assert probe.collect(cmds, lambda ms: len(ms) >= 5 and all(command(m) == (0.0, 0.0) for m in ms[-5:]),
                         timeout=10.0)
    # a fresh plant (back at the origin, far from the reference, which ran on)
    cmds.clear()
    nodes.start(specs['diff_drive_sim'])
    assert probe.collect(cmds, lambda ms: sum(1 for m in ms if command(m) != (0.0, 0.0)) >= 50, timeout=30.0)
    nodes.check_alive()
    ms = cmds.messages
    first = next(i for i, m in enumerate(ms) if command(m) != (0.0, 0.0))
    assert first > 0  # the resumed series starts from the stop
    period_ns = int(1e9 / min(Scenario.rate, 100.0))  # the loop's controller rate (closed_loop_nodes)
    ns = [conv.stamp_to_ns(m.header.stamp) for m in ms]
    worst_v = worst_w = 0.0
    for i in range(first, len(ms)):
        (v0, w0), (v1, w1) = command(ms[i - 1]), command(ms[i])
        if (v1, w1) == (0.0, 0.0):
            continue  # a deliberate stop (stale input) may come at once
        # the limiter's dt: the state-stamp step, or one control period after a stop
        # (the stop commands are stamped with the wall clock, not a state)
        dt_ns = ns[i] - ns[i - 1] if i > first and ns[i] > ns[i - 1] else period_ns
        dt = dt_ns * NS
        worst_v = max(worst_v, abs(v1 - v0) / (MAX_LINEAR_ACCEL * dt))
        worst_w = max(worst_w, abs(w1 - w0) / (MAX_ANGULAR_ACCEL * dt))
    print(f'after the plant restart: first command {command(ms[first])}, largest step '
          f'{worst_v:.3f} of max_linear_accel*dt, {worst_w:.3f} of max_angular_accel*dt')
    assert worst_v <= 1.0 + 1e-9 and worst_w <= 1.0 + 1e-9
    # and it really was saturating (the restart put the robot far from the reference)
    assert max(abs(command(m)[0]) for m in ms[first:]) > 0.3
