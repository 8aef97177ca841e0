"""``play`` and ``record`` with rosbag2's options and controls, over DDS: the player's
services and parameters (pause, play_next, seek, rate), topic exclusion, QoS overrides,
``--clock`` at rosbag2's 40 Hz; the recorder's exclusions, sim time, node name, presets."""
from __future__ import annotations

import os
import signal
import subprocess

import pytest
from nav_msgs.msg import Odometry, Path as PathMsg
from geometry_msgs.msg import AccelStamped, Vector3Stamped
from mcap.reader import make_reader
from rclpy.qos import DurabilityPolicy
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger

from nmr_msgs_util.conversions import NS_PER_S, stamp_to_ns
from nmr_msgs_util.mcap_bag import iter_raw
from nmr_sim.studies.process_runner import NodeSpec, executable_path
from test_bag_tools_dds import _synthetic_bag

pytestmark = pytest.mark.integration


def _trigger(probe, service: str) -> Trigger.Response:
    return probe._call(Trigger, service, Trigger.Request(), 20.0)


def test_player_services_parameters_and_filters(probe, nodes, tmp_path):
    bag = tmp_path / 'bag'
    _synthetic_bag(bag, seconds=2.0)  # odom x = 0.01 i at i * 10 ms, and a latched reference_path
    overrides = tmp_path / 'qos.yaml'
    overrides.write_text('/odom:\n  durability: transient_local\n  depth: 500\n')
    odom = probe.subscribe(Odometry, '/odom', 500)
    clock = probe.subscribe(Clock, '/clock', 500)
    nodes.start(NodeSpec('nmr_msgs_util', 'play', 'player',
                         arguments=(str(bag), '--start-paused', '--clock', '--exclude-topics', 'reference_path',
                                    '--qos-profile-overrides-path', str(overrides),
                                    '--playback-duration', '1.8', '--wait-for-subscribers', '1')))
    probe.wait_until_matched(odom)
    assert _trigger(probe, '/player/is_paused').success
    info = probe.node.get_publishers_info_by_topic('/odom')
    assert [i.qos_profile.durability for i in info] == [DurabilityPolicy.TRANSIENT_LOCAL]  # overridden
    assert probe.node.count_publishers('/reference_path') == 0  # excluded
    for _ in range(3):
        assert _trigger(probe, '/player/play_next').success
    probe.wait_for_messages(odom, 3)
    assert probe.set_parameters('player', {'seek': 1.5})[0].successful
    assert _trigger(probe, '/player/play_next').success  # the first message at the seek target
    probe.wait_for_messages(odom, 4)
    assert [round(m.pose.pose.position.x, 6) for m in odom.messages] == [0.0, 0.01, 0.02, 1.5]
    assert probe.set_parameters('player', {'rate': 4.0})[0].successful
    assert probe.get_parameters('player', ['rate']) == [4.0]
    clock.clear()
    resume = _trigger(probe, '/player/resume')
    assert resume.success and not _trigger(probe, '/player/is_paused').success
    assert probe.spin_until(lambda: nodes.processes['player'].poll() is not None, 30.0), nodes.log('player')
    assert nodes.processes['player'].returncode == 0, nodes.log('player')
    probe.spin_until(lambda: len(odom) >= 34, 5.0)
    xs = [round(m.pose.pose.position.x, 6) for m in odom.messages]
    assert xs == [0.0, 0.01, 0.02] + [round(0.01 * i, 6) for i in range(150, 181)]  # to --playback-duration
    resumed = [r for r, m in odom.items if m.pose.pose.position.x > 1.505]
    # 0.3 s of bag at rate 4 take 0.075 s: at rate 1 they would take 0.3 s
    assert resumed[-1] - resumed[0] < 0.2, resumed[-1] - resumed[0]
    ticks = [stamp_to_ns(m.clock) for m in clock.messages]
    steps = {b - a for a, b in zip(ticks, ticks[1:])}
    assert len(ticks) >= 5 and steps == {NS_PER_S // 40}, (len(ticks), steps)  # --clock: 40 Hz


def test_recorder_options_of_rosbag2(probe, domain_id, tmp_path):
    out = tmp_path / 'rec'
    env = {**os.environ, 'ROS_DOMAIN_ID': str(domain_id), 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    env.pop('ROS_LOCALHOST_ONLY', None)
    log = open(tmp_path / 'recorder.log', 'w')
    proc = subprocess.Popen([str(executable_path('nmr_msgs_util', 'record')), '-o', str(out), '--all',
                             '--exclude-topics', 'reference_path', '--exclude-regex', 'accel$', '--use-sim-time',
                             '--node-name', 'bag_recorder', '--storage-preset-profile', 'zstd_fast',
                             '--max-cache-size', '20000'],
                            env=env, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                            start_new_session=True)
    log.close()
    try:
        pubs = {'/clock': probe.publisher(Clock, '/clock'), '/odom': probe.publisher(Odometry, '/odom'),
                '/tracking_error': probe.publisher(Vector3Stamped, '/tracking_error'),
                '/reference_accel': probe.publisher(AccelStamped, '/reference_accel'),
                '/reference_path': probe.publisher(PathMsg, '/reference_path')}
        assert probe.spin_until(lambda: 'bag_recorder' in probe.node.get_node_names(), 20.0)
        # the recorder's time source and its raw subscription on /clock, one on each recorded topic
        probe.wait_for_subscribers(pubs['/clock'], 2)
        probe.wait_for_subscribers(pubs['/odom'])
        probe.wait_for_subscribers(pubs['/tracking_error'])
        sent = {'k': 0}

        def tick():
            k = sent['k']
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = 100, k * 10_000_000
            pubs['/clock'].publish(msg)
            if k >= 20:  # the recorder has had /clock for 20 ticks
                pubs['/odom'].publish(Odometry())
                pubs['/tracking_error'].publish(Vector3Stamped())
            pubs['/reference_accel'].publish(AccelStamped())
            pubs['/reference_path'].publish(PathMsg())
            sent['k'] = k + 1
        probe.spin_until(lambda: sent['k'] >= 70, 30.0, every=tick, period=0.01)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(30) == 0, (tmp_path / 'recorder.log').read_text()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    messages = list(iter_raw(out))
    counts = {}
    for m in messages:
        counts[m.topic] = counts.get(m.topic, 0) + 1
    assert set(counts) == {'/clock', '/odom', '/tracking_error'}, counts
    assert counts['/odom'] == counts['/tracking_error'] == 50, counts
    times = [m.timestamp_ns for m in messages if m.topic == '/odom']
    assert 100 * NS_PER_S + 190_000_000 <= min(times) and max(times) <= 100 * NS_PER_S + 700_000_000, (times[0], times[-1])
    with next(out.glob('*.mcap')).open('rb') as stream:
        assert {c.compression for c in make_reader(stream).get_summary().chunk_indexes} == {'zstd'}
