"""The player's controls without ROS: clock under rate/pause/seek, play_next, keys, options."""
from __future__ import annotations

import threading

import pytest

from nmr_msgs_util.errors import NmrError
from nmr_msgs_util.playback_control import (KeyDecoder, PlaybackClock, PlaybackControl, apply_key,
                                            filter_topics, parse_qos_overrides, playback_end_ns)

S = 1_000_000_000


class FakeWall:
    def __init__(self):
        self.ns = 0

    def __call__(self) -> int:
        return self.ns


def test_bag_time_follows_rate_pause_and_jumps_continuously():
    wall = FakeWall()
    clock = PlaybackClock(10 * S, rate=2.0, now=wall)
    wall.ns = 1 * S
    assert clock.bag_now() == 12 * S
    assert clock.wall_wait_s(14 * S) == pytest.approx(1.0)
    clock.set_rate(0.5)  # no jump at a rate change
    assert clock.bag_now() == 12 * S
    wall.ns = 3 * S
    assert clock.bag_now() == 13 * S
    clock.pause()
    wall.ns = 100 * S
    assert clock.bag_now() == 13 * S and clock.wall_wait_s(14 * S) is None
    clock.resume()
    wall.ns = 102 * S
    assert clock.bag_now() == 14 * S
    clock.jump(5 * S)
    assert clock.bag_now() == 5 * S
    with pytest.raises(NmrError):
        clock.set_rate(0.0)


def test_a_delay_holds_the_start_and_counts_in_wall_time():
    wall = FakeWall()
    clock = PlaybackClock(10 * S, rate=4.0, delay_s=2.0, now=wall)
    wall.ns = 1 * S
    assert clock.wall_wait_s(10 * S) == pytest.approx(1.0)  # due when the delay is over
    wall.ns = 3 * S
    assert clock.bag_now() == 14 * S


def test_wait_until_returns_due_at_the_time_and_play_next_steps_one_message_while_paused():
    wall = FakeWall()
    control = PlaybackControl(PlaybackClock(0, paused=True, now=wall))
    ok = lambda: True  # noqa: E731
    results = []

    def loop():  # what play._play_once does with two messages and a clock tick between them
        for due, is_message in ((1 * S, True), (2 * S, False), (3 * S, True)):
            outcome = control.wait_until(due, ok, is_message)
            results.append((due, outcome))
            if outcome == 'step':
                control.stepped(due)

    thread = threading.Thread(target=loop)
    thread.start()
    assert control.play_next(timeout_s=5.0)
    assert control.clock.bag_now() == 1 * S and control.paused
    assert control.play_next(timeout_s=5.0)  # passes the clock tick at 2 s, then the message at 3 s
    thread.join(5.0)
    assert results == [(1 * S, 'step'), (2 * S, 'due'), (3 * S, 'step')]
    control.resume()
    assert not control.play_next(timeout_s=0.1)  # only while paused
    assert control.wait_until(3 * S, ok) == 'due'
    control.seek(7 * S)
    assert control.wait_until(100 * S, ok) == 'seek' and control.take_seek() == 7 * S
    assert control.wait_until(100 * S, lambda: False) == 'stop'


def test_keys_are_those_of_ros2_bag_play():
    decoder = KeyDecoder()
    assert decoder.feed(b' \x1b[A\x1b') == ['toggle_paused', 'faster']  # an escape sequence split
    assert decoder.feed(b'[B\x1b[Cq') == ['slower', 'play_next']
    control = PlaybackControl(PlaybackClock(0, rate=1.0))
    assert apply_key(control, 'faster') == 'rate 1.1' and control.rate == pytest.approx(1.1)
    apply_key(control, 'slower')
    assert control.rate == pytest.approx(1.0)
    assert apply_key(control, 'toggle_paused') == 'paused' and control.paused
    assert apply_key(control, 'toggle_paused') == 'resumed' and not control.paused


def test_playback_window_and_topic_filters():
    assert playback_end_ns(0, 100 * S, 10 * S) == 100 * S
    assert playback_end_ns(0, 100 * S, 10 * S, duration_s=5.0) == 15 * S
    assert playback_end_ns(0, 100 * S, 10 * S, duration_s=50.0, until_ns=20 * S) == 20 * S
    topics = ['/odom', '/reference', '/reference_accel', '/reference_path', '/cmd_vel']
    assert filter_topics(topics, regex='reference', exclude=['reference_path'],
                         exclude_regex='accel$') == ['/reference']
    with pytest.raises(NmrError):
        filter_topics(topics, regex='(')


def test_qos_overrides_as_rosbag2_reads_them():
    parsed = parse_qos_overrides({'reference_path': {'reliability': 'RELIABLE', 'durability': 'transient_local',
                                                     'history': 'keep_last', 'depth': 1}})
    assert parsed == {'/reference_path': {'reliability': 'reliable', 'durability': 'transient_local',
                                          'history': 'keep_last', 'depth': 1}}
    for bad in ([1, 2], {'/a': 3}, {'/a': {'depth': -1}}, {'/a': {'reliability': 'maybe'}},
                {'/a': {'deadline': {'sec': 1}}}):
        with pytest.raises(NmrError):
            parse_qos_overrides(bad)
