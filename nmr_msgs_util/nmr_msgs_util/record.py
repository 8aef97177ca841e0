"""``ros2 run nmr_msgs_util record``: record topics to a rosbag2 MCAP bag.

Subscribes to every matching topic as it appears (raw CDR, no
deserialisation), with a QoS compatible with its publishers (transient-local
when all of them are), and stores the publishers' QoS in the metadata.
SIGINT or SIGTERM closes the bag completely. Message log times are the
recorder's clock: sim time under ``use_sim_time``.

Files are ``<bag>_0.mcap``, ``<bag>_1.mcap``, ... as ``ros2 bag record``
names them: ``--max-bag-size`` and ``--max-bag-duration`` split the bag into
several files of one rosbag2 bag (one ``metadata.yaml``). Chunks are small
(``--chunk-size``), so a recorder killed with SIGKILL leaves a file of which
``recover`` keeps all but the last, incomplete chunk.
"""
from __future__ import annotations

import argparse
import importlib
import re
import signal
import sys
from typing import List, Optional

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

from nmr_msgs_util.mcap_bag import DEFAULT_CHUNK_SIZE, SplitBagWriter
from nmr_msgs_util.node_main import run_node

HIDDEN = ('/rosout', '/parameter_events')


def message_class(msgtype: str):
    """The Python class of 'pkg/msg/Name' (no rosidl_runtime_py here)."""
    package, _, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), name)


def _bag_qos(profile) -> Qos:
    def t(duration):
        ns = duration.nanoseconds
        return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)
    return Qos(QosHistory(int(profile.history)), profile.depth, QosReliability(int(profile.reliability)),
               QosDurability(int(profile.durability)), t(profile.deadline), t(profile.lifespan),
               QosLiveliness(int(profile.liveliness)), t(profile.liveliness_lease_duration), False)


class Recorder(Node):
    """Records topics to a rosbag2 MCAP bag; see ``record --help``."""

    def __init__(self, output: str, topics: List[str], regex: Optional[str], record_all: bool,
                 compress: bool = False, max_bytes: int = 0, max_duration_s: float = 0.0,
                 chunk_size: int = DEFAULT_CHUNK_SIZE):
        super().__init__('recorder')
        self._topics = {self.resolve_topic_name(t) for t in topics}
        self._regex = re.compile(regex) if regex else None
        self._all = record_all
        self._writer = SplitBagWriter(output, compress=compress, max_bytes=max_bytes,
                                      max_duration_s=max_duration_s, chunk_size=chunk_size)
        self._recorded = {}
        self._discover()
        # wall clock: under use_sim_time, time stands still until the plant sees us
        self.create_timer(0.1, self._discover, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _wanted(self, topic: str) -> bool:
        if topic in self._topics:
            return True
        if topic in HIDDEN:
            return False
        return self._all or bool(self._regex and self._regex.search(topic))

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self._recorded or not self._wanted(topic):
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue
            msgtype = types[0]
            profiles = [p.qos_profile for p in publishers]
            latched = all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in profiles)
            reliable = all(p.reliability == ReliabilityPolicy.RELIABLE for p in profiles)
            qos = QoSProfile(depth=1000,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
                             reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT)
            self._writer.add_topic(topic, msgtype, [_bag_qos(p) for p in profiles])
            self._recorded[topic] = self.create_subscription(
                message_class(msgtype), topic, lambda data, t=topic: self._write(t, data), qos, raw=True)
            self.get_logger().info(f'recording {topic} [{msgtype}]')

    def _write(self, topic: str, data: bytes) -> None:
        self._writer.write(topic, self.get_clock().now().nanoseconds, data)

    def close(self) -> None:
        # a second SIGINT/SIGTERM must not interrupt writing the summary and metadata
        blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
        try:
            self._writer.close()
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
        total = sum(self._writer.counts.values())
        self.get_logger().info(f'bag closed: {total} messages in {self._writer.path} '
                               f'({len(self._writer.files)} file(s))')


def main(args: Optional[List[str]] = None) -> int:
    argv = list(sys.argv if args is None else args)
    cut = argv.index('--ros-args') if '--ros-args' in argv else len(argv)
    parser = argparse.ArgumentParser(prog='record', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('topics', nargs='*', help='topics to record (relative names resolve in the namespace)')
    parser.add_argument('-o', '--output', required=True, help='new bag directory to create')
    parser.add_argument('-a', '--all', action='store_true', help='record every topic (except /rosout, /parameter_events)')
    parser.add_argument('-e', '--regex', help='record topics matching this regular expression')
    parser.add_argument('--compress', action='store_true', help='zstd-compress the MCAP chunks')
    parser.add_argument('--max-bag-size', type=int, default=0, metavar='BYTES',
                        help='start a new file of the bag before one exceeds this size (0: no limit)')
    parser.add_argument('--max-bag-duration', type=float, default=0.0, metavar='S',
                        help='start a new file after this many seconds of log time (0: no limit)')
    parser.add_argument('--chunk-size', type=int, default=DEFAULT_CHUNK_SIZE, metavar='BYTES',
                        help='MCAP chunk size: at most this much is lost if the recorder is killed')
    opts = parser.parse_args(argv[1:cut])
    if not (opts.topics or opts.all or opts.regex):
        parser.error('give topics, --all or --regex')
    if opts.max_bag_size < 0 or opts.max_bag_duration < 0 or opts.chunk_size < 1:
        parser.error('--max-bag-size and --max-bag-duration must be >= 0, --chunk-size > 0')
    return run_node(Recorder, [argv[0]] + argv[cut:], output=opts.output, topics=opts.topics,
                    regex=opts.regex, record_all=opts.all, compress=opts.compress,
                    max_bytes=opts.max_bag_size, max_duration_s=opts.max_bag_duration,
                    chunk_size=opts.chunk_size)


if __name__ == '__main__':
    sys.exit(main())
