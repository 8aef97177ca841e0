"""Parameters of every node: bad start-up values are refused with one
``error:`` line naming the parameter and its range, and a non-zero exit;
live changes over the parameter services respect read-only flags and ranges."""
from __future__ import annotations

import pytest
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry

from nmr_msgs_util import conversions as conv
from nmr_sim.studies.process_runner import NodeSpec
from ros_probe import wait_for_exit

pytestmark = pytest.mark.integration

PLANT = ('nmr_sim', 'diff_drive_sim')
REFERENCE = ('nmr_sim', 'reference_trajectory')
CONTROLLER = ('nmr_controllers', 'geometric_tracker')

# (node, parameters, text every error line must hold: the parameter name and its range)
BAD_START = {
    'plant_rate_negative': (PLANT, {'rate': -1.0}, ["'rate'", 'Min: 1.0, Max: 10000.0']),
    # an integer for a float is taken as that float (-p rate:=-1 as -1.0), and refused by its range
    'plant_rate_integer': (PLANT, {'rate': -1}, ["'rate'", 'Min: 1.0, Max: 10000.0']),
    'plant_preset_nonsense': (PLANT, {'preset': 'nonsense'},
                              ["'preset'", "['harsh', 'ideal', 'mart_like', 'paper_deadband']"]),
    'plant_deadband_negative': (PLANT, {'deadband_linear': -1.0}, ["'deadband_linear'", 'Min: 0.0, Max: 10.0']),
    'plant_initial_pose_short': (PLANT, {'initial_pose': [1.0, 2.0]}, ['initial_pose', '3 finite numbers']),
    'plant_time_mode_nonsense': (PLANT, {'time_mode': 'fast'}, ["'time_mode'", "['real_time', 'lockstep']"]),
    'plant_lockstep_unstamped': (PLANT, {'time_mode': 'lockstep', 'stamped_cmd_vel': False},
                                 ['stamped_cmd_vel', 'lockstep needs stamped']),
    'controller_k_x_negative': (CONTROLLER, {'k_x': -1.0}, ["'k_x'", 'Min: 0.0, Max: 1000.0']),
    'controller_k_x_string': (CONTROLLER, {'k_x': 'fast'}, ["'k_x'", "expecting type 'DOUBLE'",
                                                            'range [0.0, 1000.0] 1/s']),
    'controller_max_linear_negative': (CONTROLLER, {'max_linear': -1.0}, ["'max_linear'", 'Min: 0.0, Max: 100.0']),
    'reference_trajectory_nonsense': (REFERENCE, {'trajectory': 'nonsense'},
                                      ["'trajectory'", "['circle', 'file', 'line', 'mart', 'path_topic', 'setpoint', 'sine']"]),
    'reference_circle_speed_range': (REFERENCE, {'circle.speed': 100.0}, ["'circle.speed'", 'Max: 10.0']),
    # within the declared range but infeasible for limits.max_speed = 2 m/s
    'reference_circle_speed_infeasible': (REFERENCE, {'circle.speed': 5.0}, ['circle', 'speed', 'max_speed = 2']),
}


def test_bad_start_up_parameters_are_refused_with_one_error_line(nodes):
    # every case at once (each process exits before it needs DDS)
    procs = {case: nodes.start(NodeSpec(pkg, exe, case, params))
             for case, ((pkg, exe), params, _) in BAD_START.items()}
    failures = []
    for case, ((_, _), params, expected) in BAD_START.items():
        code = wait_for_exit(procs[case], 60.0)
        log = nodes.log(case)
        errors = [line for line in log.splitlines() if line.startswith('error:')]
        print(f'{case}: exit {code}: {errors[0] if errors else log[-300:]}')
        ok = (code == 2 and len(errors) == 1 and 'Traceback' not in log
              and all(text in errors[0] for text in expected))
        if not ok:
            failures.append((case, code, log[-600:]))
    assert not failures, failures


AHEAD = 0.05   # m


def test_live_parameter_changes_respect_read_only_and_ranges(nodes, probe):
    # a long input timeout: the probe publishes no inputs while it waits for a service answer
    nodes.start(NodeSpec(*CONTROLLER, 'controller', {'rate': 50.0, 'input_timeout': 30.0}))
    # the plant and the reference in namespaces of their own: the probe feeds the controller
    nodes.start(NodeSpec(*PLANT, 'diff_drive_sim', {'preset': 'ideal', 'rate': 50.0}, namespace='/plant'))
    nodes.start(NodeSpec(*REFERENCE, 'reference_trajectory', {'trajectory': 'circle'}, namespace='/ref'))

    def refused(node, **values):
        return [not r.successful for r in probe.set_parameters(node, values)]

    # read-only parameters of each node
    assert refused('controller', rate=10.0, lockstep=True, stamped_cmd_vel=False) == [True] * 3
    assert refused('plant/diff_drive_sim', preset='harsh', rate=10.0, cmd_vel_timeout=2.0, deadband_linear=0.1) == [True] * 4
    assert refused('ref/reference_trajectory', trajectory='line', **{'circle.speed': 0.5}) == [True, True]
    assert probe.get_parameters('plant/diff_drive_sim', ['preset', 'rate']) == ['ideal', 50.0]
    # a gain: within range accepted, out of range or of the wrong type refused
    assert refused('controller', k_x=0.3) == [False]
    assert refused('controller', k_x=-1.0) == [True]
    assert refused('controller', k_x=2000.0) == [True]
    assert refused('controller', k_x='fast') == [True]
    assert refused('controller', max_linear=-1.0) == [True]
    assert probe.get_parameters('controller', ['k_x', 'max_linear']) == [0.3, 1.5]

    # the accepted gain is the one the law uses: robot at rest at the origin, a resting
    # reference AHEAD m ahead -> geometric law v = v_ref + k_x * AHEAD = k_x * AHEAD (AHEAD is
    # inside the large-error regime's max_position_error: the law sees the error as it is;
    # at rest, so the buffer's extrapolation to the state stamp does not move it)
    odom = probe.publisher(Odometry, 'odom')
    ref = probe.publisher(Odometry, 'reference', 50)
    cmds = probe.subscribe(TwistStamped, 'cmd_vel', 100)

    def publish():
        now = probe.now_ns()
        odom.publish(conv.make_odometry(now, 'odom', 'base_link', 0.0, 0.0, 0.0, 0.0, 0.0))
        ref.publish(conv.make_odometry(now, 'odom', 'reference', AHEAD, 0.0, 0.0, 0.0, 0.0))

    def settles_at(v):
        return lambda ms: len(ms) >= 3 and all(m.twist.linear.x == pytest.approx(v, abs=1e-6) for m in ms[-3:])
    assert probe.collect(cmds, settles_at(0.3 * AHEAD), every=publish), cmds.messages[-1:]
    assert refused('controller', k_x=0.6) == [False]
    cmds.clear()
    assert probe.collect(cmds, settles_at(0.6 * AHEAD), timeout=5.0, every=publish), cmds.messages[-1:]
    assert refused('controller', k_x=-0.6) == [True]
    cmds.clear()
    probe.spin_until(lambda: False, timeout=0.3, every=publish)
    seen = [(m.twist.linear.x, m.twist.angular.z) for m in cmds.messages]
    assert seen and all(v == pytest.approx(0.6 * AHEAD, abs=1e-6) for v, _ in seen), seen
    nodes.check_alive()
