"""``ros2 run nmr_msgs_util record``: record topics to a rosbag2 MCAP bag.

Subscribes to every matching topic as it appears (raw CDR, no
deserialisation), with a QoS compatible with its publishers (transient-local
when all of them are), and stores the publishers' QoS in the metadata.
SIGINT or SIGTERM closes the bag completely, after taking what still arrives
(``spin_then_drain``: until nothing has for 0.25 s, at most 5 s; a recorder that
lags behind its publishers loses none of their last messages; a second signal
stops at once). Message log times are the
recorder's clock: sim time under ``use_sim_time``.

Options carry ``ros2 bag record``'s names (README, "Bags and tools"). Log times
never decrease: a message received after the clock went back (a sim-time
jump) is logged at the previous message's time, with a warning.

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
import sys
import time
from typing import List, Optional, Sequence

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

from nmr_msgs_util.mcap_bag import DEFAULT_CHUNK_SIZE, STORAGE_PRESETS, MessageCache, SplitBagWriter
from nmr_msgs_util.node_main import run_node, spin

HIDDEN = ('/rosout', '/parameter_events')
DRAIN_MAX_S = 5.0   # s after a signal: the longest what still arrives is taken for
DRAIN_IDLE_S = 0.25  # s after a signal: the drain ends once nothing has arrived for this long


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
                 chunk_size: int = DEFAULT_CHUNK_SIZE, exclude_topics: Sequence[str] = (),
                 exclude_regex: Optional[str] = None, node_name: str = 'recorder', use_sim_time: bool = False,
                 storage_preset: Optional[str] = None, max_cache_size: int = 0):
        overrides = [Parameter('use_sim_time', value=True)] if use_sim_time else []
        super().__init__(node_name, parameter_overrides=overrides)
        self._topics = {self.resolve_topic_name(t) for t in topics}
        self._regex = re.compile(regex) if regex else None
        self._excluded = {self.resolve_topic_name(t) for t in exclude_topics}
        self._exclude_regex = re.compile(exclude_regex) if exclude_regex else None
        self._all = record_all
        self._writer = SplitBagWriter(output, compress=compress, max_bytes=max_bytes,
                                      max_duration_s=max_duration_s, chunk_size=chunk_size,
                                      storage=STORAGE_PRESETS[storage_preset] if storage_preset else None)
        self._cache = MessageCache(self._writer, max_cache_size)
        self.received = 0   # messages taken (counted by spin_then_drain)
        self._last_ns = 0
        self._recorded = {}
        self._discover_timer = None
        self._discover()
        # wall clock: under use_sim_time, time stands still until the plant sees us
        self._discover_timer = self.create_timer(0.1, self._discover, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _wanted(self, topic: str) -> bool:
        if topic in self._excluded or (self._exclude_regex and self._exclude_regex.search(topic)):
            return False
        if topic in self._topics:
            return True
        if topic in HIDDEN:
            return False
        return self._all or bool(self._regex and self._regex.search(topic))

    def _has_every_named_topic(self) -> bool:
        """Every topic asked for by name is recorded, and no --all or regex asks for more."""
        return not self._all and self._regex is None and self._topics <= self._recorded.keys()

    def _discover(self) -> None:
        if self._discover_timer is not None and self._has_every_named_topic():
            # the graph has nothing more for this recorder: stop listing it 10 times a second,
            # which costs ~ its size (a fleet's recorders see every robot's topics)
            self._discover_timer.cancel()
            self.get_logger().info(f'all {len(self._topics)} named topics recorded: graph polling stopped')
            return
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
        now = self.get_clock().now().nanoseconds
        if now < self._last_ns:
            self.get_logger().warning(f'clock went back by {(self._last_ns - now) * 1e-9:.3f} s: {topic} logged at '
                                      'the previous message\'s time (a bag is in log-time order)',
                                      throttle_duration_sec=5.0)
        self._last_ns = max(self._last_ns, now)
        self._cache.write(topic, self._last_ns, data)
        self.received += 1

    def record_published(self, publisher, msgtype: str) -> None:
        """Record this node's own ``publisher`` by ``write_published``, not by a subscription:
        each message is in the bag when it is sent, the last one too (none left in flight)."""
        self._writer.add_topic(publisher.topic_name, msgtype, [_bag_qos(publisher.qos_profile)])

    def write_published(self, publisher, msg) -> None:
        self._write(publisher.topic_name, serialize_message(msg))

    def close(self) -> None:
        # (a second SIGINT/SIGTERM only flags itself: it cannot interrupt the summary and metadata)
        self._cache.flush()
        self._writer.close()
        total = sum(self._writer.counts.values())
        self.get_logger().info(f'bag closed: {total} messages in {self._writer.path} '
                               f'({len(self._writer.files)} file(s))')


def spin_then_drain(node: Recorder, signals: List[int]) -> None:
    """Spin until SIGINT/SIGTERM, then take what still arrives before the bag is closed: until
    nothing has for DRAIN_IDLE_S, at most DRAIN_MAX_S, or a second signal.

    (A recorder that lagged behind, one of 44 processes on 2 cores, had lost the last 47 of a
    robot's 301 steps, which the plant had already had acknowledged, when rclpy's handlers
    shut the context down at the signal; one that stopped at the first pass that found nothing
    ready lost the last 20 steps of a loaded lockstep run, still being delivered.)
    """
    executor = spin(node, signals)
    deadline = time.monotonic() + DRAIN_MAX_S
    last = time.monotonic()
    while len(signals) < 2 and time.monotonic() < min(deadline, last + DRAIN_IDLE_S):
        before = node.received
        executor.spin_once(timeout_sec=DRAIN_IDLE_S / 5)
        if node.received != before:
            last = time.monotonic()


def main(args: Optional[List[str]] = None) -> int:
    argv = list(sys.argv if args is None else args)
    cut = argv.index('--ros-args') if '--ros-args' in argv else len(argv)
    parser = argparse.ArgumentParser(prog='record', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('topics', nargs='*', help='topics to record (relative names resolve in the namespace)')
    parser.add_argument('-o', '--output', required=True, help='new bag directory to create')
    parser.add_argument('-a', '--all', action='store_true', help='record every topic (except /rosout, /parameter_events)')
    parser.add_argument('-e', '--regex', help='record topics matching this regular expression')
    parser.add_argument('--exclude-topics', '--exclude', nargs='+', default=[], metavar='TOPIC',
                        help='never record these topics (rosbag2: --exclude-topics)')
    parser.add_argument('-x', '--exclude-regex', metavar='RE',
                        help='never record topics matching this regular expression (rosbag2: --exclude-regex)')
    parser.add_argument('--use-sim-time', action='store_true',
                        help='log times from /clock (rosbag2: --use-sim-time; same as -p use_sim_time:=true)')
    parser.add_argument('--node-name', default='recorder', help='name of the recorder node (rosbag2: --node-name)')
    parser.add_argument('--storage-preset-profile', choices=sorted(STORAGE_PRESETS),
                        help="MCAP writer preset as rosbag2_storage_mcap's: zstd_fast (zstd level 1), zstd_small "
                             '(zstd level 19, 4 MiB chunks), fastwrite (no chunks), none')
    parser.add_argument('--max-cache-size', type=int, default=0, metavar='BYTES',
                        help='hold up to this many bytes of messages in memory before writing '
                             '(0: write each message at once; lost if the recorder is killed)')
    parser.add_argument('--compress', action='store_true', help='zstd-compress the MCAP chunks (zstd level 3)')
    parser.add_argument('--max-bag-size', type=int, default=0, metavar='BYTES',
                        help='start a new file of the bag before one exceeds this size (0: no limit)')
    parser.add_argument('--max-bag-duration', type=float, default=0.0, metavar='S',
                        help='start a new file after this many seconds of log time (0: no limit)')
    parser.add_argument('--chunk-size', type=int, default=DEFAULT_CHUNK_SIZE, metavar='BYTES',
                        help='MCAP chunk size: at most this much is lost if the recorder is killed')
    opts = parser.parse_args(argv[1:cut])
    if not (opts.topics or opts.all or opts.regex):
        parser.error('give topics, --all or --regex')
    if opts.max_bag_size < 0 or opts.max_bag_duration < 0 or opts.chunk_size < 1 or opts.max_cache_size < 0:
        parser.error('--max-bag-size, --max-bag-duration and --max-cache-size must be >= 0, --chunk-size > 0')
    if opts.compress and opts.storage_preset_profile:
        parser.error('give --compress or --storage-preset-profile, not both')
    for flag, pattern in (('--regex', opts.regex), ('--exclude-regex', opts.exclude_regex)):
        try:
            re.compile(pattern or '')
        except re.error as exc:
            parser.error(f'{flag} {pattern!r}: {exc}')
    return run_node(Recorder, [argv[0]] + argv[cut:], body=spin_then_drain, output=opts.output,
                    topics=opts.topics, regex=opts.regex, record_all=opts.all, compress=opts.compress,
                    max_bytes=opts.max_bag_size, max_duration_s=opts.max_bag_duration,
                    chunk_size=opts.chunk_size, exclude_topics=opts.exclude_topics,
                    exclude_regex=opts.exclude_regex, node_name=opts.node_name, use_sim_time=opts.use_sim_time,
                    storage_preset=opts.storage_preset_profile, max_cache_size=opts.max_cache_size)


if __name__ == '__main__':
    sys.exit(main())
