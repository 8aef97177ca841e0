"""Seed 000 Sec. IV: high-gain observer + corrected SMC tracker (output feedback)."""
import math

import numpy as np
import pytest

from closed_loop import constant_circle, seed000_sine, simulate
from nmr_controllers.interface import law_class
from nmr_controllers.laws.hgo_smc import HgoSmcGains, HgoSmcTracker, observer_transition
from nmr_controllers.laws.smc_tracker import SmcTracker
from nmr_msgs_util.types import ReferenceSample, RobotState

NOISE = (0.005, 0.005)  # 5 mm, 0.005 rad white pose noise, seeded


def _expm_series(a, terms=60, squarings=10):
    m = a / 2 ** squarings
    result, term = np.eye(2), np.eye(2)
    for n in range(1, terms):
        term = term @ m / n
        result = result + term
    for _ in range(squarings):
        result = result @ result
    return result


def test_registered_pose_only():
    assert law_class('hgo_smc_tracker') is HgoSmcTracker
    assert HgoSmcTracker.measurement == 'pose'


@pytest.mark.parametrize('epsilon, dt', [(0.1, 0.01), (0.01, 0.01), (0.001, 0.01), (1.0, 0.05)])
def test_exact_discretisation(epsilon, dt):
    h = 6.0
    a_1, a_2 = h / epsilon, h / epsilon ** 2
    phi, gamma_prev, gamma_now, gamma_f = observer_transition(a_1, a_2, dt)
    a = np.array([[-a_1, 1.0], [-a_2, 0.0]])
    assert phi == pytest.approx(_expm_series(a * dt), abs=1e-9)
    # stable for any epsilon/dt: spectral radius < 1
    assert np.max(np.abs(np.linalg.eigvals(phi))) < 1.0
    # a constant measurement is a fixed point with zero rate: q = z, d = 0
    x = phi @ np.array([2.0, 0.0]) + (gamma_prev + gamma_now) * 2.0
    assert x == pytest.approx([2.0, 0.0], abs=1e-9)
    # a ramp z = r t with known model rate f = r is tracked exactly
    r = 0.7
    x = phi @ np.array([0.0, 0.0]) + gamma_prev * 0.0 + gamma_now * r * dt + gamma_f * r
    assert x == pytest.approx([r * dt, 0.0], abs=1e-9)


def test_first_call_is_corrected_smc_on_measurement_with_peaking_limit():
    # same point as test_corrected_point_value_by_hand: corrected SMC gives v = 0.996581,
    # omega = -4.206224; on the first call the observer equals the measurement, and the
    # warm-up limit 1.5 rad/s clips omega.
    law = HgoSmcTracker()
    out = law.compute(0.0, RobotState(0, 0, 0, v=123.0, omega=-45.0),  # v, omega must be ignored
                      ReferenceSample(-0.1, -0.2, -0.3, 1.0, 0.5, 0.2))
    assert out.command.v == pytest.approx(0.996581, abs=1e-5)
    assert out.command.omega == pytest.approx(-1.5)
    assert out.diagnostics['omega_unsaturated'] == pytest.approx(-4.206224, abs=1e-5)
    assert out.diagnostics['saturated'] == 1.0 and out.diagnostics['warmup'] == 1.0


def test_noise_free_tracking_matches_state_feedback():
    run = simulate(HgoSmcTracker(), seed000_sine(40.0), (2.0, 1.0, 1.0), 40.0)
    late = run.t >= 20.0
    assert run.position_error()[late].max() < 2e-5
    assert np.abs(run.heading[late]).max() < 1e-5
    # rate estimates converge to the true body velocities (robot executes the command)
    assert np.abs(run.diag('v_hat')[late] - run.v[late]).max() < 1e-3
    assert np.abs(run.diag('omega_hat')[late] - run.omega[late]).max() < 1e-3


def test_circle_seed000_scenario():
    run = simulate(HgoSmcTracker(), constant_circle(1.0, 1.0), (2.0, 1.0, 1.0), 20.0)
    assert run.position_error()[run.t >= 15.0].max() < 1e-5


def test_hgo_reduces_chatter_under_pose_noise():
    # corrected SMC fed the noisy pose directly (it needs no velocity) vs HGO-SMC, sine of eq. (25)
    ref = seed000_sine(40.0)
    direct = simulate(SmcTracker(), ref, (2.0, 1.0, 1.0), 40.0, pose_noise=NOISE, seed=1)
    hgo = simulate(HgoSmcTracker(), ref, (2.0, 1.0, 1.0), 40.0, pose_noise=NOISE, seed=1)
    tv_direct = direct.total_variation_per_second(10.0)
    tv_hgo = hgo.total_variation_per_second(10.0)
    # measured (eps = 0.1 s, h = 6): v 4.7 -> 1.1 m/s per s, omega 9.2 -> 2.3 rad/s per s (~4x)
    assert tv_direct[0] / tv_hgo[0] > 3.5
    assert tv_direct[1] / tv_hgo[1] > 3.5
    late = direct.t >= 10.0
    rms = lambda run: math.sqrt(np.mean(run.position_error()[late] ** 2))
    # RMS position error (true pose) is not worse: measured 1.17e-3 m (direct) vs 1.18e-3 m
    assert rms(hgo) < 1.1 * rms(direct)
    assert rms(hgo) < 2e-3


def test_peaking_saturation_during_warmup():
    gains = HgoSmcGains()
    run = simulate(HgoSmcTracker(gains), constant_circle(1.0, 1.0), (2.0, 1.0, 1.0), 2.0)
    warm = run.t < gains.warmup
    assert np.abs(run.v[warm]).max() <= gains.v_max_peaking + 1e-12
    assert np.abs(run.omega[warm]).max() <= gains.omega_max_peaking + 1e-12
    # the unsaturated command really exceeded the limits (saturation was active)
    assert np.abs(run.diag('v_unsaturated')[warm]).max() > 5.0
    assert np.all(run.diag('warmup')[~warm] == 0.0)


def test_divergence_guard_resets_observer():
    law = HgoSmcTracker()
    for k in range(100):
        out = law.compute(0.01 * k, RobotState(0.01 * k, 0.0, 0.0), ReferenceSample(0.01 * k, 0.0, 0.0, 1.0))
    assert out.diagnostics['observer_resets'] == 0.0
    # a 5 m jump of the measurement (relocalisation) -> reset, flagged, warm-up restarts
    out = law.compute(1.0, RobotState(6.0, 0.0, 0.0), ReferenceSample(1.0, 0.0, 0.0, 1.0))
    assert out.diagnostics['observer_reset'] == 1.0 and out.diagnostics['observer_resets'] == 1.0
    assert out.diagnostics['x_hat'] == 6.0 and out.diagnostics['warmup'] == 1.0
    assert abs(out.command.v) <= HgoSmcGains().v_max_peaking
    # non-finite measurement -> rejected, estimate and command stay finite, no reset
    out = law.compute(1.01, RobotState(float('nan'), 0.0, 0.0), ReferenceSample(1.01, 0.0, 0.0, 1.0))
    assert out.diagnostics['measurement_rejected'] == 1.0
    assert math.isfinite(out.command.v) and math.isfinite(out.command.omega)
    out = law.compute(1.02, RobotState(6.02, 0.0, 0.0), ReferenceSample(1.02, 0.0, 0.0, 1.0))
    assert out.diagnostics['measurement_rejected'] == 0.0 and out.diagnostics['observer_resets'] == 1.0
    # (the synthetic measurements ignore the commanded reversal -> model mismatch of 3 cm)
    assert out.diagnostics['x_hat'] == pytest.approx(6.02, abs=0.05)
    # a diverged (non-finite) estimate is re-initialised at the measurement and flagged
    law._d[0] = float('inf')
    out = law.compute(1.03, RobotState(6.03, 0.0, 0.0), ReferenceSample(1.03, 0.0, 0.0, 1.0))
    assert out.diagnostics['observer_reset'] == 1.0 and out.diagnostics['x_hat'] == 6.03
    assert out.diagnostics['d_x'] == 0.0


def test_small_epsilon_relative_to_dt_is_stable():
    gains = HgoSmcGains(epsilon=1e-4)  # epsilon << dt = 0.01: exact discretisation stays stable
    run = simulate(HgoSmcTracker(gains), seed000_sine(20.0), (2.0, 1.0, 1.0), 20.0,
                   pose_noise=NOISE, seed=2)
    assert run.diag('observer_resets')[-1] == 0.0
    assert run.position_error()[run.t >= 10.0].max() < 0.02
