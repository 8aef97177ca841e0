"""Stalls over DDS: a plant, controller or reference process held up for 0.3 s (SIGSTOP).

A real robot keeps moving with its last command while its software is late. The
real-time plant used to drop the stalled interval (stamps jumped 0.309 s, the pose
0.05 m); now it integrates the time that elapsed, up to cmd_vel_timeout, publishes
every period of it late (none is lost), and the loop recovers from the error a stall
leaves."""
from __future__ import annotations

import math
import os
import signal

import pytest
from geometry_msgs.msg import TwistStamped, Vector3Stamped
from nav_msgs.msg import Odometry

from nmr_msgs_util import conversions as conv
from nmr_msgs_util.types import VelocityCommand
from nmr_sim.studies.process_runner import NodeSpec
from nmr_sim.studies.scenario import Scenario, closed_loop_nodes
from ros_probe import stamp_s

pytestmark = pytest.mark.integration

STALL_S = 0.3
SPEED = 0.5  # m/s
RATE = 50.0  # Hz


def stall(probe, proc, seconds: float = STALL_S) -> None:
    """Hold the process group for ``seconds`` while the probe keeps spinning (and publishing)."""
    os.killpg(proc.pid, signal.SIGSTOP)
    try:
        probe.spin_for(seconds)
    finally:
        os.killpg(proc.pid, signal.SIGCONT)


def test_stalled_plant_publishes_every_period_of_the_stall_late(nodes, probe):
    # the command stays valid through the stall, even on a loaded machine
    nodes.start(NodeSpec('nmr_sim', 'diff_drive_sim', 'diff_drive_sim',
                         {'preset': 'ideal', 'rate': RATE, 'cmd_vel_timeout': 2.0}))
    cmd = probe.publisher(TwistStamped, 'cmd_vel')
    odom = probe.subscribe(Odometry, 'odom', 100)
    probe.wait_for_subscribers(cmd)
    probe.wait_until_matched(odom)

    def drive():
        cmd.publish(conv.make_cmd_vel(VelocityCommand(SPEED, 0.0), probe.now_ns(), 'base_link', True))

    assert probe.collect(odom, lambda ms: bool(ms) and ms[-1].twist.twist.linear.x > 0.99 * SPEED, every=drive)
    before = len(odom)
    stall(probe, nodes.processes['diff_drive_sim'])
    assert probe.collect(odom, lambda ms: len(ms) > before + 10 + STALL_S * RATE, every=drive)
    ms = odom.messages[before - 1:]
    period = 1.0 / RATE
    # every period of the stall was published after it (its stamp on the timer's grid), the
    # robot driving on at its commanded speed through each
    steps = [(stamp_s(b) - stamp_s(a), b.pose.pose.position.x - a.pose.pose.position.x) for a, b in zip(ms, ms[1:])]
    assert max(gap for gap, _ in steps) < 1.5 * period, steps
    assert all(moved == pytest.approx(SPEED * gap, rel=0.05) for gap, moved in steps), steps
    assert stamp_s(ms[-1]) - stamp_s(ms[0]) > STALL_S


@pytest.mark.parametrize('stalled', ['controller', 'reference_trajectory', 'diff_drive_sim'])
def test_loop_recovers_from_a_stall(nodes, probe, stalled):
    """Kanayama, the law that was 1-2.8 m off for 25 s after a plant stall. The ideal plant: on
    mart_like Kanayama's 1990 gains can limit-cycle from any perturbation of a few cm (README)."""
    for spec in closed_loop_nodes(Scenario(controller='kanayama_tracker', trajectory='circle', preset='ideal',
                                           duration=0.0)):
        nodes.start(spec)
    errors = probe.subscribe(Vector3Stamped, 'tracking_error', 200)
    assert probe.collect(errors, lambda ms: len(ms) > 600, timeout=60.0), nodes.log('controller')
    stall(probe, nodes.processes[stalled])
    errors.clear()
    assert probe.collect(errors, lambda ms: bool(ms) and stamp_s(ms[-1]) - stamp_s(ms[0]) > 6.0, timeout=30.0)
    t0 = stamp_s(errors.messages[0])
    late = [math.hypot(m.vector.x, m.vector.y) for m in errors.messages if stamp_s(m) - t0 > 3.0]
    assert max(late) < 0.01, (stalled, max(late))
    assert all(abs(m.vector.z) < 0.05 for m in errors.messages if stamp_s(m) - t0 > 3.0)
