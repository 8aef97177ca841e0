"""Chunked sweeps and Monte Carlo: identical to one process, on a dask cluster too; bad runner input."""
import json

import numpy as np
import pytest

from nmr_msgs_util.errors import NmrError
from nmr_sim.batch import monte_carlo, montecarlo
from nmr_sim.studies import sweep
from nmr_sim.studies.distributed import ChunkRunner, chunk_slices

MC = dict(runs=40, duration=3.0, settle_time=1.0, seed=7)


@pytest.fixture(scope='module')
def cluster():
    """One LocalCluster of 2 worker processes (started as --workers 2 does) for the module."""
    with ChunkRunner(workers=2) as runner:
        yield runner


def _figures(result):
    """A result without what depends on where and how fast it ran."""
    result = json.loads(json.dumps(result))
    result.pop('execution')
    result.pop('wall_s', None)
    result.pop('robot_steps_per_s', None)
    for d in result.get('controllers', {}).values():
        d.pop('wall_s')
        d.pop('robot_steps_per_s')
    return result


def test_chunk_slices_cover_the_population_in_order():
    assert chunk_slices(40, chunk_size=14) == [(0, 14), (14, 14), (28, 12)]
    assert chunk_slices(4000, workers=2) == [(0, 2000), (2000, 2000)]
    assert chunk_slices(700, workers=2) == [(0, 700)]          # >= 500 robots per chunk
    assert chunk_slices(10, workers=0) == [(0, 10)]
    with pytest.raises(NmrError, match='--chunk-size'):
        chunk_slices(10, chunk_size=-1)


def test_chunked_monte_carlo_on_a_cluster_is_identical_to_one_process(cluster):
    one = monte_carlo(**MC)
    done = []
    chunked = monte_carlo(**MC, runner=cluster, chunk_size=14, progress=lambda k, n: done.append((k, n)))
    assert chunked['execution']['chunks'] == 3 * 4 and chunked['execution']['where'].startswith('2 workers')
    assert done[-1] == (12, 12) and len(done) == 12
    assert _figures(chunked) == _figures(one)
    for name, d in one['controllers'].items():
        assert np.ptp(d['per_run']['max_error_m']) > 0.005, name


def test_a_worker_reuses_freed_arrays_instead_of_faulting_them_in_anew(cluster):
    """dask's nanny starts its workers with MALLOC_TRIM_THRESHOLD_=65536, which fixes glibc's mmap
    threshold at 128 KiB: each larger array was mmap'd and faulted in page by page (a 20,000-robot
    chunk ran 8x slower than in one process). Counted, not timed: 100 arrays of 1 MiB made and
    freed in turn fault in about one array's pages once the worker's heap keeps them."""
    def faults(size, progress):
        import resource
        import numpy
        before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        for _ in range(100):
            numpy.ones(size)
        return resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before

    pages = 2 ** 20 // 4096   # of one array
    counts = cluster.map(faults, [2 ** 17] * 4)
    assert max(counts) < 10 * pages, f'page faults per 100 arrays of {pages} pages: {counts}'


def test_chunked_sweep_on_a_cluster_is_identical_to_one_process(cluster, tmp_path):
    args = ['--random', '40', '--vary', 'wheel_speed_noise=0.01:0.1', '--vary', 'k_x=1:8',
            '--vary', 'initial_lateral=-0.05:0.05', '--preset', 'mart_like', '--trajectory', 'mart',
            '--controllers', 'geometric_tracker,hgo_smc_tracker', '--duration', '3', '--window', '1',
            '--quiet', '--no-plots']
    assert sweep.main(args + ['--out', str(tmp_path / 'one')]) == 0
    assert sweep.main(args + ['--out', str(tmp_path / 'cluster'), '--scheduler', cluster.address,
                              '--chunk-size', '14']) == 0
    one, chunked = (json.loads((tmp_path / d / 'results.json').read_text()) for d in ('one', 'cluster'))
    assert chunked['execution']['chunks'] == 2 * 3
    assert _figures(chunked) == _figures(one)
    assert (tmp_path / 'one' / 'results.csv').read_text() == (tmp_path / 'cluster' / 'results.csv').read_text()
    assert len({r['steady_position_error_m'] for r in one['rows']}) == 80


def test_chunks_in_this_process_give_the_same_figures_because_noise_is_drawn_per_population(monkeypatch):
    laws = dict(MC, controllers=['smc_tracker', 'hgo_smc_tracker'])   # wheel noise; pose noise too
    one = _figures(monte_carlo(**laws))
    assert _figures(monte_carlo(**laws, chunk_size=9)) == one
    # each chunk drawing its own noise stream (no population) would change every law's runs
    plant = montecarlo.BatchPlant
    monkeypatch.setattr(montecarlo, 'BatchPlant', lambda *a, population, **k: plant(*a, **k))
    naive = _figures(monte_carlo(**laws, chunk_size=9))
    for name, d in one['controllers'].items():
        changed = np.abs(np.subtract(naive['controllers'][name]['per_run']['max_error_m'],
                                     d['per_run']['max_error_m']))
        assert np.count_nonzero(changed[9:] > 1e-6) > 20, name


@pytest.mark.parametrize('kwargs, message', [
    (dict(workers=-1), '--workers must be >= 0'),
    (dict(workers=2, scheduler='tcp://127.0.0.1:8786'), 'not both'),
    (dict(scheduler='nonsense'), 'cannot reach a dask scheduler'),
    (dict(scheduler='tcp://127.0.0.1:1', connect_timeout=0.5), 'cannot reach a dask scheduler'),
])
def test_bad_runner_input_is_one_error(kwargs, message):
    with pytest.raises(NmrError, match=message):
        with ChunkRunner(**kwargs):
            pass


@pytest.mark.parametrize('command, args, message', [
    ('sweep', ['--workers', '-1'], '--workers must be >= 0'),
    ('sweep', ['--scheduler', 'nonsense'], 'cannot reach a dask scheduler'),
    ('monte_carlo', ['--workers', '2', '--scheduler', 'tcp://127.0.0.1:8786'], 'not both'),
    ('monte_carlo', ['--chunk-size', '-3'], '--chunk-size must be >= 0'),
])
def test_bad_cli_input_is_one_line(command, args, message, tmp_path, capsys):
    if command == 'sweep':
        assert sweep.main(args + ['--out', str(tmp_path), '--quiet', '--duration', '1']) == 2
    else:
        from nmr_sim.studies.monte_carlo import main
        with pytest.raises(SystemExit) as exit_info:
            main(args + ['--out', str(tmp_path), '--quiet', '--runs', '2', '--duration', '2', '--settle-time', '1'])
        assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and 'error:' in err and message in err
