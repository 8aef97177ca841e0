"""Bag tools over DDS and as command-line processes: record -> play -> record,
a controller replayed against recorded inputs, and the CLI's error paths."""
from __future__ import annotations

import json
import os
import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest

from nmr_msgs_util.bag_io import TYPESTORE, BagError, read_messages
from nmr_msgs_util.conversions import NS_PER_S, stamp_to_ns
from nmr_msgs_util.mcap_bag import SplitBagWriter, iter_raw
from nmr_sim.studies.process_runner import NodeSpec, ProcessGroup, executable_path
from ros_probe import wait_for_exit, wait_for_log

pytestmark = pytest.mark.integration

PLAYED = ('/odom', '/reference', '/reference_accel')


def _commands(bag: Path) -> dict:
    """stamp (ns) -> (v, omega) of every cmd_vel in a bag."""
    return {stamp_to_ns(m.message.header.stamp): (m.message.twist.linear.x, m.message.twist.angular.z)
            for m in read_messages(bag, ['/cmd_vel'])}


def _synthetic_bag(path: Path, seconds: float = 1.0, hz: float = 100.0) -> None:
    """odom at hz and a latched reference_path, with distinct payloads."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
    from rosbags.typesys.stores.ros2_jazzy import (builtin_interfaces__msg__Time as Time,
                                                   nav_msgs__msg__Path as PathMsg,
                                                   std_msgs__msg__Header as Header)
    zero = QosTime(0, 0)
    latched = Qos(QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL,
                  zero, zero, QosLiveliness.AUTOMATIC, zero, False)
    odom_type = 'nav_msgs/msg/Odometry'
    writer = SplitBagWriter(path)
    writer.add_topic('/odom', odom_type)
    writer.add_topic('/reference_path', 'nav_msgs/msg/Path', [latched])
    path_msg = PathMsg(Header(Time(0, 0), 'odom'), [])
    writer.write('/reference_path', 0, TYPESTORE.serialize_cdr(path_msg, 'nav_msgs/msg/Path'))
    template = TYPESTORE.deserialize_cdr(TYPESTORE.serialize_cdr(
        TYPESTORE.types[odom_type](Header(Time(0, 0), 'odom'), 'base_link', *_empty_odom_fields()), odom_type),
        odom_type)
    for i in range(int(seconds * hz)):
        ns = int(i * NS_PER_S / hz)
        template.header.stamp = Time(ns // NS_PER_S, ns % NS_PER_S)
        template.pose.pose.position.x = 0.01 * i
        writer.write('/odom', ns, TYPESTORE.serialize_cdr(template, odom_type))
    writer.close()


def _empty_odom_fields():
    from rosbags.typesys.stores import ros2_jazzy as j
    v = j.geometry_msgs__msg__Vector3(0.0, 0.0, 0.0)
    pose = j.geometry_msgs__msg__PoseWithCovariance(
        j.geometry_msgs__msg__Pose(j.geometry_msgs__msg__Point(0.0, 0.0, 0.0),
                                   j.geometry_msgs__msg__Quaternion(0.0, 0.0, 0.0, 1.0)), np.zeros(36))
    twist = j.geometry_msgs__msg__TwistWithCovariance(j.geometry_msgs__msg__Twist(v, v), np.zeros(36))
    return pose, twist


def test_record_play_record_returns_the_same_messages(domain_id, tmp_path):
    source, copy = tmp_path / 'source', tmp_path / 'copy'
    _synthetic_bag(source, seconds=1.0)
    with ProcessGroup(domain_id, tmp_path / 'logs') as group:
        group.start(NodeSpec('nmr_msgs_util', 'record', 'recorder', arguments=('-o', str(copy), '--all')))
        # both topics need the recorder: it subscribes when it sees the player's publishers
        group.start(NodeSpec('nmr_msgs_util', 'play', 'player',
                             arguments=(str(source), '--rate', '2', '--wait-for-subscribers', '1',
                                        '--wait-timeout', '20')))
        assert wait_for_exit(group.processes['player'], 120) == 0, group.log('player')
        assert group.stop('recorder') == 0, group.log('recorder')
    original = {}
    for m in iter_raw(source):
        original.setdefault(m.topic, []).append(m)
    replayed = {}
    for m in iter_raw(copy):
        replayed.setdefault(m.topic, []).append(m)
    assert set(replayed) == {'/odom', '/reference_path'}, replayed.keys()
    for topic, msgs in original.items():
        assert [m.data for m in replayed[topic]] == [m.data for m in msgs], topic  # same bytes, same order
    # original timing at --rate 2: 0.99 s of bag in 0.495 s of wall time (log times of the
    # recorder). The player never publishes early, so the span cannot be shorter (less 10 ms of
    # receive jitter, more for the first on a loaded machine); it may be longer on a loaded machine, but not as long as at --rate 1 (0.99 s).
    times = np.array([m.timestamp_ns for m in replayed['/odom']]) / NS_PER_S
    assert 0.45 <= times[-1] - times[0] < 0.8, times[-1] - times[0]
    assert np.median(np.diff(times)) == pytest.approx(0.005, abs=0.002)


def test_sigterm_gives_a_complete_split_bag_and_a_sigkilled_recording_is_recovered(domain_id, tmp_path):
    source, termed, killed = tmp_path / 'source', tmp_path / 'termed', tmp_path / 'killed'
    _synthetic_bag(source, seconds=2.0)
    with ProcessGroup(domain_id, tmp_path / 'logs') as group:
        group.start(NodeSpec('nmr_msgs_util', 'record', 'termed',
                             arguments=('-o', str(termed), '--max-bag-size', '40000', 'odom')))
        group.start(NodeSpec('nmr_msgs_util', 'record', 'killed',
                             arguments=('-o', str(killed), '--chunk-size', '8192', 'odom')))
        group.start(NodeSpec('nmr_msgs_util', 'play', 'player',
                             arguments=(str(source), '--rate', '4', '--topics', 'odom',
                                        '--wait-for-subscribers', '2', '--wait-timeout', '20')))
        assert wait_for_exit(group.processes['player'], 120) == 0, group.log('player')
        # both recorders hold every message once the player's publisher has them all acknowledged
        assert group.stop('killed', sig=signal.SIGKILL) == -signal.SIGKILL
        assert group.stop('termed', sig=signal.SIGTERM) == 0, group.log('termed')
    original = [m.data for m in iter_raw(source, ['/odom'])]
    assert len(original) == 200
    assert len(list(termed.glob('*.mcap'))) >= 3  # split, and one bag
    assert [m.data for m in iter_raw(termed)] == original
    assert not (killed / 'metadata.yaml').exists()
    with pytest.raises(BagError):
        list(iter_raw(killed))
    result = _finish(_start('recover', str(killed), '-o', str(tmp_path / 'recovered'), '--json'))
    assert result.returncode == 0, result.stderr
    kept = json.loads(result.stdout)['kept_per_topic']['/odom']
    recovered = [m.data for m in iter_raw(tmp_path / 'recovered')]
    assert len(recovered) == kept and recovered == original[:kept]
    # Odometry is 724 bytes of CDR: an 8 KiB chunk holds about 11, and at most the open chunk
    # (plus what the file buffer held back) is lost
    assert kept >= len(original) - 2 * 12, kept


def test_controller_replayed_against_recorded_inputs_repeats_its_commands(closed_loop, domain_id, tmp_path):
    _, codes, original = closed_loop(trajectory='circle', preset='paper_deadband', duration=3.0, lockstep=True)
    assert set(codes.values()) == {0}, codes
    replay = tmp_path / 'replay'
    with ProcessGroup(domain_id, tmp_path / 'replay_logs') as group:
        group.start(NodeSpec('nmr_msgs_util', 'record', 'recorder', {'use_sim_time': True},
                             arguments=('-o', str(replay), 'cmd_vel')))
        group.start(NodeSpec('nmr_controllers', 'geometric_tracker', 'controller',
                             {'use_sim_time': True, 'lockstep': True, 'wait_for_subscribers': 2}))
        # the controller's first command waits for the recorder and the player (both listen to
        # cmd_vel); the player waits for the controller on each input, then, in lockstep, for the
        # command of each odom before the next: no step can be lost however loaded the machine
        assert wait_for_log(group, 'recorder', 'recording /cmd_vel'), group.log('recorder')
        group.start(NodeSpec('nmr_msgs_util', 'play', 'player',
                             arguments=(str(original), '--topics', *PLAYED, '--clock', '100', '--timing', 'header',
                                        '--publish-ahead', '/reference:0.002', '--publish-ahead', '/reference_accel:0.002',
                                        '--lockstep', 'odom:cmd_vel',
                                        '--wait-for-subscribers', '1', '--wait-timeout', '20')))
        assert wait_for_exit(group.processes['player'], 120) == 0, group.log('player')
        codes = group.stop_all()
        assert codes['recorder'] == 0, group.log('recorder')
    before, after = _commands(original), _commands(replay)
    # The answer to the plant's final state (3 s) comes as each run ends: its recorder may be
    # stopped first, in the original as in the replay. Every step before it must be there.
    first_state = stamp_to_ns(next(iter(read_messages(original, ['/odom']))).message.header.stamp)
    final_state = first_state + 300 * 10_000_000  # 3 s of 10 ms steps
    in_run = sorted(s for s in before if s < final_state)
    assert len(in_run) == 300 and set(before) <= set(in_run) | {final_state}, (len(before), len(in_run))
    values = np.array([before[s] for s in in_run])
    assert np.ptp(values[:, 0]) > 0.1 and np.ptp(values[:, 1]) > 0.1, np.ptp(values, axis=0)  # not a trivial run
    # every recorded step is answered again, at the same stamp (no extra, stale or zero commands)
    replayed_in_run = sorted(s for s in after if s < final_state)
    assert replayed_in_run == in_run, (len(in_run), len(replayed_in_run),
                                       sorted(set(in_run) ^ set(replayed_in_run))[:5])
    assert set(after) <= set(in_run) | {final_state}, sorted(set(after) - set(in_run))[:5]
    common = sorted(set(before) & set(after))
    # Same law, same CDR inputs, same stamps (the limiter's dt comes from stamps): the
    # computation is deterministic, so the commands agree to floating-point round-off.
    # 1e-9 m/s is far below any physical effect and far above double round-off of O(1) values.
    diff = np.array([np.subtract(before[s], after[s]) for s in common])
    assert np.abs(diff).max() < 1e-9, np.abs(diff).max(axis=0)


def _start(tool: str, *args: str, domain: int = 0) -> subprocess.Popen:
    env = {**os.environ, 'ROS_DOMAIN_ID': str(domain), 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    return subprocess.Popen([str(executable_path('nmr_msgs_util', tool)), *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL, env=env)


def _finish(proc: subprocess.Popen) -> subprocess.CompletedProcess:
    try:
        out, err = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def _one_line_error_problem(result: subprocess.CompletedProcess) -> str:
    """'' if the result is a non-zero exit with exactly one 'error: ...' line on stderr."""
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    if result.returncode == 0 or 'Traceback' in result.stderr or len(lines) != 1 \
            or not lines[0].startswith('error: '):
        return f'exit {result.returncode}, stderr {result.stderr!r}'
    return ''


def _bad_inputs(tmp_path: Path) -> dict:
    missing = tmp_path / 'missing'
    empty = tmp_path / 'empty'
    empty.mkdir()
    not_bag = tmp_path / 'notes.txt'
    not_bag.write_text('hello\n')
    corrupt = tmp_path / 'corrupt'
    corrupt.mkdir()
    (corrupt / 'metadata.yaml').write_text('rosbag2_bagfile_information: [1, 2\n')
    (corrupt / 'corrupt_0.mcap').write_bytes(bytes(range(256)) * 8)
    truncated = tmp_path / 'truncated'  # a bag whose only file ends inside its first chunk
    _synthetic_bag(truncated, seconds=0.2)
    mcap_file = next(truncated.glob('*.mcap'))
    mcap_file.write_bytes(mcap_file.read_bytes()[:200])
    return {'missing': missing, 'empty': empty, 'not_bag': not_bag, 'corrupt': corrupt, 'truncated': truncated}


def test_bad_input_gives_one_line_error_and_no_traceback(tmp_path, domain_id):
    cases = {}
    for kind, path in _bad_inputs(tmp_path).items():
        for tool in ('report', 'play', 'recover'):
            extra = ('-o', str(tmp_path / f'out_{tool}_{kind}')) if tool != 'play' else ()
            cases[(tool, kind)] = _start(tool, str(path), *extra, domain=domain_id)
    cases[('record', 'existing output')] = _start('record', '-o', str(tmp_path), 'cmd_vel', domain=domain_id)
    cases[('play', 'unknown topic')] = _start('play', str(tmp_path / 'missing'), '--topics', 'x', domain=domain_id)
    problems = {case: _one_line_error_problem(_finish(proc)) for case, proc in cases.items()}  # all run at once
    assert not {c: p for c, p in problems.items() if p}


def test_every_tool_has_help():
    procs = {tool: _start(tool, '--help') for tool in ('record', 'play', 'report', 'recover', 'live')}
    for tool, proc in procs.items():
        result = _finish(proc)
        assert result.returncode == 0 and 'usage:' in result.stdout, (tool, result.stderr)
