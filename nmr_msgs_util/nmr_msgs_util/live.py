"""``ros2 run nmr_msgs_util live``: the suite's topics in the Foxglove app, without foxglove_bridge.

usage: ros2 run nmr_msgs_util live [--ros-args -p port:=8765 -p host:=127.0.0.1 -r __ns:=/robot1]

A Foxglove WebSocket server (the Foxglove SDK, ``foxglove-sdk``) on ``host:port``;
open it in Foxglove with "Open connection" -> Foxglove WebSocket ->
``ws://HOST:PORT`` and the layout ``docs/foxglove_layout.json``. Channels (JSON
messages; foxglove schemas where a panel wants one):

  /robot           foxglove.PoseInFrame      the true pose (ground_truth)
  /tf              foxglove.FrameTransform   odom -> base_link (ground_truth)
  /reference       foxglove.PoseInFrame      p_ref (reference)
  /reference_path  foxglove.PosesInFrame     the whole path (reference_path)
  /tracking_error  nmr.TrackingError         {x along track m, y lateral m, z heading rad}
  /cmd_vel         nmr.Command               {v m/s, omega rad/s}

Subscribes (relative names): ground_truth, reference (nav_msgs/Odometry),
reference_path (nav_msgs/Path, transient-local), tracking_error
(geometry_msgs/Vector3Stamped), cmd_vel (geometry_msgs/TwistStamped).
Parameters: host (read-only), port (read-only; 0 = any free port; the log names it).
"""
from __future__ import annotations

import json
import sys
from typing import Dict, List, Optional

from nmr_msgs_util.conversions import stamp_to_ns

NUMBER = {'type': 'number'}


def _object(**fields) -> dict:
    return {'type': 'object', 'properties': fields}


_VEC = _object(x=NUMBER, y=NUMBER, z=NUMBER)
_QUAT = _object(x=NUMBER, y=NUMBER, z=NUMBER, w=NUMBER)
_TIME = _object(sec=NUMBER, nsec=NUMBER)
_POSE = _object(position=_VEC, orientation=_QUAT)
#: (schema name, JSON schema) of each channel
SCHEMAS: Dict[str, tuple] = {
    '/robot': ('foxglove.PoseInFrame', _object(timestamp=_TIME, frame_id={'type': 'string'}, pose=_POSE)),
    '/tf': ('foxglove.FrameTransform', _object(timestamp=_TIME, parent_frame_id={'type': 'string'},
                                               child_frame_id={'type': 'string'}, translation=_VEC, rotation=_QUAT)),
    '/reference': ('foxglove.PoseInFrame', _object(timestamp=_TIME, frame_id={'type': 'string'}, pose=_POSE)),
    '/reference_path': ('foxglove.PosesInFrame', _object(timestamp=_TIME, frame_id={'type': 'string'},
                                                         poses={'type': 'array', 'items': _POSE})),
    '/tracking_error': ('nmr.TrackingError', _object(timestamp=_TIME, x=NUMBER, y=NUMBER, z=NUMBER)),
    '/cmd_vel': ('nmr.Command', _object(timestamp=_TIME, v=NUMBER, omega=NUMBER)),
}


# -- message -> JSON (pure: message fields only) -------------------------------------
def _time(stamp) -> dict:
    ns = stamp_to_ns(stamp)
    return {'sec': ns // 1_000_000_000, 'nsec': ns % 1_000_000_000}


def _pose(pose) -> dict:
    p, q = pose.position, pose.orientation
    return {'position': {'x': p.x, 'y': p.y, 'z': p.z}, 'orientation': {'x': q.x, 'y': q.y, 'z': q.z, 'w': q.w}}


def pose_in_frame(odom) -> dict:
    return {'timestamp': _time(odom.header.stamp), 'frame_id': odom.header.frame_id, 'pose': _pose(odom.pose.pose)}


def frame_transform(odom) -> dict:
    pose = _pose(odom.pose.pose)
    return {'timestamp': _time(odom.header.stamp), 'parent_frame_id': odom.header.frame_id,
            'child_frame_id': odom.child_frame_id, 'translation': pose['position'], 'rotation': pose['orientation']}


def poses_in_frame(path) -> dict:
    return {'timestamp': _time(path.header.stamp), 'frame_id': path.header.frame_id,
            'poses': [_pose(p.pose) for p in path.poses]}


def tracking_error(msg) -> dict:
    return {'timestamp': _time(msg.header.stamp), 'x': msg.vector.x, 'y': msg.vector.y, 'z': msg.vector.z}


def command(msg) -> dict:
    return {'timestamp': _time(msg.header.stamp), 'v': msg.twist.linear.x, 'omega': msg.twist.angular.z}


LATCHED = ('/reference_path',)  # re-sent to each new subscriber


# -- node --------------------------------------------------------------------------
def _make_node():
    import foxglove
    from geometry_msgs.msg import TwistStamped, Vector3Stamped
    from nav_msgs.msg import Odometry, Path
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile

    from nmr_msgs_util.ros_params import declare

    class LiveView(Node):
        __doc__ = __doc__

        def __init__(self):
            super().__init__('live_view')
            host = declare(self, 'host', '127.0.0.1', 'address the WebSocket server listens on', read_only=True)
            port = declare(self, 'port', 8765, 'WebSocket port (0: any free port)', '', 0, 65535, read_only=True)
            self._latched = {}  # topic -> last (data, log time) of the transient-local topics
            self._server = foxglove.start_server(name='nmr live view', host=host, port=port,
                                                 server_listener=self)
            self._channels = {
                topic: foxglove.Channel(topic, message_encoding='json', schema=foxglove.Schema(
                    name=name, encoding='jsonschema', data=json.dumps(schema).encode()))
                for topic, (name, schema) in SCHEMAS.items()}
            latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
            self.create_subscription(Odometry, 'ground_truth', self._on_ground_truth, 10)
            self.create_subscription(Odometry, 'reference', lambda m: self._log('/reference', pose_in_frame(m)), 10)
            self.create_subscription(Path, 'reference_path',
                                     lambda m: self._log('/reference_path', poses_in_frame(m)), latched)
            self.create_subscription(Vector3Stamped, 'tracking_error',
                                     lambda m: self._log('/tracking_error', tracking_error(m)), 10)
            self.create_subscription(TwistStamped, 'cmd_vel', lambda m: self._log('/cmd_vel', command(m)), 10)
            self.get_logger().info(f'live view on ws://{host}:{self._server.port} (Foxglove: open connection, '
                                   'Foxglove WebSocket; layout docs/foxglove_layout.json)')

        def _on_ground_truth(self, msg) -> None:
            self._log('/robot', pose_in_frame(msg))
            self._log('/tf', frame_transform(msg))

        def _log(self, topic: str, message: dict) -> None:
            ts = message['timestamp']
            data, log_time = json.dumps(message).encode(), ts['sec'] * 1_000_000_000 + ts['nsec']
            if topic in LATCHED:
                self._latched[topic] = (data, log_time)
            self._channels[topic].log(data, log_time=log_time)

        # foxglove.ServerListener (called from the server's thread)
        def on_subscribe(self, client, channel) -> None:
            """A client that subscribes after the path was published gets it too, as a late
            ROS subscriber of the transient-local topic would."""
            last = self._latched.get(channel.topic)
            if last is not None:
                self._channels[channel.topic].log(last[0], log_time=last[1])

        def on_unsubscribe(self, client, channel) -> None:
            pass

        def close(self) -> None:
            self._server.stop()

    return LiveView


def main(args: Optional[List[str]] = None) -> int:
    from nmr_msgs_util.node_main import run_node
    return run_node(_make_node(), args)  # --help prints the node's docstring (this module's)


if __name__ == '__main__':
    sys.exit(main())
