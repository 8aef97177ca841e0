"""trajectory:=path_topic on the core: hold without a path, the file trajectory's profile,
and a replacement that starts from the current reference state (no rclpy)."""
from __future__ import annotations

import numpy as np
import pytest

from nmr_sim.reference import InfeasibleReference, Limits, make_reference
from nmr_sim.reference.file import FileParams, FileReference

PATH = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 1.0], [3.0, 1.0]])


def test_holds_until_a_path_then_follows_it_as_the_file_trajectory():
    ref = make_reference('path_topic', {'x0': 0.5, 'yaw0': 0.2})
    held = ref.sample(np.array([0.0, 5.0]))
    assert not ref.has_path and np.allclose(held.x, 0.5) and np.allclose(held.yaw, 0.2) and np.all(held.v == 0)
    ref = make_reference('path_topic', {})
    length, duration = ref.replace(PATH, 1.0)
    same = FileReference(FileParams(), Limits(), points=PATH)  # from rest at the first point: the file trajectory
    assert (length, duration) == pytest.approx((same.length, same.duration), rel=1e-12)
    t = np.linspace(0.0, duration, 500)
    got, want = ref.sample(1.0 + t), same.sample(t)
    for field in ('x', 'y', 'yaw', 'v', 'omega', 'v_dot'):
        assert np.allclose(getattr(got, field), getattr(want, field), atol=1e-9), field
    assert np.all(ref.sample(np.array([0.0, 0.99])).v == 0)  # held before it came


def test_a_new_path_starts_from_the_current_state_and_ends_at_rest_on_its_last_point():
    ref = make_reference('path_topic', {'speed': 0.5})
    _, d1 = ref.replace(PATH, 0.0)
    t0 = 0.5 * d1
    now = ref.sample(t0)
    assert now.v > 0.3
    goal = np.array([now.x + 1.0, now.y + 3.0])
    _, d2 = ref.replace(np.array([[now.x + 1.0, now.y + 1.5], goal]), t0)
    t = np.arange(t0 - 1.0, t0 + d2 + 1.0, 0.001)
    s = ref.sample(t)
    dt = 0.001
    # continuous: no step larger than the fastest motion allows, in pose, heading and speed
    assert np.abs(np.diff(s.x)).max() < 0.5 * dt * 1.01 and np.abs(np.diff(s.y)).max() < 0.5 * dt * 1.01
    assert np.abs(np.diff(s.yaw)).max() < 3.0 * dt * 1.01  # max_yaw_rate
    assert np.abs(np.diff(s.v)).max() < 0.5 * dt * 1.01  # accel
    assert np.abs(s.v).max() <= 0.5 * (1 + 1e-9) and np.abs(s.v_dot).max() <= 0.5 * (1 + 1e-9)
    assert np.abs(s.v * s.omega).max() <= 0.5 * (1 + 1e-6)  # lateral_accel
    end = ref.sample(t0 + d2 + 0.5)
    assert (end.x, end.y, end.v) == pytest.approx((goal[0], goal[1], 0.0), abs=1e-9)


def test_a_path_the_limits_refuse_leaves_the_current_one():
    ref = make_reference('path_topic', {}, Limits(max_curvature=1.0))
    _, d1 = ref.replace(PATH * 3.0, 0.0)
    before = ref.sample(np.linspace(0, d1, 50))
    with pytest.raises(InfeasibleReference):
        ref.replace(np.array([[0.0, 0.0], [0.3, 0.3], [0.0, 0.6]]), 1.0)  # a hairpin
    after = ref.sample(np.linspace(0, d1, 50))
    assert np.array_equal(before.x, after.x) and np.array_equal(before.y, after.y)
