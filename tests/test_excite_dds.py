"""``excite`` over DDS against the plant: lockstep (every odom stamp answered with the
core's command, the robot follows it) and real time in a namespace (SIGINT stops the
robot and leaves a closed, readable bag)."""
from __future__ import annotations

import subprocess

import numpy as np
import pytest
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry

from nmr_msgs_util.bag_io import read_messages
from nmr_msgs_util.conversions import NS_PER_S, stamp_to_ns
from nmr_msgs_util.params_file import read_parameters
from nmr_sim.studies.process_runner import NodeSpec, executable_path
from nmr_sim.sysid.excitation import excitation
from ros_probe import wait_for_exit, wait_for_log

pytestmark = pytest.mark.integration

DURATION = 10.0
SEED = 3


def _by_topic(bag) -> dict:
    rows = {}
    for m in read_messages(bag):
        rows.setdefault(m.topic, []).append(m.message)
    return rows


def _twist(msgs, kind):
    """(stamps s, v, omega) of TwistStamped (kind 'cmd') or Odometry (kind 'odom') messages."""
    twists = [m.twist if kind == 'cmd' else m.twist.twist for m in msgs]
    stamps = np.array([stamp_to_ns(m.header.stamp) for m in msgs]) / NS_PER_S
    return stamps, np.array([t.linear.x for t in twists]), np.array([t.angular.z for t in twists])


def test_lockstep_excitation_answers_every_step_with_the_core_command(nodes, tmp_path):
    bag = tmp_path / 'excite'
    nodes.start(NodeSpec('nmr_sim', 'diff_drive_sim', 'plant', {
        'preset': 'mart_like', 'time_mode': 'lockstep', 'duration': DURATION, 'seed': 1}))
    excite = nodes.start(NodeSpec('nmr_sim', 'excite', 'excite', arguments=[
        '--lockstep', '--duration', str(DURATION), '--axes', 'combined', '--seed', str(SEED), '-o', str(bag)]))
    assert wait_for_exit(excite, 120.0) == 0, nodes.log('excite')[-2000:]
    assert wait_for_exit(nodes.processes['plant'], 30.0) == 0, nodes.log('plant')[-2000:]
    rows = _by_topic(bag)
    steps = round(DURATION * 100) + 1                      # stamps 0, 0.01, ..., DURATION
    counts = {t: len(rows.get(t, [])) for t in ('/cmd_vel', '/odom', '/ground_truth', '/wheel_states')}
    assert counts == dict.fromkeys(counts, steps), counts  # no odom step lost, each one answered
    core = excitation('mix', DURATION, 0.01, axes=['combined'], seed=SEED)
    t_cmd, v, omega = _twist(rows['/cmd_vel'], 'cmd')
    t_odom, _, _ = _twist(rows['/odom'], 'odom')
    np.testing.assert_array_equal(t_cmd, t_odom)           # each answer carries its odom's stamp
    np.testing.assert_allclose(t_cmd, core.t, atol=1e-9)
    np.testing.assert_array_equal(v, core.v)
    np.testing.assert_array_equal(omega, core.omega)
    _, v_true, omega_true = _twist(rows['/ground_truth'], 'odom')
    end = rows['/ground_truth'][-1].pose.pose
    turned = np.sum(np.abs(omega_true)) * 0.01
    print(f'lockstep excite {DURATION} s: ended at ({end.position.x:.3f}, {end.position.y:.3f}) m, '
          f'turned {turned:.2f} rad; corr(v) {np.corrcoef(v, v_true)[0, 1]:.3f}, '
          f'corr(omega) {np.corrcoef(omega, omega_true)[0, 1]:.3f}')
    assert np.hypot(end.position.x, end.position.y) > 0.05 and turned > 1.0   # the robot moved
    assert np.corrcoef(v, v_true)[0, 1] > 0.9                   # and followed the command
    assert np.corrcoef(omega, omega_true)[0, 1] > 0.9


def test_sigint_stops_the_robot_and_closes_the_bag(nodes, probe, tmp_path):
    bag = tmp_path / 'excite'
    # a long cmd_vel timeout: only excite's zero command can stop the robot within the test
    nodes.start(NodeSpec('nmr_sim', 'diff_drive_sim', 'plant', {'preset': 'ideal', 'cmd_vel_timeout': 60.0},
                         namespace='/robot1'))
    commands = probe.subscribe(TwistStamped, '/robot1/cmd_vel')
    truth = probe.subscribe(Odometry, '/robot1/ground_truth')
    nodes.start(NodeSpec('nmr_sim', 'excite', 'excite', namespace='/robot1', arguments=[
        '--signal', 'prbs', '--axes', 'v', '--duration', '60', '-o', str(bag)]))
    moving = probe.spin_until(lambda: len(commands) >= 10 and sum(
        abs(m.twist.twist.linear.x) > 0.1 for m in truth.messages) >= 30, 60.0)
    assert moving, nodes.log('excite')[-2000:]
    assert nodes.stop('excite', timeout=30.0) == 0, nodes.log('excite')[-2000:]  # slow teardown under load
    assert probe.collect(commands, lambda ms: ms[-1].twist.linear.x == 0.0, 5.0)   # the last one: zero
    assert probe.collect(truth, lambda ms: abs(ms[-1].twist.twist.linear.x) < 1e-9, 10.0), \
        'the robot did not stop'
    assert 'interrupted: zero command sent' in nodes.log('excite')
    assert (bag / 'metadata.yaml').exists()
    rows = _by_topic(bag)                                   # closed: the summary and index are there
    _, v, omega = _twist(rows['/robot1/cmd_vel'], 'cmd')
    assert (v[-1], omega[-1]) == (0.0, 0.0) and np.abs(v).max() > 0.1
    assert len(v) >= len(commands)                          # every command sent is in the bag
    assert len(rows['/robot1/odom']) > 10 and len(rows['/robot1/ground_truth']) > 10
    assert nodes.processes['plant'].poll() is None           # the plant runs on, stopped


def test_identify_recovers_the_plant_from_a_lockstep_excite_bag(nodes, tmp_path):
    """excite -> identify over DDS: a 60 s lockstep excitation of mart_like with a 50 ms
    dead time, fitted by the installed ``identify`` entry point."""
    bag, plant_file = tmp_path / 'excite', tmp_path / 'plant.yaml'
    nodes.start(NodeSpec('nmr_sim', 'diff_drive_sim', 'plant', {
        'preset': 'mart_like', 'time_mode': 'lockstep', 'duration': 60.0, 'seed': 2, 'command_delay': 0.05}))
    excite = nodes.start(NodeSpec('nmr_sim', 'excite', 'excite', arguments=['--lockstep', '--duration', '60', '-o', str(bag)]))
    assert wait_for_exit(excite, 240.0) == 0, nodes.log('excite')[-2000:]
    assert wait_for_exit(nodes.processes['plant'], 30.0) == 0, nodes.log('plant')[-2000:]
    done = subprocess.run([str(executable_path('nmr_sim', 'identify')), str(bag), '-o', str(plant_file),
                           '--wheel-radius', '0.1', '--track-width', '0.9', '--wheel-inertia', '2.4',
                           '--max-wheel-speed', '15'], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    fitted = read_parameters(plant_file)
    print({k: fitted[k] for k in ('velocity_time_constant', 'deadband_linear', 'deadband_angular', 'command_delay')})
    assert fitted['inner_loop'] == 'first_order'
    assert abs(fitted['velocity_time_constant'] - 0.08) <= 0.008
    assert abs(fitted['deadband_linear'] - 0.01) <= 0.005 and abs(fitted['deadband_angular'] - 0.05) <= 0.01
    assert abs(fitted['command_delay'] - 0.05) <= 0.01 + 1e-9
