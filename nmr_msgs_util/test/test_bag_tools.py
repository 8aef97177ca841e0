"""Pure parts of the bag tools: play scheduling, report numbers, recover, split bags (no rclpy)."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys.stores import ros2_jazzy as j

from nmr_msgs_util.bag_io import TYPESTORE, BagError, read_messages
from nmr_msgs_util.errors import NmrError
from nmr_msgs_util.mcap_bag import RawMessage, SplitBagWriter, iter_raw
from nmr_msgs_util.metrics import missed_steps, settling_time
from nmr_msgs_util.play import ClockTick, header_stamp_ns, logged_late_ns, make_schedule, parse_ahead, parse_remaps, playback_events
from nmr_msgs_util.recover import recover
from nmr_msgs_util import report

NS = 1_000_000_000
ODOM = 'nav_msgs/msg/Odometry'
TWIST = 'geometry_msgs/msg/TwistStamped'


def _time(ns: int):
    return j.builtin_interfaces__msg__Time(ns // NS, ns % NS)


def _odom(ns: int, x: float, y: float, yaw: float, v: float = 0.0, w: float = 0.0) -> bytes:
    vec = j.geometry_msgs__msg__Vector3
    pose = j.geometry_msgs__msg__Pose(j.geometry_msgs__msg__Point(x, y, 0.0),
                                      j.geometry_msgs__msg__Quaternion(0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)))
    msg = j.nav_msgs__msg__Odometry(
        j.std_msgs__msg__Header(_time(ns), 'odom'), 'base_link',
        j.geometry_msgs__msg__PoseWithCovariance(pose, np.zeros(36)),
        j.geometry_msgs__msg__TwistWithCovariance(j.geometry_msgs__msg__Twist(vec(v, 0.0, 0.0), vec(0.0, 0.0, w)),
                                                  np.zeros(36)))
    return TYPESTORE.serialize_cdr(msg, ODOM)


def _twist(ns: int, v: float, w: float) -> bytes:
    vec = j.geometry_msgs__msg__Vector3
    msg = j.geometry_msgs__msg__TwistStamped(j.std_msgs__msg__Header(_time(ns), 'base_link'),
                                             j.geometry_msgs__msg__Twist(vec(v, 0.0, 0.0), vec(0.0, 0.0, w)))
    return TYPESTORE.serialize_cdr(msg, TWIST)


def _raw(topic: str, ns: int, data: bytes = b'') -> RawMessage:
    return RawMessage(topic, ODOM, ns, data)


# -- play scheduling ----------------------------------------------------------
def test_messages_are_due_at_their_log_time_from_the_start_offset_to_the_end():
    msgs = [_raw('/a', 1 * NS), _raw('/b', 1_500_000_000), _raw('/a', 3 * NS), _raw('/a', 4 * NS)]
    events = list(playback_events(msgs, start_ns=1_500_000_000, end_ns=3 * NS))
    assert [(due, m.timestamp_ns) for due, m in events] == [(1_500_000_000, 1_500_000_000), (3 * NS, 3 * NS)]


def test_clock_ticks_form_a_grid_and_precede_the_messages_of_their_time():
    msgs = [_raw('/a', 0), _raw('/a', 20_000_000), _raw('/a', 25_000_000)]
    events = list(playback_events(msgs, start_ns=0, clock_hz=100.0, end_ns=40_000_000))
    kinds = [(type(item).__name__, item.time_ns if isinstance(item, ClockTick) else item.timestamp_ns)
             for _, item in events]
    assert kinds == [('ClockTick', 0), ('RawMessage', 0), ('ClockTick', 10_000_000), ('ClockTick', 20_000_000),
                     ('RawMessage', 20_000_000), ('RawMessage', 25_000_000), ('ClockTick', 30_000_000),
                     ('ClockTick', 40_000_000)]
    dues = [due for due, _ in events]
    assert dues == sorted(dues)


def test_header_timing_and_publish_ahead_restore_the_computation_order():
    # as recorded: the state of t = 0.01 s was logged before the reference of the same stamp
    ref = lambda ns: RawMessage('/reference', ODOM, ns + 3_000_000, _odom(ns, 0, 0, 0))  # noqa: E731
    state = lambda ns: RawMessage('/odom', ODOM, ns, _odom(ns, 0, 0, 0))  # noqa: E731
    msgs = [state(0), ref(0), state(10_000_000), ref(10_000_000)]
    msgs.sort(key=lambda m: m.timestamp_ns)
    assert header_stamp_ns(msgs[1].data) == 0
    schedule = make_schedule('header', parse_ahead(['reference:0.001']), ['/odom', '/reference'])
    events = list(playback_events(msgs, 0, schedule=schedule, window_ns=10_000_000))
    order = [(m.topic, header_stamp_ns(m.data)) for _, m in events]
    assert order == [('/reference', 0), ('/odom', 0), ('/reference', 10_000_000), ('/odom', 10_000_000)]
    assert [due for due, _ in events] == [0, 0, 9_000_000, 10_000_000]  # the first, 1 ms early, at once
    # log timing keeps the recorded order
    plain = [m.topic for _, m in playback_events(msgs, 0)]
    assert plain == ['/odom', '/reference', '/odom', '/reference']


def test_the_default_reorder_window_is_the_bags_own_lag(tmp_path):
    """A recorder that fell behind logged one reference 0.6 s of bag time after its stamp (0.5 s
    was the fixed window, too short): in header timing it is still played before the state of
    its stamp, which a lockstep replay's controller needs it for."""
    late = {50}   # the step whose reference was logged late
    w = SplitBagWriter(tmp_path / 'bag')
    for topic in ('/odom', '/reference'):
        w.add_topic(topic, ODOM)
    messages = []
    for k in range(200):
        ns = k * 10_000_000
        messages.append(('/odom', ns, _odom(ns, 0, 0, 0)))
        messages.append(('/reference', ns + (600_000_000 if k in late else 1_000_000), _odom(ns, 0, 0, 0)))
    for topic, log_ns, data in sorted(messages, key=lambda m: m[1]):
        w.write(topic, log_ns, data)
    w.close()
    bag = str(tmp_path / 'bag')
    window = logged_late_ns(bag, ['/odom', '/reference'])
    assert window == 600_000_000
    schedule = make_schedule('header', parse_ahead(['reference:0.002']), ['/odom', '/reference'])
    for window_ns, in_order in ((window + 2_000_000, True), (500_000_000, False)):
        order = [(header_stamp_ns(m.data), m.topic) for _, m in
                 playback_events(iter_raw(bag), 0, schedule=schedule, window_ns=window_ns)]
        assert (order == sorted(order, key=lambda o: (o[0], o[1] != '/reference'))) is in_order, window_ns


def test_play_argument_parsers_reject_malformed_input():
    assert parse_remaps(['odom:=/robot1/odom']) == {'/odom': '/robot1/odom'}
    assert parse_ahead(['/reference:0.5']) == {'/reference': 500_000_000}
    for bad in (['odom'], ['odom:='], [':=x']):
        with pytest.raises(NmrError):
            parse_remaps(bad)
    for bad in (['reference'], ['reference:-1'], ['reference:x']):
        with pytest.raises(NmrError):
            parse_ahead(bad)


# -- report -------------------------------------------------------------------
HZ = 100
LATERAL_EARLY, LATERAL_LATE, T_SETTLE, HEADING = 0.02, 0.005, 2.0, 0.1
DROPPED = (250, 251, 252)  # ground-truth samples missing: one gap of 4 periods = 3 missed steps


def _synthetic_run(path: Path, namespace: str = '', stop_after: bool = False) -> None:
    """Straight reference x = t; the robot is 2 cm to the side until 2 s, then 5 mm, heading 0.1 rad off.
    Commands v = 1, omega alternating +-0.1 (total variation 0.2 per step); ``stop_after``: and a
    zero command 0.3 s after the end (a controller stopped after the run)."""
    w = SplitBagWriter(path)
    for t in ('ground_truth', 'odom', 'reference'):
        w.add_topic(f'{namespace}/{t}', ODOM)
    w.add_topic(f'{namespace}/cmd_vel', TWIST)
    for i in range(4 * HZ + 1):
        ns = i * NS // HZ
        t = i / HZ
        lateral = LATERAL_EARLY if t < T_SETTLE else LATERAL_LATE
        w.write(f'{namespace}/reference', ns, _odom(ns, t, 0.0, 0.0, 1.0, 0.0))
        if i not in DROPPED:
            w.write(f'{namespace}/ground_truth', ns, _odom(ns, t, lateral, HEADING, 1.0, 0.0))
        w.write(f'{namespace}/odom', ns, _odom(ns, t, lateral, HEADING, 1.0, 0.0))
        w.write(f'{namespace}/cmd_vel', ns, _twist(ns, 1.0, 0.1 if i % 2 else -0.1))
    if stop_after:
        ns += 3 * NS // 10
        w.write(f'{namespace}/cmd_vel', ns, _twist(ns, 0.0, 0.0))
    w.close()


def test_report_numbers_on_a_run_with_known_errors(tmp_path):
    _synthetic_run(tmp_path / 'run')
    entry, _ = report.bag_report(tmp_path / 'run', steady_window=1.0)
    m = entry['metrics']
    n_early, n_late = 200, 201 - len(DROPPED)
    rms = math.sqrt((n_early * LATERAL_EARLY ** 2 + n_late * LATERAL_LATE ** 2) / (n_early + n_late))
    assert m['rms_position_error_m'] == pytest.approx(rms, rel=1e-6)
    assert m['max_position_error_m'] == pytest.approx(LATERAL_EARLY, rel=1e-6)
    assert m['rms_heading_error_rad'] == pytest.approx(HEADING, rel=1e-6)
    assert m['settling_time_s'] == pytest.approx(T_SETTLE, abs=1e-9)
    # below 1 cm from 2 s to the end (4 s; the last sample has no interval after it)
    assert m['time_below_1cm_s'] == pytest.approx(2.0, abs=1e-9)
    assert m['steady_state_position_error_m'] == pytest.approx(LATERAL_LATE, rel=1e-6)
    assert m['steady_state_heading_error_rad'] == pytest.approx(HEADING, rel=1e-6)
    assert (m['missed_steps'], m['step_gaps']) == (3, 1)
    assert m['nominal_period_s'] == pytest.approx(0.01)
    assert m['control_effort_v'] == pytest.approx(1.0)
    assert m['control_effort_omega'] == pytest.approx(0.1)
    assert m['total_variation_v'] == pytest.approx(0.0)
    assert m['total_variation_omega'] == pytest.approx(0.2 * 400)
    topics = entry['topics']
    assert topics['/ground_truth']['count'] == 401 - len(DROPPED)
    assert topics['/cmd_vel']['rate_hz'] == pytest.approx(100.0)


def test_a_command_after_the_run_is_not_in_its_metrics(tmp_path):
    _synthetic_run(tmp_path / 'run')
    _synthetic_run(tmp_path / 'stopped', stop_after=True)
    assert report.bag_report(tmp_path / 'stopped')[0]['metrics'] == report.bag_report(tmp_path / 'run')[0]['metrics']
    assert report.bag_report(tmp_path / 'stopped')[0]['topics']['/cmd_vel']['count'] == 402  # still in the bag


def test_report_cli_writes_one_json_entry_per_bag_and_overlay_plots(tmp_path):
    _synthetic_run(tmp_path / 'b', namespace='/robot2')
    out = tmp_path / 'out'
    assert report.main(['report', str(tmp_path / 'b'), str(tmp_path / 'b'), '--namespace', '/robot2',
                        '-o', str(out)]) == 0
    data = json.loads((out / 'metrics.json').read_text())
    assert [e['label'] for e in data['bags']] == ['b', 'b_2']
    assert data['bags'][0]['metrics'] == data['bags'][1]['metrics']
    assert data['bags'][0]['metrics']['missed_steps'] == 3
    for name in ('compare_xy.png', 'compare_errors.png', 'compare_velocities.png', 'b/xy.png', 'b_2/errors.png'):
        assert (out / name).stat().st_size > 5000, name
    # the root namespace of bag b has no robot: a one-line error, exit 2
    assert report.main(['report', str(tmp_path / 'b'), '--no-plots', '-o', str(out / 'x')]) == 2


def test_settling_time_and_missed_steps_edge_cases():
    t = np.arange(5.0)
    assert settling_time(t, np.array([3, 2, 0, 0, 0.0]), 1.0) == 2.0
    assert settling_time(t, np.zeros(5), 1.0) == 0.0
    assert settling_time(t, np.array([0, 0, 0, 0, 2.0]), 1.0) is None
    assert missed_steps(np.array([0, 1, 2, 5, 6.0]))['missed_steps'] == 2
    assert missed_steps(np.array([0, 1, 2, 3.4]))['missed_steps'] == 0  # 1.4 periods: jitter, not a miss


# -- split bags ---------------------------------------------------------------
def _metadata(bag: Path) -> dict:
    from ruamel.yaml import YAML
    return YAML(typ='safe').load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']


def _write_split(path: Path, n: int = 3000, **limits) -> list:
    w = SplitBagWriter(path, chunk_size=4096, **limits)
    w.add_topic('/cmd_vel', TWIST)
    w.add_topic('/odom', ODOM)
    written = []
    for i in range(n):
        ns = i * 10_000_000
        topic, data = ('/cmd_vel', _twist(ns, i * 1e-3, -i * 1e-3)) if i % 2 else ('/odom', _odom(ns, i, 0, 0))
        w.write(topic, ns, data)
        written.append((topic, ns, data))
    w.close()
    return written


def test_split_by_size_is_one_bag_readable_by_rosbags_and_by_the_mcap_library(tmp_path):
    bag = tmp_path / 'split'
    written = _write_split(bag, max_bytes=100_000)
    files = _metadata(bag)['relative_file_paths']
    with Reader(bag) as reader:
        assert files == [f'split_{i}.mcap' for i in range(len(files))] and len(files) >= 4, files
        got = [(c.topic, t, bytes(d)) for c, t, d in reader.messages()]
    assert got == written
    sizes = [(bag / f).stat().st_size for f in files]
    assert max(sizes) <= 100_000 + 8192, sizes  # summary and index of the last chunk may exceed a little
    decoded = 0
    for f in files:
        with (bag / f).open('rb') as stream:
            mcap = make_reader(stream, decoder_factories=[DecoderFactory()])
            assert mcap.get_summary().statistics.message_count > 0
            for schema, channel, message, ros_msg in mcap.iter_decoded_messages():
                assert channel.message_encoding == 'cdr' and schema.encoding == 'ros2msg'
                assert ros_msg.header.stamp.sec * NS + ros_msg.header.stamp.nanosec == message.log_time
                decoded += 1
    assert decoded == len(written)


def test_split_by_duration(tmp_path):
    bag = tmp_path / 'dur'
    _write_split(bag, n=1000, max_duration_s=2.5)  # 10 s of messages
    meta = _metadata(bag)
    assert len(meta['files']) == 4
    with Reader(bag) as reader:
        assert sum(1 for _ in reader.messages()) == 1000
        for f in meta['files']:
            assert f['duration']['nanoseconds'] < 2.5 * NS


# -- recover ------------------------------------------------------------------
def _chunks(path: Path):
    """(end offset, message count) of every chunk of a complete MCAP file."""
    with path.open('rb') as stream:
        indexes = make_reader(stream).get_summary().chunk_indexes
    counts = []
    with path.open('rb') as stream:
        for record in StreamReader(stream, emit_chunks=True).records:
            if isinstance(record, Chunk):
                counts.append(sum(isinstance(r, Message) for r in breakup_chunk(record)))
    return [(i.chunk_start_offset + i.chunk_length, n) for i, n in zip(indexes, counts)]


@pytest.mark.parametrize('fraction', [0.05, 0.3, 0.5, 0.77, 0.99])
def test_recover_keeps_every_message_of_the_complete_chunks(tmp_path, fraction):
    bag = tmp_path / 'full'
    written = _write_split(bag, n=1500)
    mcap_file = bag / 'full_0.mcap'
    chunks = _chunks(mcap_file)
    assert len(chunks) > 20
    size = mcap_file.stat().st_size
    cut = int(size * fraction)
    expected = sum(n for end, n in chunks if end <= cut)
    broken = tmp_path / 'broken.mcap'
    broken.write_bytes(mcap_file.read_bytes()[:cut])
    with pytest.raises(BagError):
        list(read_messages(bag.parent / 'nonexistent'))
    if expected == 0:
        with pytest.raises(NmrError, match='nothing to recover'):
            recover(broken, tmp_path / 'out')
        return
    result = recover(broken, tmp_path / 'out')
    assert result.total == expected
    got = [(m.topic, m.timestamp_ns, m.data) for m in iter_raw(tmp_path / 'out')]
    assert got == written[:expected]  # a prefix of the recording, byte for byte
    assert result.kept == {t: sum(1 for w in written[:expected] if w[0] == t) for t in ('/cmd_vel', '/odom')}


def test_recover_skips_a_corrupt_chunk_and_keeps_the_rest(tmp_path):
    bag = tmp_path / 'full'
    written = _write_split(bag, n=600)
    mcap_file = bag / 'full_0.mcap'
    chunks = _chunks(mcap_file)
    data = bytearray(mcap_file.read_bytes())
    data[chunks[3][0] - 100] ^= 0xFF  # inside the data of the 4th chunk
    (bag / 'full_0.mcap').write_bytes(bytes(data))
    (bag / 'metadata.yaml').write_text('garbage: [')
    result = recover(bag, tmp_path / 'out')
    assert result.files[0].bad_chunks == 1
    assert result.total == len(written) - chunks[3][1]


def test_recover_a_bag_written_by_rosbags(tmp_path):
    """Bags of the earlier recorder (rosbags' writer, 1 MiB chunks) recover as well."""
    w = Writer(tmp_path / 'old', version=9, storage_plugin=StoragePlugin.MCAP)
    w.open()
    odom = w.add_connection('/odom', ODOM, typestore=TYPESTORE)
    for i in range(6000):
        w.write(odom, i, _odom(i, i, 0, 0))
    w.close()
    path = tmp_path / 'old' / 'old.mcap'
    chunks = _chunks(path)
    cut = chunks[1][0] + 10
    path.write_bytes(path.read_bytes()[:cut])
    with pytest.raises(BagError):
        list(read_messages(tmp_path / 'old'))
    result = recover(tmp_path / 'old', tmp_path / 'out')
    assert result.total == chunks[0][1] + chunks[1][1]
    assert sum(1 for _ in read_messages(tmp_path / 'out')) == result.total
