"""What ``ros2 bag play`` lets a user change while it plays, without rclpy.

``PlaybackClock`` maps bag time to wall time as rosbag2's ``TimeControllerClock``
does: one anchor (bag time, wall time), a rate, and a paused flag; a rate
change, a pause or a jump moves the anchor, so bag time stays continuous.
``PlaybackControl`` puts it behind a lock for the player's other threads
(services, parameters, keyboard) and lets the playback loop wait for each
message's due time, for the next message when paused (``play_next``), or for
a seek. ``KeyDecoder`` turns terminal bytes into the keyboard controls of
``ros2 bag play`` (space, up, down, right arrow). ``parse_qos_overrides``
reads ``--qos-profile-overrides-path``; ``playback_end_ns`` and
``filter_topics`` are the other options.
"""
from __future__ import annotations

import re
import threading
import time
from typing import Callable, Dict, Iterable, List, Optional

from nmr_msgs_util.conversions import NS_PER_S
from nmr_msgs_util.errors import NmrError

MIN_RATE, MAX_RATE = 0.01, 100.0
RATE_STEP = 1.1  # ros2 bag play: up arrow x1.1, down arrow /1.1
WAIT_SLICE_S = 0.05  # longest single wait, so that shutdown is noticed promptly


class PlaybackClock:
    """Bag time at wall time ``now()`` (ns): ``anchor_bag + rate (now - anchor_wall)``, frozen when paused."""

    def __init__(self, bag_ns: int, rate: float = 1.0, paused: bool = False, delay_s: float = 0.0,
                 now: Callable[[], int] = time.monotonic_ns):
        check_rate(rate)
        self._now = now
        self.rate = float(rate)
        self.paused = bool(paused)
        self._bag = int(bag_ns)
        self._wall = now() + int(delay_s * NS_PER_S)  # bag_ns is reached delay_s from now

    def bag_now(self) -> int:
        if self.paused:
            return self._bag
        return self._bag + int((self._now() - self._wall) * self.rate)

    def wall_wait_s(self, bag_ns: int) -> Optional[float]:
        """Wall seconds until bag time ``bag_ns`` (<= 0: due); None while paused."""
        if self.paused:
            return None
        return (bag_ns - self._bag) / self.rate / NS_PER_S - (self._now() - self._wall) / NS_PER_S

    def set_rate(self, rate: float) -> None:
        check_rate(rate)
        if not self.paused and self._now() >= self._wall:
            self._bag, self._wall = self.bag_now(), self._now()
        self.rate = float(rate)

    def pause(self) -> None:
        if not self.paused:
            self._bag = self.bag_now() if self._now() >= self._wall else self._bag
            self.paused = True

    def resume(self) -> None:
        if self.paused:
            self._wall = max(self._now(), self._wall)
            self.paused = False

    def jump(self, bag_ns: int, delay_s: float = 0.0) -> None:
        """Bag time is ``bag_ns`` now (a seek, the next message played while paused), or after ``delay_s``."""
        self._bag, self._wall = int(bag_ns), self._now() + int(delay_s * NS_PER_S)


def check_rate(rate: float) -> float:
    if not MIN_RATE <= rate <= MAX_RATE:
        raise NmrError(f'rate {rate:g} is outside [{MIN_RATE:g}, {MAX_RATE:g}]')
    return rate


class PlaybackControl:
    """A ``PlaybackClock`` shared by the playback loop and the player's services.

    ``wait_until(due_ns, ok, is_message)`` returns ``'due'`` when bag time
    reaches ``due_ns``, ``'step'`` when paused and ``play_next`` asked for one
    message (the clock ticks before it pass at once too; the loop then calls
    ``stepped`` after the message), ``'seek'`` after ``seek``, or ``'stop'``
    once ``ok()`` is false.
    """

    def __init__(self, clock: PlaybackClock):
        self.clock = clock
        self._cond = threading.Condition()
        self._steps = 0
        self._stepped = 0
        self._seek: Optional[int] = None

    # -- requests (any thread) ----------------------------------------------------
    def _notify(self, change: Callable[[], object]):
        with self._cond:
            result = change()
            self._cond.notify_all()
            return result

    def pause(self) -> None:
        self._notify(self.clock.pause)

    def resume(self) -> None:
        self._notify(self.clock.resume)

    def toggle_paused(self) -> bool:
        """Pause or resume; True if now paused."""
        def toggle():
            self.clock.resume() if self.clock.paused else self.clock.pause()
            return self.clock.paused
        return self._notify(toggle)

    @property
    def paused(self) -> bool:
        with self._cond:
            return self.clock.paused

    @property
    def rate(self) -> float:
        with self._cond:
            return self.clock.rate

    def set_rate(self, rate: float) -> None:
        self._notify(lambda: self.clock.set_rate(rate))

    def seek(self, bag_ns: int) -> None:
        def seek():
            self._seek = int(bag_ns)
            self.clock.jump(bag_ns)
        self._notify(seek)

    def restart(self, bag_ns: int, delay_s: float = 0.0) -> None:
        """(Re)start playing at ``bag_ns``, ``delay_s`` wall seconds from now (paused stays paused)."""
        self._notify(lambda: self.clock.jump(bag_ns, delay_s))

    def play_next(self, timeout_s: float = 1.0) -> bool:
        """While paused, have the loop publish the next message; True once it did."""
        with self._cond:
            if not self.clock.paused:
                return False
            self._steps += 1
            target = self._steps
            self._cond.notify_all()
            return self._cond.wait_for(lambda: self._stepped >= target, timeout_s)

    # -- the playback loop ----------------------------------------------------------
    def take_seek(self) -> Optional[int]:
        with self._cond:
            target, self._seek = self._seek, None
            return target

    def wait_until(self, due_ns: int, ok: Callable[[], bool], is_message: bool = True) -> str:
        with self._cond:
            while True:
                if not ok():
                    return 'stop'
                if self._seek is not None:
                    return 'seek'
                if self.clock.paused and self._steps > self._stepped:
                    return 'step' if is_message else 'due'
                wait = self.clock.wall_wait_s(due_ns)
                if wait is not None and wait <= 0:
                    return 'due'
                self._cond.wait(WAIT_SLICE_S if wait is None else min(wait, WAIT_SLICE_S))

    def stepped(self, bag_ns: int) -> None:
        """The loop published the message ``play_next`` asked for: bag time is its time."""
        with self._cond:
            self.clock.jump(bag_ns)
            self._stepped += 1
            self._cond.notify_all()


class KeyDecoder:
    """Bytes typed on a terminal -> ``ros2 bag play``'s keyboard actions.

    space: 'toggle_paused'; up arrow: 'faster'; down arrow: 'slower';
    right arrow: 'play_next'. Other keys are ignored.
    """

    KEYS = {b' ': 'toggle_paused', b'\x1b[A': 'faster', b'\x1b[B': 'slower', b'\x1b[C': 'play_next',
            b'\x1bOA': 'faster', b'\x1bOB': 'slower', b'\x1bOC': 'play_next'}

    def __init__(self):
        self._pending = b''

    def feed(self, data: bytes) -> List[str]:
        actions = []
        buf = self._pending + data
        while buf:
            if buf[:1] != b'\x1b':
                actions += [self.KEYS[buf[:1]]] if buf[:1] in self.KEYS else []
                buf = buf[1:]
                continue
            if len(buf) < 3:
                break  # the rest of an escape sequence is still to come
            actions += [self.KEYS[buf[:3]]] if buf[:3] in self.KEYS else []
            buf = buf[3:]
        self._pending = buf
        return actions


def apply_key(control: PlaybackControl, action: str) -> str:
    """Carry out one keyboard action; a one-line description for the log."""
    if action == 'toggle_paused':
        return 'paused' if control.toggle_paused() else 'resumed'
    if action in ('faster', 'slower'):
        rate = control.rate * (RATE_STEP if action == 'faster' else 1 / RATE_STEP)
        rate = min(MAX_RATE, max(MIN_RATE, rate))
        control.set_rate(rate)
        return f'rate {rate:.3g}'
    if action == 'play_next':
        return 'played the next message' if control.play_next() else 'play next: only while paused'
    raise ValueError(f'unknown action {action!r}')


# -- options ----------------------------------------------------------------------
def playback_end_ns(bag_start: int, bag_end: int, start_ns: int, duration_s: float = 0.0,
                    until_ns: Optional[int] = None) -> int:
    """Last bag time to play: the bag's end, ``--playback-duration`` after the start, ``--playback-until``."""
    end = bag_end
    if duration_s > 0:
        end = min(end, start_ns + int(duration_s * NS_PER_S))
    if until_ns is not None:
        end = min(end, until_ns)
    return end


def filter_topics(topics: Iterable[str], regex: Optional[str] = None, exclude: Iterable[str] = (),
                  exclude_regex: Optional[str] = None) -> List[str]:
    """``--regex`` (search), then ``--exclude-topics`` and ``--exclude-regex`` take topics out."""
    names = [t if t.startswith('/') else '/' + t for t in exclude]
    try:
        keep = re.compile(regex) if regex else None
        drop = re.compile(exclude_regex) if exclude_regex else None
    except re.error as exc:
        raise NmrError(f'bad regular expression: {exc}') from None
    return [t for t in topics if (keep is None or keep.search(t)) and t not in names
            and not (drop and drop.search(t))]


QOS_CHOICES = {'reliability': ('reliable', 'best_effort', 'system_default'),
               'durability': ('volatile', 'transient_local', 'system_default'),
               'history': ('keep_last', 'keep_all', 'system_default')}


def parse_qos_overrides(data: object, source: str = 'QoS overrides') -> Dict[str, Dict[str, object]]:
    """``{topic: {reliability, durability, history, depth}}`` of a rosbag2 QoS overrides file."""
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise NmrError(f'{source}: expected a mapping of topic names to QoS settings')
    out = {}
    for topic, settings in data.items():
        if not isinstance(settings, dict):
            raise NmrError(f'{source}: {topic}: expected a mapping of QoS settings')
        clean = {}
        for key, value in settings.items():
            if key == 'depth':
                if not isinstance(value, int) or isinstance(value, bool) or value < 0:
                    raise NmrError(f'{source}: {topic}: depth must be an integer >= 0, got {value!r}')
                clean[key] = value
            elif key in QOS_CHOICES:
                if str(value).lower() not in QOS_CHOICES[key]:
                    raise NmrError(f'{source}: {topic}: {key} {value!r} is not one of {", ".join(QOS_CHOICES[key])}')
                clean[key] = str(value).lower()
            else:
                raise NmrError(f'{source}: {topic}: unsupported QoS setting {key!r} '
                               f'(supported: {", ".join([*QOS_CHOICES, "depth"])})')
        out[topic if str(topic).startswith('/') else '/' + str(topic)] = clean
    return out
