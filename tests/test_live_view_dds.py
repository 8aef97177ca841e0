"""``live``: the suite's topics served to Foxglove over its WebSocket protocol, checked
with a headless WebSocket client that subscribes and decodes what the app would get."""
from __future__ import annotations

import json
import re
import struct

import pytest
from geometry_msgs.msg import PoseStamped, Vector3Stamped
from nav_msgs.msg import Odometry, Path
from rclpy.qos import DurabilityPolicy, QoSProfile
from websockets.sync.client import connect

from nmr_msgs_util import conversions as conv
from nmr_sim.studies.process_runner import NodeSpec
from ros_probe import wait_for_log

pytestmark = pytest.mark.integration
MESSAGE_DATA = 0x01  # server -> client binary opcode of the Foxglove WebSocket protocol


def test_live_view_serves_robot_path_and_errors_to_a_websocket_client(nodes, probe):
    nodes.start(NodeSpec('nmr_msgs_util', 'live', 'live_view', {'port': 0}))
    assert wait_for_log(nodes, 'live_view', 'live view on ws://', 30.0), nodes.log('live_view')
    port = int(re.search(r'ws://127\.0\.0\.1:(\d+)', nodes.log('live_view')).group(1))
    truth = probe.publisher(Odometry, 'ground_truth')
    errors = probe.publisher(Vector3Stamped, 'tracking_error')
    path_pub = probe.publisher(Path, 'reference_path', QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    path = Path()
    path.header.frame_id = 'odom'
    for x in (0.0, 1.0, 2.0):
        pose = PoseStamped()
        pose.pose = conv.make_pose(x, 0.5 * x, 0.0)
        path.poses.append(pose)
    path_pub.publish(path)
    robot = conv.make_odometry(1_500_000_000, 'odom', 'base_link', 1.25, -0.5, 0.3, 0.4, 0.1)
    error = Vector3Stamped()
    error.header.stamp = conv.ns_to_stamp(1_500_000_000)
    error.vector.x, error.vector.y, error.vector.z = 0.01, -0.02, 0.03
    with connect(f'ws://127.0.0.1:{port}', subprotocols=['foxglove.sdk.v1'], open_timeout=20) as ws:
        channels = {}
        while not {'/robot', '/tf', '/reference_path', '/tracking_error'} <= set(channels):
            message = json.loads(ws.recv(timeout=20))
            if message['op'] == 'advertise':
                channels.update({c['topic']: c for c in message['channels']})
        assert channels['/robot']['schemaName'] == 'foxglove.PoseInFrame'
        assert channels['/reference_path']['schemaName'] == 'foxglove.PosesInFrame'
        assert channels['/tf']['schemaName'] == 'foxglove.FrameTransform'
        assert {c['encoding'] for c in channels.values()} == {'json'}
        wanted = ['/robot', '/tf', '/reference_path', '/tracking_error']
        ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
            {'id': i, 'channelId': channels[t]['id']} for i, t in enumerate(wanted)]}))
        got = {}

        def receive() -> bool:
            try:
                frame = ws.recv(timeout=0.01)
            except TimeoutError:
                return False
            if isinstance(frame, bytes) and frame[0] == MESSAGE_DATA:
                sub, log_time = struct.unpack_from('<IQ', frame, 1)
                got[wanted[sub]] = (log_time, json.loads(frame[13:]))
            return set(got) == set(wanted)

        def send() -> None:
            truth.publish(robot)
            errors.publish(error)

        assert probe.spin_until(receive, 30.0, every=send, period=0.05), (sorted(got), nodes.log('live_view'))
    log_time, pose = got['/robot']
    assert log_time == 1_500_000_000 and pose['frame_id'] == 'odom'
    assert (pose['pose']['position']['x'], pose['pose']['position']['y']) == (1.25, -0.5)
    assert pose['pose']['orientation']['z'] == pytest.approx(robot.pose.pose.orientation.z)
    tf = got['/tf'][1]
    assert (tf['parent_frame_id'], tf['child_frame_id'], tf['translation']['x']) == ('odom', 'base_link', 1.25)
    assert [p['position']['y'] for p in got['/reference_path'][1]['poses']] == [0.0, 0.5, 1.0]
    assert {k: got['/tracking_error'][1][k] for k in 'xyz'} == {'x': 0.01, 'y': -0.02, 'z': 0.03}
