"""``diff_drive_sim`` as a process over DDS, commanded by an in-test probe:
cmd_vel timeout, rejection of bad commands, Twist vs TwistStamped, lockstep
determinism and the lockstep deadline. Every test runs on its own domain."""
from __future__ import annotations

import math
import signal
import time

import numpy as np
import pytest
from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry

from nmr_msgs_util import conversions as conv
from nmr_msgs_util.types import VelocityCommand
from nmr_sim.studies.process_runner import NodeSpec
from nmr_sim.studies.scenario import Scenario, closed_loop_nodes
from ros_probe import NS, Probe, finite, stamp_s, wait_for_exit, wait_for_log

pytestmark = pytest.mark.integration

PLANT = 'diff_drive_sim'


def plant_spec(name: str = PLANT, namespace: str = '', **parameters) -> NodeSpec:
    return NodeSpec('nmr_sim', 'diff_drive_sim', name, {'preset': 'ideal', **parameters}, namespace=namespace)


def stamped(v: float, omega: float, stamp_ns: int = 0) -> TwistStamped:
    return conv.make_cmd_vel(VelocityCommand(v, omega), stamp_ns, 'base_link', True)


def unstamped(v: float, omega: float) -> Twist:
    return conv.make_cmd_vel(VelocityCommand(v, omega), 0, 'base_link', False)


def speed(msg: Odometry) -> float:
    return msg.twist.twist.linear.x


def pose_finite(msg: Odometry) -> bool:
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    return finite(p.x, p.y, q.z, q.w, msg.twist.twist.linear.x, msg.twist.twist.angular.z)


def test_cmd_vel_timeout_stops_the_robot(nodes, probe):
    timeout, rate = 0.3, 50.0
    nodes.start(plant_spec(rate=rate, cmd_vel_timeout=timeout))
    cmd = probe.publisher(TwistStamped, 'cmd_vel')
    truth = probe.subscribe(Odometry, 'ground_truth', 100)
    probe.wait_for_subscribers(cmd)
    # drive until the ideal robot moves at the commanded speed
    drive = lambda: cmd.publish(stamped(0.5, 0.0, probe.now_ns()))  # noqa: E731
    assert probe.collect(truth, lambda ms: ms and speed(ms[-1]) == pytest.approx(0.5), every=drive)
    for _ in range(10):  # keep commanding for a while so the robot is in steady motion
        drive()
        probe.spin_for(0.02)
    last_cmd = probe.now_ns() * NS
    drive()
    truth.clear()
    assert probe.collect(truth, lambda ms: any(speed(m) == 0.0 for m in ms), timeout=10.0)
    stop = next(m for m in truth.messages if speed(m) == 0.0)
    moving = [m for m in truth.messages if stamp_s(m) < stamp_s(stop)]
    lag = stamp_s(stop) - last_cmd
    print(f'cmd_vel timeout {timeout} s at {rate} Hz: stopped {lag:.3f} s after the last command')
    # not before the timeout (the plant stops on the receive time, >= the publish time) ...
    assert lag > timeout
    assert len(moving) >= 5 and all(speed(m) == pytest.approx(0.5) for m in moving)  # 50 Hz: ~15
    # ... and within the timeout + one period + delivery and scheduling lag on a loaded machine
    assert lag < timeout + 1.0 / rate + 0.4  # unloaded: +0.003..0.02 s
    # and it stays stopped
    truth.clear()
    probe.spin_for(0.3)
    assert len(truth) > 5 and all(speed(m) == 0.0 for m in truth.messages)
    nodes.check_alive()


@pytest.mark.parametrize('bad', [(math.nan, 0.0), (0.0, math.inf), (1e9, 0.0), (0.3, -math.inf)],
                         ids=['nan_v', 'inf_omega', '1e9_v', 'neg_inf_omega'])
def test_bad_commands_are_rejected_and_the_node_keeps_running(nodes, probe, bad):
    # a long cmd_vel timeout, so a stop at once cannot be the timeout's
    nodes.start(plant_spec(rate=50.0, cmd_vel_timeout=2.0))
    cmd = probe.publisher(TwistStamped, 'cmd_vel')
    truth = probe.subscribe(Odometry, 'ground_truth', 100)
    probe.wait_for_subscribers(cmd)
    good = lambda: cmd.publish(stamped(0.4, 0.2, probe.now_ns()))  # noqa: E731
    assert probe.collect(truth, lambda ms: ms and speed(ms[-1]) == pytest.approx(0.4), every=good)
    # one bad command replaces the motion by a stop at the next tick (not after the timeout)
    sent = probe.now_ns() * NS
    cmd.publish(stamped(*bad, probe.now_ns()))
    truth.clear()
    assert probe.collect(truth, lambda ms: any(speed(m) == 0.0 for m in ms), timeout=10.0)
    stop = next(m for m in truth.messages if speed(m) == 0.0)
    print(f'bad command {bad}: stopped {stamp_s(stop) - sent:.3f} s after it was sent')
    assert stamp_s(stop) - sent < 0.5, 'a bad command must stop the robot at once, not after cmd_vel_timeout'
    # bad commands keep arriving: the robot stays stopped with a finite pose
    truth.clear()
    probe.spin_until(lambda: False, timeout=0.5, every=lambda: cmd.publish(stamped(*bad, probe.now_ns())))
    assert len(truth) > 10
    assert all(speed(m) == 0.0 and m.twist.twist.angular.z == 0.0 and pose_finite(m) for m in truth.messages)
    assert 'rejected cmd_vel' in nodes.log(PLANT)
    nodes.check_alive()
    # a good command afterwards moves it again
    truth.clear()
    assert probe.collect(truth, lambda ms: ms and speed(ms[-1]) == pytest.approx(0.4), timeout=5.0, every=good)
    nodes.check_alive()


def test_plants_follow_the_cmd_vel_type_that_is_published(nodes, probe, domain_id):
    """teleop_twist_keyboard publishes Twist, a stamped controller TwistStamped: a real-time
    plant names a publisher of the other type, follows its type while it is the only one,
    and goes back to its configured type when that is published too."""
    # /stamped: the default (TwistStamped); /plain: stamped_cmd_vel:=false (Twist)
    nodes.start(plant_spec('plant_stamped', '/stamped', rate=50.0))
    nodes.start(plant_spec('plant_plain', '/plain', rate=50.0, stamped_cmd_vel=False))
    truth = {ns: probe.subscribe(Odometry, f'/{ns}/ground_truth', 100) for ns in ('stamped', 'plain')}
    configured = {'stamped': 'geometry_msgs/msg/TwistStamped', 'plain': 'geometry_msgs/msg/Twist'}
    # the other type on each topic comes from a second participant (one topic, one type per participant)
    with Probe(domain_id, 'other_types') as other:
        other_pub = {'stamped': (other.publisher(Twist, '/stamped/cmd_vel'), lambda: unstamped(0.5, 0.0)),
                     'plain': (other.publisher(TwistStamped, '/plain/cmd_vel'),
                               lambda: stamped(0.5, 0.0, other.now_ns()))}

        def drive_until(ns, condition, also=None, timeout=20.0):
            end = time.monotonic() + timeout
            while time.monotonic() < end:
                pub, make = other_pub[ns]
                pub.publish(make())
                if also:
                    also()
                other.spin_for(0.01)
                probe.spin_for(0.01)
                if condition(truth[ns].messages):
                    return True
            return False

        for ns in truth:
            probe.wait_for_messages(truth[ns], 1)
            assert drive_until(ns, lambda ms: ms and speed(ms[-1]) == pytest.approx(0.5)), ns
            log = nodes.log(f'plant_{ns}')
            other_type = 'geometry_msgs/msg/Twist' if ns == 'stamped' else 'geometry_msgs/msg/TwistStamped'
            assert f'/other_types publishes /{ns}/cmd_vel as {other_type}' in log, log
            assert f'cmd_vel: now subscribed as {other_type}' in log, log
        # the configured type published as well (at 0.3 m/s): it wins
        right = {'stamped': (probe.publisher(TwistStamped, '/stamped/cmd_vel'), lambda: stamped(0.3, 0.0, probe.now_ns())),
                 'plain': (probe.publisher(Twist, '/plain/cmd_vel'), lambda: unstamped(0.3, 0.0))}
        for ns, (pub, make) in right.items():
            assert drive_until(ns, lambda ms: ms and speed(ms[-1]) == pytest.approx(0.3),
                               also=lambda: pub.publish(make())), ns
            assert f'cmd_vel: now subscribed as {configured[ns]}' in nodes.log(f'plant_{ns}')
    nodes.check_alive()


def ground_truth_series(run) -> np.ndarray:
    g = run.ground_truth
    return np.column_stack([g.t, g.x, g.y, g.yaw, g.v, g.omega])


def test_lockstep_runs_are_bit_identical_for_one_seed(closed_loop):
    # lockstep speed is whatever the shared machine gives: a generous wall-time limit per run
    common = dict(lockstep=True, preset='mart_like', trajectory='circle', duration=2.0, timeout=300.0)
    runs = [closed_loop(seed=seed, **common)[0] for seed in (7, 7, 8)]
    a, b, c = (ground_truth_series(r) for r in runs)
    steps = 200  # 2 s at 100 Hz, plus the final state at 2 s
    grid = np.round(np.arange(steps + 1) * 0.01, 6)
    for series in (a, b, c):
        # one sample per 10 ms step; the recorder may miss at most the final one at exit
        assert len(series) >= steps and np.array_equal(np.round(series[:steps, 0], 6), grid[:steps]), series[:, 0]
    n = min(len(a), len(b), len(c))
    a, b, c = a[:n], b[:n], c[:n]
    assert np.all(np.isfinite(a))
    assert a.tobytes() == b.tobytes()  # bit-identical, noise included
    # a different seed: a different noise realisation (mart_like has wheel noise)
    differ = np.abs(a[:, 1:] - c[:, 1:]).max()
    print(f'{n} steps; seed 7 vs 7 bit-identical; seed 7 vs 8: largest ground-truth difference {differ:.3g}')
    assert np.array_equal(a[:, 0], c[:, 0]) and differ > 1e-6


def test_lockstep_plant_ends_with_an_error_when_its_controller_dies(nodes, probe):
    lockstep_timeout = 1.0
    scenario = Scenario(lockstep=True, preset='ideal', duration=0.0, plant_parameters={
        'lockstep_timeout': lockstep_timeout})
    for spec in closed_loop_nodes(scenario):
        nodes.start(spec)
    truth = probe.subscribe(Odometry, 'ground_truth', 100)
    # running: sim time advances (the plant steps only when the controller answers)
    assert probe.collect(truth, lambda ms: len(ms) >= 50, timeout=60.0), len(truth)
    nodes.check_alive()
    killed = time.monotonic()
    nodes.stop('controller', sig=signal.SIGKILL)
    plant = nodes.processes[PLANT]
    # the deadline is the plant's watchdog reporting the error; exiting (tear-down) comes after
    assert wait_for_log(nodes, PLANT, 'error:', timeout=lockstep_timeout + 30.0), nodes.log(PLANT)[-2000:]
    reported = time.monotonic() - killed
    code = wait_for_exit(plant, 30.0)
    took = time.monotonic() - killed
    log = nodes.log(PLANT)
    print(f'lockstep_timeout {lockstep_timeout} s: plant reported the error {reported:.2f} s and exited '
          f'{took:.2f} s after the controller died, code {code}')
    assert code == 2, log[-2000:]
    errors = [line for line in log.splitlines() if line.startswith('error:')]
    assert len(errors) == 1 and 'lockstep: no cmd_vel stamped' in errors[0], log[-2000:]
    assert 'Traceback' not in log and 'Error occurred at:' not in log and 'FATAL' not in log, log[-2000:]
    # within the deadline + the watchdog period (0.1 s) + a load margin (unloaded: +0.1 s;
    # seen up to +3 s at a load average of 50 on 2 cores); the last step may have been
    # published a few ms before the kill
    assert lockstep_timeout - 0.1 < reported < lockstep_timeout + 5.0
    assert took < reported + 10.0
