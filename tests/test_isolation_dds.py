"""Isolation of test runs: two ROS domains see nothing of each other, and every
node process (tests and demo alike, both through ProcessGroup) discovers on
localhost only."""
from __future__ import annotations

from pathlib import Path

import pytest
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry

from nmr_msgs_util import conversions as conv
from nmr_msgs_util.types import VelocityCommand
from nmr_sim.studies import demo
from nmr_sim.studies.process_runner import NodeSpec, ProcessGroup
from ros_probe import Probe

pytestmark = pytest.mark.integration


def process_environment(pid: int) -> dict:
    raw = Path(f'/proc/{pid}/environ').read_bytes().split(b'\0')
    return dict(item.decode(errors='replace').split('=', 1) for item in raw if b'=' in item)


def test_two_domains_see_nothing_of_each_other(domain_id, extra_domain, tmp_path):
    domains = {'a': domain_id, 'b': extra_domain}
    start_x = {'a': 1.0, 'b': -7.0}
    with ProcessGroup(domains['a'], tmp_path / 'a') as group_a, \
            ProcessGroup(domains['b'], tmp_path / 'b') as group_b, \
            Probe(domains['a'], 'probe_a') as probe_a, Probe(domains['b'], 'probe_b') as probe_b:
        groups, probes = {'a': group_a, 'b': group_b}, {'a': probe_a, 'b': probe_b}
        for k in 'ab':
            # the same topic names in both domains; the node names tell them apart
            groups[k].start(NodeSpec('nmr_sim', 'diff_drive_sim', f'plant_{k}',
                                     {'preset': 'ideal', 'rate': 50.0, 'initial_pose': [start_x[k], 0.0, 0.0]}))
        truth = {k: probes[k].subscribe(Odometry, 'ground_truth', 100) for k in 'ab'}
        cmd = {k: probes[k].publisher(TwistStamped, 'cmd_vel') for k in 'ab'}
        for k in 'ab':
            probes[k].wait_for_subscribers(cmd[k])
            probes[k].wait_for_messages(truth[k], 20)
        # each probe sees its own plant only: one publisher, one node, its own start pose
        for k, other in ('ab', 'ba'):
            node = probes[k].node
            assert node.count_publishers('ground_truth') == 1
            assert cmd[k].get_subscription_count() == 1
            names = {n for n, _ in node.get_node_names_and_namespaces()}
            assert f'plant_{k}' in names and f'plant_{other}' not in names, names
            assert all(m.pose.pose.position.x == start_x[k] for m in truth[k].messages)
        # driving in domain a moves plant a only
        for k in 'ab':
            truth[k].clear()

        def drive_a():
            cmd['a'].publish(conv.make_cmd_vel(VelocityCommand(0.5, 0.0), probe_a.now_ns(), 'base_link', True))
        assert probe_a.collect(truth['a'], lambda ms: bool(ms) and ms[-1].pose.pose.position.x > start_x['a'] + 0.05,
                               every=drive_a)
        probe_b.spin_for(0.3)
        assert len(truth['b']) > 5
        assert all(m.pose.pose.position.x == start_x['b'] and m.twist.twist.linear.x == 0.0
                   for m in truth['b'].messages)
        # each process runs on its own domain id with localhost-only discovery
        for k in 'ab':
            env = process_environment(groups[k].processes[f'plant_{k}'].pid)
            assert env['ROS_DOMAIN_ID'] == str(domains[k])
            assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
            assert 'ROS_LOCALHOST_ONLY' not in env
            groups[k].check_alive()


def test_process_group_forces_localhost_discovery(monkeypatch, tmp_path):
    # whatever the calling shell says, every node process discovers on localhost only
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'SUBNET')
    monkeypatch.setenv('ROS_LOCALHOST_ONLY', '0')
    monkeypatch.setenv('ROS_DOMAIN_ID', '0')
    group = ProcessGroup(42, tmp_path)
    assert group.env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert group.env['ROS_DOMAIN_ID'] == '42'
    assert 'ROS_LOCALHOST_ONLY' not in group.env
    # the demo starts its nodes through the same ProcessGroup (run_scenario)
    assert demo.ProcessGroup is ProcessGroup
