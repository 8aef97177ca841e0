"""Jumps of time over DDS: a bag looping with --clock (sim time back), a paused
player resuming (forward), and a restarted lockstep simulator (time from 0 again).

Before these were handled, a use_sim_time controller kept publishing its last
command forever after a backward jump (``now - state_stamp`` < 0 never timed
out), the reference published nothing after it, and a restarted simulator's
loop stalled on 'dropping out-of-order state'."""
from __future__ import annotations

import pytest
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock

from nmr_msgs_util import conversions as conv
from nmr_msgs_util.types import VelocityCommand
from nmr_sim.studies.process_runner import NodeSpec
from nmr_sim.studies.scenario import Scenario, closed_loop_nodes
from ros_probe import NS, stamp_s, wait_for_exit, wait_for_log

pytestmark = pytest.mark.integration

STEP_NS = 10_000_000  # the probe's sim clock advances 10 ms per tick


class SimTime:
    """A /clock publisher in the probe, and inputs stamped with its time: a robot at rest
    at the origin, a reference 1 m ahead at 0.5 m/s (the controller's command is v > 0)."""

    def __init__(self, probe, start_s: float, inputs: bool = True):
        self.probe, self.now_ns, self.inputs = probe, int(start_s / NS), inputs
        self.clock = probe.publisher(Clock, '/clock')
        self.odom = probe.publisher(Odometry, 'odom')
        self.reference = probe.publisher(Odometry, 'reference', 50)

    def jump_to(self, seconds: float) -> None:
        self.now_ns = int(seconds / NS)

    def tick(self) -> None:
        self.clock.publish(Clock(clock=conv.ns_to_stamp(self.now_ns)))
        if self.inputs:
            self.odom.publish(conv.make_odometry(self.now_ns, 'odom', 'base_link', 0.0, 0.0, 0.0, 0.0, 0.0))
            self.reference.publish(conv.make_odometry(self.now_ns, 'odom', 'reference', 1.0, 0.0, 0.0, 0.5, 0.0))
        self.now_ns += STEP_NS


def v_of(msg) -> float:
    return msg.twist.linear.x


def start_sim_time_controller(nodes, probe, start_s: float):
    nodes.start(NodeSpec('nmr_controllers', 'geometric_tracker', 'controller',
                         {'use_sim_time': True, 'rate': 50.0, 'input_timeout': 0.3}))
    sim = SimTime(probe, start_s)
    cmds = probe.subscribe(TwistStamped, 'cmd_vel', 100)
    for pub in (sim.clock, sim.odom, sim.reference):
        probe.wait_for_subscribers(pub)
    probe.wait_until_matched(cmds)
    assert probe.collect(cmds, lambda ms: bool(ms) and v_of(ms[-1]) > 0.1, every=sim.tick, period=0.005)
    return sim, cmds


@pytest.mark.parametrize('jump_to, word', [(10.5, 'back'), (90.0, 'forward')])
def test_controller_stops_resets_and_resumes_on_a_clock_jump(nodes, probe, jump_to, word):
    sim, cmds = start_sim_time_controller(nodes, probe, 20.0)
    before_ns = sim.now_ns
    cmds.clear()
    sim.jump_to(jump_to)  # the bag loops (or a paused player resumes): inputs go on at the new time

    def new_timeline(ms):
        return [m for m in ms if conv.stamp_to_ns(m.header.stamp) < before_ns - 5 * STEP_NS
                or conv.stamp_to_ns(m.header.stamp) > before_ns + 5 * STEP_NS]

    # a zero command on the new timeline, then commands again from fresh inputs
    assert probe.collect(cmds, lambda ms: any(v_of(m) == 0.0 for m in new_timeline(ms)), timeout=10.0,
                         every=sim.tick, period=0.005), [(stamp_s(m), v_of(m)) for m in cmds.messages[-5:]]
    first_zero = next(i for i, m in enumerate(cmds.messages) if v_of(m) == 0.0)
    assert probe.collect(cmds, lambda ms: any(v_of(m) > 0.1 for m in ms[first_zero:]), timeout=10.0,
                         every=sim.tick, period=0.005)
    assert wait_for_log(nodes, 'controller', f'time jumped {word} by', timeout=5.0), nodes.log('controller')
    # the last command of the old timeline was not sent on: nothing stamped after the jump moves
    # before the zero
    assert all(v_of(m) == 0.0 or stamp_s(m) * 1e9 <= before_ns for m in cmds.messages[:first_zero])


def test_plant_and_reference_follow_sim_time_back(nodes, probe):
    """A real-time plant and a reference on sim time: one log line each, the plant keeps its pose
    (no integration of negative time), the reference restarts its samples at the new time."""
    nodes.start(NodeSpec('nmr_sim', 'diff_drive_sim', 'diff_drive_sim',
                         {'use_sim_time': True, 'preset': 'ideal', 'rate': 50.0, 'cmd_vel_timeout': 5.0}))
    nodes.start(NodeSpec('nmr_sim', 'reference_trajectory', 'reference_trajectory',
                         {'use_sim_time': True, 'trajectory': 'circle'}))
    sim = SimTime(probe, 30.0, inputs=False)
    cmd = probe.publisher(TwistStamped, 'cmd_vel')
    odom = probe.subscribe(Odometry, 'odom', 100)
    reference = probe.subscribe(Odometry, 'reference', 100)
    probe.wait_for_subscribers(sim.clock, 2)
    probe.wait_for_subscribers(cmd)
    probe.wait_until_matched(odom)
    probe.wait_until_matched(reference)

    def tick():
        sim.tick()
        cmd.publish(conv.make_cmd_vel(VelocityCommand(0.5, 0.0), sim.now_ns, 'base_link', True))

    assert probe.collect(odom, lambda ms: len(ms) > 20 and ms[-1].pose.pose.position.x > 0.05, every=tick,
                         period=0.005)
    assert probe.collect(reference, lambda ms: len(ms) > 20, every=tick, period=0.005)
    last_x = odom.messages[-1].pose.pose.position.x
    odom.clear()
    reference.clear()
    sim.jump_to(5.0)
    assert probe.collect(odom, lambda ms: sum(stamp_s(m) < 20.0 for m in ms) > 20, every=tick, period=0.005)
    assert probe.collect(reference, lambda ms: sum(stamp_s(m) < 20.0 for m in ms) > 20, every=tick, period=0.005)
    after = [m for m in odom.messages if stamp_s(m) < 20.0]
    # the pose carries on from where it was (no jump, no negative integration)
    assert abs(after[0].pose.pose.position.x - last_x) < 0.1, (after[0].pose.pose.position.x, last_x)
    stamps = [stamp_s(m) for m in reference.messages if stamp_s(m) < 20.0]
    assert stamps[0] == pytest.approx(5.0, abs=0.1) and stamps == sorted(stamps)
    assert wait_for_log(nodes, 'diff_drive_sim', 'time jumped back by', timeout=5.0)
    assert wait_for_log(nodes, 'reference_trajectory', 'samples restart at', timeout=5.0)
    assert nodes.log('diff_drive_sim').count('time jumped') == 1, nodes.log('diff_drive_sim')


def test_a_stale_clock_after_a_jump_back_does_not_flood_the_reference(nodes, probe):
    """A /clock of the old timeline taken after the node's clock jumped back (two readers of one
    /clock: the node's and its time source's, in either order under load) must not move the
    reference to the old time: one did, and no sample of the new timeline came for 25 s. (Where
    the late tick reaches the time source too, the clock really jumps there and back, and the
    samples restart once more: a repeated stamp, not a flood.)"""
    nodes.start(NodeSpec('nmr_sim', 'reference_trajectory', 'reference_trajectory',
                         {'use_sim_time': True, 'trajectory': 'circle'}))
    sim = SimTime(probe, 30.0, inputs=False)
    probe.publisher(TwistStamped, 'cmd_vel')  # a controller for the reference to start for
    reference = probe.subscribe(Odometry, 'reference', 5000)
    probe.wait_for_subscribers(sim.clock)
    probe.wait_until_matched(reference)
    # up to the live edge: the start's burst (a second of samples behind the clock) all taken
    assert probe.collect(reference, lambda ms: bool(ms) and stamp_s(ms[-1]) > sim.now_ns * NS - 0.03,
                         every=sim.tick, period=0.005)
    stale_ns = sim.now_ns
    sim.jump_to(5.0)
    sim.tick()
    assert wait_for_log(nodes, 'reference_trajectory', 'samples restart at', probe=probe)
    sim.clock.publish(Clock(clock=conv.ns_to_stamp(stale_ns)))  # the old timeline's tick, late

    def new_timeline(ms):
        return [stamp_s(m) for m in ms if stamp_s(m) < 29.0]   # (the old one's last samples come on too)
    assert probe.collect(reference, lambda ms: len(new_timeline(ms)) > 20, every=sim.tick, period=0.005)
    probe.spin_for(0.5)  # what was published by then has arrived
    stamps = new_timeline(reference.messages)
    assert max(stamps) < sim.now_ns * NS + 0.1, (min(stamps), max(stamps), len(stamps))
    assert min(stamps) == pytest.approx(5.0, abs=0.1)


def test_lockstep_loop_survives_a_restarted_simulator(nodes):
    """The plant exits and a new one starts at sim time 0: the running controller and
    reference follow it, and the second run completes too."""
    specs = {s.name: s for s in closed_loop_nodes(Scenario(lockstep=True, duration=1.5, preset='ideal'))}
    for spec in specs.values():
        nodes.start(spec)
    assert wait_for_exit(nodes.processes['diff_drive_sim'], 90.0) == 0, nodes.log('diff_drive_sim')
    del nodes.processes['diff_drive_sim']
    nodes.start(specs['diff_drive_sim'])
    assert wait_for_exit(nodes.processes['diff_drive_sim'], 90.0) == 0, \
        nodes.log('diff_drive_sim') + nodes.log('controller')
    assert 'in 150 lockstep steps' in nodes.log('diff_drive_sim')
    # the reference restarts at the first new /clock it gets (discovery of the new plant's clock
    # may take a few of its steps: the controller holds the samples of the old run's first second)
    assert wait_for_log(nodes, 'reference_trajectory', 'time jumped back by', timeout=5.0)
    assert 'state stamps went back by' in nodes.log('controller') or 'time jumped back' in nodes.log('controller')
