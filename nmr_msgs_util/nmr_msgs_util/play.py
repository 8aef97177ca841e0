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
import os
import struct
import sys
import threading
import time
from dataclasses import dataclass, field
from typing import Callable, Dict, Iterable, Iterator, List, Optional, Sequence, Tuple, Union

from nmr_msgs_util.conversions import NS_PER_S
from nmr_msgs_util.errors import NmrError, one_line
from nmr_msgs_util.mcap_bag import RawMessage, TopicInfo, bag_time_range, bag_topics, iter_raw
from nmr_msgs_util.playback_control import (MAX_RATE, MIN_RATE, KeyDecoder, PlaybackClock, PlaybackControl,
                                            apply_key, filter_topics, parse_qos_overrides, playback_end_ns)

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


def playback_events(messages: Iterable[RawMessage], start_ns: int, clock_hz: float = 0.0,
                    end_ns: Optional[int] = None, schedule: Optional[Callable[[RawMessage], int]] = None,
                    window_ns: int = 0) -> Iterator[Event]:
    """(bag time due [ns], message or clock tick) in playback order.

    A message scheduled at bag time ``s`` (its log time, or ``schedule(msg)``,
    e.g. its header stamp or a time ahead of its log time) is due at ``s``
    (at ``start_ns`` if earlier); messages logged before ``start_ns`` or after
    ``end_ns`` are skipped. ``messages`` come in log-time order; when ``schedule`` differs
    from the log time by up to ``window_ns``, a buffer of that much bag time
    puts them in schedule order (ties keep the log order). With ``clock_hz``
    > 0, clock ticks at bag times ``start_ns + k / clock_hz`` up to the last
    message (or ``end_ns``) are merged in, a tick before the messages of its
    time, so a node's clock has reached a message's time when it arrives.
    The wall time of a bag time is the ``PlaybackClock``'s business (rate, pause, seek).
    """
    period_ns = int(round(NS_PER_S / clock_hz)) if clock_hz > 0 else 0
    when = schedule or (lambda m: m.timestamp_ns)
    state = {'tick': start_ns, 'last': None}
    pending: list = []

    def release(limit: Optional[int]) -> Iterator[Event]:
        while pending and (limit is None or pending[0][0] <= limit):
            due, _, msg = heapq.heappop(pending)
            while period_ns and state['tick'] <= due:
                yield state['tick'], ClockTick(state['tick'])
                state['tick'] += period_ns
            yield max(start_ns, due), msg
            state['last'] = due

    for seq, msg in enumerate(messages):
        if end_ns is not None and msg.timestamp_ns > end_ns:
            break
        if msg.timestamp_ns >= start_ns:
            heapq.heappush(pending, (when(msg), seq, msg))
        yield from release(msg.timestamp_ns - window_ns)
    yield from release(None)
    if period_ns:
        stop = end_ns if end_ns is not None else state['last']
        while stop is not None and state['tick'] <= stop:
            yield state['tick'], ClockTick(state['tick'])
            state['tick'] += period_ns


def logged_late_ns(bag: str, topics: Sequence[str]) -> int:
    """The longest a message of the stamped ``topics`` was logged after its header stamp (ns, >= 0;
    zero stamps left out): the reorder window that puts all of them in stamp order.

    A recorder that fell behind (a loaded machine) logged a reference 0.54 s of sim time after
    its stamp; a fixed 0.5 s window then published the odom of that stamp first, and a lockstep
    replay waited for an answer that needed the reference still held back.
    """
    late = 0
    for msg in iter_raw(bag, topics):
        stamp = header_stamp_ns(msg.data)
        if stamp:
            late = max(late, msg.timestamp_ns - stamp)
    return late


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
@dataclass
class PlayOptions:
    """Everything ``play --help`` lists, as the playback loop takes it."""

    rate: float = 1.0
    start_offset: float = 0.0
    clock_hz: float = 0.0
    loop: bool = False
    wait_for: int = 0
    wait_timeout: float = 30.0
    timing: str = 'log'
    ahead_ns: Dict[str, int] = field(default_factory=dict)
    window_s: Optional[float] = None   # None: the bag's own (``logged_late_ns``)
    lockstep: Optional[Tuple[str, str, str]] = None
    lockstep_timeout: float = 10.0
    start_paused: bool = False
    delay_s: float = 0.0
    duration_s: float = 0.0
    until_ns: Optional[int] = None
    qos_overrides: Dict[str, Dict[str, object]] = field(default_factory=dict)
    keyboard: bool = True


class Player:
    """Publishers of the played topics (and /clock) on one rclpy node."""

    def __init__(self, node, topics: Dict[str, TopicInfo], remaps: Dict[str, str], clock: bool,
                 qos_overrides: Optional[Dict[str, Dict[str, object]]] = None):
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
            for key, value in (qos_overrides or {}).get(topic, {}).items():
                policy = {'reliability': ReliabilityPolicy, 'durability': DurabilityPolicy,
                          'history': HistoryPolicy}.get(key)
                setattr(qos, key, value if policy is None else policy[value.upper()])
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
    seen (the player's executor thread calls back); ``wait(stamp)`` blocks
    until an answer stamped ``>= stamp`` arrives, as the lockstep plant waits
    for the command of its state.
    """

    def __init__(self, node, topic: str, msgtype: str, timeout_s: float):
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        from nmr_msgs_util.record import message_class

        self.topic, self.timeout_s, self.newest = topic, timeout_s, None
        self._cond = threading.Condition()
        node.create_subscription(message_class(msgtype), topic, self._on_answer,
                                 QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE), raw=True)

    def _on_answer(self, data: bytes) -> None:
        stamp = header_stamp_ns(data)
        with self._cond:
            if stamp is not None and (self.newest is None or stamp > self.newest):
                self.newest = stamp
                self._cond.notify_all()

    def wait(self, stamp: int, ok) -> None:
        deadline = time.monotonic() + self.timeout_s
        with self._cond:
            while ok() and (self.newest is None or self.newest < stamp):
                if time.monotonic() > deadline:
                    raise NmrError(f'lockstep: no answer on {self.topic} for the state stamped '
                                   f'{stamp / NS_PER_S:.3f} s within {self.timeout_s:g} s')
                self._cond.wait(POLL_S)


def parse_lockstep(spec: Optional[str]) -> Optional[Tuple[str, str]]:
    """'state:answer' -> ('/state', '/answer')."""
    if not spec:
        return None
    state, sep, answer = spec.partition(':')
    if not sep or not state or not answer:
        raise NmrError(f'--lockstep {spec!r}: expected STATE_TOPIC:ANSWER_TOPIC, e.g. odom:cmd_vel')
    return tuple(t if t.startswith('/') else '/' + t for t in (state, answer))


class PlayerInterface:
    """The services and parameters of ``ros2 bag play``'s node, on ours.

    Services (std_srvs/Trigger): ``~/pause``, ``~/resume``, ``~/toggle_paused``,
    ``~/is_paused`` (success = paused), ``~/play_next`` (while paused: publish
    the next message; success once it is out). Parameters: ``rate`` (live, the
    GetRate/SetRate of rosbag2), ``seek`` (s after the bag start; setting it
    jumps there, rosbag2's Seek).
    """

    def __init__(self, node, control: PlaybackControl, bag_start_ns: int, start_offset: float):
        from rcl_interfaces.msg import SetParametersResult
        from std_srvs.srv import Trigger

        from nmr_msgs_util.ros_params import declare

        self._control, self._bag_start = control, bag_start_ns
        self._result = SetParametersResult
        declare(node, 'rate', control.rate, 'playback speed factor (2: twice as fast); live',
                '', MIN_RATE, MAX_RATE)
        declare(node, 'seek', float(start_offset), 'bag time to play from, after the bag start; '
                'setting it jumps there', 's', 0.0, 1e9)
        node.add_on_set_parameters_callback(self._on_set)
        services = {'pause': self._pause, 'resume': self._resume, 'toggle_paused': self._toggle,
                    'is_paused': self._is_paused, 'play_next': self._play_next}
        for name, handler in services.items():
            node.create_service(Trigger, f'~/{name}', handler)

    def _on_set(self, params):
        for p in params:
            if p.name == 'rate':
                self._control.set_rate(float(p.value))
            elif p.name == 'seek':
                self._control.seek(self._bag_start + int(float(p.value) * NS_PER_S))
        return self._result(successful=True)

    @staticmethod
    def _answer(response, success: bool, message: str):
        response.success, response.message = success, message
        return response

    def _pause(self, _, response):
        self._control.pause()
        return self._answer(response, True, 'paused')

    def _resume(self, _, response):
        self._control.resume()
        return self._answer(response, True, 'playing')

    def _toggle(self, _, response):
        paused = self._control.toggle_paused()
        return self._answer(response, True, 'paused' if paused else 'playing')

    def _is_paused(self, _, response):
        paused = self._control.paused
        return self._answer(response, paused, 'paused' if paused else 'playing')

    def _play_next(self, _, response):
        if self._control.play_next():
            return self._answer(response, True, 'played the next message')
        return self._answer(response, False, 'play_next works while paused' if not self._control.paused
                            else 'no message left to play')


class Keyboard:
    """``ros2 bag play``'s keyboard controls while stdin is a terminal (cbreak mode, restored on close)."""

    def __init__(self, control: PlaybackControl, log):
        import termios
        import tty
        self._fd = sys.stdin.fileno()
        self._saved = termios.tcgetattr(self._fd)
        self._termios = termios
        tty.setcbreak(self._fd)
        self._control, self._log = control, log
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._read, name='keyboard', daemon=True)
        self._thread.start()
        log('keyboard: space pause/resume, up/down rate x1.1 / /1.1, right arrow next message')

    def _read(self) -> None:
        import select
        decoder = KeyDecoder()
        while not self._stop.is_set():
            if select.select([self._fd], [], [], POLL_S)[0]:
                for action in decoder.feed(os.read(self._fd, 16)):
                    self._log(apply_key(self._control, action))

    def close(self) -> None:
        self._stop.set()
        self._thread.join(1.0)
        self._termios.tcsetattr(self._fd, self._termios.TCSADRAIN, self._saved)


def play(node, bag: str, topics: Dict[str, TopicInfo], remaps: Dict[str, str], opts: PlayOptions, ok) -> int:
    """Play until the end of the bag (or forever with ``loop``); returns messages published.

    Each message is published when the ``PlaybackClock`` reaches its bag time
    (rate, pause, seek and play_next come from the services, parameters and
    keyboard, served by an executor thread). ``opts.lockstep`` = (state topic,
    answer topic, answer type): publish as fast as the answers come instead.
    """
    from rclpy.executors import SingleThreadedExecutor

    player = Player(node, topics, remaps, opts.clock_hz > 0, opts.qos_overrides)
    gate = AnswerGate(node, *opts.lockstep[1:], opts.lockstep_timeout) if opts.lockstep else None
    bag_start, bag_end = bag_time_range(bag)
    start_ns = bag_start + int(opts.start_offset * NS_PER_S)
    end_ns = playback_end_ns(bag_start, bag_end, start_ns, opts.duration_s, opts.until_ns)
    control = PlaybackControl(PlaybackClock(start_ns, opts.rate, opts.start_paused))
    PlayerInterface(node, control, bag_start, opts.start_offset)
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, name='player-executor', daemon=True)
    spinner.start()
    keyboard = Keyboard(control, node.get_logger().info) if opts.keyboard and sys.stdin.isatty() else None
    try:
        if opts.wait_for > 0:
            player.wait_for_subscribers(opts.wait_for, opts.wait_timeout, ok)
        stamped = [t for t, i in topics.items() if has_header(i.msgtype)]
        schedule = make_schedule(opts.timing, opts.ahead_ns, stamped)
        window_ns = max([0, *opts.ahead_ns.values()])
        if opts.timing == 'header':
            window_ns += logged_late_ns(bag, stamped) if opts.window_s is None else int(opts.window_s * NS_PER_S)
        published = 0
        first, delay = start_ns, opts.delay_s
        while ok():
            published += _play_once(player, control, gate, bag, topics, first, end_ns, schedule,
                                    window_ns, opts, ok, delay)
            target = control.take_seek()
            if target is not None:
                first, delay = max(bag_start, min(target, end_ns)), 0.0
                continue
            if not opts.loop:
                break
            first, delay = start_ns, opts.delay_s
        if ok():
            player.wait_for_acks()
        return published
    finally:
        if keyboard is not None:
            keyboard.close()
        executor.shutdown(timeout_sec=1.0)
        # a process that exits while this thread is still inside rcl's wait aborted
        # ("terminate called without an active exception", exit -6, 3 of 4 SIGINTs)
        spinner.join(timeout=2.0)


def _play_once(player: Player, control: PlaybackControl, gate: Optional[AnswerGate], bag: str,
               topics: Dict[str, TopicInfo], first_ns: int, end_ns: int, schedule, window_ns: int,
               opts: PlayOptions, ok, delay_s: float) -> int:
    """One pass from ``first_ns`` to ``end_ns``; stops early on a seek (the caller restarts).

    The clock starts at ``first_ns`` (``delay_s`` later) when the first event is read, so
    neither the wait for subscribers nor opening the bag makes the first messages late.
    """
    messages = iter_raw(bag, topics, max(bag_time_range(bag)[0], first_ns - window_ns))
    published = 0
    for n, (due, item) in enumerate(playback_events(messages, first_ns, opts.clock_hz, end_ns, schedule,
                                                    window_ns)):
        if n == 0:
            control.restart(first_ns, delay_s)
        is_message = not isinstance(item, ClockTick)
        outcome = 'due' if gate is not None else control.wait_until(due, ok, is_message)
        if outcome in ('stop', 'seek') or not ok():
            break
        player.publish(item)  # 'due', or 'step' (play_next: a message and the clock ticks before it)
        if outcome == 'step':
            control.stepped(due)
        published += is_message
        if gate is not None and is_message and item.topic == opts.lockstep[0]:
            stamp = header_stamp_ns(item.data)
            if stamp is not None:
                gate.wait(stamp, ok)
    return published


def _parser() -> argparse.ArgumentParser:
    """The command line, option for option as ros2 bag play has it (README: bag section)."""
    parser = argparse.ArgumentParser(prog='play', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('bag', help='bag directory (metadata.yaml + .mcap files)')
    parser.add_argument('-r', '--rate', type=float, default=1.0,
                        help=f'playback speed factor (2: twice as fast), in [{MIN_RATE:g}, {MAX_RATE:g}]; '
                             'live: parameter rate, up/down arrows')
    parser.add_argument('-s', '--start-offset', type=float, default=0.0, metavar='S',
                        help='start this many seconds after the bag start')
    parser.add_argument('--start-paused', action='store_true',
                        help='start paused (resume: space, ~/resume or ~/toggle_paused)')
    parser.add_argument('--playback-duration', type=float, default=0.0, metavar='S',
                        help='play this many seconds of bag time from the start offset (0: to the end)')
    parser.add_argument('--playback-until-sec', '--playback-until', type=float, metavar='T',
                        help='stop at this bag time stamp, seconds since the epoch (of the log times)')
    parser.add_argument('--playback-until-nsec', type=int, metavar='NS',
                        help='as --playback-until-sec, in nanoseconds')
    parser.add_argument('-d', '--delay', type=float, default=0.0, metavar='S',
                        help='wait this many wall seconds before playing (each loop starts at once)')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC', help='play only these topics')
    parser.add_argument('-e', '--regex', metavar='RE', help='play only topics matching this regular expression')
    parser.add_argument('--exclude-topics', nargs='+', default=[], metavar='TOPIC', help='do not play these topics')
    parser.add_argument('-x', '--exclude-regex', metavar='RE', help='do not play topics matching this expression')
    parser.add_argument('--qos-profile-overrides-path', metavar='YAML',
                        help='QoS per topic, as rosbag2 reads it: {topic: {reliability, durability, history, depth}}')
    parser.add_argument('--remap', action='append', default=[], metavar='OLD:=NEW',
                        help='publish bag topic OLD as NEW (repeatable)')
    parser.add_argument('--timing', choices=('log', 'header'), default='log',
                        help='schedule by log time (as recorded) or by header stamp where messages have one '
                             '(the order the recorded nodes computed in, independent of recording jitter)')
    parser.add_argument('--publish-ahead', action='append', default=[], metavar='TOPIC:S',
                        help='publish TOPIC S seconds early, e.g. a reference known ahead (repeatable)')
    parser.add_argument('--reorder-window', type=float, default=None, metavar='S',
                        help='with --timing header: largest stamp/log-time difference to reorder (default: '
                             "the bag's own, found in one pass before playing)")
    parser.add_argument('--lockstep', metavar='STATE:ANSWER',
                        help='after each STATE message (e.g. odom) wait for an ANSWER (e.g. cmd_vel) of its '
                             'stamp, as fast as the answers come: a lockstep node replayed independent of load')
    parser.add_argument('--lockstep-timeout', type=float, default=10.0, metavar='S',
                        help='give up (error) when an answer takes longer')
    parser.add_argument('-l', '--loop', action='store_true', help='restart at the end of the bag')
    parser.add_argument('--clock', nargs='?', type=float, const=40.0, default=0.0, metavar='HZ',
                        help='publish /clock from the bag log time at HZ (without a value 40 Hz, as rosbag2)')
    parser.add_argument('--disable-keyboard-controls', action='store_true',
                        help='ignore the keyboard even on a terminal')
    parser.add_argument('--wait-for-subscribers', type=int, default=0, metavar='N',
                        help='wait until every played topic has N subscribers')
    parser.add_argument('--wait-timeout', type=float, default=30.0, metavar='S',
                        help='give up waiting for subscribers after S seconds (error)')
    return parser


def _plan(opts):
    """(topics, PlayOptions, remaps) of the parsed options; NmrError on a bag or option that cannot be played."""
    until_ns = opts.playback_until_nsec if opts.playback_until_sec is None else int(opts.playback_until_sec * NS_PER_S)
    available = bag_topics(opts.bag)
    if not available:
        raise NmrError(f'{opts.bag}: the bag has no topics')
    wanted = opts.topics
    if opts.clock and wanted:  # we publish our own /clock: asking for it is no error
        wanted = [t for t in wanted if t.lstrip('/') != CLOCK_TOPIC.lstrip('/')]
    names = filter_topics(select_topics(available, wanted), opts.regex, opts.exclude_topics,
                          opts.exclude_regex) if wanted or not opts.topics else []
    if opts.clock:
        names = [t for t in names if t != CLOCK_TOPIC]
    if not names:
        raise NmrError('no topic left to play after --regex / --exclude-topics / --exclude-regex')
    topics = {t: available[t] for t in names}
    overrides = {}
    if opts.qos_profile_overrides_path:
        overrides = parse_qos_overrides(_load_yaml(opts.qos_profile_overrides_path),
                                        opts.qos_profile_overrides_path)
    lockstep = parse_lockstep(opts.lockstep)
    if lockstep:
        if lockstep[0] not in topics:
            raise NmrError(f'--lockstep: {lockstep[0]} is not among the played topics')
        if lockstep[1] not in available:
            raise NmrError(f'--lockstep: {lockstep[1]} is not in the bag, so its type is unknown')
        lockstep = (lockstep[0], lockstep[1], available[lockstep[1]].msgtype)
    play_opts = PlayOptions(
        rate=opts.rate, start_offset=opts.start_offset, clock_hz=opts.clock, loop=opts.loop,
        wait_for=opts.wait_for_subscribers, wait_timeout=opts.wait_timeout, timing=opts.timing,
        ahead_ns=parse_ahead(opts.publish_ahead), window_s=opts.reorder_window, lockstep=lockstep,
        lockstep_timeout=opts.lockstep_timeout, start_paused=opts.start_paused, delay_s=opts.delay,
        duration_s=opts.playback_duration, until_ns=until_ns, qos_overrides=overrides,
        keyboard=not opts.disable_keyboard_controls)
    remaps = parse_remaps(opts.remap)
    return topics, play_opts, remaps


def main(args: Optional[List[str]] = None) -> int:
    argv = list(sys.argv if args is None else args)
    cut = argv.index('--ros-args') if '--ros-args' in argv else len(argv)
    parser = _parser()
    opts = parser.parse_args(argv[1:cut])
    if not MIN_RATE <= opts.rate <= MAX_RATE or opts.start_offset < 0 or opts.clock < 0 \
            or opts.wait_for_subscribers < 0 or opts.delay < 0 or opts.playback_duration < 0:
        parser.error(f'--rate must be in [{MIN_RATE:g}, {MAX_RATE:g}]; --start-offset, --clock, --delay, '
                     '--playback-duration, --wait-for-subscribers >= 0')
    if opts.playback_until_sec is not None and opts.playback_until_nsec is not None:
        parser.error('give --playback-until-sec or --playback-until-nsec, not both')
    try:
        topics, play_opts, remaps = _plan(opts)
    except NmrError as exc:
        print(f'error: {one_line(exc)}', file=sys.stderr)
        return 2

    from rclpy.node import Node

    from nmr_msgs_util.node_main import run

    def body(node, signals) -> None:
        count = play(node, opts.bag, topics, remaps, play_opts, lambda: not signals)
        node.get_logger().info(f'played {count} messages from {opts.bag}')

    return run([argv[0]] + argv[cut:], lambda: Node('player'), body)


def _load_yaml(path: str):
    from ruamel.yaml import YAML, YAMLError  # the suite's one YAML library
    try:
        with open(path) as handle:
            return YAML(typ='safe').load(handle)
    except OSError as exc:
        raise NmrError(f'{path}: {exc.strerror}') from None
    except YAMLError as exc:
        raise NmrError(f'{path}: not YAML ({one_line(exc)})') from None


if __name__ == '__main__':
    sys.exit(main())
