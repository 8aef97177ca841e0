"""Several namespaced robots in one ROS domain, each with its own lockstep clock, found
through the fleet's own Fast DDS discovery server (or simple discovery)."""
import itertools
import time

import pytest
import rclpy
from builtin_interfaces.msg import Time
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock

from nmr_msgs_util.errors import NmrError
from nmr_sim.studies import fleet, fleet_launch
from nmr_sim.studies.discovery_server import DiscoveryServer, Partitions, parse_server_list
from nmr_sim.studies.fleet import OWN_SERVER, SIMPLE, cross_talk_problems, robot_nodes, robot_scenario, run_fleet
from nmr_sim.studies.process_runner import NodeSpec, ProcessGroup
from nmr_sim.studies.scenario import Scenario
from ros_probe import Probe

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


def test_partitions_put_groups_of_robots_on_one_server_each():
    servers = (('10.0.0.1', 11811), None, ('10.0.0.2', 11811))  # ids 0 and 2
    parts = Partitions(servers, robots_per_server=2)
    assert [parts.server_id(k) for k in range(1, 8)] == [0, 0, 2, 2, 0, 0, 2]  # round robin
    assert parts.clients(3) == ';;10.0.0.2:11811' and parts.clients(1) == '10.0.0.1:11811'
    assert parts.monitor == '10.0.0.1:11811;;10.0.0.2:11811'
    # a run of robots 11.. on its own servers numbers its groups from its first robot
    assert Partitions(servers[:1] * 2, 3, first=11).server_id(14) == 1


def test_discovery_server_lists_parse_as_ros_discovery_server():
    assert parse_server_list('127.0.0.1:7400') == [('127.0.0.1', 7400)]
    # the position is the server id; an empty entry skips an id; the port defaults to 11811
    assert parse_server_list(';hostb:12000;10.0.0.3') == [None, ('hostb', 12000), ('10.0.0.3', 11811)]
    for bad in ('', ';', 'a:b', ':7400', 'a:70000'):
        with pytest.raises(NmrError):
            parse_server_list(bad)


def test_fleet_cli_rejects_a_bad_server_list_in_one_line(capsys):
    with pytest.raises(SystemExit) as exit_:
        fleet.main(['--discovery-server', 'hosta:port'])
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith('fleet: error: discovery server ') and '\n' not in err


def test_process_group_carries_exactly_the_given_discovery_server(monkeypatch, tmp_path):
    # a server a shell exported is not inherited: without one, every process discovers simply
    monkeypatch.setenv('ROS_DISCOVERY_SERVER', '10.1.1.1:11811')
    monkeypatch.setenv('ROS_SUPER_CLIENT', 'TRUE')
    plain = ProcessGroup(42, tmp_path)
    assert 'ROS_DISCOVERY_SERVER' not in plain.env and 'ROS_SUPER_CLIENT' not in plain.env
    client = ProcessGroup(42, tmp_path, discovery_server='127.0.0.1:40000')
    assert client.env['ROS_DISCOVERY_SERVER'] == '127.0.0.1:40000' and 'ROS_SUPER_CLIENT' not in client.env
    assert client.env['ROS_DOMAIN_ID'] == '42' and client.env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET'


class FakeProcess:
    pids = itertools.count(1000)

    def __init__(self):
        self.pid, self.returncode = next(self.pids), None

    def poll(self):
        return self.returncode


class FakeGroup:
    """What Launch uses of a ProcessGroup: start, processes, log."""

    def __init__(self):
        self.processes, self.logs = {}, {}

    def start(self, spec):
        self.processes[spec.name] = FakeProcess()

    def log(self, name):
        return self.logs.get(name, '')


def test_robots_start_in_waves_and_stop_once_done(monkeypatch):
    # a wave starts once every robot of the last one is done; a robot stops once its plant is
    signalled = []
    monkeypatch.setattr(fleet_launch, 'signal_group', lambda proc, sig: signalled.append(proc))
    groups = [FakeGroup() for _ in range(5)]
    specs = [[NodeSpec('nmr_msgs_util', 'record', 'recorder'), NodeSpec('nmr_sim', 'diff_drive_sim', fleet.PLANT)]] * 5
    launch = fleet_launch.Launch(groups, specs, range(1, 6), wave=2)
    launch.poll(0.0)
    assert [bool(g.processes) for g in groups] == [True, True, False, False, False] and launch.waves == 1
    groups[1].logs[fleet.PLANT] = fleet_launch.PLANT_DONE
    launch.poll(1.0)
    assert not groups[2].processes  # robot 1 is not done yet
    # robot 2's plant is done: its other nodes are stopped a moment later, not at the fleet's end
    launch.poll(1.0 + fleet_launch.ROBOT_LINGER_S + 0.1)
    assert signalled == [groups[1].processes['recorder']] and not launch.done[1]
    groups[1].processes[fleet.PLANT].returncode = 0  # the plant has exited
    launch.poll(5.0)
    assert launch.done == [False, True, False, False, False] and launch.waves == 1
    # a plant that exits at once after its done line: its robot is stopped all the same, and
    # with every robot of the wave done the next wave starts
    groups[0].logs[fleet.PLANT] = fleet_launch.PLANT_DONE
    groups[0].processes[fleet.PLANT].returncode = 0
    launch.poll(6.0)
    assert [bool(g.processes) for g in groups] == [True, True, True, True, False] and launch.waves == 2
    launch.poll(6.0 + fleet_launch.ROBOT_LINGER_S + 0.1)
    assert launch.done[0] and signalled[-1] is groups[0].processes['recorder']
    launch.poll(6.0 + fleet_launch.WAVE_SETTLE_S + 0.1)  # the last wave starts at the latest after this
    assert all(g.processes for g in groups) and launch.waves == 3


def test_start_up_is_timed_from_the_start_and_spread_per_wave():
    robots = [{'rate': {'first_s': t}} for t in (103.0, 101.0, 104.5, 150.0, 158.0)]
    timing = fleet._start_up(robots, wave=2, started_wall=100.0)
    assert timing['first_step_after_s'] == 1.0
    assert timing['wave_first_step_spread_s'] == [2.0, 45.5, 0.0]


class _Usage:
    """CPU seconds of all processes growing 1.5 s per wall second (UsageSampler.cpu_between)."""

    @staticmethod
    def cpu_between(start, end):
        return 1.5 * (end - start)


def test_fleet_throughput_leaves_out_the_start_up_of_every_wave():
    """Two waves of two robots, 101 steps each over 10 s, the second wave 25 s after the first
    (its start-up in between): 400 steps over 20 s of stepping, not over the 35 s span. Waves
    that overlap (one robot each, 100-110, 105-120, 118-130 s) count their overlap once: 30 s."""
    def robot(first, last):
        return {'rate': {'first_s': first, 'last_s': last, 'messages': 101, 'steps_per_s': 100 / (last - first)}}

    rates = fleet._aggregate_rates([robot(100, 110), robot(101, 109), robot(125, 135), robot(126, 134)], _Usage, 2)
    assert rates['stepping_s'] == 20.0
    assert rates['aggregate_steps_per_s'] == 400 / 20.0
    assert rates['span_steps_per_s'] == 400 / 35.0
    assert rates['cpu_ms_per_step'] == pytest.approx(1e3 * 1.5 * 20.0 / 400)
    overlapping = fleet._aggregate_rates([robot(100, 110), robot(105, 120), robot(118, 130)], _Usage, 1)
    assert overlapping['stepping_s'] == 30.0


def test_only_graph_introspecting_nodes_are_super_clients(tmp_path):
    lockstep = robot_scenario(Scenario(lockstep=True, duration=1.0), 1, bag_dir=tmp_path)
    real_time = robot_scenario(Scenario(lockstep=False, duration=1.0), 1, bag_dir=tmp_path)
    supers = {spec.executable for spec in robot_nodes(lockstep, super_clients=True)
              if spec.env.get('ROS_SUPER_CLIENT') == 'TRUE'}
    assert supers == {'record'}
    supers = {spec.executable for spec in robot_nodes(real_time, super_clients=True)
              if spec.env.get('ROS_SUPER_CLIENT') == 'TRUE'}
    assert supers == {'record', 'reference_trajectory'}
    assert not any(spec.env for spec in robot_nodes(real_time))  # simple discovery: no client at all


def test_a_simple_participant_sees_nothing_of_the_servers_clients(domain_id, tmp_path):
    # the proof that a fleet really goes through its server: a plant started through a
    # ProcessGroup with the server reaches a client probe, while a plain probe on the
    # same domain and host never learns it exists
    with DiscoveryServer(tmp_path / 'server.log') as server, \
            ProcessGroup(domain_id, tmp_path / 'logs', discovery_server=server.clients) as group:
        group.start(NodeSpec('nmr_sim', 'diff_drive_sim', 'plant', {'preset': 'ideal', 'rate': 50.0}))
        with Probe(domain_id, 'client_probe', discovery_server=server.clients) as client:
            with Probe(domain_id, 'simple_probe') as simple:
                heard = client.subscribe(Odometry, 'ground_truth')
                unheard = simple.subscribe(Odometry, 'ground_truth')
                assert client.spin_until(lambda: len(heard) >= 5, timeout=60.0), group.log('plant')[-2000:]
                # simple discovery on localhost takes 0.003-2.7 s: give it more, spinning both
                end = time.monotonic() + 5.0
                while time.monotonic() < end:
                    simple.spin_for(0.05)
                    client.spin_for(0.05)
                group.check_alive()
                assert len(unheard) == 0 and simple.node.count_publishers('ground_truth') == 0
                assert 'plant' not in simple.node.get_node_names()
                assert len(heard) > 50 and client.node.count_publishers('ground_truth') == 1


def assert_every_step_recorded(robot, steps: int) -> None:
    """Every step of the robot's lockstep run is in its own bag, from each of its nodes. (The
    recorder is not in the chain: loaded, it falls behind, and it matched some writers after
    their first samples; a 44-process run lost the first 42 of tracking_error.)"""
    counts = robot['messages']
    for topic in ('odom', 'ground_truth', 'wheel_states', 'cmd_vel', 'tracking_error'):
        assert counts[topic] == steps, (robot['namespace'], counts)
    assert counts['pose_measurement'] == steps - 1, (robot['namespace'], counts)  # none with the last state
    assert counts['reference'] == counts['reference_accel'] >= steps, (robot['namespace'], counts)


def test_three_lockstep_robots_through_the_fleets_discovery_server(domain_id, tmp_path):
    base = Scenario(controller='geometric_tracker', trajectory='circle', preset='paper_deadband',
                    lockstep=True, duration=6.0)
    # two discovery partitions: robots 1 and 2 clients of server 0, robot 3 of server 1
    result = run_fleet(3, base, domain_id, tmp_path, timeout=150.0, discovery=OWN_SERVER, robots_per_server=2)
    found = result['discovery']
    assert found['mode'] == 'server' and found['servers'] == 2 and result['processes'] == 14
    first, second = found['ROS_DISCOVERY_SERVER'].split(';')
    assert first.startswith('127.0.0.1:') and second.startswith('127.0.0.1:')
    assert [r['ROS_DISCOVERY_SERVER'] for r in result['robots']] == [first, first, ';' + second]
    assert result['waves'] == 1
    # each server was started, then stopped cleanly with the robots
    for j in (0, 1):
        server_log = (tmp_path / 'logs' / f'discovery_server{j}.log').read_text()
        assert f'Server ID:          {j}' in server_log and 'Server shut down' in server_log
    # a recorder, a super client that sees the whole fleet, stops listing the graph once it
    # records every topic it was given (listing costs ~ the graph's size, 10 times a second)
    for k in (1, 2, 3):
        assert 'named topics recorded: graph polling stopped' in (tmp_path / 'logs' / f'robot{k}' / 'recorder.log').read_text()
    assert cross_talk_problems(result) == []
    for k, robot in enumerate(result['robots'], 1):
        assert set(robot['exit_codes'].values()) == {0}, robot['exit_codes']
        assert_every_step_recorded(robot, 601)
        lo, hi = robot['x_range']
        assert (k - 1) * 5.0 - 1.5 < lo < hi < (k - 1) * 5.0 + 1.5
    assert result['per_robot_steps_per_s_min'] > 5


def test_eleven_robots_past_the_32_participant_discovery_limit(domain_id, tmp_path):
    # 44 processes in one domain, simple discovery. With rmw_fastrtps' LOCALHOST defaults a participant
    # announces itself to the first 32 participant ports only, so participants 33+ never
    # discover one another; 12 of them among 11 robots means two of one robot, whose loop
    # then never closes (9 robots, 4 of 36, passed without the fix).
    # The fleet loads fastdds_many_participants.xml above 32 processes.
    n, duration = 11, 3.0
    assert 4 * n - 32 > n
    base = Scenario(controller='geometric_tracker', trajectory='circle', preset='paper_deadband',
                    lockstep=True, duration=duration)
    result = run_fleet(n, base, domain_id, tmp_path, timeout=240.0, discovery=SIMPLE, wave=n)  # all 44 at once
    assert result['discovery']['ROS_DISCOVERY_SERVER'] is None
    assert cross_talk_problems(result) == []
    expected = round(duration * 100) + 1
    for k, robot in enumerate(result['robots'], 1):
        assert robot['namespace'] == f'/robot{k}'
        # every node did its work: no error exit (a negative code is our own signal, for a
        # node that hung in Fast DDS's teardown after its bag was closed or its run done)
        assert all(code <= 0 for code in robot['exit_codes'].values()), robot['exit_codes']
        assert_every_step_recorded(robot, expected)
        lo, hi = robot['x_range']
        assert (k - 1) * 5.0 - 1.5 < lo <= hi < (k - 1) * 5.0 + 1.5
    assert result['per_robot_steps_per_s_min'] > 2
