"""Kinematic consistency of every reference: (a) pose derivative, (b) integrated
velocities reproduce the pose, (c) v_dot / omega_dot are the derivatives."""
import math

import numpy as np
import pytest

from nmr_sim.reference import Limits, make_reference
from nmr_sim.reference.file import FileParams, FileReference

H = 1e-3  # s, grid step for the numerical checks
WAYPOINTS = [[0, 0], [2, 0], [3, 1], [3, 3], [1, 4], [-1, 3]]

CASES = {
    'line': ('line', {}),
    'line_bounded_reverse': ('line', dict(speed=-0.8, length=5.0, yaw0=0.7)),
    'line_cosine': ('line', dict(speed=1.2, length=6.0, ramp_shape='cosine')),
    'circle_seed001': ('circle', {}),
    'circle_seed000_no_ramp': ('circle', dict(speed=1.0, yaw_rate=1.0, ramp_start=0.0, ramp_end=0.0)),
    'circle_cw': ('circle', dict(speed=0.6, yaw_rate=-0.4, x0=1.0, y0=-2.0, yaw0=2.0)),
    'sine': ('sine', {}),
    'sine_fast': ('sine', dict(v_amplitude=0.5, v_frequency=0.5, omega_frequency=0.8, omega_amplitude=0.5, horizon=20.0)),
    'mart': ('mart', {}),
    'mart_cw': ('mart', dict(direction='cw', yaw0=1.0, x0=3.0)),
    'setpoint': ('setpoint', dict(x=1.0, y=2.0, yaw=0.5)),
}


@pytest.fixture(scope='module')
def references(tmp_path_factory):
    refs = {key: make_reference(name, params) for key, (name, params) in CASES.items()}
    path = tmp_path_factory.mktemp('wp') / 'route.csv'
    path.write_text('x,y\n' + '\n'.join(f'{x},{y}' for x, y in WAYPOINTS) + '\n')
    refs['file'] = make_reference('file', dict(path=str(path), speed=0.8, accel=0.6))
    return refs


ALL = list(CASES) + ['file']


def grid(ref):
    end = max(ref.time_window(), 2 * H)
    n = int(round(min(end, 60.0) / H))
    n -= n % 2  # even number of intervals for Simpson
    return np.linspace(0.0, n * H, n + 1)


def smooth_mask(ref, t, s):
    """Samples away from points where a derivative is allowed to jump."""
    mask = np.ones(t.shape, bool)
    mask[:2] = mask[-2:] = False
    if isinstance(ref, FileReference):  # omega_dot jumps at interior waypoints
        knots_s = ref.arc_length(ref.spline.knots)
        dist, _, _ = ref.time_law(t)
        vmax = np.max(np.abs(s.v))
        for ks in knots_s[1:-1]:
            mask &= np.abs(dist - ks) > 3 * H * vmax
    return mask


@pytest.mark.parametrize('key', ALL)
def test_pose_derivative_matches_velocities(references, key):
    ref = references[key]
    t = grid(ref)
    s = ref.sample(t)
    c = slice(1, -1)
    dx = (s.x[2:] - s.x[:-2]) / (2 * H)
    dy = (s.y[2:] - s.y[:-2]) / (2 * H)
    dyaw = (s.yaw[2:] - s.yaw[:-2]) / (2 * H)
    tol = 2e-6
    if key == 'circle_seed000_no_ramp':  # v steps from 0 at t = 0 by design
        c, dx, dy, dyaw = slice(2, -1), dx[1:], dy[1:], dyaw[1:]
    assert np.max(np.abs(dx - s.v[c] * np.cos(s.yaw[c]))) < tol
    assert np.max(np.abs(dy - s.v[c] * np.sin(s.yaw[c]))) < tol
    # omega is only C1 across interior waypoints of the file reference
    mask = smooth_mask(ref, t, s)[c]
    assert np.max(np.abs(dyaw - s.omega[c])[mask], initial=0.0) < tol


def cumulative_simpson(f, h):
    """Integral from 0 to every even node (composite Simpson)."""
    pieces = h / 3 * (f[0:-2:2] + 4 * f[1:-1:2] + f[2::2])
    return np.concatenate([[0.0], np.cumsum(pieces)])


@pytest.mark.parametrize('key', ALL)
def test_integrated_velocities_reproduce_pose(references, key):
    ref = references[key]
    t = grid(ref)
    s = ref.sample(t)
    # yaw on every node: Simpson to even nodes, plus Simpson over [t - H, t]
    # (midpoint sampled from the reference) for the odd ones
    yaw = s.yaw[0] + cumulative_simpson(s.omega, H)
    yaw_full = np.empty_like(t)
    yaw_full[0::2] = yaw
    mid = ref.sample(t[1::2] - H / 2).omega
    yaw_full[1::2] = yaw[:-1] + H / 6 * (s.omega[0:-1:2] + 4 * mid + s.omega[1::2])
    x = s.x[0] + cumulative_simpson(s.v * np.cos(yaw_full), H)
    y = s.y[0] + cumulative_simpson(s.v * np.sin(yaw_full), H)
    tol = 1e-9 if key.startswith('sine') else 1e-7
    assert np.max(np.abs(yaw - s.yaw[0::2])) < tol
    assert np.max(np.hypot(x - s.x[0::2], y - s.y[0::2])) < tol


@pytest.mark.parametrize('key', ALL)
def test_rates_are_derivatives_of_velocities(references, key):
    ref = references[key]
    t = grid(ref)
    s = ref.sample(t)
    mask = smooth_mask(ref, t, s)[1:-1]
    dv = (s.v[2:] - s.v[:-2]) / (2 * H)
    dw = (s.omega[2:] - s.omega[:-2]) / (2 * H)
    # the cosine ramp is only C1: v_ddot jumps at the ramp ends -> O(H) error there
    tol = 5e-3 if key == 'line_cosine' else 2e-5
    assert mask.sum() > 0.9 * mask.size or key == 'setpoint'
    assert np.max(np.abs(dv - s.v_dot[1:-1])[mask], initial=0.0) < tol
    assert np.max(np.abs(dw - s.omega_dot[1:-1])[mask], initial=0.0) < tol
    assert np.max(np.abs(dv - s.v_dot[1:-1]), initial=0.0) < 10 * tol + (5e-3 if key == 'file' else 0.0)


@pytest.mark.parametrize('key', ALL)
def test_scalar_and_array_sampling_agree(references, key):
    ref = references[key]
    t = np.array([-1.0, 0.0, 0.37, 5.5, 12.25])
    arr = ref.sample(t)
    for i, ti in enumerate(t):
        one = ref.sample(float(ti))
        assert isinstance(one.x, float) and isinstance(one.omega_dot, float)
        for name in ('x', 'y', 'yaw', 'v', 'omega', 'v_dot', 'omega_dot'):
            assert getattr(arr, name).shape == t.shape
            assert getattr(one, name) == pytest.approx(getattr(arr, name)[i], abs=1e-12)


@pytest.mark.parametrize('key', ALL)
def test_rest_before_start_and_hold_after_end(references, key):
    ref = references[key]
    before, start = ref.sample(-3.0), ref.sample(0.0)
    assert (before.x, before.y, before.yaw) == pytest.approx((start.x, start.y, start.yaw))
    assert (before.v, before.omega, before.v_dot, before.omega_dot) == (0.0, 0.0, 0.0, 0.0)
    if ref.bounded:
        end, after = ref.sample(ref.duration), ref.sample(ref.duration + 7.0)
        assert (after.x, after.y, after.yaw) == pytest.approx((end.x, end.y, end.yaw))
        assert (after.v, after.omega, after.v_dot, after.omega_dot) == (0.0, 0.0, 0.0, 0.0)
        assert abs(end.v) < 1e-9 and abs(end.omega) < 1e-9


@pytest.mark.parametrize('key', ALL)
def test_path_covers_window(references, key):
    ref = references[key]
    p = ref.path(0.1)
    assert np.ndim(p.x) == 1 and p.x.size >= 1
    assert np.all(np.isfinite(p.x)) and np.all(np.isfinite(p.yaw))
