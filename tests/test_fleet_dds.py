"""Several namespaced robots in one ROS domain, each with its own lockstep clock."""
import time

import pytest
import rclpy
from builtin_interfaces.msg import Time
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from nmr_sim.studies.fleet import cross_talk_problems, robot_nodes, robot_scenario, run_fleet
from nmr_sim.studies.scenario import Scenario

pytestmark = pytest.mark.integration


def test_time_source_follows_a_remapped_clock(domain_id, monkeypatch):
    # the fleet relies on it: -r /clock:=/robotK/clock must move use_sim_time's time source
    monkeypatch.setenv('ROS_DOMAIN_ID', str(domain_id))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    context = Context()
    rclpy.init(context=context)
    try:
        sim = [Parameter('use_sim_time', value=True)]
        remapped = Node('remapped', namespace='/robot9', context=context, parameter_overrides=sim,
                        cli_args=['--ros-args', '-r', '/clock:=/robot9/clock'])
        plain = Node('plain', context=context, parameter_overrides=sim)
        source = Node('source', context=context)
        own, shared = (source.create_publisher(Clock, name, 10) for name in ('/robot9/clock', '/clock'))
        executor = SingleThreadedExecutor(context=context)
        for node in (remapped, plain, source):
            executor.add_node(node)
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline and not (remapped.get_clock().now().nanoseconds
                                                   and plain.get_clock().now().nanoseconds):
            own.publish(Clock(clock=Time(sec=42)))
            shared.publish(Clock(clock=Time(sec=7)))
            executor.spin_once(timeout_sec=0.05)
        assert remapped.get_clock().now().nanoseconds == 42_000_000_000
        assert plain.get_clock().now().nanoseconds == 7_000_000_000
        executor.shutdown()
    finally:
        rclpy.shutdown(context=context)


def test_fleet_nodes_remap_clock_per_robot():
    s = robot_scenario(Scenario(lockstep=True, duration=1.0, bag='x'), 2)
    assert s.namespace == '/robot2' and s.initial_pose[0] == 5.0
    for spec in robot_nodes(s):
        assert spec.namespace == '/robot2'
        assert ('/clock', '/robot2/clock') in spec.remappings


def test_three_lockstep_robots_without_cross_talk(domain_id, tmp_path):
    base = Scenario(controller='geometric_tracker', trajectory='circle', preset='paper_deadband',
                    lockstep=True, duration=6.0)
    result = run_fleet(3, base, domain_id, tmp_path, timeout=150.0)
    assert cross_talk_problems(result) == []
    for k, robot in enumerate(result['robots'], 1):
        assert set(robot['exit_codes'].values()) == {0}, robot['exit_codes']
        # its own clock's steps, recorded in its own bag (a recorder that falls behind on a
        # loaded machine loses a few samples: it is not in the lockstep chain)
        assert 0.95 * 601 <= robot['ground_truth_steps'] <= 601
        lo, hi = robot['x_range']
        assert (k - 1) * 5.0 - 1.5 < lo < hi < (k - 1) * 5.0 + 1.5
    assert result['per_robot_steps_per_s_min'] > 5


def test_eleven_robots_past_the_32_participant_discovery_limit(domain_id, tmp_path):
    # 44 processes in one domain. With rmw_fastrtps' LOCALHOST defaults a participant
    # announces itself to the first 32 participant ports only, so participants 33+ never
    # discover one another; 12 of them among 11 robots means two of one robot, whose loop
    # then never closes (9 robots, 4 of 36, passed without the fix).
    # The fleet loads fastdds_many_participants.xml above 32 processes.
    n, duration = 11, 3.0
    assert 4 * n - 32 > n
    base = Scenario(controller='geometric_tracker', trajectory='circle', preset='paper_deadband',
                    lockstep=True, duration=duration)
    result = run_fleet(n, base, domain_id, tmp_path, timeout=240.0)
    assert cross_talk_problems(result) == []
    expected = round(duration * 100) + 1
    for k, robot in enumerate(result['robots'], 1):
        assert robot['namespace'] == f'/robot{k}'
        # every node did its work: no error exit (a negative code is our own signal, for a
        # node that hung in Fast DDS's teardown after its bag was closed or its run done)
        assert all(code <= 0 for code in robot['exit_codes'].values()), robot['exit_codes']
        assert 0.95 * expected <= robot['ground_truth_steps'] <= expected, (k, robot['ground_truth_steps'])
        lo, hi = robot['x_range']
        assert (k - 1) * 5.0 - 1.5 < lo <= hi < (k - 1) * 5.0 + 1.5
    assert result['per_robot_steps_per_s_min'] > 2
