"""The closed loop as a list of node processes: one definition for the demo,
the tests and the launch file (``launch/closed_loop.launch.py``), so they
cannot drift apart.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, List, Optional

from nmr_controllers.interface import law_class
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


def closed_loop_nodes(s: Scenario) -> List[NodeSpec]:
    """The node processes of a scenario, in start order (the plant last)."""
    sim_time = {'use_sim_time': s.lockstep}
    # in lockstep each publisher waits for its subscribers, so the recorder misses nothing
    def listeners(topic: str) -> int:
        return 1 + bool(s.bag and topic in s.recorded_topics)

    nodes = []
    if s.bag:
        nodes.append(NodeSpec('nmr_msgs_util', 'record', 'recorder', sim_time,
                              arguments=('-o', s.bag, *(('--compress',) if s.compress else ()),
                                         *s.recorded_topics), namespace=s.namespace))
    nodes.append(NodeSpec('nmr_sim', 'reference_trajectory', 'reference_trajectory',
                          {**sim_time, 'trajectory': s.trajectory, 'rate': s.rate,
                           'wait_for_subscribers': listeners('reference'), **s.reference_parameters},
                          namespace=s.namespace))
    nodes.append(NodeSpec('nmr_controllers', s.controller, 'controller',
                          {**sim_time, 'lockstep': s.lockstep, 'rate': min(s.rate, 100.0),
                           'wait_for_subscribers': listeners('cmd_vel'), **s.controller_parameters},
                          namespace=s.namespace))
    # the plant's first lockstep step waits until the controller's input topic and the
    # recorder are matched (the recorder listens to every plant topic)
    measurement = s.controller_parameters.get('measurement', law_class(s.controller).measurement)
    law_input = 'pose_measurement' if measurement == 'pose' else 'odom'
    wait_for = [f'{law_input}:{listeners(law_input)}']
    if s.bag:
        wait_for += [t for t in ('odom', 'ground_truth', 'wheel_states', 'pose_measurement')
                     if t != law_input and t in s.recorded_topics]
    nodes.append(NodeSpec('nmr_sim', 'diff_drive_sim', 'diff_drive_sim',
                          {'preset': s.preset, 'rate': s.rate, 'duration': float(s.duration), 'seed': s.seed,
                           'time_mode': 'lockstep' if s.lockstep else 'real_time',
                           'initial_pose': [float(v) for v in s.initial_pose],
                           'lockstep_wait_for': wait_for, **s.plant_parameters},
                          namespace=s.namespace))
    return nodes
