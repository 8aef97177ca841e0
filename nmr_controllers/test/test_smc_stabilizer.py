"""Seed 000 Sec. III.A point stabiliser: as published (fails) and the converging Aicardi law."""
import math

import numpy as np
import pytest

from closed_loop import simulate
from nmr_controllers.interface import law_class
from nmr_controllers.laws.smc_stabilizer import SmcStabilizer, SmcStabilizerGains, chained_coordinates
from nmr_msgs_util.types import ReferenceSample, RobotState

ORIGIN = ReferenceSample(0.0, 0.0, 0.0)
PUBLISHED = SmcStabilizerGains(variant='as_published')
EXACT = SmcStabilizerGains(goal_tolerance=0.0)  # the paper's law: converges to the point itself
STARTS = [(2.0, 1.0, 1.0), (-1.0, 1.0, 0.5), (0.0, 1.0, 0.0), (1.0, 0.0, 0.0),
          (-2.0, -2.0, -2.5), (0.5, 0.5, 3.0), (0.0, -1.0, 1.57)]


def test_registered():
    assert law_class('smc_stabilizer') is SmcStabilizer


def test_chained_form_matches_unicycle():
    # x0' = u0, x1' = x2 u0, x2' = u1 - x1 u0 (eq. 2), by finite differences
    dt, v, w = 1e-6, 0.7, -0.4
    pose = (0.3, -0.8, 0.6)
    sp = ReferenceSample(0.2, 0.1, 0.3)
    c0 = chained_coordinates(RobotState(*pose), sp)
    yaw = pose[2] + w * dt
    moved = (pose[0] + v * dt * math.cos(pose[2] + w * dt / 2), pose[1] + v * dt * math.sin(pose[2] + w * dt / 2), yaw)
    c1 = chained_coordinates(RobotState(*moved), sp)
    rates = [(b - a) / dt for a, b in zip(c0[:3], c1[:3])]
    assert rates == pytest.approx([w, c0[2] * w, v - c0[1] * w], abs=1e-5)


def test_as_published_point_value_by_hand():
    # robot (1, 0.5, 0.2), set-point origin: x0 = 0.2 (< eps = 0.5 -> beta = 0.2), u0 = -5*0.2 = -1
    # x1 = sin 0.2 - 0.5 cos 0.2 = -0.291364, x2 = cos 0.2 + 0.5 sin 0.2 = 1.079401
    # sigma = 6 (x1 + x2) = 4.728223 -> sat(sigma/0.5) = 1
    # u1 = (-6 * (-1) * 1.079401 - 6 * 1) / 6 = 0.079401
    out = SmcStabilizer(PUBLISHED).compute(0.0, RobotState(1.0, 0.5, 0.2), ORIGIN)
    assert out.diagnostics['x1'] == pytest.approx(-0.291364, abs=1e-6)
    assert out.diagnostics['sigma'] == pytest.approx(4.728223, abs=1e-5)
    assert out.command.omega == pytest.approx(-1.0)
    assert out.command.v == pytest.approx(0.079401, abs=1e-6)


def test_converging_point_value_by_hand():
    # robot (-1, -1, 0): e = sqrt 2, theta_g = atan2(1, 1) = pi/4, alpha = pi/4
    # v = gamma cos(pi/4) sqrt 2 = 1
    # omega = k alpha + gamma cos a sin a / a (a + h theta_g) = 3 pi/4 + (0.5/(pi/4)) (3 pi/4) = 2.356194 + 1.5
    out = SmcStabilizer().compute(0.0, RobotState(-1.0, -1.0, 0.0), ORIGIN)
    assert out.command.v == pytest.approx(1.0, abs=1e-12)
    assert out.command.omega == pytest.approx(3.856194, abs=1e-6)
    # set-point not at the origin: same relative geometry after a rigid motion
    sp = ReferenceSample(2.0, -1.0, math.pi / 2)
    out2 = SmcStabilizer().compute(0.0, RobotState(3.0, -2.0, math.pi / 2), sp)
    assert (out2.command.v, out2.command.omega) == pytest.approx((out.command.v, out.command.omega))


@pytest.mark.parametrize('start', STARTS)
def test_converging_reaches_set_point_from_any_pose(start):
    run = simulate(SmcStabilizer(EXACT), lambda t: ORIGIN, start, 20.0)
    assert run.position_error()[-1] < 1e-6
    assert abs(run.heading[-1]) < 1e-5
    lyap = run.diag('lyapunov')
    assert np.max(np.diff(lyap)) <= 1e-12  # V = (e^2 + alpha^2 + h theta_g^2)/2 non-increasing


def test_converging_from_nontrivial_set_point():
    sp = ReferenceSample(1.0, 2.0, -2.0)
    run = simulate(SmcStabilizer(EXACT), lambda t: sp, (-1.0, 0.0, 1.0), 20.0)
    assert run.position_error()[-1] < 1e-6 and abs(run.heading[-1]) < 1e-5


@pytest.mark.parametrize('start', STARTS)
def test_default_tolerance_stops_the_robot_near_the_goal(start):
    # goal_tolerance 1 cm by default: the robot comes to rest within it instead of
    # spinning at the goal, where theta_g = atan2(-y, -x) flips
    run = simulate(SmcStabilizer(), lambda t: ORIGIN, start, 20.0)
    assert run.position_error()[-1] < SmcStabilizerGains().goal_tolerance
    final = SmcStabilizer().compute(20.0, RobotState(run.x[-1], run.y[-1], run.yaw[-1]), ORIGIN)
    assert (final.command.v, final.command.omega) == (0.0, 0.0)


def test_as_published_smc_stabilizer_fails_to_reach_set_point():
    # x0 = theta -> 0, then u0 -> 0 and x1 freezes; measured final position errors (m) after 20 s:
    # (2,1,1): 3.03, (-1,1,0.5): 1.45, (0,1,0): 1.41, (-2,-2,-2.5): 0.78, (0.5,0.5,3): 0.57, (0,-1,1.57): 3.13
    finals = {}
    for start in STARTS:
        run = simulate(SmcStabilizer(PUBLISHED), lambda t: ORIGIN, start, 20.0)
        x1, x2 = run.diag('x1'), run.diag('x2')
        finals[start] = run.position_error()[-1]
        assert abs(run.heading[-1]) < 1e-6                        # theta does go to zero ...
        assert abs(x1[-1] - x1[-100]) < 1e-9                      # ... x1 is frozen ...
        assert x2[-1] == pytest.approx(-x1[-1], abs=1e-6)         # ... sigma = 6 (x1 + x2) = 0
    stuck = [s for s in STARTS if s != (1.0, 0.0, 0.0)]
    assert min(finals[s] for s in stuck) > 0.5
    assert finals[(2.0, 1.0, 1.0)] == pytest.approx(3.03, abs=0.02)
    # only the start with x1 = 0 (on the set-point's x axis, aligned) converges
    assert finals[(1.0, 0.0, 0.0)] < 1e-6
