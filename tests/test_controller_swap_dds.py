"""Swap test: the same lockstep DDS scenario passes with every tracker
executable and no other change (the controller is a name, never an edit)."""
import pytest

from nmr_msgs_util.metrics import tracking_metrics

pytestmark = pytest.mark.integration

# seed 001 Fig. 8 circle (ramp from 2 s to 4 s, v = omega = 1) on the ideal plant, robot
# starting on the reference: every correct tracker stays within a few mm; a wrong sign
# or a broken input path leaves the circle (errors of metres).
TRACKERS = {
    'geometric_tracker': 2e-3,
    'kanayama_tracker': 2e-3,
    'smc_tracker': 2e-3,
    # output feedback from the noisy pose only (mart_like noise off here: ideal plant
    # with 2 mm / 2 mrad pose noise): the observer's estimation error bounds the tracking
    'hgo_smc_tracker': 1.5e-2,
}


@pytest.mark.parametrize('controller', sorted(TRACKERS))
def test_every_tracker_tracks_the_same_circle(closed_loop, controller):
    run, codes, _ = closed_loop(controller=controller, trajectory='circle', preset='ideal', duration=12.0,
                                lockstep=True,
                                plant_parameters={'pose_noise_position': 0.002, 'pose_noise_yaw': 0.002})
    assert set(codes.values()) == {0}, codes
    m = tracking_metrics(run, settle_time=6.0)
    assert m['max_position_error_m'] < TRACKERS[controller], m
    assert m['control_steps'] >= 1200


def test_stabilizer_reaches_a_setpoint(closed_loop):
    # the converging variant of the point stabiliser, from 1 m behind and 0.5 m beside the goal
    run, codes, _ = closed_loop(controller='smc_stabilizer', trajectory='setpoint', preset='ideal',
                                duration=20.0, lockstep=True, initial_pose=(-1.0, 0.5, 0.0),
                                controller_parameters={'variant': 'converging', 'goal_tolerance': 0.0})
    assert set(codes.values()) == {0}, codes
    m = tracking_metrics(run, settle_time=15.0)
    assert m['final_position_error_m'] < 1e-3, m
