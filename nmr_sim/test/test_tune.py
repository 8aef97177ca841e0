"""The tune command and its core: robust gain search on the batch simulator (issue 14, item 4)."""
import dataclasses
import json

import numpy as np
import pytest

from nmr_controllers.law_table import batch_names, law_class
from nmr_controllers.laws.kanayama import KANAYAMA_1990
from nmr_msgs_util.params_file import read_parameters, write_parameters
from nmr_sim.plant import params_from_preset
from nmr_sim.studies import trials
from nmr_sim.studies.plant_draws import draw_plants, read_uncertainty
from nmr_sim.studies.search_space import Dimension, search_space
from nmr_sim.studies.trials import Chunk, TuningProblem, evaluate_chunk, join
from nmr_sim.studies.tune import main
from nmr_sim.studies.tuning import DIVERGED, candidate_cost, tune

# a lagging loop behind 0.2 s of dead time: Kanayama's 1990 gains swing metres off the MART path
SLOW = {'velocity_time_constant': 0.1, 'command_delay': 0.2, 'max_substep': 0.01}
FAST = ['--duration', '10', '--settle-time', '2', '--draws', '2', '--quiet']


def slow_problem(law='kanayama_tracker', **kwargs):
    params = params_from_preset('ideal', **SLOW)
    draws = {'command_delay': np.array([0.2, 0.22])}
    settings = {'duration': 10.0, 'settle_time': 2.0, 'divergence': 5.0, **kwargs}
    return TuningProblem(law, params, draws, 2, **settings)


def cost(problem, gains):
    return candidate_cost(evaluate_chunk(problem, Chunk(gains)), 'max', 'odometry', 'worst')[0]


def test_tuning_beats_the_1990_gains_that_lose_by_metres():
    problem = slow_problem(large_error=None)   # the bare law: its large-error regime keeps them 0.2 m off
    default = cost(problem, dataclasses.asdict(KANAYAMA_1990))
    result = tune(problem, search_space('kanayama_tracker'), evaluations=45, seed=0)
    assert default >= DIVERGED                 # runs past the 5 m divergence bound on a draw
    assert result.evaluations == 45 and result.history[-1] == result.cost
    assert result.cost < 0.02 and cost(problem, result.gains) < 0.02   # the rounded, written gains too
    assert default / result.cost > 50.0


def test_candidates_run_in_the_nodes_large_error_regime_by_default():
    """The controller node runs a tracking law in its large-error regime, so tune does: the 1990
    gains that run away bare stay within decimetres in it."""
    in_regime = cost(slow_problem(), dataclasses.asdict(KANAYAMA_1990))
    assert in_regime < 0.5, in_regime


def test_a_seed_repeats_a_run_in_any_chunks_and_another_seed_does_not():
    problem = slow_problem(duration=4.0, settle_time=1.0)
    space = search_space('kanayama_tracker')
    first, again, other = (tune(problem, space, evaluations=30, seed=s) for s in (3, 3, 4))
    chunked = tune(problem, space, evaluations=30, seed=3, chunk=4)   # 15 candidates as 4 + 4 + 4 + 3
    assert first.gains == again.gains == chunked.gains and first.history == again.history == chunked.history
    assert first.gains != other.gains


def test_a_candidate_that_diverges_on_a_draw_loses():
    problem = slow_problem('smc_tracker', duration=6.0, divergence=1.0)
    printed = {'variant': 'as_published', 'k_1': np.array([8.0, -8.0]), 'k_2': np.array([8.0, -8.0])}
    figures = evaluate_chunk(problem, Chunk(printed))
    assert not figures.diverged[0].any() and figures.diverged[1].all()   # the paper's -8 runs away
    costs = candidate_cost(figures, 'max', 'odometry', 'worst')
    assert costs[0] < 1.0 < DIVERGED < costs[1]
    # searched across the sign: the tuned gains keep the law stable on every draw
    space = search_space('smc_tracker', [Dimension('k_1', -10.0, 10.0, 'lin'), Dimension('k_2', -10.0, 10.0, 'lin')],
                         {'variant': 'as_published'})
    result = tune(problem, space, evaluations=30, seed=1)
    assert result.cost < 1.0 and result.gains['k_1'] > 0.0 and result.gains['k_2'] > 0.0


class _NanForSecondRobot:
    measurement = 'odom'

    def reset(self):
        pass

    def compute(self, t, odometry, reference):
        v = np.full(len(odometry.x), 0.3)
        v[1] = np.nan
        return v, np.zeros_like(v)


def test_a_non_finite_command_is_divergence_and_stops_that_robot_only(monkeypatch):
    monkeypatch.setattr(trials, 'batch_law', lambda name, n, gains, large_error: _NanForSecondRobot())
    problem = TuningProblem('kanayama_tracker', params_from_preset('ideal', max_substep=0.01), {}, 2,
                            reference='line', duration=2.0, settle_time=0.5, divergence=10.0)
    figures = evaluate_chunk(problem, Chunk({}))   # the plant refuses a NaN command: it never gets one
    assert figures.diverged.tolist() == [[False, True]] and figures.survived[0, 1] == 0.0
    assert np.isfinite(figures.truth['max']).all()


def test_odometry_drift_shows_in_the_truth_error_unless_the_law_reads_ground_truth():
    params = params_from_preset('ideal', slip_left=0.03, odom_track_error=0.03, max_substep=0.01)
    figures = {feedback: evaluate_chunk(TuningProblem('kanayama_tracker', params, {}, 1, duration=10.0, settle_time=2.0,
                                                      feedback=feedback), Chunk({}))
               for feedback in ('odom', 'ground_truth')}
    drift = figures['odom']
    assert drift.truth['max'][0, 0] > 10.0 * drift.odometry['max'][0, 0] > 0.0   # tracks its odometry, not the path
    truth = figures['ground_truth']
    assert np.array_equal(truth.odometry['max'], truth.truth['max']) and truth.truth['max'][0, 0] < 0.02


def test_a_generation_in_chunks_gives_the_figures_of_one_batch():
    params = params_from_preset('harsh', max_substep=0.01)
    problem = TuningProblem('geometric_tracker', params, {'deadband_linear': np.array([0.05, 0.06])}, 2,
                            duration=3.0, settle_time=1.0)
    gains = {'k_x': np.array([1.0, 2.0, 3.0, 4.0]), 'k_z': np.array([4.0, 3.0, 2.0, 1.0])}
    whole = evaluate_chunk(problem, Chunk(gains))
    halves = join(evaluate_chunk(problem, Chunk({k: v[i:i + 2] for k, v in gains.items()})) for i in (0, 2))
    for name in trials.ERRORS:
        for key in trials.FIGURES:
            assert np.array_equal(whole.error(name)[key], halves.error(name)[key]), (name, key)
    assert whole.odometry['max'].std() > 0.0   # noisy, distinct candidates: the equality means something


def test_every_candidate_sees_the_same_noise_on_a_draw():
    """Common random numbers: equal gains anywhere in a generation give equal figures on the
    noisy harsh plant (a candidate's place changed its disturbance before), and each draw its own."""
    params = params_from_preset('harsh', max_substep=0.01)
    problem = TuningProblem('geometric_tracker', params, {'deadband_linear': np.array([0.05, 0.05])}, 2,
                            duration=3.0, settle_time=1.0)
    figures = evaluate_chunk(problem, Chunk({'k_x': np.array([2.0, 3.0, 2.0])}))
    error = figures.odometry['max']
    assert np.array_equal(error[0], error[2]) and not np.array_equal(error[0], error[1])
    assert error[0, 0] != error[0, 1]   # equal draws, different noise rows


def test_every_batch_law_has_a_search_box_inside_its_declared_ranges():
    for law in batch_names():
        space = search_space(law)
        fields = {f.name: f.metadata for f in dataclasses.fields(law_class(law).Gains)}
        for d in space.dimensions:
            assert fields[d.name]['low'] <= d.low < d.high <= fields[d.name]['high'], (law, d)


def test_draws_start_at_the_nominal_plant_and_stay_in_range():
    params = params_from_preset('harsh')
    draws = draw_plants(params, {'deadband_linear': 0.05, 'pi_kp': 0.05}, 4000, seed=2)
    assert draws['deadband_linear'][0] == 0.05 and draws['pi_kp'][0] == 0.25
    assert draws['deadband_linear'].min() == 0.0                  # clipped at the field's low bound
    assert draws['pi_kp'][1:].std() == pytest.approx(0.05, rel=0.05)
    alone = draw_plants(params, {'pi_kp': 0.05}, 4000, seed=2)
    assert np.array_equal(alone['pi_kp'], draws['pi_kp'])         # a field's draws are its own


def _plant_file(tmp_path, uncertainty=None):
    path = write_parameters(tmp_path / 'plant.yaml', {'preset': 'ideal', **SLOW})
    if uncertainty is not None:
        (tmp_path / 'plant.uncertainty.json').write_text(json.dumps(
            {'source': [], 'parameters': uncertainty, 'fit': {}}))
    return str(path)


def test_the_gains_file_holds_the_laws_gains_and_the_sibling_uncertainty_is_used(tmp_path, capsys):
    plant = _plant_file(tmp_path, {'command_delay': {'value': 0.2, 'std': 0.01}})
    out, record = tmp_path / 'gains.yaml', tmp_path / 'run.json'
    assert main(['--plant', plant, '--controller', 'smc_tracker', '--evaluations', '15', '-o', str(out),
                 '--json', str(record)] + FAST) == 0
    values = read_parameters(out)
    assert set(values) == {f.name for f in dataclasses.fields(law_class('smc_tracker').Gains)}
    assert law_class('smc_tracker').Gains(**values) is not None
    run = json.loads(record.read_text())
    assert values == run['tuned_gains'] and run['evaluations'] == 15
    assert 'uncertainty from' in run['settings']['draw_note']
    printed = capsys.readouterr().out
    assert 'default' in printed and 'tuned' in printed and 'odometry  max [mm]' in printed


def test_without_an_uncertainty_file_the_default_spread_is_said(tmp_path, capsys):
    assert main(['--plant', _plant_file(tmp_path), '--controller', 'geometric_tracker', '--evaluations', '20',
                 '-o', str(tmp_path / 'g.yaml')] + FAST) == 0
    assert 'no uncertainty file: default spread, std 10 % of command_delay, velocity_time_constant' \
        in capsys.readouterr().out


@pytest.mark.parametrize('args, message', [
    (['--controller', 'smc_stabilizer'], 'no batch form'),
    (['--controller', 'kanayama_tracker', '--gain', 'k_q=1:2'], "unknown gain(s) ['k_q']"),
    (['--controller', 'kanayama_tracker', '--gain', 'k_x=1:2000'], 'need 0 <= LOW < HIGH <= 1000'),
    (['--controller', 'kanayama_tracker', '--gain', 'k_x=0:2:log'], 'a log box needs LOW > 0'),
    (['--controller', 'kanayama_tracker', '--gain', 'k_x=1:2', '--fix', 'k_x=1'], 'both searched'),
    (['--controller', 'smc_tracker', '--gain', 'variant=1:2'], 'is a choice'),
    (['--controller', 'kanayama_tracker', '--robust', 'p200'], '--robust'),
    (['--controller', 'kanayama_tracker', '--evaluations', '5'], 'below one generation'),
    (['--controller', 'kanayama_tracker', '--settle-time', '10'], 'leaves nothing'),
    (['--controller', 'kanayama_tracker', '--draws', '0'], '--draws'),
    (['--controller', 'kanayama_tracker', '--trajectory', 'spiral'], 'unknown reference'),
    (['--controller', 'kanayama_tracker', '--uncertainty', 'missing.json'], 'not an uncertainty file'),
])
def test_bad_input_fails_with_one_line(args, message, tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(['--plant', _plant_file(tmp_path), '-o', str(tmp_path / 'g.yaml')] + FAST + args)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err, err


def test_a_bad_plant_or_uncertainty_file_fails_with_one_line(tmp_path, capsys):
    (tmp_path / 'plant.yaml').write_text('/**:\n  ros__parameters: {preset: ideal, wheel_radius: -1.0}\n')
    with pytest.raises(SystemExit) as exit_info:
        main(['--plant', str(tmp_path / 'plant.yaml'), '--controller', 'kanayama_tracker', '-o', 'g.yaml'])
    assert exit_info.value.code == 2 and 'wheel_radius' in capsys.readouterr().err
    (tmp_path / 'u.json').write_text(json.dumps({'parameters': {'inner_loop': {'value': 0, 'std': 1}}}))
    with pytest.raises(Exception, match='not numeric plant parameters'):
        read_uncertainty(tmp_path / 'u.json')


def test_a_tune_on_a_local_dask_cluster_writes_the_gains_of_one_process(tmp_path):
    plant = _plant_file(tmp_path, {'command_delay': {'value': 0.2, 'std': 0.01}})
    outputs = {}
    for label, extra in (('one', []), ('dask', ['--workers', '2'])):
        outputs[label] = tmp_path / f'{label}.yaml'
        assert main(['--plant', plant, '--controller', 'kanayama_tracker', '--evaluations', '30',
                     '-o', str(outputs[label]), '--json', str(tmp_path / f'{label}.json')] + FAST + extra) == 0
    assert read_parameters(outputs['one']) == read_parameters(outputs['dask'])
    runs = [json.loads((tmp_path / f'{label}.json').read_text()) for label in ('one', 'dask')]
    assert runs[0]['history'] == runs[1]['history'] and runs[0]['figures'] == runs[1]['figures']
