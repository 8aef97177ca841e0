"""One face for `ros2 run` and `ros2 launch`: names, defaults, --help, parameters as users
type them (nodes built in this process; no DDS traffic is needed)."""
from __future__ import annotations

import os

import pytest
import rclpy
from rclpy.parameter import Parameter

from nmr_controllers.law_table import names
from nmr_controllers.node import NODE_NAME, ControllerNode
from nmr_msgs_util.errors import NmrError
from nmr_msgs_util.ros_params import warn_unknown_overrides
from nmr_sim.plant_node import PlantNode
from nmr_sim.reference_node import ReferenceNode
from nmr_sim.studies.scenario import LAUNCH_ARGUMENTS, closed_loop_nodes, scenario_from_launch


@pytest.fixture
def ros(domain_id):
    """rclpy's default context on the test's domain, with ``args`` for the nodes built in it."""
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    made = []

    def init(*ros_args):
        rclpy.init(args=['test', '--ros-args', *ros_args], domain_id=domain_id)
        made.append(True)

    yield init
    if made:
        rclpy.try_shutdown()


def test_launch_defaults_are_the_nodes_own(ros):
    ros()
    plant, reference, controller = PlantNode(), ReferenceNode(), ControllerNode(LAUNCH_ARGUMENTS['controller'][0])
    try:
        assert controller.get_name() == NODE_NAME == 'controller'
        assert plant.get_parameter('preset').value == LAUNCH_ARGUMENTS['preset'][0]
        assert reference.get_parameter('trajectory').value == LAUNCH_ARGUMENTS['trajectory'][0]
        rate = float(LAUNCH_ARGUMENTS['rate'][0])
        for node in (plant, reference, controller):
            assert node.get_parameter('rate').value == rate, node.get_name()
        assert plant.get_parameter('duration').value == float(LAUNCH_ARGUMENTS['duration'][0])
        assert plant.get_parameter('seed').value == int(LAUNCH_ARGUMENTS['seed'][0])
        assert list(plant.get_parameter('initial_pose').value) == [0.0, 0.0, 0.0]
    finally:
        for node in (plant, reference, controller):
            node.destroy_node()


def test_launch_arguments_make_the_scenario():
    s = scenario_from_launch({'controller': 'smc_stabilizer', 'trajectory': 'setpoint', 'goal': '[0.5, -1, 0.2]',
                              'initial_pose': '[-1.0, 0.5, 0]', 'goal_tolerance': '0.02', 'lockstep': 'true',
                              'namespace': '/robot1'})
    assert s.reference_parameters == {'setpoint.x': 0.5, 'setpoint.y': -1.0, 'setpoint.yaw': 0.2}
    assert s.initial_pose == (-1.0, 0.5, 0.0) and s.controller_parameters == {'goal_tolerance': 0.02}
    nodes = {n.name: n for n in closed_loop_nodes(s)}
    for node in nodes.values():
        # a namespaced lockstep loop owns its clock and prefixes its frames
        assert ('/clock', '/robot1/clock') in node.remappings, node.name
        assert node.parameters.get('frame_prefix') == 'robot1/', node.name
    assert set(nodes) == {'reference_trajectory', 'controller', 'diff_drive_sim'}


@pytest.mark.parametrize('args, message', [
    ({'goal': '[1, 2, 3]'}, 'goal needs trajectory:=setpoint'),
    ({'goal_tolerance': '0.1'}, 'goal_tolerance is a gain of smc_stabilizer'),
    ({'initial_pose': '[1, 2]'}, r'is not \[x, y, yaw\]'),
    ({'rate': 'fast'}, 'is not a number'),
])
def test_bad_launch_arguments_are_named(args, message):
    with pytest.raises(NmrError, match=message):
        scenario_from_launch(args)


def test_each_law_help_lists_its_own_gains():
    texts = {law: ControllerNode.help(law) for law in names()}
    assert len(set(texts.values())) == len(texts)
    assert 'k_theta = 6.0 1/m in [0.0, 1000.0]' in texts['kanayama_tracker']
    assert 'epsilon = 0.1 s in [0.0001, 10.0]' in texts['hgo_smc_tracker']
    assert 'goal_tolerance = 0.01 m' in texts['smc_stabilizer']
    for law, text in texts.items():
        assert 'max_linear = 1.5 m/s' in text and 'input_timeout' in text
        # the tracking laws' large-error regime; the set-point law has none
        assert ('max_position_error = 0.1 m' in text) == (law != 'smc_stabilizer'), law


def test_integers_for_floats_and_misspelt_overrides(ros, capfd):
    ros('-p', 'k_x:=2', '-p', 'k_yy:=1.0', '-p', 'max_linear:=1')
    node = ControllerNode('kanayama_tracker')
    try:
        assert node.get_parameter('k_x').value == 2.0 and node.law.gains.k_x == 2.0
        assert node.get_parameter('max_linear').type_ == Parameter.Type.DOUBLE
        warn_unknown_overrides(node)
        assert "parameter 'k_yy' is not a parameter of this node: ignored; did you mean 'k_y'?" in capfd.readouterr().err
        # live: `ros2 param set /controller k_x 3` sends an integer
        assert node.set_parameters([Parameter('k_x', value=3)])[0].successful
        assert node.get_parameter('k_x').value == 3.0 and node.law.gains.k_x == 3.0
    finally:
        node.destroy_node()
