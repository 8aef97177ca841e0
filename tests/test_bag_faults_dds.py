"""Bag reliability: a recorder signalled at random moments keeps everything it received, and
the tools meet oversized input with a one-line error and bounded memory."""
from __future__ import annotations

import random
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from std_msgs.msg import UInt32

from nmr_msgs_util.bag_io import read_messages
from nmr_sim.studies.process_runner import NodeSpec, ProcessGroup, executable_path
from ros_probe import Probe, wait_for_log

pytestmark = pytest.mark.integration

SAMPLES = Path(__file__).resolve().parents[1] / 'bags' / 'samples'


@pytest.mark.parametrize('seed', [1, 2, 3])
def test_recorder_signalled_at_a_random_moment_keeps_every_received_message(domain_id, tmp_path, seed):
    rng = random.Random(seed)
    sig = rng.choice([signal.SIGINT, signal.SIGTERM])
    bag = tmp_path / 'bag'
    with ProcessGroup(domain_id, tmp_path / 'logs') as group, Probe(domain_id) as probe:
        group.start(NodeSpec('nmr_msgs_util', 'record', 'recorder', arguments=('-o', str(bag), 'counter')))
        pub = probe.publisher(UInt32, 'counter', qos=1000)
        probe.wait_for_subscribers(pub)
        assert wait_for_log(group, 'recorder', 'recording /counter'), group.log('recorder')
        sent = 0
        stop_after = rng.uniform(0.3, 1.5)  # seconds of publishing at ~500 Hz, then the signal
        deadline = probe.now_ns() + int(stop_after * 1e9)
        while probe.now_ns() < deadline:
            pub.publish(UInt32(data=sent))
            sent += 1
            probe.spin_for(0.002)
        code = group.stop('recorder', sig=sig)
        log = group.log('recorder')
    assert code == 0, log
    numbers = [m.message.data for m in read_messages(bag)]
    # the bag is complete and readable; what it holds is a gap-free run of what was sent
    # (the signal may arrive while the last few are still in flight: those were never received)
    assert numbers, log
    assert numbers == list(range(numbers[0], numbers[0] + len(numbers)))
    assert numbers[0] == 0 and len(numbers) >= 0.9 * sent, (len(numbers), sent)
    assert f'bag closed: {len(numbers)} messages' in log


def test_recorder_signalled_while_behind_its_publisher_takes_what_it_had_received(domain_id, tmp_path):
    """A burst of 1,000 messages, every one acknowledged by the recorder's reader (so in its DDS
    history), then SIGINT at once: the recorder, still taking them one by one, writes them all
    (rclpy's own handler shut the context down first and lost the rest)."""
    from rclpy.duration import Duration
    bag, burst = tmp_path / 'bag', 1000
    with ProcessGroup(domain_id, tmp_path / 'logs') as group, Probe(domain_id) as probe:
        group.start(NodeSpec('nmr_msgs_util', 'record', 'recorder', arguments=('-o', str(bag), 'counter')))
        pub = probe.publisher(UInt32, 'counter', qos=burst)
        probe.wait_for_subscribers(pub)
        assert wait_for_log(group, 'recorder', 'recording /counter'), group.log('recorder')
        for k in range(burst):
            pub.publish(UInt32(data=k))
        assert pub.wait_for_all_acked(Duration(seconds=10.0))
        code = group.stop('recorder', sig=signal.SIGINT)
        log = group.log('recorder')
    assert code == 0, log
    numbers = [m.message.data for m in read_messages(bag)]
    assert numbers == list(range(burst)), (len(numbers), log[-500:])


# runs argv[1:], passes its stderr and exit code on, prints its peak RSS (kB): a small launcher's
# child, so the figure is the tool's own (a child forked from this test process, ~1 GB after the
# suite's earlier tests, counts the pages it shared before exec; RUSAGE_CHILDREN here, the largest
# child this process ever had)
_MEASURED = ('import resource, subprocess, sys\n'
             'code = subprocess.run(sys.argv[1:], stdin=subprocess.DEVNULL).returncode\n'
             'print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)\n'
             'sys.exit(code)\n')


def _run_measured(command, timeout: float = 120.0):
    """(exit code, stderr, peak RSS MB) of one command."""
    result = subprocess.run([sys.executable, '-c', _MEASURED, *command], capture_output=True, text=True,
                            timeout=timeout, stdin=subprocess.DEVNULL)
    return result.returncode, result.stderr, int(result.stdout.split()[-1]) / 1024


def test_oversized_input_fails_fast_with_one_line_error_and_bounded_memory(tmp_path):
    # a 4 GiB sparse bag (no disk used): a real bag's metadata.yaml, its .mcap replaced by zeros
    sample = SAMPLES / 'seed001_mart'
    bag = tmp_path / 'huge'
    bag.mkdir()
    shutil.copy(sample / 'metadata.yaml', bag / 'metadata.yaml')
    with open(bag / 'seed001_mart_0.mcap', 'wb') as f:
        f.truncate(4 * 1024 ** 3)
    lone = tmp_path / 'lone.mcap'
    with open(lone, 'wb') as f:
        f.truncate(4 * 1024 ** 3)
    for tool, target in (('report', bag), ('play', bag), ('recover', lone), ('recover', bag)):
        code, stderr, peak_mb = _run_measured([str(executable_path('nmr_msgs_util', tool)), str(target),
                                               *(('-o', str(tmp_path / f'out_{tool}_{target.name}'))
                                                 if tool != 'play' else ())])
        lines = [line for line in stderr.splitlines() if line.strip()]
        assert code != 0 and 'Traceback' not in stderr, (tool, stderr[-500:])
        assert len(lines) == 1 and lines[0].startswith('error: '), (tool, lines)
        # a 4 GiB file is never loaded: a process peaks far below its size
        assert peak_mb < 400, (tool, peak_mb)
