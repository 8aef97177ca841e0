"""Identification records from rosbag2 bags: cmd_vel and odometry of any bag (no rclpy).

Topics: the odometry is the ``nav_msgs/msg/Odometry`` topic whose last name
part is ``odom`` (so a namespaced ``/robot1/odom``; ``ground_truth`` is not
odometry), the command the ``geometry_msgs/msg/Twist`` or ``TwistStamped``
topic whose last part is ``cmd_vel``; ``odom_topic`` / ``cmd_topic`` name them
when a bag holds several. Excitation bags, ``ros2 bag record`` bags and
closed-loop bags read alike.

Clocks (``experiment.make_experiment``): a TwistStamped command with header
stamps is placed by its stamp against the odometry stamps (lockstep and sim
time: the command stamped t_k answers the odometry of t_k); a Twist, or a
TwistStamped with zero stamps, by its log (receive) time against the
odometry's log times (real time: the plant integrates with the latest
command it has).
"""
from __future__ import annotations

from pathlib import Path
from typing import Dict, List, Optional, Tuple

import numpy as np

from nmr_msgs_util.bag_io import read_messages
from nmr_msgs_util.errors import NmrError
from nmr_msgs_util.mcap_bag import bag_topics

from .experiment import Experiment, make_experiment

ODOMETRY = 'nav_msgs/msg/Odometry'
COMMANDS = ('geometry_msgs/msg/TwistStamped', 'geometry_msgs/msg/Twist')
MIN_SAMPLES = 100      # odometry samples a record needs
MIN_DURATION = 5.0     # s of odometry a record needs


def _pick(topics: Dict[str, str], types, last: str, given: Optional[str], what: str, path: Path) -> str:
    if given is not None:
        if given not in topics or topics[given] not in types:
            raise NmrError(f'{path}: no {what} topic {given!r} of type {" or ".join(types)}; '
                           f'topics: {_listing(topics)}')
        return given
    found = topics_named(topics, types, last)
    if not found:
        raise NmrError(f'{path}: no {what} topic (a {" or ".join(types)} topic named {last}); topics: {_listing(topics)}')
    if len(found) > 1:
        raise NmrError(f'{path}: several {what} topics {found}: choose one with --{last.replace("_", "-")}-topic')
    return found[0]


def topics_named(topics: Dict[str, str], types, last: str) -> List[str]:
    """The topics (name -> type) of one of ``types`` whose last name part is ``last``, sorted."""
    return sorted(t for t, kind in topics.items() if kind in types and t.rsplit('/', 1)[-1] == last)


def _listing(topics: Dict[str, str]) -> str:
    return ', '.join(f'{t} [{k}]' for t, k in sorted(topics.items())) or 'none'


def header_time(header) -> float:
    """A header's stamp in s."""
    return header.stamp.sec + 1e-9 * header.stamp.nanosec


def read_record(path, odom_topic: Optional[str] = None, cmd_topic: Optional[str] = None) -> Experiment:
    """The ``Experiment`` of one bag (see the module docstring); NmrError (one line) if the bag
    has no usable command or odometry, is too short, or never moves."""
    path = Path(path)
    topics = {t: info.msgtype for t, info in bag_topics(path).items()}
    odom = _pick(topics, (ODOMETRY,), 'odom', odom_topic, 'odometry', path)
    cmd = _pick(topics, COMMANDS, 'cmd_vel', cmd_topic, 'cmd_vel', path)
    odometry: List[Tuple[float, float, float, float]] = []
    commands: List[Tuple[float, float, float, float]] = []
    for m in read_messages(path, [odom, cmd]):
        if m.topic == odom:
            twist = m.message.twist.twist
            odometry.append((header_time(m.message.header), m.timestamp_ns * 1e-9, twist.linear.x, twist.angular.z))
        else:
            stamped = hasattr(m.message, 'header')
            twist = m.message.twist if stamped else m.message
            commands.append((header_time(m.message.header) if stamped else 0.0, m.timestamp_ns * 1e-9,
                             twist.linear.x, twist.angular.z))
    return _experiment(path, odometry, commands)


def _experiment(path: Path, odometry, commands) -> Experiment:
    if not commands:
        raise NmrError(f'{path}: the cmd_vel topic holds no message')
    if len(odometry) < MIN_SAMPLES:
        raise NmrError(f'{path}: {len(odometry)} odometry messages, at least {MIN_SAMPLES} needed')
    o, c = np.array(odometry), np.array(commands)
    by_stamp = bool(np.all(c[:, 0] > 0.0))
    e = make_experiment(o[:, 0], o[:, 2], o[:, 3], o[:, 0] if by_stamp else o[:, 1],
                        c[:, 0] if by_stamp else c[:, 1], c[:, 2], c[:, 3], str(path))
    if e.duration < MIN_DURATION:
        raise NmrError(f'{path}: {e.duration:.1f} s of odometry, at least {MIN_DURATION:.0f} s needed')
    if not (np.any(np.abs(e.v_cmd) > 1e-3) or np.any(np.abs(e.omega_cmd) > 1e-3)):
        raise NmrError(f'{path}: every command is zero: no motion to identify')
    if not (np.any(np.abs(e.v) > 1e-3) or np.any(np.abs(e.omega) > 1e-3)):
        raise NmrError(f'{path}: the odometry never moves: nothing to identify (is this the robot\'s odom?)')
    return e
