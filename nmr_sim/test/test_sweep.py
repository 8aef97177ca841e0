"""The sweep command: a small grid end to end, outputs, one-line errors."""
import csv
import json

import pytest

from nmr_sim.studies.sweep import main


def test_small_grid_writes_csv_json_and_plot(tmp_path, capsys):
    out = tmp_path / 'sweep'
    code = main(['--vary', 'v_ref=0.2,1.0', '--vary', 'k_z=2,5', '--duration', '50', '--window', '8',
                 '--out', str(out), '--quiet'])
    assert code == 0
    rows = list(csv.DictReader(open(out / 'results.csv')))
    assert len(rows) == 2 * 2 * 2  # 2 controllers x 2 v_ref x 2 k_z (a geometric gain only)
    result = json.loads((out / 'results.json').read_text())
    assert result['points_per_controller'] == 4 and len(result['rows']) == 8
    assert (out / 'steady_state_vs_v_ref.png').stat().st_size > 1000
    # seed 001's claim on the paper_deadband plant, radius 1 m: the geometric tracker's steady
    # state does not depend on v_ref; with K_x = K_z = 5 it is the closed form 14.56 mm
    geometric = [r for r in result['rows'] if r['controller'] == 'geometric_tracker' and r['k_z'] == 5.0]
    assert [r['steady_position_error_m'] for r in geometric] == pytest.approx([0.01456, 0.01456], abs=2e-4)
    # Kanayama (its own gains): the lateral error moves by millimetres between 0.2 and 1 m/s
    kanayama = {r['v_ref']: r for r in result['rows'] if r['controller'] == 'kanayama_tracker' and r['k_z'] == 5.0}
    assert kanayama[0.2]['steady_lateral_m'] - kanayama[1.0]['steady_lateral_m'] < -2e-3
    assert 'robot-steps/s' in capsys.readouterr().out


def test_random_sampling_is_seeded(tmp_path):
    args = ['--random', '5', '--vary', 'deadband_linear=0:0.05', '--vary', 'k_x=1:8', '--trajectory', 'line',
            '--duration', '5', '--quiet', '--no-plots', '--controllers', 'geometric_tracker']
    assert main(args + ['--out', str(tmp_path / 'a')]) == 0
    assert main(args + ['--out', str(tmp_path / 'b')]) == 0
    a = json.loads((tmp_path / 'a' / 'results.json').read_text())['rows']
    b = json.loads((tmp_path / 'b' / 'results.json').read_text())['rows']
    assert a == b and len(a) == 5
    assert all(0.0 <= r['deadband_linear'] <= 0.05 for r in a)


@pytest.mark.parametrize('args, message', [
    (['--vary', 'v_ref=abc'], 'not a number'),
    (['--vary', 'nonsense=1,2'], 'unknown axis'),
    (['--controllers', 'smc_stabilizer'], 'no batch form'),
    (['--preset', 'harsh'], "supports 'first_order' only"),
    (['--vary', 'v_ref=0:1'], 'needs --random'),
    (['--dt', '-1'], '--dt must be > 0'),
    (['--no-such-option'], 'unrecognized arguments'),
])
def test_bad_input_fails_with_one_line(tmp_path, capsys, args, message):
    with pytest.raises(SystemExit) if args == ['--no-such-option'] else _returns(2):
        assert main(args + ['--out', str(tmp_path), '--quiet']) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith('sweep: error:') and message in err
    assert len(err.splitlines()) == 1


class _returns:
    def __init__(self, code):
        self.code = code

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False
