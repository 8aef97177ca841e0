"""The committed sample bags are genuine rosbag2 MCAP bags that every reader accepts."""
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader

from nmr_msgs_util.metrics import tracking_metrics
from nmr_msgs_util.series import load_run

SAMPLES = sorted((Path(__file__).resolve().parents[1] / 'bags' / 'samples').iterdir())


def test_there_are_samples_and_each_is_indexed():
    index = (SAMPLES[0].parent.parent / 'README.md').read_text()
    assert len(SAMPLES) >= 3
    for bag in SAMPLES:
        assert f'samples/{bag.name}' in index, bag.name
        assert sum(f.stat().st_size for f in bag.iterdir()) < 5 * 1024 * 1024, bag.name


@pytest.mark.parametrize('bag', SAMPLES, ids=[b.name for b in SAMPLES])
def test_rosbags_and_mcap_read_every_message(bag):
    with Reader(bag) as reader:
        expected = {c.topic: c.msgcount for c in reader.connections}
        assert reader.message_count == sum(expected.values()) > 1000
    counted = {}
    for path in sorted(bag.glob('*.mcap')):
        with open(path, 'rb') as f:
            for _, channel, _, decoded in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
                counted[channel.topic] = counted.get(channel.topic, 0) + 1
                assert decoded is not None
    assert counted == expected
    metrics = tracking_metrics(load_run(bag))
    assert metrics['missed_steps'] == 0 and metrics['duration_s'] > 15.0
