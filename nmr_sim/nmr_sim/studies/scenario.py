"""The closed loop as a list of node processes: one definition for the demo,
the tests and the launch file (``launch/closed_loop.launch.py``), so they
cannot drift apart.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, List, Mapping, Optional

from ruamel.yaml import YAML, YAMLError

from nmr_controllers.interface import law_class
from nmr_msgs_util.errors import NmrError
from nmr_sim.studies.process_runner import NodeSpec

# What the recorder keeps of a run: enough for metrics, plots and replay.
RECORDED_TOPICS = ('cmd_vel', 'odom', 'ground_truth', 'reference', 'reference_accel', 'tracking_error',
                   'wheel_states', 'pose_measurement', 'reference_path')


@dataclass(frozen=True)
class Scenario:
    """A closed-loop run: plant + reference + controller (+ recorder).

    ``*_parameters`` are extra ROS parameters for each node; ``duration`` is
    the simulated time after which the plant exits (0: until stopped).
    """

    controller: str = 'geometric_tracker'
    trajectory: str = 'circle'
    preset: str = 'mart_like'
    lockstep: bool = False
    rate: float = 100.0
    duration: float = 20.0
    seed: int = 0
    initial_pose: tuple = (0.0, 0.0, 0.0)
    namespace: str = ''
    bag: Optional[str] = None
    recorded_topics: tuple = RECORDED_TOPICS
    compress: bool = False
    plant_parameters: Dict[str, object] = field(default_factory=dict)
    reference_parameters: Dict[str, object] = field(default_factory=dict)
    controller_parameters: Dict[str, object] = field(default_factory=dict)
    # ROS 2 parameters files (identify's plant.yaml, tune's gains.yaml); the fields above override them
    plant_params_file: Optional[str] = None
    controller_params_file: Optional[str] = None
    # the state a state-feedback law reads: 'odom' (the robot's odometry) or 'ground_truth'
    # (external localisation, e.g. motion capture: the controller's odom remapped to it)
    feedback: str = 'odom'


def closed_loop_nodes(s: Scenario) -> List[NodeSpec]:
    """The node processes of a scenario, in start order (the plant last)."""
    sim_time = {'use_sim_time': s.lockstep}
    # in lockstep each publisher waits for its subscribers, so the recorder misses nothing
    def listeners(topic: str) -> int:
        return 1 + bool(s.bag and topic in s.recorded_topics)

    nodes = []
    ns = s.namespace.strip('/')
    # a namespaced robot: frames robot1/odom, robot1/base_link (as diff_drive_controller's
    # tf_frame_prefix), and in lockstep its own /clock, so two loops in one domain never share one
    remap = (('/clock', f'/{ns}/clock'),) if ns and s.lockstep else ()
    frames = {'frame_prefix': f'{ns}/'} if ns else {}
    if s.bag:
        nodes.append(NodeSpec('nmr_msgs_util', 'record', 'recorder', sim_time,
                              arguments=('-o', s.bag, *(('--compress',) if s.compress else ()),
                                         *s.recorded_topics), namespace=s.namespace, remappings=remap))
    nodes.append(NodeSpec('nmr_sim', 'reference_trajectory', 'reference_trajectory',
                          {**sim_time, 'trajectory': s.trajectory, 'rate': s.rate,
                           'wait_for_subscribers': listeners('reference'), **frames, **s.reference_parameters},
                          namespace=s.namespace, remappings=remap))
    measurement = s.controller_parameters.get('measurement', law_class(s.controller).measurement)
    if s.feedback not in ('odom', 'ground_truth'):
        raise NmrError(f"feedback must be 'odom' or 'ground_truth', got {s.feedback!r}")
    law_input = 'pose_measurement' if measurement == 'pose' else s.feedback
    feedback = (('odom', 'ground_truth'),) if law_input == 'ground_truth' else ()
    nodes.append(NodeSpec('nmr_controllers', s.controller, 'controller',
                          {**sim_time, 'lockstep': s.lockstep, 'rate': min(s.rate, 100.0),
                           'wait_for_subscribers': listeners('cmd_vel'), **frames, **s.controller_parameters},
                          namespace=s.namespace, remappings=remap + feedback,
                          params_files=_files(s.controller_params_file)))
    # the plant's first lockstep step waits until the controller's input topic and the
    # recorder are matched (the recorder listens to every plant topic)
    wait_for = [f'{law_input}:{listeners(law_input)}']
    if s.bag:
        wait_for += [t for t in ('odom', 'ground_truth', 'wheel_states', 'pose_measurement')
                     if t != law_input and t in s.recorded_topics]
    preset = {} if s.plant_params_file else {'preset': s.preset}   # the file names its own preset
    nodes.append(NodeSpec('nmr_sim', 'diff_drive_sim', 'diff_drive_sim',
                          {**preset, 'rate': s.rate, 'duration': float(s.duration), 'seed': s.seed,
                           'time_mode': 'lockstep' if s.lockstep else 'real_time',
                           'initial_pose': [float(v) for v in s.initial_pose],
                           'lockstep_wait_for': wait_for, **frames, **s.plant_parameters},
                          namespace=s.namespace, remappings=remap, params_files=_files(s.plant_params_file)))
    return nodes


def _files(path: Optional[str]) -> tuple:
    return (str(path),) if path else ()


# ``ros2 launch nmr_sim closed_loop.launch.py`` arguments: name -> (default, help). The
# defaults are the nodes' own (tests/test_node_faces.py holds them to that), so a
# launched loop and `ros2 run` nodes behave alike.
LAUNCH_ARGUMENTS = {
    'controller': ('geometric_tracker', 'controller executable of nmr_controllers'),
    'trajectory': ('circle', 'reference: line, circle, sine, mart, file, setpoint, ...'),
    'preset': ('mart_like', 'plant preset: ideal, paper_deadband, mart_like, harsh'),
    'lockstep': ('false', 'lockstep sim time (the plant owns /clock) instead of real time'),
    'rate': ('100.0', 'plant, reference and controller rate [Hz]'),
    'duration': ('0.0', 'simulated seconds after which the plant exits; 0 = run until stopped'),
    'seed': ('0', 'plant noise seed'),
    'namespace': ('', 'namespace of all nodes, e.g. /robot1 (frames robot1/odom, own /clock in lockstep)'),
    'bag': ('', 'record the run to this new bag directory; empty = no recording'),
    'initial_pose': ('[0.0, 0.0, 0.0]', 'start pose of the robot [x m, y m, yaw rad]'),
    'goal': ('', 'trajectory:=setpoint: the goal [x m, y m, yaw rad]; empty = the origin'),
    'goal_tolerance': ('', 'controller:=smc_stabilizer: distance [m] below which it stops; empty = its default'),
}


def _pose(name: str, text: str) -> tuple:
    try:
        pose = YAML(typ='safe').load(text)
    except YAMLError:
        pose = None
    if not (isinstance(pose, list) and len(pose) == 3 and all(isinstance(v, (int, float)) for v in pose)):
        raise NmrError(f'launch argument {name}:={text!r} is not [x, y, yaw]')
    return tuple(float(v) for v in pose)


def _number(name: str, text: str, kind=float):
    try:
        return kind(text)
    except ValueError:
        raise NmrError(f'launch argument {name}:={text!r} is not a number') from None


def scenario_from_launch(args: Mapping[str, str]) -> Scenario:
    """The Scenario of launch arguments (strings; missing ones take their defaults)."""
    arg = {name: args.get(name, default) for name, (default, _) in LAUNCH_ARGUMENTS.items()}
    reference, controller = {}, {}
    if arg['goal']:
        if arg['trajectory'] != 'setpoint':
            raise NmrError(f"launch argument goal needs trajectory:=setpoint (not {arg['trajectory']!r})")
        reference = dict(zip(('setpoint.x', 'setpoint.y', 'setpoint.yaw'), _pose('goal', arg['goal'])))
    if arg['goal_tolerance']:
        if arg['controller'] != 'smc_stabilizer':
            raise NmrError(f"launch argument goal_tolerance is a gain of smc_stabilizer, not of {arg['controller']}")
        controller['goal_tolerance'] = _number('goal_tolerance', arg['goal_tolerance'])
    return Scenario(controller=arg['controller'], trajectory=arg['trajectory'], preset=arg['preset'],
                    lockstep=arg['lockstep'].lower() in ('true', '1', 'yes'), rate=_number('rate', arg['rate']),
                    duration=_number('duration', arg['duration']), seed=_number('seed', arg['seed'], int),
                    initial_pose=_pose('initial_pose', arg['initial_pose']), namespace=arg['namespace'],
                    bag=arg['bag'] or None, reference_parameters=reference, controller_parameters=controller)
