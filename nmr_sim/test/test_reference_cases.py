"""MART facts, waypoint-file errors, feasibility errors, scheduling, registry."""
import dataclasses
import math

import numpy as np
import pytest

from nmr_sim.reference import (REFERENCES, InfeasibleReference, Limits, Scheduled,
                               make_reference)
from nmr_sim.reference.file import WaypointError


# ---------------------------------------------------------------- MART (seed 001 Sec. 9)
@pytest.fixture(scope='module')
def mart_samples():
    ref = make_reference('mart', {})
    t = np.linspace(0.0, ref.duration, 60001)
    return ref, t, ref.sample(t)


def test_mart_facts(mart_samples):
    ref, t, s = mart_samples
    assert ref.duration == 30.0
    length = np.sum(np.hypot(np.diff(s.x), np.diff(s.y)))
    assert length == pytest.approx(12.0, abs=0.5)
    dist = np.hypot(s.x - s.x[0], s.y - s.y[0])
    i = int(np.argmax(dist))
    assert dist[i] == pytest.approx(4.0, abs=0.25)
    assert t[i] == pytest.approx(13.0, abs=0.5)
    assert s.v[0] == 0.0 and abs(s.v[-1]) < 1e-12
    assert abs(s.v_dot[0]) < 1e-12 and abs(s.v_dot[-1]) < 1e-12
    assert math.hypot(s.x[-1] - s.x[0], s.y[-1] - s.y[0]) < 1e-3
    assert s.yaw[-1] - s.yaw[0] == pytest.approx(2 * math.pi, abs=1e-9)
    moving = s.v > 1e-3
    curvature = np.abs(s.omega[moving] / s.v[moving])
    assert curvature.max() < 1.0  # radius of curvature > 1 m everywhere
    assert np.all(s.v >= 0.0) and s.v.max() < 1.0


def test_mart_loops_with_continuous_pose(mart_samples):
    ref, _, _ = mart_samples
    looped = Scheduled(ref, start_time=1.0, loop=True)
    assert math.isinf(looped.duration)
    a, b = looped.sample(1.0 + 5.0), looped.sample(1.0 + 2 * 30.0 + 5.0)
    assert (b.x, b.y, b.v, b.omega) == pytest.approx((a.x, a.y, a.v, a.omega), abs=1e-9)
    assert b.yaw - a.yaw == pytest.approx(4 * math.pi, abs=1e-9)
    t = np.linspace(25.0, 40.0, 15001)  # across the lap boundary at t = 31 s
    s = looped.sample(t)
    assert np.max(np.abs(np.diff(s.x))) < 1e-3 and np.max(np.abs(np.diff(s.yaw))) < 1e-3


# ---------------------------------------------------------------- scheduling
def test_start_offset_rests_then_runs():
    line = make_reference('line', dict(speed=1.0, length=3.0, ramp_start=0.0, ramp_end=1.0))
    late = Scheduled(line, start_time=5.0)
    assert late.duration == pytest.approx(5.0 + line.duration)
    t = np.array([0.0, 4.99, 5.0, 6.3, 100.0])
    s = late.sample(t)
    assert np.all(s.x[:3] == 0.0) and np.all(s.v[:3] == 0.0)
    assert s.x[3] == pytest.approx(line.sample(1.3).x)
    assert s.v[3] == pytest.approx(line.sample(1.3).v)
    assert s.x[4] == pytest.approx(3.0, abs=1e-12) and s.v[4] == 0.0


def test_bounded_line_holds_final_pose():
    line = make_reference('line', dict(speed=0.5, length=2.0, yaw0=math.pi / 2))
    end = line.sample(line.duration + 10.0)
    assert (end.x, end.y) == pytest.approx((0.0, 2.0), abs=1e-12)
    assert (end.v, end.v_dot) == (0.0, 0.0)


def test_looping_an_open_or_unbounded_reference_is_an_error():
    with pytest.raises(ValueError, match='final pose differs'):
        Scheduled(make_reference('line', dict(length=2.0)), loop=True)
    with pytest.raises(ValueError, match='unbounded'):
        Scheduled(make_reference('circle', {}), loop=True)


# ---------------------------------------------------------------- feasibility
@pytest.mark.parametrize('name, params, limits, needle', [
    ('line', dict(speed=1.5), Limits(max_speed=1.0), 'max_speed'),
    ('line', dict(speed=1.0, ramp_start=2.0, ramp_end=2.5), Limits(), 'max_accel'),
    ('line', dict(speed=1.0, ramp_end=0.0, ramp_start=0.0, length=3.0), Limits(), 'max_accel'),
    ('circle', dict(speed=2.0, yaw_rate=2.5), Limits(max_yaw_rate=2.0), 'max_yaw_rate'),
    ('circle', dict(speed=0.1, yaw_rate=2.0), Limits(), 'max_curvature'),
    ('sine', dict(horizon=400.0), Limits(), 'max_curvature'),
])
def test_infeasible_request_names_limit_value_and_time(name, params, limits, needle):
    with pytest.raises(InfeasibleReference, match=needle) as info:
        make_reference(name, params, limits)
    assert ' at t = ' in str(info.value) and 'exceeds' in str(info.value)


def test_infeasible_accel_reports_time_inside_ramp():
    with pytest.raises(InfeasibleReference) as info:
        make_reference('line', dict(speed=1.0, ramp_start=2.0, ramp_end=2.5))
    t = float(str(info.value).split(' at t = ')[1].split()[0])
    assert 2.0 < t < 2.5
    assert 'tangential acceleration |v_dot| = 3.75' in str(info.value)  # 1.875 * speed / width


# ---------------------------------------------------------------- file input
def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def test_file_yaml_formats_and_waypoints_reached(tmp_path):
    a = make_reference('file', dict(path=write(tmp_path, 'a.yaml', '- [0, 0]\n- [3, 0]\n- [4, 2]\n')))
    b = make_reference('file', dict(path=write(tmp_path, 'b.yml',
                                               'waypoints:\n- {x: 0, y: 0}\n- {x: 3, y: 0}\n- {x: 4, y: 2}\n')))
    c = make_reference('file', dict(path=write(tmp_path, 'c.csv', '0,0\n3,0\n4,2\n')))
    for ref in (a, b, c):
        start, end = ref.sample(0.0), ref.sample(ref.duration)
        assert (start.x, start.y, start.v) == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
        assert (end.x, end.y, end.v) == pytest.approx((4.0, 2.0, 0.0), abs=1e-9)
    s = a.sample(np.linspace(0.0, a.duration, 20001))
    assert np.min(np.hypot(s.x - 3.0, s.y - 0.0)) < 1e-3  # passes through the middle waypoint
    assert np.max(s.v) <= 0.5 + 1e-9 and np.max(np.abs(s.v_dot)) <= 0.5 + 1e-9
    assert np.max(np.abs(s.v * s.omega)) <= 0.5 + 1e-9


def test_file_speed_profile_respects_limits(tmp_path):
    path = write(tmp_path, 'zig.csv', 'x,y\n' + '\n'.join(f'{i},{(i % 2) * 0.8}' for i in range(8)))
    limits = Limits(max_speed=0.7, max_accel=0.4, max_yaw_rate=0.9)
    ref = make_reference('file', dict(path=path, speed=1.5, accel=1.0, lateral_accel=0.3), limits)
    s = ref.sample(np.linspace(0.0, ref.duration, 40001))
    assert np.max(np.abs(s.v)) <= 0.7 + 1e-9
    assert np.max(np.abs(s.v_dot)) <= 0.4 + 1e-9
    assert np.max(np.abs(s.omega)) <= 0.9 + 1e-9
    assert np.max(np.abs(s.v * s.omega)) <= 0.3 + 1e-9
    assert np.min(s.v) >= -1e-12


@pytest.mark.parametrize('name, text, needle', [
    ('few.csv', 'x,y\n1,2\n', 'need at least 2 waypoints, got 1'),
    ('empty.yaml', '', 'need at least 2 waypoints, got 0'),
    ('nan.csv', 'x,y\n0,0\n1,nan\n2,0\n', 'waypoint 1 has a non-finite value'),
    ('inf.yaml', '- [0, 0]\n- [1, .inf]\n', 'waypoint 1 has a non-finite value'),
    ('dup.csv', '0,0\n1,0\n1,0\n2,1\n', 'waypoints 1 and 2 are duplicates'),
    ('text.csv', 'x,y\n0,0\n1,abc\n', "data row 2: 'abc' is not a number"),
    ('bad.yaml', '- [0, 0\n', 'cannot read as yaml'),
    ('map.yaml', 'a: 1\n', 'expected a list'),
    ('route.json', '[[0, 0], [1, 1]]', 'unknown waypoint file extension'),
])
def test_file_errors_are_clear(tmp_path, name, text, needle):
    with pytest.raises(WaypointError, match=needle) as info:
        make_reference('file', dict(path=write(tmp_path, name, text)))
    assert '\n' not in str(info.value)


def test_missing_file(tmp_path):
    with pytest.raises(WaypointError, match='waypoint file not found'):
        make_reference('file', dict(path=str(tmp_path / 'nope.csv')))


def test_infeasible_corner_names_waypoint(tmp_path):
    path = write(tmp_path, 'sharp.csv', '0,0\n2,0\n2.05,0.05\n2,0.1\n0,0.1\n')
    with pytest.raises(InfeasibleReference, match=r'corner at waypoint [123] .*exceeds max_curvature'):
        make_reference('file', dict(path=path))
    ok = make_reference('file', dict(path=path), Limits(max_curvature=200.0))
    assert ok.duration > 0


# ---------------------------------------------------------------- registry
def test_registry_errors():
    with pytest.raises(ValueError, match=r"unknown reference 'spiral'.*'circle'"):
        make_reference('spiral', {})
    with pytest.raises(ValueError, match=r"unknown parameter\(s\) \['radius'\]"):
        make_reference('circle', dict(radius=2.0))
    with pytest.raises(ValueError, match='speed'):
        make_reference('line', dict(speed=50.0))  # outside the declared range


@pytest.mark.parametrize('name', sorted(REFERENCES))
def test_params_are_ros_parameter_friendly(name):
    params_cls, _ = REFERENCES[name]
    for f in dataclasses.fields(params_cls):
        assert isinstance(f.default, (float, str)), f.name
        assert f.metadata.get('description'), f.name
        assert 'unit' in f.metadata, f.name
        if isinstance(f.default, float):
            assert f.metadata['low'] <= f.default <= f.metadata['high']
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(params_cls(), dataclasses.fields(params_cls)[0].name, 1.0)


def test_make_reference_accepts_dataclass_and_defaults():
    params_cls, _ = REFERENCES['circle']
    ref = make_reference('circle', params_cls(speed=0.5, yaw_rate=0.25))
    s = ref.sample(100.0)
    assert math.hypot(s.x - 0.0, s.y - 2.0) == pytest.approx(2.0, abs=1e-12)  # radius v/omega
    assert make_reference('setpoint').sample(3.0).v == 0.0
