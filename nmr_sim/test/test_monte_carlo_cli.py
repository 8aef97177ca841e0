"""The monte_carlo command: distributions per controller, JSON + CDF plot, one-line errors."""
import json

import pytest

from nmr_sim.studies.monte_carlo import main


def test_writes_distributions_for_every_controller(tmp_path, capsys):
    assert main(['--runs', '24', '--duration', '6', '--out', str(tmp_path), '--quiet']) == 0
    result = json.loads((tmp_path / 'results.json').read_text())
    assert sorted(result['controllers']) == ['geometric_tracker', 'hgo_smc_tracker', 'kanayama_tracker', 'smc_tracker']
    for name, d in result['controllers'].items():
        runs = d['per_run']['max_error_m']
        assert len(runs) == 24 and all(0.0 < e < 0.5 for e in runs), name
        ordered = sorted(runs)
        assert d['max_error_m']['p50'] == pytest.approx((ordered[11] + ordered[12]) / 2, rel=1e-12)
    assert (tmp_path / 'max_error_cdf.png').stat().st_size > 10_000
    table = capsys.readouterr().out
    assert 'hgo_smc_tracker' in table and 'max error p5/p50/p95/p99 mm' in table


@pytest.mark.parametrize('args, message', [
    (['--controllers', 'smc_stabilizer'], 'no batch form'),
    (['--runs', '0'], '--runs must be >= 1'),
    (['--preset', 'nonsense'], 'nonsense'),
])
def test_bad_input_fails_with_one_line(args, message, tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(args + ['--out', str(tmp_path), '--quiet', '--runs', args[1] if args[0] == '--runs' else '2'])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err
