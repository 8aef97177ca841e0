"""Scenario command lines: parameters files (--params-file after --ros-args, before the -p overrides), feedback."""
import pytest

from nmr_msgs_util.errors import NmrError
from nmr_sim.studies.process_runner import NodeSpec, command_line
from nmr_sim.studies.scenario import Scenario, closed_loop_nodes


def test_params_files_come_before_the_overrides():
    cmd = command_line(NodeSpec('nmr_sim', 'diff_drive_sim', 'plant', {'rate': 50.0}, params_files=('/p.yaml',)))
    assert cmd[cmd.index('--ros-args'):] == ['--ros-args', '-r', '__node:=plant', '--params-file', '/p.yaml',
                                             '-p', 'rate:=50.0']


def test_scenario_files_go_to_their_nodes_and_a_plant_file_names_its_own_preset():
    nodes = {n.executable: n for n in closed_loop_nodes(
        Scenario(controller='kanayama_tracker', plant_params_file='plant.yaml', controller_params_file='gains.yaml'))}
    assert nodes['kanayama_tracker'].params_files == ('gains.yaml',)
    assert nodes['diff_drive_sim'].params_files == ('plant.yaml',)
    assert 'preset' not in nodes['diff_drive_sim'].parameters
    assert nodes['reference_trajectory'].params_files == ()
    plain = {n.executable: n for n in closed_loop_nodes(Scenario(preset='harsh'))}
    assert plain['diff_drive_sim'].parameters['preset'] == 'harsh' and plain['diff_drive_sim'].params_files == ()


def test_ground_truth_feedback_remaps_the_controller_and_the_plant_waits_for_it():
    nodes = {n.executable: n for n in closed_loop_nodes(Scenario(feedback='ground_truth', lockstep=True))}
    assert ('odom', 'ground_truth') in nodes['geometric_tracker'].remappings
    assert nodes['diff_drive_sim'].parameters['lockstep_wait_for'][0].startswith('ground_truth:')
    hgo = {n.executable: n for n in closed_loop_nodes(Scenario(controller='hgo_smc_tracker', feedback='ground_truth'))}
    assert hgo['hgo_smc_tracker'].remappings == ()   # an output-feedback law reads pose_measurement
    with pytest.raises(NmrError, match='feedback'):
        closed_loop_nodes(Scenario(feedback='mocap'))
