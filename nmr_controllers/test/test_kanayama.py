"""Kanayama et al. 1990 tracker (seed 001 App. C eq. 21)."""

import numpy as np
import pytest

from closed_loop import constant_circle, seed000_sine, seed001_ramp, simulate
from nmr_controllers.interface import law_class
from nmr_controllers.laws.kanayama import KANAYAMA_1990, KanayamaGains, KanayamaTracker
from nmr_msgs_util.geometry import pose_from_robot_frame_error
from nmr_msgs_util.types import ReferenceSample, RobotState


def test_registered():
    assert law_class('kanayama_tracker') is KanayamaTracker


def test_point_value_by_hand():
    # robot at the origin, yaw 0; reference (0.1, 0.2, 0.3), v_r = 1, omega_r = 0.5.
    # Kanayama error e = R(0)^T (p_ref - p) = (0.1, 0.2), e_theta = 0.3.
    # v = cos 0.3 + 10 * 0.1 = 0.955336 + 1 = 1.955336
    # omega = 0.5 + 1 * (64 * 0.2 + 16 sin 0.3) = 0.5 + 12.8 + 16 * 0.295520 = 18.028323
    out = KanayamaTracker(KANAYAMA_1990).compute(0.0, RobotState(0, 0, 0), ReferenceSample(0.1, 0.2, 0.3, 1.0, 0.5))
    assert out.command.v == pytest.approx(1.955336, abs=1e-6)
    assert out.command.omega == pytest.approx(18.028323, abs=1e-6)
    # reported error is the shared p - p_ref one
    assert (out.error.along_track, out.error.lateral, out.error.heading) == pytest.approx((-0.1, -0.2, -0.3))


@pytest.mark.parametrize('gains, rate', [(KANAYAMA_1990, 8.0), (KanayamaGains(), 3.0)])
def test_gains_are_critically_damped(gains, rate):
    # linearised lateral loop: s^2 + v_r K_theta s + v_r^2 K_y; double root iff K_y = K_theta^2/4
    for v_r in (0.5, 1.0, 2.0):
        roots = np.roots([1.0, v_r * gains.k_theta, v_r ** 2 * gains.k_y])
        assert roots == pytest.approx([-rate * v_r, -rate * v_r], abs=1e-6)


def test_circle_seed000_scenario_converges():
    # seed 000 Sec. III.B: v = omega = 1, robot starts at (2, 1, 1)
    run = simulate(KanayamaTracker(KANAYAMA_1990), constant_circle(1.0, 1.0), (2.0, 1.0, 1.0), 10.0)
    late = run.t >= 5.0
    assert run.position_error()[late].max() < 1e-6
    assert np.abs(run.heading[late]).max() < 1e-6


@pytest.mark.parametrize('v_end, omega_end', [(1.0, 0.0), (0.5, 0.0), (1.0, 1.0), (0.5, 1.0)])
def test_seed001_ramp_references(v_end, omega_end):
    # seed 001 Sec. 7 sim 1 initial errors dx = 0.04, dy = -0.08, dphi = -0.02 (ideal MR)
    ref = seed001_ramp(v_end, omega_end, 15.0)
    run = simulate(KanayamaTracker(KANAYAMA_1990), ref, pose_from_robot_frame_error(ref(0.0), 0.04, -0.08, -0.02), 15.0)
    assert abs(run.along[0] - 0.04) < 1e-12 and abs(run.lateral[0] + 0.08) < 1e-12
    late = run.t >= 10.0
    assert run.position_error()[late].max() < 1e-6
    assert np.abs(run.heading[late]).max() < 1e-6
    # standing reference (t < 2): only the along-track error is corrected
    standing = run.t < 2.0
    assert np.abs(run.omega[standing]).max() == 0.0
    assert abs(run.along[run.t <= 1.99][-1]) < 1e-6


def test_sine_reference_converges():
    run = simulate(KanayamaTracker(KANAYAMA_1990), seed000_sine(40.0), (2.0, 1.0, 1.0), 40.0)
    late = run.t >= 20.0
    assert run.position_error()[late].max() < 2e-5
    assert np.abs(run.heading[late]).max() < 1e-5


def test_lyapunov_non_increasing():
    # V = (e_x^2 + e_y^2)/2 + (1 - cos e_theta)/K_y, dV/dt = -K_x e_x^2 - v_r K_theta sin^2/K_y
    run = simulate(KanayamaTracker(KANAYAMA_1990), constant_circle(1.0, 1.0), (0.3, -0.2, 0.4), 5.0, dt=0.001)
    lyap = run.diag('lyapunov')
    assert lyap[0] > 0.05
    assert np.max(np.diff(lyap)) <= 1e-9
    assert lyap[-1] < 1e-12
