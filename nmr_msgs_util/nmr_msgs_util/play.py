"""``ros2 run nmr_msgs_util play BAG``: republish a bag with its original timing.

Messages are published as the raw CDR bytes of the bag (no deserialisation),
at their log times scaled by ``--rate``, from ``--start-offset`` seconds into
the bag, with the recorded publishers' QoS (reliability, and transient-local
durability where every recorded publisher was, e.g. ``reference_path``).
``--clock`` also publishes ``/clock`` (rosgraph_msgs/Clock) from the bag's
log time, so nodes with ``use_sim_time`` follow the bag. ``--wait-for-subscribers N``
waits (up to ``--wait-timeout`` s) until every played topic has N subscribers
before the first message. The bag is streamed: memory does not grow with it.

The scheduling (``playback_events``) is a pure function, tested without ROS.
"""
from __future__ import annotations

import argparse
import heapq
import struct
import sys
import time
from dataclasses import dataclass
from typing import Callable, Dict, Iterable, Iterator, List, Optional, Sequence, Tuple, Union

from nmr_msgs_util.conversions import NS_PER_S
from nmr_msgs_util.errors import NmrError, one_line
from nmr_msgs_util.mcap_bag import RawMessage, TopicInfo, bag_time_range, bag_topics, iter_raw

CLOCK_TOPIC = '/clock'
POLL_S = 0.05  # longest sleep, so that SIGINT is noticed promptly


# -- pure scheduling core ------------------------------------------------------
@dataclass(frozen=True)
class ClockTick:
    """Publish /clock = ``time_ns`` (bag log time)."""

    time_ns: int


Event = Tuple[float, Union[RawMessage, ClockTick]]


def header_stamp_ns(data: bytes) -> Optional[int]:
    """The header stamp of a raw CDR message whose first field is a std_msgs/Header."""
    if len(data) < 12:
        return None
    sec, nanosec = struct.unpack_from('<iI' if data[1] == 1 else '>iI', data, 4)
    return sec * NS_PER_S + nanosec


def playback_events(messages: Iterable[RawMessage], start_ns: int, rate: float = 1.0,
                    clock_hz: float = 0.0, end_ns: Optional[int] = None,
                    schedule: Optional[Callable[[RawMessage], int]] = None,
                    window_ns: int = 0) -> Iterator[Event]:
    """(wall seconds after start, message or clock tick) in playback order.

    A message scheduled at bag time ``s`` (its log time, or ``schedule(msg)``,
    e.g. its header stamp or a time ahead of its log time) is due at
    ``(s - start_ns) / rate`` s (at once if that is negative); messages
    logged before ``start_ns`` are skipped. ``messages`` come in log-time order; when ``schedule`` differs
    from the log time by up to ``window_ns``, a buffer of that much bag time
    puts them in schedule order (ties keep the log order). With ``clock_hz``
    > 0, clock ticks at bag times ``start_ns + k / clock_hz`` up to the last
    message (or ``end_ns``) are merged in, a tick before the messages of its
    time, so a node's clock has reached a message's time when it arrives.
    """
    if rate <= 0:
        raise ValueError('rate must be > 0')
    period_ns = int(round(NS_PER_S / clock_hz)) if clock_hz > 0 else 0
    when = schedule or (lambda m: m.timestamp_ns)
    state = {'tick': start_ns, 'last': None}
    pending: list = []

    def release(limit: Optional[int]) -> Iterator[Event]:
        while pending and (limit is None or pending[0][0] <= limit):
            due, _, msg = heapq.heappop(pending)
            while period_ns and state['tick'] <= due:
                yield (state['tick'] - start_ns) / NS_PER_S / rate, ClockTick(state['tick'])
                state['tick'] += period_ns
            yield max(0.0, (due - start_ns) / NS_PER_S / rate), msg
            state['last'] = due

    for seq, msg in enumerate(messages):
        if msg.timestamp_ns >= start_ns:
            heapq.heappush(pending, (when(msg), seq, msg))
        yield from release(msg.timestamp_ns - window_ns)
    yield from release(None)
    if period_ns:
        stop = end_ns if end_ns is not None else state['last']
        while stop is not None and state['tick'] <= stop:
            yield (state['tick'] - start_ns) / NS_PER_S / rate, ClockTick(state['tick'])
            state['tick'] += period_ns


def make_schedule(timing: str, ahead_ns: Dict[str, int], stamped: Iterable[str]) -> Callable[[RawMessage], int]:
    """Bag time at which to publish a message: log time or header stamp, minus its topic's lead."""
    stamped = set(stamped)

    def schedule(msg: RawMessage) -> int:
        base = msg.timestamp_ns
        if timing == 'header' and msg.topic in stamped:
            stamp = header_stamp_ns(msg.data)
            base = stamp if stamp is not None else base
        return base - ahead_ns.get(msg.topic, 0)
    return schedule


def has_header(msgtype: str) -> bool:
    from nmr_msgs_util.bag_io import TYPESTORE
    fields = TYPESTORE.fielddefs.get(msgtype, ((), ()))[1]
    return bool(fields) and fields[0][0] == 'header'


def parse_ahead(items: Sequence[str]) -> Dict[str, int]:
    """'topic:seconds' pairs -> {absolute topic: ns}."""
    out = {}
    for item in items:
        topic, sep, value = item.rpartition(':')
        try:
            seconds = float(value)
        except ValueError:
            seconds = -1.0
        if not sep or not topic or seconds < 0:
            raise NmrError(f'--publish-ahead {item!r}: expected TOPIC:SECONDS (>= 0)')
        out[topic if topic.startswith('/') else '/' + topic] = int(seconds * NS_PER_S)
    return out


def parse_remaps(remaps: Sequence[str]) -> Dict[str, str]:
    """'old:=new' pairs; a bag topic without a leading '/' is taken as absolute."""
    out = {}
    for item in remaps:
        old, sep, new = item.partition(':=')
        if not sep or not old or not new:
            raise NmrError(f'--remap {item!r}: expected old:=new')
        out[old if old.startswith('/') else '/' + old] = new
    return out


def select_topics(available: Dict[str, TopicInfo], wanted: Optional[Sequence[str]]) -> List[str]:
    """The bag topics to play (all, or the ``--topics`` given; unknown names are an error)."""
    if not wanted:
        return sorted(available)
    names = [t if t.startswith('/') else '/' + t for t in wanted]
    missing = [t for t in names if t not in available]
    if missing:
        raise NmrError(f'topics not in the bag: {", ".join(missing)} (it has {", ".join(sorted(available))})')
    return names


def playback_qos(qos_list, latched_default: bool = False) -> Tuple[bool, bool, int]:
    """(reliable, transient_local, depth) that fits the recorded publishers' QoS."""
    if not qos_list:
        return True, latched_default, 10
    reliable = all(q.reliability.name.lower() == 'reliable' for q in qos_list)
    latched = all(q.durability.name.lower() == 'transient_local' for q in qos_list)
    depth = max(max(int(q.depth) for q in qos_list), 1)
    return reliable, latched, depth if latched else max(depth, 10)


# -- node ----------------------------------------------------------------------
class Player:
    """Publishers of the played topics (and /clock) on one rclpy node."""

    def __init__(self, node, topics: Dict[str, TopicInfo], remaps: Dict[str, str], clock: bool):
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock

        from nmr_msgs_util.record import message_class

        self.node = node
        self.publishers = {}
        for topic, info in topics.items():
            reliable, latched, depth = playback_qos(info.qos)
            qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                             reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
            try:
                cls = message_class(info.msgtype)
            except (ImportError, AttributeError, ValueError):
                raise NmrError(f'{topic}: message type {info.msgtype} is not installed here') from None
            self.publishers[topic] = node.create_publisher(cls, remaps.get(topic, topic), qos)
        self._clock_msg = Clock
        self.clock_pub = node.create_publisher(Clock, CLOCK_TOPIC, 10) if clock else None

    def wait_for_subscribers(self, count: int, timeout: float, ok) -> None:
        deadline = time.monotonic() + timeout
        while ok():
            short = {t: p.get_subscription_count() for t, p in self.publishers.items()
                     if p.get_subscription_count() < count}
            if not short:
                return
            if time.monotonic() > deadline:
                raise NmrError(f'fewer than {count} subscribers after {timeout:g} s on '
                               + ', '.join(f'{self.publishers[t].topic_name} ({n})' for t, n in short.items()))
            time.sleep(0.01)  # polling the DDS graph (no event for matches in rclpy)

    def publish(self, item) -> None:
        if isinstance(item, ClockTick):
            msg = self._clock_msg()
            msg.clock.sec, msg.clock.nanosec = divmod(item.time_ns, NS_PER_S)
            self.clock_pub.publish(msg)
        else:
            self.publishers[item.topic].publish(item.data)

    def wait_for_acks(self, timeout_s: float = 2.0) -> None:
        from rclpy.duration import Duration
        for pub in self.publishers.values():
            pub.wait_for_all_acked(Duration(nanoseconds=int(timeout_s * NS_PER_S)))


class AnswerGate:
    """Lockstep replay: after each state message, wait for the answer of its stamp.

    Subscribes (raw) to the answer topic and keeps the newest header stamp
    seen; ``wait(stamp)`` spins the node until an answer stamped ``>= stamp``
    arrives, as the lockstep plant waits for the command of its state.
    """

    def __init__(self, node, topic: str, msgtype: str, timeout_s: float):
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        from nmr_msgs_util.record import message_class

        self.topic, self.timeout_s, self.newest = topic, timeout_s, None
        node.create_subscription(message_class(msgtype), topic, self._on_answer,
                                 QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE), raw=True)
        self._executor = SingleThreadedExecutor(context=node.context)
        self._executor.add_node(node)

    def _on_answer(self, data: bytes) -> None:
        stamp = header_stamp_ns(data)
        if stamp is not None and (self.newest is None or stamp > self.newest):
            self.newest = stamp

    def wait(self, stamp: int, ok) -> None:
        deadline = time.monotonic() + self.timeout_s
        while ok() and (self.newest is None or self.newest < stamp):
            if time.monotonic() > deadline:
                raise NmrError(f'lockstep: no answer on {self.topic} for the state stamped {stamp / NS_PER_S:.3f} s '
                               f'within {self.timeout_s:g} s')
            self._executor.spin_once(timeout_sec=POLL_S)

    def close(self) -> None:
        self._executor.shutdown()


def parse_lockstep(spec: Optional[str]) -> Optional[Tuple[str, str]]:
    """'state:answer' -> ('/state', '/answer')."""
    if not spec:
        return None
    state, sep, answer = spec.partition(':')
    if not sep or not state or not answer:
        raise NmrError(f'--lockstep {spec!r}: expected STATE_TOPIC:ANSWER_TOPIC, e.g. odom:cmd_vel')
    return tuple(t if t.startswith('/') else '/' + t for t in (state, answer))


def play(node, bag: str, topics: Dict[str, TopicInfo], remaps: Dict[str, str], rate: float,
         start_offset: float, clock_hz: float, loop: bool, wait_for: int, wait_timeout: float, ok,
         timing: str = 'log', ahead_ns: Optional[Dict[str, int]] = None, window_s: float = 0.5,
         lockstep: Optional[Tuple[str, str, str]] = None, lockstep_timeout: float = 10.0) -> int:
    """Play until the end of the bag (or forever with ``loop``); returns messages published.

    ``lockstep`` = (state topic, answer topic, answer type): publish as fast as
    the answers come instead of on the bag's timing.
    """
    player = Player(node, topics, remaps, clock_hz > 0)
    gate = AnswerGate(node, lockstep[1], lockstep[2], lockstep_timeout) if lockstep else None
    if wait_for > 0:
        player.wait_for_subscribers(wait_for, wait_timeout, ok)
    bag_start, bag_end = bag_time_range(bag)
    start_ns = bag_start + int(start_offset * NS_PER_S)
    ahead_ns = ahead_ns or {}
    schedule = make_schedule(timing, ahead_ns, [t for t, i in topics.items() if has_header(i.msgtype)])
    window_ns = max([0, *ahead_ns.values()]) + (int(window_s * NS_PER_S) if timing == 'header' else 0)
    published = 0
    while ok():
        wall0 = time.monotonic()
        messages = iter_raw(bag, topics, max(bag_start, start_ns - window_ns))
        for due, item in playback_events(messages, start_ns, rate, clock_hz, bag_end, schedule, window_ns):
            while ok() and gate is None:
                remaining = wall0 + due - time.monotonic()
                if remaining <= 0:
                    break
                time.sleep(min(remaining, POLL_S))  # scheduling to the bag's timing
            if not ok():
                break
            player.publish(item)
            published += not isinstance(item, ClockTick)
            if gate is not None and not isinstance(item, ClockTick) and item.topic == lockstep[0]:
                stamp = header_stamp_ns(item.data)
                if stamp is not None:
                    gate.wait(stamp, ok)
        if not loop:
            break
    if ok():
        player.wait_for_acks()
    if gate is not None:
        gate.close()
    return published


def main(args: Optional[List[str]] = None) -> int:
    argv = list(sys.argv if args is None else args)
    cut = argv.index('--ros-args') if '--ros-args' in argv else len(argv)
    parser = argparse.ArgumentParser(prog='play', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('bag', help='bag directory (metadata.yaml + .mcap files)')
    parser.add_argument('-r', '--rate', type=float, default=1.0, help='playback speed factor (2: twice as fast)')
    parser.add_argument('-s', '--start-offset', type=float, default=0.0, metavar='S',
                        help='start this many seconds after the bag start')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC', help='play only these topics')
    parser.add_argument('--remap', action='append', default=[], metavar='OLD:=NEW',
                        help='publish bag topic OLD as NEW (repeatable)')
    parser.add_argument('--timing', choices=('log', 'header'), default='log',
                        help='schedule by log time (as recorded) or by header stamp where messages have one '
                             '(the order the recorded nodes computed in, independent of recording jitter)')
    parser.add_argument('--publish-ahead', action='append', default=[], metavar='TOPIC:S',
                        help='publish TOPIC S seconds early, e.g. a reference known ahead (repeatable)')
    parser.add_argument('--reorder-window', type=float, default=0.5, metavar='S',
                        help='with --timing header: largest stamp/log-time difference to reorder')
    parser.add_argument('--lockstep', metavar='STATE:ANSWER',
                        help='after each STATE message (e.g. odom) wait for an ANSWER (e.g. cmd_vel) of its '
                             'stamp, as fast as the answers come: a lockstep node replayed independent of load')
    parser.add_argument('--lockstep-timeout', type=float, default=10.0, metavar='S',
                        help='give up (error) when an answer takes longer')
    parser.add_argument('-l', '--loop', action='store_true', help='restart at the end of the bag')
    parser.add_argument('--clock', nargs='?', type=float, const=100.0, default=0.0, metavar='HZ',
                        help='publish /clock from the bag log time at HZ (default 100 Hz)')
    parser.add_argument('--wait-for-subscribers', type=int, default=0, metavar='N',
                        help='wait until every played topic has N subscribers')
    parser.add_argument('--wait-timeout', type=float, default=30.0, metavar='S',
                        help='give up waiting for subscribers after S seconds (error)')
    opts = parser.parse_args(argv[1:cut])
    if opts.rate <= 0 or opts.start_offset < 0 or opts.clock < 0 or opts.wait_for_subscribers < 0:
        parser.error('--rate must be > 0; --start-offset, --clock, --wait-for-subscribers >= 0')
    try:
        available = bag_topics(opts.bag)
        if not available:
            raise NmrError(f'{opts.bag}: the bag has no topics')
        names = select_topics(available, opts.topics)
        if opts.clock:
            names = [t for t in names if t != CLOCK_TOPIC]  # we publish our own
        topics = {t: available[t] for t in names}
        remaps = parse_remaps(opts.remap)
        ahead = parse_ahead(opts.publish_ahead)
        lockstep = parse_lockstep(opts.lockstep)
        if lockstep:
            if lockstep[0] not in topics:
                raise NmrError(f'--lockstep: {lockstep[0]} is not among the played topics')
            if lockstep[1] not in available:
                raise NmrError(f'--lockstep: {lockstep[1]} is not in the bag, so its type is unknown')
            lockstep = (lockstep[0], lockstep[1], available[lockstep[1]].msgtype)
    except NmrError as exc:
        print(f'error: {one_line(exc)}', file=sys.stderr)
        return 2

    import rclpy
    from rclpy.node import Node

    from nmr_msgs_util.node_main import run

    def body(node) -> None:
        count = play(node, opts.bag, topics, remaps, opts.rate, opts.start_offset, opts.clock, opts.loop,
                     opts.wait_for_subscribers, opts.wait_timeout, rclpy.ok, opts.timing, ahead,
                     opts.reorder_window, lockstep, opts.lockstep_timeout)
        node.get_logger().info(f'played {count} messages from {opts.bag}')

    return run([argv[0]] + argv[cut:], lambda: Node('player'), body)

if __name__ == '__main__':
    sys.exit(main())
