"""Closed-form and property tests of the DiffDrivePlant core."""
import math

import numpy as np
import pytest

from nmr_msgs_util.geometry import wrap_angle
from nmr_msgs_util.types import VelocityCommand
from nmr_sim.plant import DiffDrivePlant, PlantParams, PlantState, params_from_preset

FIELDS = ('time', 'x', 'y', 'yaw', 'v', 'omega', 'odom_x', 'odom_y', 'odom_yaw', 'odom_v', 'odom_omega')


def run(plant, command, duration, dt):
    steps = int(round(duration / dt))
    for _ in range(steps):
        plant.step(command, dt)
    return plant.state


def trajectory(plant, commands, dt, measure=False):
    rows = []
    for command in commands:
        plant.step(command, dt)
        s = plant.state
        row = [getattr(s, f) for f in FIELDS] + list(s.wheel_position + s.wheel_velocity + s.wheel_effort)
        if measure:
            row += list(plant.measure_pose())
        rows.append(row)
    return np.array(rows)


def varied_commands(n=300):
    t = np.arange(n) * 0.01
    return [VelocityCommand(float(0.6 * math.sin(0.7 * ti) + 0.2), float(1.2 * math.cos(1.3 * ti)))
            for ti in t]


def circle(x0, y0, yaw0, v, omega, t):
    return (x0 + v / omega * (math.sin(yaw0 + omega * t) - math.sin(yaw0)),
            y0 - v / omega * (math.cos(yaw0 + omega * t) - math.cos(yaw0)),
            float(wrap_angle(yaw0 + omega * t)))


# ------------------------------------------------------------------ ideal
@pytest.mark.parametrize('dt, max_substep', [(0.01, 0.001), (0.0137, 0.001), (0.1, 0.003), (0.05, 0.1)])
@pytest.mark.parametrize('fast_path', [True, False])
def test_ideal_constant_turn_is_exact_circle(dt, max_substep, fast_path):
    plant = DiffDrivePlant(params_from_preset('ideal', max_substep=max_substep), initial_pose=(1.0, -2.0, 2.5))
    plant._fast_path = fast_path
    v, omega = 0.8, -1.3
    steps = int(round(3.0 / dt))
    state = run(plant, VelocityCommand(v, omega), steps * dt, dt)
    t = steps * dt
    x, y, yaw = circle(1.0, -2.0, 2.5, v, omega, t)
    assert state.time == pytest.approx(t, abs=1e-12)
    assert (state.x, state.y) == pytest.approx((x, y), abs=1e-9)
    assert wrap_angle(state.yaw - yaw) == pytest.approx(0.0, abs=1e-9)
    assert (state.v, state.omega) == pytest.approx((v, omega), abs=1e-12)
    assert (state.odom_x, state.odom_y, state.odom_yaw) == (state.x, state.y, state.yaw)


@pytest.mark.parametrize('fast_path', [True, False])
def test_ideal_straight_line_is_exact(fast_path):
    plant = DiffDrivePlant(PlantParams(), initial_pose=(0.5, 0.25, -0.7))
    plant._fast_path = fast_path
    state = run(plant, VelocityCommand(-0.4, 0.0), 2.5, 0.02)
    assert (state.x, state.y) == pytest.approx((0.5 - 0.4 * 2.5 * math.cos(-0.7),
                                                0.25 - 0.4 * 2.5 * math.sin(-0.7)), abs=1e-9)
    assert state.yaw == pytest.approx(-0.7, abs=1e-12)
    # wheel angles are the integrated wheel speeds
    assert state.wheel_position == pytest.approx((-0.4 / 0.1 * 2.5, -0.4 / 0.1 * 2.5), abs=1e-9)
    assert state.wheel_effort == (0.0, 0.0)


def test_yaw_is_wrapped():
    plant = DiffDrivePlant(PlantParams(), initial_pose=(0.0, 0.0, 3.0))
    for _ in range(1000):
        plant.step(VelocityCommand(0.0, 2.0), 0.01)
        assert -math.pi <= plant.state.yaw < math.pi
        assert -math.pi <= plant.state.odom_yaw < math.pi
    assert plant.state.yaw == pytest.approx(float(wrap_angle(23.0)), abs=1e-9)
    assert (plant.state.x, plant.state.y) == pytest.approx((0.0, 0.0), abs=1e-12)


def test_initial_yaw_is_wrapped():
    plant = DiffDrivePlant(PlantParams(), initial_pose=(0.0, 0.0, 7.0))
    assert plant.state.yaw == pytest.approx(7.0 - 2 * math.pi)


# --------------------------------------------------------------- deadband
@pytest.mark.parametrize('v_d, omega_d, v_ss, omega_ss', [
    (0.5, 1.0, 0.43, 0.95), (-0.5, -1.0, -0.43, -0.95), (0.5, -1.0, 0.43, -0.95),
    (0.07, 0.05, 0.0, 0.0), (-0.05, 0.03, 0.0, 0.0), (0.2, 0.0, 0.13, 0.0)])
def test_paper_deadband_steady_state(v_d, omega_d, v_ss, omega_ss):
    plant = DiffDrivePlant(params_from_preset('paper_deadband'), initial_pose=(0.0, 0.0, 0.3))
    state = run(plant, VelocityCommand(v_d, omega_d), 2.0, 0.01)
    assert state.v == pytest.approx(v_ss, abs=1e-12)
    assert state.omega == pytest.approx(omega_ss, abs=1e-12)
    if omega_ss != 0.0:
        x, y, yaw = circle(0.0, 0.0, 0.3, v_ss, omega_ss, 2.0)
    else:
        x, y, yaw = v_ss * 2.0 * math.cos(0.3), v_ss * 2.0 * math.sin(0.3), 0.3
    assert (state.x, state.y) == pytest.approx((x, y), abs=1e-9)
    assert wrap_angle(state.yaw - yaw) == pytest.approx(0.0, abs=1e-9)


# -------------------------------------------------------- first-order lag
@pytest.mark.parametrize('dt', [0.01, 0.0137])
def test_first_order_lag_step_response(dt):
    tau = 0.1
    params = PlantParams(velocity_time_constant=tau)
    linear = DiffDrivePlant(params)
    turning = DiffDrivePlant(params)
    t = 0.0
    for _ in range(int(1.0 / dt)):
        linear.step(VelocityCommand(0.5, 0.0), dt)
        turning.step(VelocityCommand(0.0, -1.5), dt)
        t += dt
        decay = math.exp(-t / tau)
        s = linear.state
        assert s.v == pytest.approx(0.5 * (1 - decay), abs=1e-9)
        assert s.omega == pytest.approx(0.0, abs=1e-12)
        # exact mean speed per substep -> exact distance
        assert s.x == pytest.approx(0.5 * (t - tau * (1 - decay)), abs=1e-9)
        assert s.y == pytest.approx(0.0, abs=1e-12)
        r = turning.state
        assert r.omega == pytest.approx(-1.5 * (1 - decay), abs=1e-9)
        assert r.yaw == pytest.approx(-1.5 * (t - tau * (1 - decay)), abs=1e-9)
        assert s.wheel_effort[0] == pytest.approx(params.wheel_inertia / tau * (5.0 - s.wheel_velocity[0]), rel=1e-9)


def test_first_order_friction_steady_state_and_stiction():
    tau, inertia, coulomb, viscous = 0.1, 0.05, 0.02, 0.01
    params = PlantParams(velocity_time_constant=tau, wheel_inertia=inertia,
                         coulomb_friction=coulomb, viscous_friction=viscous)
    plant = DiffDrivePlant(params)
    state = run(plant, VelocityCommand(0.5, 0.0), 5.0, 0.01)
    w_ss = (5.0 - tau * coulomb / inertia) / (1 + tau * viscous / inertia)
    assert state.wheel_velocity == pytest.approx((w_ss, w_ss), abs=1e-9)
    assert state.v == pytest.approx(0.1 * w_ss, abs=1e-10)
    assert state.v < 0.5 - 0.01   # friction costs speed in first_order mode
    # below the breakaway setpoint tau*coulomb/J = 0.04 rad/s the wheels never move
    stuck = DiffDrivePlant(params)
    state = run(stuck, VelocityCommand(0.0039, 0.0), 1.0, 0.01)
    assert state.wheel_velocity == (0.0, 0.0) and state.x == 0.0
    # released, a moving wheel stops exactly (no chatter around zero)
    run(plant, VelocityCommand(0.0, 0.0), 2.0, 0.01)
    assert plant.state.wheel_velocity == (0.0, 0.0)


# ------------------------------------------------------------------ PI loop
def pi_params(**overrides):
    base = dict(inner_loop='pi', wheel_inertia=0.05, pi_kp=0.25, pi_ki=1.25, max_torque=1.0,
                coulomb_friction=0.1, viscous_friction=0.0)
    base.update(overrides)
    return PlantParams(**base)


def test_pi_torque_saturation_gives_exact_ramp_then_integral_removes_friction_loss():
    plant = DiffDrivePlant(pi_params())
    for k in range(5):
        plant.step(VelocityCommand(0.5, 0.0), 0.01)
        s = plant.state
        assert s.wheel_effort == (1.0, 1.0)   # saturated
        # J dw/dt = max_torque - coulomb
        assert s.wheel_velocity[0] == pytest.approx((1.0 - 0.1) / 0.05 * 0.01 * (k + 1), abs=1e-9)
    state = run(plant, VelocityCommand(0.5, 0.0), 8.0, 0.01)
    assert state.v == pytest.approx(0.5, abs=1e-4)
    assert state.wheel_effort[0] == pytest.approx(0.1, abs=1e-3)   # holds Coulomb friction
    assert max(abs(e) for e in state.wheel_effort) <= 1.0


def test_pi_stiction_breakaway_time():
    # w_sp = 0.1 rad/s: Kp e = 0.025 < coulomb 0.1; breakaway when Ki e t = 0.075 -> t = 0.6 s
    plant = DiffDrivePlant(pi_params(max_torque=0.0))
    run(plant, VelocityCommand(0.01, 0.0), 0.59, 0.01)
    assert plant.state.wheel_velocity == (0.0, 0.0)
    run(plant, VelocityCommand(0.01, 0.0), 0.03, 0.01)
    assert plant.state.wheel_velocity[0] > 0.0


def test_pi_reversal_through_zero():
    plant = DiffDrivePlant(pi_params(viscous_friction=0.01))
    run(plant, VelocityCommand(0.5, 0.3), 3.0, 0.01)
    state = run(plant, VelocityCommand(-0.5, -0.3), 8.0, 0.01)
    assert all(math.isfinite(value) for value in (state.x, state.y, state.yaw))
    assert (state.v, state.omega) == pytest.approx((-0.5, -0.3), abs=1e-3)


# -------------------------------------------------------------- saturation
@pytest.mark.parametrize('mode, command, expected', [
    ('scale', (2.0, 0.0), (1.0, 0.0)), ('clip', (2.0, 0.0), (1.0, 0.0)),
    ('scale', (0.0, 10.0), (0.0, 4.0)), ('scale', (0.0, -10.0), (0.0, -4.0)),
    ('scale', (1.5, 2.0), (0.75, 1.0)), ('clip', (1.5, 2.0), (1.0, 0.0)),
    ('scale', (-1.5, 2.0), (-0.75, 1.0)), ('clip', (-1.5, 2.0), (-1.0, 0.0)),
    ('scale', (0.5, 1.0), (0.5, 1.0))])
def test_wheel_speed_limit(mode, command, expected):
    plant = DiffDrivePlant(PlantParams(max_wheel_speed=10.0, wheel_limit_mode=mode))
    state = run(plant, VelocityCommand(*command), 0.1, 0.01)
    assert (state.v, state.omega) == pytest.approx(expected, abs=1e-12)
    assert max(abs(w) for w in state.wheel_velocity) <= 10.0 + 1e-12
    if mode == 'scale' and command[0] != 0.0:
        assert state.omega / state.v == pytest.approx(command[1] / command[0])


def test_accel_limit_ramp():
    plant = DiffDrivePlant(PlantParams(accel_limit_v=0.5, accel_limit_omega=2.0))
    t = 0.0
    for _ in range(300):
        plant.step(VelocityCommand(1.0, 1.0), 0.01)
        t += 0.01
        s = plant.state
        assert s.v == pytest.approx(min(0.5 * t, 1.0), abs=1e-9)
        assert s.omega == pytest.approx(min(2.0 * t, 1.0), abs=1e-9)
    # straight ramp: x = a t^2 / 2 exactly
    straight = DiffDrivePlant(PlantParams(accel_limit_v=0.5))
    state = run(straight, VelocityCommand(1.0, 0.0), 1.5, 0.01)
    assert state.x == pytest.approx(0.25 * 1.5 ** 2, abs=1e-9)
    state = run(straight, VelocityCommand(1.0, 0.0), 1.5, 0.01)   # ramp ends at t = 2
    assert state.x == pytest.approx(1.0 + 1.0, abs=1e-9)
    # braking is limited too
    state = run(straight, VelocityCommand(0.0, 0.0), 1.0, 0.01)
    assert state.v == pytest.approx(0.5, abs=1e-9)


# ----------------------------------------------------- determinism, noise
def test_same_seed_is_bit_identical_and_seeds_differ():
    commands = varied_commands()
    a = trajectory(DiffDrivePlant(params_from_preset('harsh'), seed=5), commands, 0.01, measure=True)
    b = trajectory(DiffDrivePlant(params_from_preset('harsh'), seed=5), commands, 0.01, measure=True)
    c = trajectory(DiffDrivePlant(params_from_preset('harsh'), seed=6), commands, 0.01, measure=True)
    assert np.array_equal(a, b)
    assert not np.allclose(a[:, 1:3], c[:, 1:3], atol=1e-6)      # process noise differs
    assert not np.allclose(a[:, -3:], c[:, -3:], atol=1e-6)      # measurement noise differs
    plant = DiffDrivePlant(params_from_preset('harsh'), seed=5)
    trajectory(plant, commands[:50], 0.01)
    plant.reset()
    assert np.array_equal(trajectory(plant, commands, 0.01, measure=True), a)


def test_measure_pose_does_not_change_the_truth():
    commands = varied_commands(200)
    a = trajectory(DiffDrivePlant(params_from_preset('mart_like'), seed=2), commands, 0.01, measure=True)
    b = trajectory(DiffDrivePlant(params_from_preset('mart_like'), seed=2), commands, 0.01)
    assert np.array_equal(a[:, :b.shape[1]], b)


def test_measure_pose_statistics():
    plant = DiffDrivePlant(PlantParams(pose_noise_position=0.05, pose_noise_yaw=0.02),
                           initial_pose=(1.0, 2.0, 3.1), seed=9)
    samples = np.array([plant.measure_pose() for _ in range(4000)])
    assert np.std(samples[:, 0]) == pytest.approx(0.05, rel=0.05)
    assert np.std(samples[:, 1]) == pytest.approx(0.05, rel=0.05)
    assert abs(np.mean(samples[:, 0]) - 1.0) < 0.005
    yaw_error = wrap_angle(samples[:, 2] - 3.1)
    assert np.std(yaw_error) == pytest.approx(0.02, rel=0.05)
    assert np.all(samples[:, 2] >= -np.pi) and np.all(samples[:, 2] < np.pi)
    assert not (samples[:, 2] < 0).all()   # wraps, so some samples are negative, some positive
    assert (samples[:, 2] < 0).any()
    # noise-free plant returns the truth
    exact = DiffDrivePlant(PlantParams(), initial_pose=(1.0, 2.0, 3.0))
    assert exact.measure_pose() == (1.0, 2.0, 3.0)


def test_wheel_noise_is_stationary_with_given_std():
    plant = DiffDrivePlant(PlantParams(wheel_speed_noise=0.3, wheel_noise_correlation_time=0.02), seed=4)
    speeds = []
    for _ in range(2000):
        plant.step(VelocityCommand(0.0, 0.0), 0.01)
        speeds.append(plant.state.wheel_velocity)
    speeds = np.array(speeds)
    assert np.std(speeds) == pytest.approx(0.3, rel=0.15)
    assert abs(np.mean(speeds)) < 0.05


# ---------------------------------------------------------------- odometry
def test_odometry_equals_truth_without_slip_or_calibration_error():
    params = params_from_preset('harsh', slip_left=0.0, slip_right=0.0, odom_scale_error=0.0, odom_track_error=0.0)
    data = trajectory(DiffDrivePlant(params, seed=3), varied_commands(), 0.01)
    np.testing.assert_array_equal(data[:, 1:6], data[:, 6:11])   # bit-identical, noise and PI on
    assert np.ptp(data[:, 1]) > 0.1


def test_equal_slip_overestimates_distance():
    plant = DiffDrivePlant(PlantParams(slip_left=0.1, slip_right=0.1))
    state = run(plant, VelocityCommand(0.5, 0.0), 2.0, 0.01)
    assert state.x == pytest.approx(0.9 * 1.0, abs=1e-9)
    assert state.odom_x == pytest.approx(1.0, abs=1e-9)
    assert state.v == pytest.approx(0.45) and state.odom_v == pytest.approx(0.5)


@pytest.mark.parametrize('overrides', [dict(slip_left=0.0, slip_right=0.05),
                                       dict(odom_scale_error=0.02), dict(odom_track_error=0.05)])
def test_odometry_drifts(overrides):
    plant = DiffDrivePlant(PlantParams(**overrides))
    data = trajectory(plant, varied_commands(), 0.01)
    drift = np.hypot(data[:, 1] - data[:, 6], data[:, 2] - data[:, 7])
    assert drift[-1] > 1e-3
    assert drift[-1] > drift[len(drift) // 3]   # grows with distance travelled


def test_unequal_slip_turns_the_robot():
    plant = DiffDrivePlant(PlantParams(slip_right=0.05))
    state = run(plant, VelocityCommand(0.5, 0.0), 2.0, 0.01)
    # right wheel loses 5 %: omega = r (0.95 w - w) / b = -0.05 * 0.5 / 0.25... in closed form
    omega = 0.1 * (0.95 * 5.0 - 5.0) / 0.5
    assert state.omega == pytest.approx(omega, abs=1e-12)
    assert state.yaw == pytest.approx(omega * 2.0, abs=1e-9)
    assert state.odom_yaw == 0.0


# ---------------------------------------------------------- interface, errors
@pytest.mark.parametrize('command, dt', [
    (VelocityCommand(math.nan, 0.0), 0.01), (VelocityCommand(0.0, math.inf), 0.01),
    (VelocityCommand(0.1, 0.1), 0.0), (VelocityCommand(0.1, 0.1), -0.01),
    (VelocityCommand(0.1, 0.1), math.nan), (VelocityCommand(0.1, 0.1), math.inf)])
def test_bad_input_raises_and_leaves_state(command, dt):
    plant = DiffDrivePlant(params_from_preset('mart_like'))
    plant.step(VelocityCommand(0.3, 0.2), 0.01)
    before = plant.state
    with pytest.raises(ValueError):
        plant.step(command, dt)
    assert plant.state == before


def test_bad_pose_raises():
    with pytest.raises(ValueError):
        DiffDrivePlant(PlantParams(), initial_pose=(0.0, math.nan, 0.0))
    with pytest.raises(ValueError):
        DiffDrivePlant(PlantParams(), initial_pose=(0.0, 0.0))


def test_reset_and_state_types():
    plant = DiffDrivePlant(params_from_preset('harsh'), initial_pose=(1.0, 2.0, 0.5), seed=1)
    run(plant, VelocityCommand(0.4, 0.4), 1.0, 0.01)
    plant.reset(initial_pose=(-1.0, 0.0, 0.0), seed=2)
    s = plant.state
    assert isinstance(s, PlantState)
    assert (s.time, s.x, s.y, s.yaw, s.v, s.omega) == (0.0, -1.0, 0.0, 0.0, 0.0, 0.0)
    assert (s.odom_x, s.odom_y, s.odom_yaw) == (-1.0, 0.0, 0.0)
    assert s.wheel_position == (0.0, 0.0) and s.wheel_velocity == (0.0, 0.0)
    run(plant, VelocityCommand(0.4, 0.4), 0.5, 0.01)
    s = plant.state
    for name in FIELDS:
        assert type(getattr(s, name)) is float, name
    for name in ('wheel_position', 'wheel_velocity', 'wheel_effort'):
        assert all(type(value) is float for value in getattr(s, name)), name
    with pytest.raises(Exception):
        s.x = 0.0   # frozen


def test_pi_anti_windup_limits_overshoot():
    # a long saturated start: without anti-windup the integral overshoots to ~9 rad/s (+80 %)
    plant = DiffDrivePlant(pi_params(max_torque=0.3))
    peak = 0.0
    for _ in range(1000):
        plant.step(VelocityCommand(0.5, 0.0), 0.01)
        peak = max(peak, plant.state.wheel_velocity[0])
        assert max(abs(e) for e in plant.state.wheel_effort) <= 0.3
    assert 5.0 < peak < 5.5
    assert plant.state.wheel_velocity[0] == pytest.approx(5.0, abs=1e-6)
