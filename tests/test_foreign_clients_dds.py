"""Clients the suite did not write, over DDS: a Twist publisher (teleop_twist_keyboard),
a Twist subscriber, a reference source without reference_accel, nodes left waiting,
a second /clock, and two namespaced lockstep loops in one domain."""
from __future__ import annotations

import dataclasses
import math

import pytest
from geometry_msgs.msg import Twist, TwistStamped
from mcap.reader import make_reader
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock

from nmr_msgs_util import conversions as conv
from nmr_sim.studies.process_runner import NodeSpec
from nmr_sim.studies.scenario import Scenario, closed_loop_nodes
from ros_probe import NS, wait_for_exit, wait_for_log

pytestmark = pytest.mark.integration


def plant(name='diff_drive_sim', **parameters) -> NodeSpec:
    return NodeSpec('nmr_sim', 'diff_drive_sim', name, {'preset': 'ideal', 'rate': 50.0, **parameters})


def controller(**parameters) -> NodeSpec:
    return NodeSpec('nmr_controllers', 'geometric_tracker', 'controller', parameters)


def test_plant_follows_a_twist_publisher_and_says_so(nodes, probe):
    """teleop_twist_keyboard publishes Twist; the default plant listens for TwistStamped."""
    nodes.start(plant())
    teleop = probe.publisher(Twist, 'cmd_vel')
    odom = probe.subscribe(Odometry, 'odom', 50)
    probe.wait_until_matched(odom)
    drive = Twist()
    drive.linear.x = 0.4
    assert probe.collect(odom, lambda ms: bool(ms) and ms[-1].twist.twist.linear.x > 0.35, timeout=20.0,
                         every=lambda: teleop.publish(drive), period=0.05), nodes.log('diff_drive_sim')
    log = nodes.log('diff_drive_sim')
    assert '/probe publishes /cmd_vel as geometry_msgs/msg/Twist' in log and 'stamped_cmd_vel:=false' in log, log
    assert 'now subscribed as geometry_msgs/msg/Twist' in log


def test_controller_names_a_cmd_vel_subscriber_of_the_other_type(nodes, probe):
    nodes.start(controller())
    probe.subscribe(Twist, 'cmd_vel')  # a Twist robot
    assert wait_for_log(nodes, 'controller', '/probe subscribes /cmd_vel as geometry_msgs/msg/Twist',
                        probe=probe), nodes.log('controller')
    assert 'set stamped_cmd_vel:=false on this node' in nodes.log('controller')


def test_lockstep_runs_on_a_reference_source_without_reference_accel(nodes, probe):
    """A reference source that publishes only `reference` (no reference_accel publisher)."""
    nodes.start(controller(use_sim_time=True, lockstep=True))
    nodes.start(plant(time_mode='lockstep', duration=1.0))
    reference = probe.publisher(Odometry, 'reference', 100)
    sent = set()

    def on_clock(msg: Clock) -> None:  # publish 50 ms ahead of the clock, as the reference node does
        if reference.get_subscription_count() == 0:
            return  # not matched yet: a sample sent now is lost; the plant re-sends /clock while it waits
        now = conv.stamp_to_ns(msg.clock)
        for k in range(6):
            stamp = now + k * 10_000_000
            if stamp not in sent:
                sent.add(stamp)
                reference.publish(conv.make_odometry(stamp, 'odom', 'reference', 0.5 * stamp * NS, 0.0, 0.0,
                                                     0.5, 0.0))

    probe.node.create_subscription(Clock, '/clock', on_clock, 10)
    proc = nodes.processes['diff_drive_sim']
    assert probe.spin_until(lambda: proc.poll() is not None, 60.0), 'plant still running'
    assert proc.returncode == 0, nodes.log('diff_drive_sim') + nodes.log('controller')


def test_waiting_lockstep_nodes_say_what_they_wait_for(nodes, probe):
    """A reference that waits for two subscribers (it has one): each node of the stalled
    lockstep chain names what it waits for, within a second of waiting."""
    nodes.start(plant(time_mode='lockstep'))
    nodes.start(controller(use_sim_time=True, lockstep=True))
    nodes.start(NodeSpec('nmr_sim', 'reference_trajectory', 'reference_trajectory',
                         {'use_sim_time': True, 'wait_for_subscribers': 2}))
    expected = {'reference_trajectory': 'waiting for 2 subscribers of reference (have 1)',
                'controller': 'lockstep: waiting for reference and reference_accel stamped 0.000 s (newest: none)',
                'diff_drive_sim': 'lockstep: waiting for cmd_vel stamped 0.000 s (publishers: /controller)'}
    for name, text in expected.items():
        assert wait_for_log(nodes, name, text, probe=probe, timeout=30.0), nodes.log(name)


def test_plant_without_controller_says_what_it_waits_for_and_names_the_missing_input(nodes, probe):
    nodes.start(plant(time_mode='lockstep', lockstep_timeout=1.0, startup_timeout=30.0))
    assert wait_for_log(nodes, 'diff_drive_sim', 'lockstep: waiting for a cmd_vel publisher', probe=probe,
                        timeout=20.0), nodes.log('diff_drive_sim')
    probe.publisher(TwistStamped, 'cmd_vel')  # a controller that never answers
    odom = probe.subscribe(Odometry, 'odom')
    probe.wait_for_messages(odom)
    code = wait_for_exit(nodes.processes['diff_drive_sim'], 20.0)
    log = nodes.log('diff_drive_sim')
    assert code == 2, log
    assert 'no cmd_vel stamped 0.000 s within 1.0 s (cmd_vel publishers: /probe)' in log, log


def test_a_second_lockstep_clock_is_refused(nodes, probe):
    """Two lockstep plants on one /clock: the first to see the other refuses to start,
    naming it (then the survivor owns the clock alone)."""
    nodes.start(plant('plant_a', time_mode='lockstep'))
    assert wait_for_log(nodes, 'plant_a', 'lockstep: waiting for', probe=probe, timeout=30.0)
    nodes.start(plant('plant_b', time_mode='lockstep'))
    procs = nodes.processes
    assert probe.spin_until(lambda: any(procs[n].poll() is not None for n in ('plant_a', 'plant_b')), 30.0)
    refused, other = ('plant_a', 'plant_b') if procs['plant_a'].poll() is not None else ('plant_b', 'plant_a')
    assert procs[refused].returncode == 2, nodes.log(refused)
    assert f'lockstep: /{other} also publishes /clock' in nodes.log(refused), nodes.log(refused)


def _log_times(bag_dir):
    times = []
    for path in sorted(bag_dir.glob('*.mcap')):
        with open(path, 'rb') as f:
            times += [m.log_time for _, _, m in make_reader(f).iter_messages(log_time_order=False)]
    return times


def test_two_namespaced_lockstep_loops_keep_their_own_clocks(nodes, tmp_path):
    """Two `namespace:=` lockstep launches in one domain: each loop owns <ns>/clock, and each
    bag's messages are in non-decreasing log time (mcap doctor --strict-message-order)."""
    bags = {}
    for ns in ('a', 'b'):
        bags[ns] = tmp_path / f'bag_{ns}'
        for spec in closed_loop_nodes(Scenario(lockstep=True, duration=2.0, preset='ideal', namespace=f'/{ns}',
                                               bag=str(bags[ns]), recorded_topics=('odom', 'cmd_vel', 'reference'))):
            nodes.start(dataclasses.replace(spec, name=f'{spec.name}_{ns}'))
    for ns in ('a', 'b'):
        assert wait_for_exit(nodes.processes[f'diff_drive_sim_{ns}'], 90.0) == 0, nodes.log(f'diff_drive_sim_{ns}')
    nodes.stop_all()
    for ns, bag in bags.items():
        times = _log_times(bag)
        assert len(times) > 400, (ns, len(times))
        assert all(a <= b for a, b in zip(times, times[1:])), ns
        assert max(times) <= 2.0 / NS + 1, ns  # sim time of its own loop (2 s), never the other's
        assert min(times) >= 0 and not math.isnan(min(times))
