"""``reference_trajectory`` as a process: the latched path, the sample grid, start
offset, the hold after a bounded reference ends, and a /clock reader that re-creates itself."""
from __future__ import annotations


import numpy as np
import pytest
from geometry_msgs.msg import AccelStamped
from nav_msgs.msg import Odometry, Path
from rclpy.qos import DurabilityPolicy, QoSProfile
from rosgraph_msgs.msg import Clock

from nmr_msgs_util import conversions as conv
from nmr_sim.studies.process_runner import NodeSpec
from nmr_sim.reference import make_reference
from ros_probe import wait_for_log

pytestmark = pytest.mark.integration


def test_path_is_latched_and_samples_follow_the_trajectory(nodes, probe):
    # a short line (2 m at 0.5 m/s after the 2 s ramp) that starts 1 s late
    # start_on subscriber: the probe is no controller (the default start waits for one)
    params = {'trajectory': 'line', 'rate': 50.0, 'start_time': 1.0, 'line.speed': 0.5, 'line.length': 2.0,
              'start_on': 'subscriber'}
    nodes.start(NodeSpec('nmr_sim', 'reference_trajectory', 'reference_trajectory', params))
    # the accelerations' reader matched first: the node's clock starts once `reference`
    # has a subscriber, and every sample's acceleration must reach us
    accels = probe.subscribe(AccelStamped, 'reference_accel', qos=100)
    probe.wait_until_matched(accels)
    samples = probe.subscribe(Odometry, 'reference', qos=100)
    # subscribed after the node started: transient-local QoS still delivers the whole path
    path = probe.subscribe(Path, 'reference_path', qos=QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    probe.wait_for_messages(path, 1)
    poses = path.messages[0].poses
    assert len(poses) > 50
    assert poses[-1].pose.position.x == pytest.approx(2.0, abs=1e-6)  # the line's end
    # samples lie on the 20 ms grid; reference time starts when a subscriber exists
    assert probe.collect(samples, lambda msgs: len(msgs) >= 400, timeout=30.0), len(samples)
    msgs = samples.messages
    ns = [conv.stamp_to_ns(m.header.stamp) for m in msgs]  # integers: seconds since 1970 lose ns
    assert {b - a for a, b in zip(ns, ns[1:])} == {20_000_000}
    stamps = [(n - ns[0]) * 1e-9 for n in ns]
    t0 = 0.0
    line = make_reference('line', {'speed': 0.5, 'length': 2.0})
    for m, t in zip(msgs, stamps):
        tau = t - t0 - 1.0  # the start_time offset
        expected = line.sample(max(tau, 0.0))
        assert m.pose.pose.position.x == pytest.approx(expected.x if tau > 0 else 0.0, abs=1e-9)
        assert m.twist.twist.linear.x == pytest.approx(expected.v if tau > 0 else 0.0, abs=1e-9)
    # at rest before start_time + ramp_start (1 + 2 s), moving after the ramp
    assert all(m.twist.twist.linear.x == 0.0 for m, t in zip(msgs, stamps) if t - t0 < 3.0)
    assert max(m.twist.twist.linear.x for m in msgs) == pytest.approx(0.5, abs=1e-9)
    # every reference has its acceleration under the same stamp
    assert probe.collect(accels, lambda a: {conv.stamp_to_ns(x.header.stamp) for x in a} >= set(ns[:300]),
                         timeout=10.0), f'{len(accels)} accelerations for {len(ns)} samples'


def test_bounded_reference_holds_its_final_pose(nodes, probe):
    # 2 m at 1 m/s with 1.5 s ramps up and down (peak 1.25 m/s^2 < max_accel 2 m/s^2):
    # over at 3.5 s; then v = omega = 0 at the end pose
    params = {'trajectory': 'line', 'rate': 50.0, 'line.speed': 1.0, 'line.length': 2.0,
              'line.ramp_start': 0.0, 'line.ramp_end': 1.5, 'start_on': 'subscriber'}
    nodes.start(NodeSpec('nmr_sim', 'reference_trajectory', 'reference_trajectory', params))
    samples = probe.subscribe(Odometry, 'reference', qos=100)
    assert probe.collect(samples, lambda msgs: len(msgs) >= 250, timeout=30.0), len(samples)
    nodes.check_alive()
    msgs = samples.messages
    assert max(m.twist.twist.linear.x for m in msgs) == pytest.approx(1.0, abs=1e-9)  # it drove
    tail = msgs[-50:]  # the last second: from 4 s on
    assert all(m.twist.twist.linear.x == 0.0 and m.twist.twist.angular.z == 0.0 for m in tail)
    assert all(m.pose.pose.position.x == pytest.approx(2.0, abs=1e-9) for m in tail)
    assert all(m.pose.pose.position.y == 0.0 for m in tail)


def test_path_topic_holds_then_follows_each_path_from_the_current_state(nodes, probe):
    from geometry_msgs.msg import PoseStamped
    params = {'trajectory': 'path_topic', 'rate': 50.0, 'path_topic.speed': 1.0, 'path_topic.accel': 2.0,
              'path_topic.lateral_accel': 1.0, 'start_on': 'subscriber'}
    nodes.start(NodeSpec('nmr_sim', 'reference_trajectory', 'reference_trajectory', params))
    samples = probe.subscribe(Odometry, 'reference', qos=1000)
    pub = probe.publisher(Path, 'path')
    probe.wait_until_matched(samples)
    probe.wait_for_subscribers(pub)
    probe.wait_for_messages(samples, 20)
    assert 'no path yet: holding' in nodes.log('reference_trajectory')
    assert all(m.twist.twist.linear.x == 0.0 and m.pose.pose.position.x == 0.0 for m in samples.messages)

    def path(points):
        msg = Path()
        msg.header.frame_id = 'odom'
        for x, y in points:
            pose = PoseStamped()
            pose.pose = conv.make_pose(x, y, 0.0)
            msg.poses.append(pose)
        return msg

    pub.publish(path([(1.0, 0.0), (2.0, 1.0), (3.0, 1.0)]))
    assert probe.collect(samples, lambda msgs: msgs[-1].pose.pose.position.x > 1.0, 30.0)
    now = samples.messages[-1].pose.pose.position
    goal = (now.x + 1.0, now.y + 2.5)
    pub.publish(path([(now.x + 1.0, now.y + 1.2), goal]))
    assert probe.collect(samples, lambda msgs: msgs[-1].pose.pose.position.y > goal[1] - 1e-6
                         and msgs[-1].twist.twist.linear.x == 0.0, 30.0), samples.messages[-1].pose.pose.position
    msgs = samples.messages
    xy = np.array([(m.pose.pose.position.x, m.pose.pose.position.y) for m in msgs])
    v = np.array([m.twist.twist.linear.x for m in msgs])
    assert np.hypot(*np.diff(xy, axis=0).T).max() < 1.0 * 0.02 * 1.01  # speed 1 m/s on the 20 ms grid
    assert np.abs(np.diff(v)).max() < 2.0 * 0.02 * 1.01  # accel 2 m/s^2: v continuous at the switch
    assert tuple(xy[-1]) == pytest.approx(goal, abs=1e-9)
    assert nodes.log('reference_trajectory').count('new path') == 2


def test_a_clock_reader_that_hears_nothing_from_a_publisher_is_re_created(nodes, probe):
    """nmr_msgs_util.rematch: a lockstep reference whose /clock reader hears nothing while the
    graph shows a /clock publisher re-creates the reader after 5 s; the new one delivers."""
    nodes.start(NodeSpec('nmr_sim', 'reference_trajectory', 'reference_trajectory',
                         {'use_sim_time': True, 'trajectory': 'circle', 'rate': 50.0, 'wait_for_subscribers': 1}))
    samples = probe.subscribe(Odometry, 'reference', qos=100)
    clock = probe.publisher(Clock, '/clock')
    probe.wait_for_subscribers(clock)
    # a publisher in the graph that sends nothing: as the plant's writer the reader never matched
    assert wait_for_log(nodes, 'reference_trajectory', 'subscription re-created', timeout=20.0, probe=probe), \
        nodes.log('reference_trajectory')
    assert not samples.messages
    probe.wait_for_subscribers(clock)
    for _ in range(50):
        clock.publish(Clock(clock=conv.ns_to_stamp(1_000_000_000)))
        probe.spin_for(0.05)
        if samples.messages:
            break
    assert probe.collect(samples, lambda ms: any(conv.stamp_to_ns(m.header.stamp) >= 1_000_000_000 for m in ms),
                         timeout=10.0), len(samples.messages)
