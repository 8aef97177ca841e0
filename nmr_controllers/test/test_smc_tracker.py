"""Seed 000 Sec. III.B sliding-mode tracker, eq. (19)-(21): as published and corrected."""
import math

import numpy as np
import pytest

from closed_loop import constant_circle, seed000_sine, seed001_ramp, simulate, unicycle_step
from nmr_controllers.interface import law_class
from nmr_controllers.laws.smc_tracker import PAPER_GAINS, SmcTracker, SmcTrackerGains
from nmr_msgs_util.geometry import pose_from_robot_frame_error, robot_frame_error
from nmr_msgs_util.types import ReferenceSample, RobotState


def test_registered_and_gain_checks():
    assert law_class('smc_tracker') is SmcTracker
    with pytest.raises(ValueError):
        SmcTrackerGains(variant='corrected', k_1=-8.0)
    with pytest.raises(ValueError):
        SmcTrackerGains(variant='typo')
    assert PAPER_GAINS.k_1 == PAPER_GAINS.k_2 == -8.0


def test_eq7_is_the_derivative_of_p_minus_pref_not_of_eq6():
    # Finite-difference the robot-frame error along an arbitrary motion of robot and reference.
    dt = 1e-6
    robot, ref = (0.3, -0.4, 0.7), (1.0, 0.5, -0.2)
    v, w, v_r, w_r = 0.8, -0.6, 1.2, 0.4
    e0 = robot_frame_error(RobotState(*robot), ReferenceSample(*ref))
    e1 = robot_frame_error(RobotState(*unicycle_step(*robot, v, w, dt)),
                           ReferenceSample(*unicycle_step(*ref, v_r, w_r, dt)))
    rate = np.array([e1.along_track - e0.along_track, e1.lateral - e0.lateral, e1.heading - e0.heading]) / dt
    ex, ey, eth = e0.along_track, e0.lateral, e0.heading
    eq7 = np.array([w * ey + v - v_r * math.cos(eth), -w * ex + v_r * math.sin(eth), w - w_r])
    assert rate == pytest.approx(eq7, abs=1e-5)
    # eq. (6)'s error is -e; eq. (7) applied to it gives a different (wrong) derivative
    eq7_on_eq6 = np.array([w * -ey + v - v_r * math.cos(eth), -w * -ex + v_r * math.sin(-eth), w - w_r])
    assert np.abs(-rate - eq7_on_eq6).max() > 0.5


def test_corrected_point_value_by_hand():
    # robot at origin yaw 0; reference (-0.1, -0.2, -0.3): e = p - p_ref = (0.1, 0.2, 0.3);
    # v_r = 1, omega_r = 0.5, v_r_dot = 0.2, k = 8, phi = 1.
    # D = 1.04; sigma_1 = 0.1; sigma_2 = 0.3 + atan(0.2) = 0.497396; den = 1 - 0.1/1.04 = 0.903846
    # omega = (0.5 - (0.2*0.2 + sin 0.3)/1.04 - 8*0.497396)/0.903846 = -3.801781/0.903846 = -4.206224
    # v = cos 0.3 - omega*0.2 - 8*0.1 = 0.955336 + 0.841245 - 0.8 = 0.996581
    out = SmcTracker().compute(0.0, RobotState(0, 0, 0), ReferenceSample(-0.1, -0.2, -0.3, 1.0, 0.5, 0.2))
    assert out.diagnostics['sigma_2'] == pytest.approx(0.497396, abs=1e-6)
    assert out.command.omega == pytest.approx(-4.206224, abs=1e-5)
    assert out.command.v == pytest.approx(0.996581, abs=1e-5)


def test_as_published_point_value_by_hand():
    # same point; eq. (6) error e = p_ref - p = (-0.1, -0.2, -0.3); k_1 = k_2 = -8, sat width 1
    # sigma_2 = -0.3 + atan(-0.2) = -0.497396
    # omega = 0.5 + 0.2*(-0.2)/1.04 + sin(-0.3)/1.04 + (-8)(-0.497396)
    #       = 0.5 - 0.038462 - 0.284154 + 3.979166 = 4.156551
    # v = (-0.2)(4.156551) + cos 0.3 + (-8)(-0.1) = -0.831310 + 0.955336 + 0.8 = 0.924026
    out = SmcTracker(PAPER_GAINS).compute(0.0, RobotState(0, 0, 0),
                                          ReferenceSample(-0.1, -0.2, -0.3, 1.0, 0.5, 0.2))
    assert out.command.omega == pytest.approx(4.156551, abs=1e-5)
    assert out.command.v == pytest.approx(0.924026, abs=1e-5)


def _predicted_sigma(sigma0, k, phi, t):
    """Solution of sigma' = -k sat(sigma/phi)."""
    t_reach = max(abs(sigma0) - phi, 0.0) / k
    if t < t_reach:
        return sigma0 - math.copysign(k * t, sigma0)
    start = sigma0 if abs(sigma0) <= phi else math.copysign(phi, sigma0)
    return start * math.exp(-k * (t - t_reach) / phi)


def test_corrected_sigma_evolves_as_predicted():
    # seed 000 Sec. III.B circle from (2, 1, 1), sampled finely (ZOH error O(dt))
    # (with phi = 1 the denominator 1 - v_r e_x/D stays >= 0.101 > min_denominator along this run;
    # with phi = 0.5 it dips below 0.1 and is clamped for 0.12 s, where the prediction is not exact)
    gains = SmcTrackerGains()
    deviation = {}
    for dt in (0.001, 0.0005):
        run = simulate(SmcTracker(gains), constant_circle(1.0, 1.0), (2.0, 1.0, 1.0), 1.5, dt=dt)
        assert np.nansum(run.diag('denominator_clamped')) == 0
        assert abs(run.diag('sigma_1')[0]) > gains.boundary_layer  # reaching phase is exercised
        for name, k in (('sigma_1', gains.k_1), ('sigma_2', gains.k_2)):
            sigma = run.diag(name)
            predicted = np.array([_predicted_sigma(sigma[0], k, gains.boundary_layer, t) for t in run.t])
            deviation[name, dt] = np.abs(sigma - predicted).max()
    # measured: sigma_1 1.7e-3 / 8.6e-4, sigma_2 1.8e-4 / 9.1e-5 -- first order in dt (the command
    # is held over each step), i.e. exact in the continuous-time limit
    assert deviation['sigma_1', 0.0005] < 1.5e-3 and deviation['sigma_2', 0.0005] < 2e-4
    for name in ('sigma_1', 'sigma_2'):
        assert deviation[name, 0.001] / deviation[name, 0.0005] == pytest.approx(2.0, rel=0.1)


def test_corrected_sliding_lyapunov_non_increasing():
    run = simulate(SmcTracker(), seed000_sine(10.0), (2.0, 1.0, 1.0), 10.0, dt=0.001)
    lyap = 0.5 * (run.diag('sigma_1') ** 2 + run.diag('sigma_2') ** 2)
    assert lyap[0] > 0.5
    assert np.max(np.diff(lyap)) <= 1e-9
    assert lyap[-1] < 1e-12


def test_corrected_circle_seed000_scenario():
    run = simulate(SmcTracker(), constant_circle(1.0, 1.0), (2.0, 1.0, 1.0), 20.0)
    late = run.t >= 15.0
    assert run.position_error()[late].max() < 1e-5
    assert np.abs(run.heading[late]).max() < 1e-5


@pytest.mark.parametrize('v_end, omega_end, bound', [(1.0, 0.0, 1e-6), (0.5, 0.0, 2e-3),
                                                     (1.0, 1.0, 1e-6), (0.5, 1.0, 2e-3)])
def test_corrected_seed001_ramp_references(v_end, omega_end, bound):
    # on sigma = 0 the lateral error decays like e_y' = -v_r sin(atan(v_r e_y)) ~ -v_r^2 e_y,
    # i.e. 4x slower for v_r = 0.5 -> looser bound at t = 20..25 s
    ref = seed001_ramp(v_end, omega_end, 25.0)
    run = simulate(SmcTracker(), ref, pose_from_robot_frame_error(ref(0.0), 0.04, -0.08, -0.02), 25.0)
    late = run.t >= 20.0
    assert run.position_error()[late].max() < bound


def test_corrected_sine_reference():
    run = simulate(SmcTracker(), seed000_sine(40.0), (2.0, 1.0, 1.0), 40.0)
    late = run.t >= 20.0
    assert run.position_error()[late].max() < 2e-5
    assert np.abs(run.heading[late]).max() < 1e-5


def test_as_published_smc_tracker_fails_on_circle():
    # Paper gains k_1 = k_2 = -8 with eq. (6)'s error: sigma_1' = +8 sat(sigma_1), runs away.
    run = simulate(SmcTracker(PAPER_GAINS), constant_circle(1.0, 1.0), (2.0, 1.0, 1.0), 20.0)
    assert run.position_error()[0] < 2.5
    assert run.position_error()[-1] > 100.0        # measured: ~388 m after 20 s
    assert np.abs(run.v).max() > 1000.0            # measured: ~3500 m/s
    # sigma_1 runs away at the slope the sign error predicts: sigma_1' = -k_1 sat = -8 m/s
    # (sigma_1: -1.92 at t = 0, -17.91 at t = 2 s), then the robot spins at omega ~ 9 rad/s
    sigma_1 = run.diag('sigma_1')
    assert (sigma_1[200] - sigma_1[0]) / 2.0 == pytest.approx(-8.0, abs=0.1)
    assert abs(run.omega[-1]) > 8.5


def test_as_published_with_flipped_gain_sign_converges():
    # documents the reading: the printed law is stabilising with k_1 = k_2 = +8
    gains = SmcTrackerGains(variant='as_published', k_1=8.0, k_2=8.0)
    run = simulate(SmcTracker(gains), constant_circle(1.0, 1.0), (2.0, 1.0, 1.0), 20.0)
    assert run.position_error()[run.t >= 15.0].max() < 1e-5
