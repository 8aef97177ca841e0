"""Bags as Jazzy's rosbag2 MCAP plugin writes them, field by field (no rclpy).

The type hashes are checked against the ones rosidl generated for the installed
message packages (``share/<pkg>/msg/<Name>.json``), i.e. what a Jazzy node offers.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader
from rosbags.typesys.stores import ros2_jazzy as j

from nmr_msgs_util.bag_io import TYPESTORE, BagError
from nmr_msgs_util.mcap_bag import STORAGE_PRESETS, SplitBagWriter

TYPES = {'/cmd_vel': 'geometry_msgs/msg/TwistStamped', '/odom': 'nav_msgs/msg/Odometry',
         '/reference_path': 'nav_msgs/msg/Path'}


def _rosidl_hash(msgtype: str) -> str:
    """RIHS01 of ``msgtype`` as rosidl generated it for the installed package."""
    package, _, name = msgtype.split('/')
    description = json.loads((Path(sys.prefix) / 'share' / package / 'msg' / f'{name}.json').read_text())
    return next(h['hash_string'] for h in description['type_hashes'] if h['type_name'] == msgtype)


def _twist(ns: int) -> bytes:
    v = j.geometry_msgs__msg__Vector3(0.5, 0.0, 0.0)
    msg = j.geometry_msgs__msg__TwistStamped(
        j.std_msgs__msg__Header(j.builtin_interfaces__msg__Time(ns // 10**9, ns % 10**9), 'base_link'),
        j.geometry_msgs__msg__Twist(v, v))
    return TYPESTORE.serialize_cdr(msg, 'geometry_msgs/msg/TwistStamped')


def _bag(path: Path, preset: str = 'none', max_bytes: int = 0) -> None:
    writer = SplitBagWriter(path, max_bytes=max_bytes, storage=STORAGE_PRESETS[preset])
    for topic, msgtype in TYPES.items():
        writer.add_topic(topic, msgtype)
    for i in range(300):
        writer.write('/cmd_vel', 1_000_000_000 + i * 10_000_000, _twist(i * 10_000_000))
    writer.close()


@pytest.mark.parametrize('preset', ['none', 'zstd_fast', 'zstd_small', 'fastwrite'])
def test_channels_metadata_record_and_yaml_are_those_of_jazzy(tmp_path, preset):
    bag = tmp_path / 'bag'
    _bag(bag, preset)
    mcap_file = bag / 'bag_0.mcap'
    with mcap_file.open('rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary.statistics.message_count == 300
        channels = {c.topic: c for c in summary.channels.values()}
        assert set(channels) == set(TYPES)
        for topic, msgtype in TYPES.items():
            channel = channels[topic]
            assert channel.message_encoding == 'cdr'
            assert summary.schemas[channel.schema_id].name == msgtype
            assert summary.schemas[channel.schema_id].encoding == 'ros2msg'
            assert set(channel.metadata) == {'offered_qos_profiles', 'topic_type_hash'}
            assert channel.metadata['topic_type_hash'] == _rosidl_hash(msgtype), topic
        records = [m for m in reader.iter_metadata() if m.name == 'rosbag2']
        assert len(records) == 1 and records[0].metadata['ROS_DISTRO'] == 'jazzy'
        embedded = yaml.safe_load(records[0].metadata['serialized_metadata'])['rosbag2_bagfile_information']
        stamps = [m.log_time for _, _, m, _ in reader.iter_decoded_messages(log_time_order=False)]
        chunks = [c.compression for c in summary.chunk_indexes]
    assert stamps == sorted(stamps) and len(stamps) == 300  # file order is log-time order
    expected_chunks = {'none': {''}, 'zstd_fast': {'zstd'}, 'zstd_small': {'zstd'}, 'fastwrite': set()}[preset]
    assert set(chunks) == expected_chunks
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap' and info['ros_distro'] == 'jazzy'
    assert embedded == info  # one file: the record holds the whole bag's metadata
    hashes = {t['topic_metadata']['name']: t['topic_metadata']['type_description_hash']
              for t in info['topics_with_message_count']}
    assert hashes == {topic: _rosidl_hash(msgtype) for topic, msgtype in TYPES.items()}
    assert info['message_count'] == 300
    assert info['starting_time']['nanoseconds_since_epoch'] == 1_000_000_000
    assert info['duration']['nanoseconds'] == 299 * 10_000_000
    with Reader(bag) as reader:  # rosbags takes it without guessing
        assert {c.topic: c.msgtype for c in reader.connections} == TYPES
        assert {c.topic: c.digest for c in reader.connections} == hashes
        assert sum(1 for _ in reader.messages()) == 300


def test_compression_presets_trade_size_for_speed(tmp_path):
    sizes = {}
    for preset in ('none', 'zstd_fast', 'zstd_small'):
        _bag(tmp_path / preset, preset)
        sizes[preset] = (tmp_path / preset / f'{preset}_0.mcap').stat().st_size
    assert sizes['zstd_small'] < sizes['zstd_fast'] < 0.5 * sizes['none'], sizes


def test_each_file_of_a_split_bag_carries_the_metadata_so_far(tmp_path):
    bag = tmp_path / 'split'
    _bag(bag, max_bytes=8000)
    files = sorted(bag.glob('*.mcap'), key=lambda p: int(p.stem.rsplit('_', 1)[1]))
    assert len(files) >= 3
    for n, path in enumerate(files, start=1):
        with path.open('rb') as stream:
            record = next(m for m in make_reader(stream).iter_metadata() if m.name == 'rosbag2')
        info = yaml.safe_load(record.metadata['serialized_metadata'])['rosbag2_bagfile_information']
        assert [f['path'] for f in info['files']] == [p.name for p in files[:n]]


def test_a_message_before_the_previous_one_is_refused(tmp_path):
    writer = SplitBagWriter(tmp_path / 'bag')
    writer.add_topic('/cmd_vel', TYPES['/cmd_vel'])
    writer.write('/cmd_vel', 2_000, _twist(0))
    writer.write('/cmd_vel', 2_000, _twist(0))  # equal log times are in order
    with pytest.raises(BagError, match='log-time order'):
        writer.write('/cmd_vel', 1_999, _twist(0))
    writer.close()


def test_max_cache_size_holds_messages_until_full_then_writes_them_in_order(tmp_path):
    from nmr_msgs_util.mcap_bag import MessageCache, iter_raw
    writer = SplitBagWriter(tmp_path / 'bag')
    writer.add_topic('/cmd_vel', TYPES['/cmd_vel'])
    data = _twist(0)
    cache = MessageCache(writer, max_bytes=3 * len(data))
    for i in range(2):
        cache.write('/cmd_vel', i, data)
    assert cache.held == 2 and writer.last_ns is None  # nothing written yet
    cache.write('/cmd_vel', 2, data)  # full: all three go to the bag
    assert cache.held == 0 and writer.last_ns == 2
    cache.write('/cmd_vel', 3, data)
    cache.flush()
    writer.close()
    assert [m.timestamp_ns for m in iter_raw(tmp_path / 'bag')] == [0, 1, 2, 3]
    direct = MessageCache(SplitBagWriter(tmp_path / 'direct'), 0)
    direct.writer.add_topic('/cmd_vel', TYPES['/cmd_vel'])
    direct.write('/cmd_vel', 5, data)
    assert direct.held == 0 and direct.writer.last_ns == 5
    direct.writer.close()
