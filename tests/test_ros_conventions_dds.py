"""ROS conventions over DDS: the reference starts for a controller (not for `ros2 topic
echo`) or on ~/start; frame_prefix and /initialpose, as diff_drive_controller and
nav2_loopback_sim have them; a timed-out cmd_vel says when it resumes; a SIGINT'ed
node shuts down without rosout noise."""
from __future__ import annotations

import signal
from pathlib import Path

import pytest
from geometry_msgs.msg import PoseWithCovarianceStamped, TwistStamped
from nav_msgs.msg import Odometry
from std_srvs.srv import Trigger

from nmr_msgs_util import conversions as conv
from nmr_msgs_util.types import VelocityCommand
from nmr_sim.studies.process_runner import NodeSpec
from ros_probe import wait_for_log

pytestmark = pytest.mark.integration

SAMPLE_BAG = Path(__file__).resolve().parents[1] / 'bags' / 'samples' / 'seed001_mart'


def reference(**parameters) -> NodeSpec:
    return NodeSpec('nmr_sim', 'reference_trajectory', 'reference_trajectory', {'trajectory': 'circle', **parameters})


def test_reference_starts_for_a_controller_not_for_an_echo(nodes, probe):
    nodes.start(reference())
    samples = probe.subscribe(Odometry, 'reference', 50)  # what `ros2 topic echo /reference` does
    probe.wait_until_matched(samples)
    assert wait_for_log(nodes, 'reference_trajectory', 'waiting for a controller', probe=probe)
    probe.spin_for(1.0)  # a measurement window: an echo alone must not start it
    assert len(samples) == 0
    probe.publisher(TwistStamped, 'cmd_vel')  # now the probe also commands a robot: a controller
    probe.wait_for_messages(samples, 10)
    assert 'started by a controller' in nodes.log('reference_trajectory')


def test_reference_start_service(nodes, probe):
    nodes.start(reference(start_on='service'))
    samples = probe.subscribe(Odometry, 'reference', 50)
    probe.publisher(TwistStamped, 'cmd_vel')
    probe.wait_until_matched(samples)
    assert wait_for_log(nodes, 'reference_trajectory', 'waiting for a call of ~/start', probe=probe)
    assert len(samples) == 0
    client = probe.node.create_client(Trigger, '/reference_trajectory/start')
    assert probe.spin_until(client.service_is_ready)
    future = client.call_async(Trigger.Request())
    assert probe.spin_until(future.done) and future.result().success
    probe.wait_for_messages(samples, 10)
    assert abs(samples.messages[0].twist.twist.linear.x) < 1e-9  # reference time 0: the circle at rest


def test_frame_prefix_initialpose_and_resumed_commands(nodes, probe):
    nodes.start(NodeSpec('nmr_sim', 'diff_drive_sim', 'diff_drive_sim',
                         {'preset': 'ideal', 'rate': 50.0, 'frame_prefix': 'robot1/', 'cmd_vel_timeout': 0.2}))
    odom = probe.subscribe(Odometry, 'odom', 50)
    initialpose = probe.publisher(PoseWithCovarianceStamped, 'initialpose')
    cmd = probe.publisher(TwistStamped, 'cmd_vel')
    probe.wait_for_messages(odom)
    assert (odom.messages[-1].header.frame_id, odom.messages[-1].child_frame_id) == ('robot1/odom', 'robot1/base_link')
    assert 'tf2_msgs is not importable' in nodes.log('diff_drive_sim')  # one line where there is no tf2_msgs
    probe.wait_for_subscribers(initialpose)
    initialpose.publish(conv.make_pose_measurement(0, 'robot1/odom', 2.0, -1.0, 1.2, 0.0, 0.0))
    assert probe.collect(odom, lambda ms: abs(ms[-1].pose.pose.position.x - 2.0) < 1e-9)
    last = odom.messages[-1].pose.pose
    assert last.position.y == pytest.approx(-1.0) and conv.quaternion_to_yaw(last.orientation) == pytest.approx(1.2)
    assert 'initialpose: robot put at x=2.000 m' in nodes.log('diff_drive_sim')
    # commands, a pause past cmd_vel_timeout, commands again: a warning, then an info line
    drive = lambda: cmd.publish(conv.make_cmd_vel(VelocityCommand(0.2, 0.0), probe.now_ns(), 'base_link', True))  # noqa: E731
    probe.wait_for_subscribers(cmd)
    assert probe.collect(odom, lambda ms: ms[-1].twist.twist.linear.x > 0.19, every=drive)
    assert wait_for_log(nodes, 'diff_drive_sim', 'cmd_vel timed out', probe=probe)
    log = lambda: nodes.log('diff_drive_sim')  # noqa: E731
    assert probe.spin_until(lambda: 'cmd_vel resumed' in log(), every=drive, period=0.05), log()
    assert log().index('cmd_vel timed out') < log().index('cmd_vel resumed')


@pytest.mark.parametrize('package, executable, arguments, started', [
    ('nmr_msgs_util', 'record', ('-o', 'BAG', 'odom'), 'recording /odom'),
    ('nmr_sim', 'diff_drive_sim', (), 'preset mart_like'),
    ('nmr_controllers', 'smc_tracker', (), 'smc_tracker: '),
    ('nmr_msgs_util', 'play', (str(SAMPLE_BAG), '--loop', '--clock'), None),
])
def test_sigint_shutdown_is_quiet(nodes, probe, tmp_path, package, executable, arguments, started):
    args = tuple(str(tmp_path / 'bag') if a == 'BAG' else a for a in arguments)
    nodes.start(NodeSpec(package, executable, executable, {}, arguments=args))
    if started:
        probe.publisher(Odometry, 'odom')  # a peer at shutdown (and something to record)
        assert wait_for_log(nodes, executable, started, probe=probe), nodes.log(executable)
    else:  # the player: until it plays to us
        probe.wait_for_messages(probe.subscribe(Odometry, 'ground_truth'), 5)
    assert nodes.stop(executable, sig=signal.SIGINT) == 0
    log = nodes.log(executable)
    # (a SIGINT that lands while rclpy builds its executor can still print rclpy's own
    # "Exception ignored in ... __del__": not ours, and the exit stays clean)
    assert 'Failed to publish log message to rosout' not in log and 'ExternalShutdownException' not in log, log
