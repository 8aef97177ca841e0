"""Seed 001 (geometric tracker vs Kanayama) on the pure cores: plant + reference + law.

Closed forms used (seed 001 eq. 13, 14, with the deadband perturbation of Sec. 7,
eps_v = -d_v sign(v_d), eps_omega = -d_omega sign(omega_d)):
  dx_ss = eps_v / K_x,  dz_ss = eps_omega / K_z,
  sin(dphi_ss) v_ref = omega_ref dx_ss        (eq. 14)
  dy_ss = (dz_ss - dphi_ss) / alpha            (v_ref > 0)
"""
import math

import pytest

from nmr_controllers.laws.geometric import GeometricGains, GeometricTracker
from nmr_controllers.laws.kanayama import KANAYAMA_1990, KanayamaTracker
from nmr_sim.core_loop import run_closed_loop
from nmr_sim.plant import DiffDrivePlant, params_from_preset
from nmr_sim.reference import make_reference


def plant(preset='ideal', pose=(0.0, 0.0, 0.0), **overrides):
    return DiffDrivePlant(params_from_preset(preset, **overrides), pose)


def circle(v, omega):
    return make_reference('circle', {'speed': v, 'yaw_rate': omega})


def steady(run, t0):
    m = run.after(t0)
    return run.along_track[m].mean(), run.lateral[m].mean(), run.heading[m].mean()


def test_sim1_ideal_line_initial_errors_vanish():
    # seed 001 sim 1: ideal MR, K_x = K_z = 5, alpha = 1, initial errors (0.04, -0.08, -0.02)
    # (robot frame; robot yaw -0.02 against a reference heading 0)
    line = make_reference('line', {'speed': 1.0})
    run = run_closed_loop(GeometricTracker(GeometricGains(k_x=5, k_z=5, alpha=1)),
                          plant('ideal', (0.04, -0.08, -0.02)), line, 12.0)
    assert run.position_error[0] == pytest.approx(math.hypot(0.04, 0.08), abs=2e-3)
    assert run.position_error[-1] < 1e-5
    assert abs(run.heading[-1]) < 1e-5
    # dx decays like exp(-K_x t) already while the reference stands (t < 2 s)
    assert abs(run.along_track[run.t.searchsorted(1.0)]) < 0.04 * math.exp(-5 * 1.0) * 1.5 + 1e-4


def test_sim1_lateral_error_converges_per_distance_not_time():
    # App. B: with dz -> 0, dy decays with covered distance; the same distance at
    # different speeds gives the same lateral error.
    lateral_at_2m = []
    for v in (0.25, 0.5, 1.0):
        line = make_reference('line', {'speed': v, 'ramp_start': 0.0, 'ramp_end': 0.0})
        run = run_closed_loop(GeometricTracker(), plant('ideal', (0.0, -0.1, 0.0)), line, 2.0 / v + 0.5)
        lateral_at_2m.append(abs(run.lateral[run.t.searchsorted(2.0 / v)]))
    # linearised App. B: d(dy)/dl = -alpha dy, so 2 m shrink dy by about e^-2 (a little
    # less, since dz is only driven to zero at the finite rate K_z)
    expected = 0.1 * math.exp(-2.0)
    assert all(0.9 * expected < e < 1.4 * expected for e in lateral_at_2m), lateral_at_2m
    assert max(lateral_at_2m) / min(lateral_at_2m) < 1.25


def test_sim2_line_deadband_gives_along_track_error_only():
    # sim 2: d_v = 0.05 on a line: dx_ss = -d_v / K_x = -0.01 m, no lateral/heading error
    run = run_closed_loop(GeometricTracker(), plant('ideal', deadband_linear=0.05),
                          make_reference('line', {'speed': 1.0}), 15.0)
    dx, dy, dphi = steady(run, 10.0)
    assert dx == pytest.approx(-0.05 / 5.0, abs=2e-4)
    assert abs(dy) < 1e-4 and abs(dphi) < 1e-4


@pytest.mark.parametrize('v', [1.0, 0.5, 0.25])
def test_sim3_circle_deadband_matches_eq14_closed_form(v):
    # sim 3: d_v = 0.07, d_omega = 0.05, K = 2, omega_ref = 1, v_ref in {1, 0.5, 0.25}
    k = 2.0
    run = run_closed_loop(GeometricTracker(GeometricGains(k_x=k, k_z=k)), plant('paper_deadband'),
                          circle(v, 1.0), 30.0)
    dx_ss, dz_ss = -0.07 / k, -0.05 / k
    dphi_ss = math.asin(1.0 * dx_ss / v)
    dy_ss = dz_ss - dphi_ss
    dx, dy, dphi = steady(run, 22.0)
    assert dx == pytest.approx(dx_ss, abs=1e-3)
    assert dphi == pytest.approx(dphi_ss, abs=2e-3)
    assert dy == pytest.approx(dy_ss, abs=2e-3)


def test_sim4_constant_radius_steady_state_independent_of_speed_but_kanayama_is_not():
    # sim 4: omega_ref = v_ref (radius 1 m): the geometric tracker's steady-state error
    # depends on the geometry only; Kanayama's grows as v_ref falls (App. C eq. 23)
    # Measured: geometric dy = 10.0 mm at every v; Kanayama (its own gains) 0.9 mm at
    # 1 m/s, -6.0 mm at 0.1 m/s.
    geometric, kanayama = [], []
    for v in (1.0, 0.5, 0.25, 0.1):
        for law, out in ((GeometricTracker(GeometricGains(k_x=2, k_z=2)), geometric),
                         (KanayamaTracker(KANAYAMA_1990), kanayama)):
            run = run_closed_loop(law, plant('paper_deadband'), circle(v, v), 60.0)
            out.append(run.lateral[run.after(50.0)].mean())
    assert max(geometric) - min(geometric) < 3e-4
    assert abs(kanayama[-1]) > 4.0 * abs(kanayama[0])
