"""Batch simulator: agreement with the per-step core, vectorisation over robots, seeds."""
import numpy as np
import pytest

from nmr_controllers.large_error import LargeErrorLimits, LargeErrorRegime
from nmr_controllers.laws.geometric import GeometricGains, GeometricTracker, geometric_law
from nmr_controllers.laws.hgo_smc import HgoSmcTracker
from nmr_controllers.laws.kanayama import KanayamaTracker, kanayama_law
from nmr_controllers.laws.smc_tracker import SmcTracker, SmcTrackerGains
from nmr_msgs_util.geometry import pose_from_robot_frame_error, wrap_angle
from nmr_msgs_util.types import VelocityCommand
from nmr_sim.batch import BatchPlant, batch_law, monte_carlo, run_batch, stack_params, summarise_batch
from nmr_sim.core_loop import run_closed_loop
from nmr_sim.plant import DiffDrivePlant, params_from_preset
from nmr_sim.reference import make_reference

LAWS = {'geometric_tracker': GeometricTracker, 'kanayama_tracker': KanayamaTracker, 'smc_tracker': SmcTracker,
        'hgo_smc_tracker': HgoSmcTracker}
# every first-order feature at once: lag, friction with stiction, deadband, accel and wheel
# limits ('clip' here, 'scale' in mart_like), slip, odometry errors, wheel noise
STRESS = dict(inner_loop='first_order', velocity_time_constant=0.05, wheel_inertia=0.05,
              coulomb_friction=0.1, viscous_friction=0.01, deadband_linear=0.05, deadband_angular=0.1,
              accel_limit_v=0.5, accel_limit_omega=1.5, max_wheel_speed=10.0, wheel_limit_mode='clip',
              slip_left=0.02, slip_right=0.05, odom_scale_error=0.01, odom_track_error=0.03,
              wheel_speed_noise=0.3, wheel_noise_correlation_time=0.1)
# dead time in both places, neither a multiple of the 10 ms step
DELAYS = dict(command_delay=0.035, odom_delay=0.012)


def assert_runs_agree(single, batch, column=0, tol=1e-9):
    assert np.abs(single.x - batch.x[:, column]).max() < tol
    assert np.abs(single.y - batch.y[:, column]).max() < tol
    assert np.abs(wrap_angle(single.yaw - batch.yaw[:, column])).max() < tol
    assert np.abs(single.command_v - batch.command_v[:, column]).max() < tol
    assert np.abs(single.command_omega - batch.command_omega[:, column]).max() < tol
    assert np.abs(single.lateral - batch.lateral[:, column]).max() < tol


@pytest.mark.parametrize('law', sorted(LAWS))
@pytest.mark.parametrize('preset, overrides', [('ideal', {}), ('paper_deadband', {}), ('mart_like', {}),
                                               ('ideal', STRESS), ('mart_like', {'max_substep': 0.01}),
                                               ('harsh', {}), ('mart_like', DELAYS)])
def test_one_robot_agrees_with_the_per_step_core(law, preset, overrides):
    params = params_from_preset(preset, **overrides)
    reference = make_reference('mart')
    pose = (0.03, -0.02, 0.04)
    # numpy's vectorised exp/log may differ from libm's by an ulp. On harsh, where the default
    # gains lose the path (Kanayama reaches 11 m/s), the loop amplifies that: 5 s there
    duration = 5.0 if preset == 'harsh' else 15.0
    single = run_closed_loop(LAWS[law](), DiffDrivePlant(params, pose, seed=7), reference, duration)
    batch = run_batch(batch_law(law, 1), BatchPlant(params, 1, pose, seed=7), reference, duration)
    assert_runs_agree(single, batch)


def test_published_smc_agrees_and_diverges_as_the_single_law():
    # eq. (21) as printed with the paper's k = -8: the batch reproduces the scalar run, divergence included
    params = params_from_preset('ideal')
    reference = make_reference('circle', {'speed': 1.0, 'yaw_rate': 1.0})
    gains = dict(variant='as_published', k_1=-8.0, k_2=-8.0)
    single = run_closed_loop(SmcTracker(SmcTrackerGains(**gains)), DiffDrivePlant(params, (0.05, 0.0, 0.0)),
                             reference, 5.0)
    batch = run_batch(batch_law('smc_tracker', 1, gains), BatchPlant(params, 1, (0.05, 0.0, 0.0)), reference, 5.0)
    assert_runs_agree(single, batch, tol=1e-6 * max(1.0, np.abs(single.x).max()))
    assert batch.position_error[-1, 0] > 1.0


def test_plant_step_agrees_through_stiction_and_reversals():
    # stop-and-go and reversing commands exercise the stiction branch (wheel stops inside a substep)
    params = params_from_preset('ideal', **STRESS)
    single, batch = DiffDrivePlant(params, seed=3), BatchPlant(params, 1, seed=3)
    rng = np.random.default_rng(0)
    for k in range(600):
        v, w = (rng.uniform(-0.6, 0.6), rng.uniform(-2, 2)) if k % 40 < 25 else (0.0, 0.0)
        single.step(VelocityCommand(v, w), 0.01)
        batch.step(v, w, 0.01)
        s = single.state
        for name in ('x', 'y', 'odom_x', 'odom_y', 'v', 'omega', 'odom_v', 'odom_omega'):
            assert getattr(batch, name)[0] == pytest.approx(getattr(s, name), abs=1e-9), (k, name)
        assert abs(wrap_angle(batch.yaw[0] - s.yaw)) < 1e-9


def test_many_robots_equal_the_same_robots_run_one_by_one():
    # 4 different plants, poses and gains in one batch == each alone (noise off: one generator per batch)
    presets = [params_from_preset(p) for p in ('ideal', 'paper_deadband')] + \
        [params_from_preset('mart_like', wheel_speed_noise=0.0, velocity_time_constant=tau) for tau in (0.03, 0.1)]
    poses = np.array([[0.0, 0.0, 0.0], [0.05, -0.03, 0.02], [-0.04, 0.02, -0.05], [0.01, 0.06, 0.1]])
    k_x = np.array([5.0, 2.0, 3.0, 8.0])
    reference = make_reference('mart')
    many = run_batch(batch_law('geometric_tracker', 4, {'k_x': k_x}),
                     BatchPlant(presets, None, poses), reference, 15.0)
    for i in range(4):
        single = run_closed_loop(GeometricTracker(GeometricGains(k_x=float(k_x[i]))),
                                 DiffDrivePlant(presets[i], tuple(poses[i])), reference, 15.0)
        assert_runs_agree(single, many, column=i)


@pytest.mark.parametrize('law', sorted(LAWS))
def test_streamed_summary_equals_the_summary_of_the_kept_run(law):
    params = params_from_preset('mart_like', max_substep=0.01)
    reference = make_reference('mart')
    pose = np.random.default_rng(1).uniform(-0.05, 0.05, (16, 3))
    kept = run_batch(batch_law(law, 16), BatchPlant(params, 16, pose, seed=3), reference, 8.0)
    for settle, window in ((2.0, None), (0.0, 1.5)):
        streamed = summarise_batch(batch_law(law, 16), BatchPlant(params, 16, pose, seed=3), reference, 8.0,
                                   settle_time=settle, window=window)
        for name, value in kept.summary(settle, window).items():
            assert np.allclose(streamed[name], value, rtol=1e-12, atol=1e-15), name
    assert kept.summary(2.0)['max_error_m'].min() > 0.0


def test_per_robot_references_broadcast():
    # one circle per robot, as the sweep uses: (T+1, N) reference arrays
    t = np.arange(1001) * 0.01
    refs = [make_reference('circle', {'speed': v, 'yaw_rate': v}).sample(t) for v in (0.2, 1.0)]
    stacked = type(refs[0])(*(np.column_stack([getattr(r, f) for r in refs]) for f in refs[0].__dataclass_fields__))
    params = params_from_preset('paper_deadband')
    both = run_batch(batch_law('kanayama_tracker', 2), BatchPlant(params, 2), stacked, 10.0)
    for i, v in enumerate((0.2, 1.0)):
        single = run_closed_loop(KanayamaTracker(), DiffDrivePlant(params),
                                 make_reference('circle', {'speed': v, 'yaw_rate': v}), 10.0)
        assert_runs_agree(single, both, column=i)


def test_same_seed_same_result_other_seed_differs():
    params = params_from_preset('mart_like', max_substep=0.01)
    reference = make_reference('mart')

    def once(seed):
        return run_batch(batch_law('geometric_tracker', 8), BatchPlant(params, 8, seed=seed), reference, 5.0)

    a, b, c = once(1), once(1), once(2)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.command_omega, b.command_omega)
    assert not np.array_equal(a.x, c.x)
    # the 8 robots draw different noise
    assert len(np.unique(a.x[-1])) == 8


def test_monte_carlo_is_reproducible_and_reports_distributions():
    kwargs = dict(runs=20, duration=6.0, seed=5)
    r1, r2 = monte_carlo(**kwargs), monte_carlo(**kwargs)
    assert sorted(r1['controllers']) == sorted(LAWS)
    for name in LAWS:
        d1, d2 = r1['controllers'][name], r2['controllers'][name]
        assert d1['max_error_m'] == d2['max_error_m']
        q = d1['max_error_m']
        assert 0.0 < q['p5'] <= q['p50'] <= q['p95'] <= q['p99'] < 0.5
        assert 0.0 <= d1['share_below_1cm']['p50'] <= 1.0


def test_shared_law_functions_work_on_scalars_and_arrays():
    args = (0.01, -0.02, 0.03, 0.4, 1.0, 0.5, 0.001, 5.0, 5.0, 1.0, 0.0)
    scalar = geometric_law(*args)
    assert all(isinstance(v, float) for v in scalar)
    arrays = geometric_law(*(np.full(3, a) for a in args))
    assert np.allclose(arrays[0], scalar[0], rtol=0, atol=1e-15)
    v, w = kanayama_law(np.array([0.1, -0.1]), 0.0, 0.0, 1.0, 0.0, 10.0, 64.0, 16.0)
    assert v == pytest.approx([0.0, 2.0])


def test_bad_input_is_rejected():
    with pytest.raises(ValueError, match='inner_loop'):
        BatchPlant([params_from_preset('harsh'), params_from_preset('mart_like')])
    with pytest.raises(ValueError, match='population'):
        BatchPlant(params_from_preset('ideal'), 3, population=(8, 10))
    with pytest.raises(ValueError, match='max_substep'):
        BatchPlant([params_from_preset('ideal'), params_from_preset('ideal', max_substep=0.01)])
    with pytest.raises(ValueError, match='deadband_linear'):
        stack_params(params_from_preset('ideal'), 2, deadband_linear=[-1.0, 0.0])
    with pytest.raises(ValueError, match='no batch form'):
        batch_law('smc_stabilizer', 2)
    # the law's own cross-field rule, per robot: 'corrected' needs k_1, k_2 > 0
    with pytest.raises(ValueError, match='corrected'):
        batch_law('smc_tracker', 3, {'k_1': [8.0, -1.0, 8.0]})
    with pytest.raises(ValueError, match='epsilon'):
        batch_law('hgo_smc_tracker', 2, {'epsilon': [0.1, 0.0]})
    with pytest.raises(ValueError, match='k_x'):
        batch_law('geometric_tracker', 2, {'k_x': [1.0, 2.0, 3.0]})


def test_hgo_guard_resets_only_the_robot_whose_measurement_jumps():
    # three robots fed the same synthetic pose streams as three scalar HGO laws; robot 1's
    # measurement jumps 2 m at step 50 (> divergence_threshold 1 m): only its observer resets
    from nmr_msgs_util.types import ReferenceSample, RobotState
    from nmr_controllers.batch import ReferenceStep
    from nmr_sim.batch.plant import Pose
    law = batch_law('hgo_smc_tracker', 3)
    singles = [HgoSmcTracker() for _ in range(3)]
    law.reset()
    for k in range(120):
        t = 0.01 * k
        x = np.array([0.5 * t, 0.5 * t + 0.01, 0.5 * t - 0.02])
        if k >= 50:
            x[1] += 2.0
        y, yaw = np.array([0.01, -0.01, 0.0]), np.array([0.02, 0.0, -0.03])
        ref = ReferenceSample(0.5 * t, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0)
        v, w = law.compute(t, Pose(x, y, yaw),
                           ReferenceStep(ref.x, ref.y, ref.yaw, 1.0, 0.0, ref.v, ref.omega, ref.v_dot))
        resets = []
        for i, single in enumerate(singles):
            out = single.compute(t, RobotState(x[i], y[i], yaw[i]), ref)
            assert v[i] == pytest.approx(out.command.v, abs=1e-9) and w[i] == pytest.approx(out.command.omega, abs=1e-9)
            resets.append(out.diagnostics['observer_resets'])
    assert law.resets.tolist() == resets == [0, 1, 0]


def test_study_defaults_derive_from_the_table():
    from nmr_controllers import law_table
    from nmr_sim.batch import BATCH_LAWS
    from nmr_sim.batch.montecarlo import CONTROLLERS
    assert CONTROLLERS == BATCH_LAWS == law_table.batch_names()
    assert set(law_table.SWEEP_DEFAULT) <= set(law_table.batch_names())


def test_ground_truth_feedback_tracks_the_truth_where_odometry_drifts():
    # harsh's odometry is miscalibrated (3 % track, 1 % radius) and slips: with odometry feedback
    # the true path drifts away; a law fed the ground truth keeps it
    params = params_from_preset('harsh', pose_noise_position=0.0)
    reference = make_reference('circle', {'speed': 0.3, 'yaw_rate': 0.3})
    figures = {feedback: summarise_batch(batch_law('geometric_tracker', 1), BatchPlant(params, 1, seed=1),
                                         reference, 20.0, settle_time=10.0, feedback=feedback)
               for feedback in ('odom', 'ground_truth')}
    assert figures['ground_truth']['max_error_m'][0] < 0.04     # measured 25 mm over 30 s
    assert figures['odom']['max_error_m'][0] > 0.2              # measured 0.6 m over 30 s
    with pytest.raises(ValueError, match='feedback'):
        summarise_batch(batch_law('geometric_tracker', 1), BatchPlant(params, 1), reference, 1.0, feedback='gps')


@pytest.mark.parametrize('law', sorted(LAWS))
def test_large_error_regime_runs_row_by_row_as_the_node_runs_it(law):
    """One batch, one robot far off (the regime bounds what the law sees and asks for) and one
    near (the bare law): each row is its own scalar run in ``LargeErrorRegime``, to 1e-9."""
    params = params_from_preset('mart_like', **DELAYS, wheel_speed_noise=0.0, pose_noise_position=0.0,
                                pose_noise_yaw=0.0)
    reference = make_reference('mart')
    poses = [pose_from_robot_frame_error(reference.sample(0.0), -0.4, 0.45, -1.2), (0.03, -0.02, 0.04)]
    batch = run_batch(batch_law(law, 2, large_error=LargeErrorLimits()), BatchPlant(params, 2, np.array(poses)),
                      reference, 8.0)
    bare = run_batch(batch_law(law, 2), BatchPlant(params, 2, np.array(poses)), reference, 8.0)
    for column, pose in enumerate(poses):
        single = run_closed_loop(LargeErrorRegime(LAWS[law]()), DiffDrivePlant(params, pose), reference, 8.0)
        assert_runs_agree(single, batch, column)
    shaped = np.abs(batch.command_omega - bare.command_omega).max(axis=0)
    assert shaped[0] > 0.1, f'the regime did not shape the far robot ({shaped[0]:.3g} rad/s)'
    assert shaped[1] == 0.0, 'the regime changed the near robot'
