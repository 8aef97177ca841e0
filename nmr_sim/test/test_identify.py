"""identify recovers known plants: the suite's own plant driven by a 60 s excitation (every
preset with a dead time, 20 random draws) and in closed loop; the CLI's files and errors."""
from __future__ import annotations

import dataclasses
import json
import warnings

import numpy as np
import pytest

from nmr_controllers.interface import law_class
from nmr_controllers.laws.kanayama import KANAYAMA_1990
from nmr_msgs_util.errors import NmrError
from nmr_msgs_util.params_file import read_parameters
from nmr_sim.core_loop import run_closed_loop
from nmr_sim.plant import DiffDrivePlant, params_from_preset
from nmr_sim.reference import make_reference
from nmr_sim.studies import identify as cli
from nmr_sim.studies.plant_draws import load_plant, read_uncertainty
from nmr_sim.sysid.excitation import excitation
from nmr_sim.sysid.experiment import make_experiment
from nmr_sim.sysid.identify import identify, identify_many
from nmr_sim.sysid.pose_noise import read_pose_noise
from nmr_sim.sysid.simulate import simulate
from nmr_msgs_util.types import VelocityCommand

DT = 0.01
STEP = 0.01                      # the fit's dead-time resolution
EXCITATION = excitation(duration=60.0, dt=DT)
DEAD_TIME = 0.05                 # s, added to every preset
TOLERANCE = {'deadband_linear': 0.005, 'deadband_angular': 0.01}   # m/s, rad/s


class Recording:
    """A plant that records what a run sends it and what its odometry says (lockstep stamps)."""

    def __init__(self, plant: DiffDrivePlant):
        self.plant = plant
        self.odometry = [(0.0, 0.0, 0.0)]
        self.commands = []

    @property
    def state(self):
        return self.plant.state

    def measure_pose(self):
        return self.plant.measure_pose()

    def step(self, command: VelocityCommand, dt: float) -> None:
        self.commands.append((self.plant.state.time, command.v, command.omega))
        self.plant.step(command, dt)
        s = self.plant.state
        self.odometry.append((s.time, s.odom_v, s.odom_omega))

    def experiment(self):
        o, c = np.array(self.odometry), np.array(self.commands)
        return make_experiment(o[:, 0], o[:, 1], o[:, 2], o[:, 0], c[:, 0], c[:, 1], c[:, 2], 'run')


def excited(params, seed: int = 1):
    rec = Recording(DiffDrivePlant(params, seed=seed))
    for v, omega in zip(EXCITATION.v[:-1], EXCITATION.omega[:-1]):
        rec.step(VelocityCommand(float(v), float(omega)), DT)
    return rec.experiment()


def base_of(p):
    """What the user gives identify: geometry, inertia, motor limit; the fit's substep."""
    return params_from_preset('ideal', wheel_radius=p.wheel_radius, track_width=p.track_width,
                              wheel_inertia=p.wheel_inertia, max_wheel_speed=p.max_wheel_speed, max_substep=STEP)


def loop_errors(fields, truth) -> dict:
    """Relative errors of the loop: the lag (first order), kp and ki (PI)."""
    names = ('velocity_time_constant',) if truth.inner_loop == 'first_order' else ('pi_kp', 'pi_ki')
    return {n: abs(fields[n] - getattr(truth, n)) / getattr(truth, n) for n in names}


def check(result, truth, relative=0.10, tolerance=TOLERANCE, dead_time=STEP):
    f = result.fields
    assert f['inner_loop'] == truth.inner_loop, (f['inner_loop'], result.model_costs)
    if truth.inner_loop == 'first_order' and truth.velocity_time_constant == 0.0:
        assert f['velocity_time_constant'] == 0.0, f
    else:
        errors = loop_errors(f, truth)
        assert max(errors.values()) <= relative, errors
    for name, tol in tolerance.items():
        assert abs(f[name] - getattr(truth, name)) <= tol, (name, f[name], getattr(truth, name))
    assert abs(f['command_delay'] - truth.command_delay) <= dead_time + 1e-9, (f['command_delay'], truth.command_delay)


def test_a_diverging_candidate_is_simulated_without_numpy_warnings():
    """A PI loop far too stiff for the wheel overflows; the fit clips it (objective.DIVERGED).
    identify printed five RuntimeWarnings of plant/signal_path.py on a mart_like excite bag."""
    n = 200
    record = make_experiment(np.arange(1, n + 1) * DT, np.zeros(n), np.zeros(n), np.arange(1, n + 1) * DT,
                             np.arange(n) * DT, np.full(n, 0.5), np.full(n, 0.5), 'steps')
    base = params_from_preset('ideal', inner_loop='pi', pi_kp=1.0, pi_ki=1.0, max_substep=STEP)
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        (v, _), = simulate(base, {'pi_kp': np.array([0.2, 1000.0]), 'pi_ki': np.array([1.0, 1e6])}, [record])
    assert np.all(np.isfinite(v[0])) and abs(v[0, -1] - 0.5) < 0.05, v[0, -1]   # the sane candidate tracks
    assert not np.all(np.isfinite(v[1])), v[1, -5:]                             # the stiff one diverged


PRESET_CASES = ('ideal', 'paper_deadband', 'mart_like', 'harsh')


@pytest.fixture(scope='module')
def presets():
    truths = [params_from_preset(name, command_delay=DEAD_TIME) for name in PRESET_CASES]
    results = identify_many([([excited(p)], base_of(p)) for p in truths])
    return dict(zip(PRESET_CASES, zip(results, truths)))


@pytest.mark.parametrize('preset', PRESET_CASES)
def test_every_preset_is_recovered_from_a_60_s_excitation(presets, preset):
    result, truth = presets[preset]
    print(preset, {k: result.fields[k] for k in result.std}, result.model_costs)
    if preset == 'harsh':
        # 0.3 rad/s of coloured wheel noise (0.085 rad/s on omega) against a 0.1 rad/s deadband:
        # the deadband's std over 60 s is ~0.008 rad/s (fitted std, below), so 0.01 is 1.2 sigma
        assert result.std['deadband_angular'] > 0.003
        check(result, truth, tolerance={'deadband_linear': 0.005, 'deadband_angular': 0.02})
    else:
        check(result, truth)
    assert result.axes['v']['r2'] > 0.95 and result.axes['omega']['r2'] > 0.9, result.axes
    assert all(np.isfinite(std) and std < 0.2 * max(abs(result.fields[k]), 1.0) for k, std in result.std.items()), result.std


def draw(rng):
    """A random first-order robot: geometry, lag, friction, deadbands, dead time, noise."""
    lag = rng.uniform(0.02, 0.3)
    inertia = rng.uniform(0.02, 2.0)
    return params_from_preset(
        'ideal', wheel_radius=rng.uniform(0.05, 0.15), track_width=rng.uniform(0.3, 0.9), wheel_inertia=inertia,
        velocity_time_constant=lag, coulomb_friction=rng.uniform(0.0, 0.05) * inertia / lag,
        viscous_friction=rng.uniform(0.0, 0.05) * inertia / lag,
        deadband_linear=rng.uniform(0.0, 0.05), deadband_angular=rng.uniform(0.0, 0.1),
        command_delay=STEP * int(rng.integers(0, 21)), wheel_speed_noise=rng.uniform(0.0, 0.1))


def test_twenty_random_plants_are_recovered():
    rng = np.random.default_rng(2026)
    truths = [draw(rng) for _ in range(20)]
    results = identify_many([([excited(p, seed=i)], base_of(p)) for i, p in enumerate(truths)], try_pi=False)
    failures = []
    for i, (result, truth) in enumerate(zip(results, truths)):
        try:
            check(result, truth)
        except AssertionError as exc:
            failures.append((i, str(exc)[:200]))
    assert not failures, failures


def linear_speed_deficit(p) -> float:
    """The speed (m/s) a first-order wheel loop loses driving straight, deadband and Coulomb
    friction together: v_out = k/(k + b) (v - deadband_linear - r F_c / k), k = J / tau."""
    friction = p['wheel_radius'] * p['coulomb_friction'] * p['velocity_time_constant'] / p['wheel_inertia']
    return p['deadband_linear'] + friction


@pytest.mark.parametrize('law, gains', [('kanayama_tracker', KANAYAMA_1990), ('hgo_smc_tracker', None)])
def test_a_closed_loop_run_is_recovered_within_25_percent(law, gains):
    """A tracker's own run on the MART path, not an excitation. Smooth commands do not tell lag
    from dead time (the geometric tracker's, or Kanayama's at its default gains, identify only their
    sum, 0.138 s for 0.13), nor the linear deadband from Coulomb friction: on the MART path both
    wheels turn forwards, where friction only takes r F_c / k off the speed, as the deadband does.
    So the check is on that sum (truth 0.0167 m/s; Kanayama's fit, seeds 1-6: 0.0165-0.0172,
    with the deadband alone 0.0147-0.0172 and F_c 0-0.59 N m for 2)."""
    truth = params_from_preset('mart_like', command_delay=DEAD_TIME)
    rec = Recording(DiffDrivePlant(truth, seed=4))
    run_closed_loop(law_class(law)() if gains is None else law_class(law)(gains), rec, make_reference('mart'), 60.0, DT)
    result = identify([rec.experiment()], base_of(truth), try_pi=False)
    print({k: result.fields[k] for k in result.std})
    check(result, truth, relative=0.25, tolerance={'deadband_angular': 0.25 * truth.deadband_angular},
          dead_time=max(STEP, 0.25 * DEAD_TIME))
    fitted, true = linear_speed_deficit(result.fields), linear_speed_deficit(dataclasses.asdict(truth))
    assert abs(fitted - true) <= 0.002, (fitted, true, result.fields['deadband_linear'], result.fields['coulomb_friction'])


def test_a_dead_time_that_trades_off_with_the_lag_is_reported_uncertain(presets):
    """The dead time's std comes from the covariance of the loop and the dead time together. A
    geometric tracker's smooth commands tell only the sum of lag and dead time: the std covers
    the error (it was the grid's rounding, 2.9 ms, against 30-50 ms off). An excitation pins the
    dead time: its std is that rounding."""
    truth = params_from_preset('mart_like', command_delay=DEAD_TIME)
    rec = Recording(DiffDrivePlant(truth, seed=5))
    run_closed_loop(law_class('geometric_tracker')(), rec, make_reference('mart'), 60.0, DT)
    result = identify([rec.experiment()], base_of(truth), try_pi=False)
    error, std = abs(result.fields['command_delay'] - DEAD_TIME), result.std['command_delay']
    assert std > 3 * STEP / 12 ** 0.5 and error <= 3 * std, (error, std)
    excited_result, _ = presets['mart_like']
    assert excited_result.std['command_delay'] == pytest.approx(STEP / 12 ** 0.5), excited_result.std


# -- the CLI ------------------------------------------------------------------
def _write_bag(path, experiment, twist_stamped=True, odom='odom', cmd='cmd_vel', pose_noise=None, truth=True):
    """``pose_noise`` (position m, yaw rad): also a pose sensor at rest at the origin with that
    noise (claiming twice it in its covariance) and, with ``truth``, the ground truth there."""
    from rosbags.typesys.stores import ros2_jazzy as j
    from nmr_msgs_util.bag_io import TYPESTORE
    from nmr_msgs_util.mcap_bag import SplitBagWriter
    vec, ns = j.geometry_msgs__msg__Vector3, 1_000_000_000

    def header(t):
        return j.std_msgs__msg__Header(j.builtin_interfaces__msg__Time(int(t), int(round((t % 1) * ns)) % ns), 'odom')
    w = SplitBagWriter(path)
    kind = 'geometry_msgs/msg/TwistStamped' if twist_stamped else 'geometry_msgs/msg/Twist'
    w.add_topic(odom, 'nav_msgs/msg/Odometry')
    w.add_topic(cmd, kind)
    zero = j.geometry_msgs__msg__Pose(j.geometry_msgs__msg__Point(0.0, 0.0, 0.0), j.geometry_msgs__msg__Quaternion(0.0, 0.0, 0.0, 1.0))
    sensor = None if pose_noise is None else _pose_sensor(w, j, header, pose_noise, truth)
    for k, t in enumerate(experiment.t):
        v, omega = (0.0, 0.0) if k == 0 else (experiment.v[k - 1], experiment.omega[k - 1])
        twist = j.geometry_msgs__msg__Twist(vec(v, 0.0, 0.0), vec(0.0, 0.0, omega))
        msg = j.nav_msgs__msg__Odometry(header(t), 'base_link', j.geometry_msgs__msg__PoseWithCovariance(zero, np.zeros(36)),
                                        j.geometry_msgs__msg__TwistWithCovariance(twist, np.zeros(36)))
        stamp = int(round(t * ns)) + 1
        w.write(odom, stamp, TYPESTORE.serialize_cdr(msg, 'nav_msgs/msg/Odometry'))
        if k < len(experiment.v_cmd):
            command = j.geometry_msgs__msg__Twist(vec(experiment.v_cmd[k], 0.0, 0.0), vec(0.0, 0.0, experiment.omega_cmd[k]))
            if twist_stamped:
                command = j.geometry_msgs__msg__TwistStamped(header(t), command)
            w.write(cmd, stamp + 1000, TYPESTORE.serialize_cdr(command, kind))
        if sensor is not None:
            sensor(t, stamp + 2000)
    w.close()


def _pose_sensor(w, j, header, noise, truth: bool):
    """A writer of one pose sample (and the truth) per call: ``write(t, log_time_ns)``."""
    from nmr_msgs_util.bag_io import TYPESTORE
    kind, odometry = 'geometry_msgs/msg/PoseWithCovarianceStamped', 'nav_msgs/msg/Odometry'
    w.add_topic('/robot1/pose_measurement', kind)
    if truth:
        w.add_topic('/robot1/ground_truth', odometry)
    rng = np.random.default_rng(3)
    covariance = np.zeros(36)
    covariance[0] = covariance[7] = (2.0 * noise[0]) ** 2
    covariance[35] = (2.0 * noise[1]) ** 2
    vec, point, quaternion = j.geometry_msgs__msg__Vector3, j.geometry_msgs__msg__Point, j.geometry_msgs__msg__Quaternion
    rest = j.geometry_msgs__msg__Pose(point(0.0, 0.0, 0.0), quaternion(0.0, 0.0, 0.0, 1.0))
    still = j.geometry_msgs__msg__TwistWithCovariance(j.geometry_msgs__msg__Twist(vec(0.0, 0.0, 0.0), vec(0.0, 0.0, 0.0)),
                                                      np.zeros(36))

    def write(t, log_ns):
        x, y, yaw = rng.standard_normal(3) * (noise[0], noise[0], noise[1])
        pose = j.geometry_msgs__msg__Pose(point(x, y, 0.0), quaternion(0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)))
        w.write('/robot1/pose_measurement', log_ns, TYPESTORE.serialize_cdr(j.geometry_msgs__msg__PoseWithCovarianceStamped(
            header(t), j.geometry_msgs__msg__PoseWithCovariance(pose, covariance)), kind))
        if truth:
            w.write('/robot1/ground_truth', log_ns + 1, TYPESTORE.serialize_cdr(j.nav_msgs__msg__Odometry(
                header(t), 'base_link', j.geometry_msgs__msg__PoseWithCovariance(rest, np.zeros(36)), still), odometry))
    return write


@pytest.mark.parametrize('truth', [True, False])
def test_the_pose_sensor_noise_is_measured_against_the_truth_or_read_from_its_covariance(tmp_path, truth):
    """6,000 samples of 5 cm / 0.05 rad: against the truth within 3 %; without it, what the
    sensor claims (twice that, in this bag)."""
    e = excited(params_from_preset('ideal'))
    _write_bag(tmp_path / 'bag', e, pose_noise=(0.05, 0.05), truth=truth)
    noise = read_pose_noise(tmp_path / 'bag')
    assert noise.source == ('ground truth' if truth else 'covariance') and noise.samples == len(e.t)
    expected = 0.05 if truth else 0.1
    assert noise.position == pytest.approx(expected, rel=0.03) and noise.yaw == pytest.approx(expected, rel=0.03)
    assert read_pose_noise(tmp_path / 'bag', '/robot1/pose_measurement') == noise
    _write_bag(tmp_path / 'none', e)
    assert read_pose_noise(tmp_path / 'none') is None
    with pytest.raises(NmrError, match="no pose topic '/pose'"):
        read_pose_noise(tmp_path / 'bag', '/pose')


def test_cli_writes_a_plant_file_the_plant_and_tune_load(tmp_path, capsys):
    truth = params_from_preset('paper_deadband', command_delay=0.03, wheel_radius=0.08, track_width=0.4)
    _write_bag(tmp_path / 'bag', excited(truth), odom='/robot1/odom', cmd='/robot1/cmd_vel', pose_noise=(0.02, 0.03))
    out = tmp_path / 'plant.yaml'
    assert cli.main([str(tmp_path / 'bag'), '-o', str(out), '--report', str(tmp_path / 'report'),
                     '--wheel-radius', '0.08', '--track-width', '0.4', '--first-order-only']) == 0
    values = read_parameters(out)
    assert values['preset'] == 'ideal' and values['command_delay'] == pytest.approx(0.03)
    loaded = load_plant(str(out))
    assert loaded.deadband_linear == pytest.approx(0.07, abs=1e-3) and loaded.wheel_radius == 0.08
    stds = read_uncertainty(tmp_path / 'plant.uncertainty.json')
    assert 'command_delay' in stds
    doc = json.loads((tmp_path / 'plant.uncertainty.json').read_text())
    assert doc['fit']['v']['r2'] > 0.999 and doc['source'] == [str(tmp_path / 'bag')]
    assert sorted(p.name for p in (tmp_path / 'report').iterdir()) == ['fit_0_bag.png', 'summary.txt']
    assert loaded.pose_noise_position == pytest.approx(0.02, rel=0.05) and 'pose_noise_yaw' in stds
    assert loaded.pose_noise_yaw == pytest.approx(0.03, rel=0.05)
    printed = capsys.readouterr().out
    assert 'deadband_linear' in printed and 'samples, from ground truth)' in printed


def test_cli_reads_twist_bags_by_receive_time(tmp_path):
    truth = params_from_preset('ideal', velocity_time_constant=0.1, command_delay=0.02)
    _write_bag(tmp_path / 'bag', excited(truth), twist_stamped=False)
    out = tmp_path / 'plant.yaml'
    assert cli.main([str(tmp_path / 'bag'), '-o', str(out), '--first-order-only']) == 0
    values = read_parameters(out)
    assert values['velocity_time_constant'] == pytest.approx(0.1, rel=0.1)
    assert abs(values['command_delay'] - 0.02) <= STEP + 1e-9


@pytest.mark.parametrize('case, message', [
    ('no_cmd', 'no cmd_vel topic'), ('short', 'odometry messages, at least'),
    ('still', 'every command is zero'), ('missing', 'not a readable rosbag2 bag')])
def test_bad_input_is_one_error_line(tmp_path, capsys, case, message):
    e = excited(params_from_preset('ideal'))
    if case == 'short':
        e = dataclasses.replace(e, t=e.t[:51], v_cmd=e.v_cmd[:50], omega_cmd=e.omega_cmd[:50], v=e.v[:50], omega=e.omega[:50])
    if case == 'still':
        e = dataclasses.replace(e, v_cmd=0 * e.v_cmd, omega_cmd=0 * e.omega_cmd)
    if case != 'missing':
        _write_bag(tmp_path / 'bag', e, cmd='cmd_vel' if case != 'no_cmd' else 'teleop')
    with pytest.raises(SystemExit) as exit_:
        cli.main([str(tmp_path / 'bag'), '-o', str(tmp_path / 'plant.yaml')])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and err.count('\n') == 1 and 'identify: error:' in err and message in err, err
    assert not (tmp_path / 'plant.yaml').exists()


def test_field_jacobian_moves_one_coordinate_at_a_time():
    """Plain coordinates map to themselves, negative ones included (an odometry error of -1 %);
    per-inertia ones scale by J; the deadband of a first-order fit does not depend on its lag."""
    from nmr_sim.sysid.model import coordinates, field_jacobian
    coords = coordinates('pi', ('v', 'omega'))
    names = [c.field for c in coords]
    x = np.array([5.0, 25.0, 2.0, 0.2, -0.01, 0.03, 0.05, 0.1, 2.0, 0.7])
    jacobian = field_jacobian(coords, x, inertia=0.05)
    expected = np.diag([0.05 if c.kind == 'per_inertia' else 1.0 for c in coords])
    limits = [names.index('accel_limit_v'), names.index('accel_limit_omega')]
    np.testing.assert_allclose(np.delete(np.delete(jacobian, limits, 0), limits, 1),
                               np.delete(np.delete(expected, limits, 0), limits, 1), rtol=1e-6, atol=1e-9)
    for i in limits:   # inverse coordinates: d(1/u)/du = -1/u^2, nothing else moves
        np.testing.assert_allclose(jacobian[i, i], -1.0 / x[i] ** 2, rtol=1e-5)
        assert np.count_nonzero(np.abs(jacobian[i]) > 1e-9) == 1
