"""The nmr closed loop for a real Jazzy install: reference, controller, plant (+ recorder).

    ros2 launch nmr_sim closed_loop.launch.py controller:=smc_tracker trajectory:=mart
    ros2 launch nmr_sim closed_loop.launch.py lockstep:=true duration:=30.0 bag:=bags/run1

The node list comes from nmr_sim.studies.scenario.closed_loop_nodes, the same function
the demo and the integration tests run through nmr_sim.studies.process_runner, so the
launch file and the demo start identical processes with identical parameters.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from nmr_sim.studies.scenario import Scenario, closed_loop_nodes

ARGUMENTS = {
    'controller': ('geometric_tracker', 'controller executable of nmr_controllers'),
    'trajectory': ('circle', 'reference: line, circle, sine, mart, file, setpoint'),
    'preset': ('mart_like', 'plant preset: ideal, paper_deadband, mart_like, harsh'),
    'lockstep': ('false', 'lockstep sim time (the plant owns /clock) instead of real time'),
    'rate': ('100.0', 'plant and reference rate [Hz]'),
    'duration': ('0.0', 'simulated seconds after which the plant exits; 0 = run until stopped'),
    'seed': ('0', 'plant noise seed'),
    'namespace': ('', 'namespace of all nodes, e.g. /robot1'),
    'bag': ('', 'record the run to this new bag directory; empty = no recording'),
}


def _nodes(context):
    arg = {name: LaunchConfiguration(name).perform(context) for name in ARGUMENTS}
    scenario = Scenario(controller=arg['controller'], trajectory=arg['trajectory'], preset=arg['preset'],
                        lockstep=arg['lockstep'].lower() in ('true', '1', 'yes'), rate=float(arg['rate']),
                        duration=float(arg['duration']), seed=int(arg['seed']), namespace=arg['namespace'],
                        bag=arg['bag'] or None)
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
         for name, (default, text) in ARGUMENTS.items()]
        + [OpaqueFunction(function=_nodes)])
