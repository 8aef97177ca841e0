"""The nmr closed loop for a real Jazzy install: reference, controller, plant (+ recorder).

    ros2 launch nmr_sim closed_loop.launch.py controller:=smc_tracker trajectory:=mart
    ros2 launch nmr_sim closed_loop.launch.py lockstep:=true duration:=30.0 bag:=bags/run1
    ros2 launch nmr_sim closed_loop.launch.py controller:=smc_stabilizer trajectory:=setpoint \
        initial_pose:='[-1.0, 0.5, 0.0]' goal:='[0.5, 0.0, 0.0]' goal_tolerance:=0.01

The arguments, their defaults (the nodes' own) and the node list come from
nmr_sim.studies.scenario (LAUNCH_ARGUMENTS, scenario_from_launch, closed_loop_nodes), the
same functions the demo and the integration tests run through
nmr_sim.studies.process_runner, so the launch file and the demo start identical
processes with identical names and parameters.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from nmr_sim.studies.scenario import LAUNCH_ARGUMENTS, closed_loop_nodes, scenario_from_launch


def _nodes(context):
    scenario = scenario_from_launch({name: LaunchConfiguration(name).perform(context) for name in LAUNCH_ARGUMENTS})
    nodes = [Node(package=spec.package, executable=spec.executable, name=spec.name,
                  namespace=spec.namespace or None, parameters=[dict(spec.parameters)],
                  arguments=list(spec.arguments), remappings=list(spec.remappings), output='screen')
             for spec in closed_loop_nodes(scenario)]
    if scenario.duration <= 0:
        return nodes
    # a finite run ends everything when the plant is done (the recorder then closes the bag)
    plant = nodes[-1]
    return nodes + [RegisterEventHandler(OnProcessExit(target_action=plant, on_exit=[EmitEvent(event=Shutdown(
        reason='plant finished its duration'))]))]


def generate_launch_description():
    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default, description=text)
         for name, (default, text) in LAUNCH_ARGUMENTS.items()]
        + [OpaqueFunction(function=_nodes)])
