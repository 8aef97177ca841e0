"""batch.noise: chunks of a population draw what one batch of all of it draws, each only its blocks."""
import numpy as np

from nmr_sim.batch.noise import BLOCK, PopulationNoise


def draws(rows, total, width=2, calls=3, seed=7):
    noise = PopulationNoise(np.random.SeedSequence(seed).spawn(2)[0], rows, total, width)
    return np.stack([noise.draw().copy() for _ in range(calls)]), noise


def test_one_block_is_one_generator_drawing_the_whole_population():
    # what the batch plant drew before blocks, and the single plant's stream at N = 1
    expected = np.random.default_rng(np.random.SeedSequence(7).spawn(2)[0])
    got, _ = draws(slice(0, 300), 300)
    for k in range(3):
        assert np.array_equal(got[k], expected.standard_normal((300, 2)).T)


def test_chunks_and_rows_of_a_population_get_its_numbers():
    total = 2 * BLOCK + 500
    whole, _ = draws(slice(0, total), total)
    for lo, hi in ((0, 1200), (1200, 2000), (2000, total), (BLOCK, 2 * BLOCK)):
        part, noise = draws(slice(lo, hi), total)
        assert np.array_equal(part, whole[:, :, lo:hi]), (lo, hi)
        assert noise.blocks == tuple(range(lo // BLOCK, (hi - 1) // BLOCK + 1))   # its blocks only
    rows = np.array([2400, 5, 5, 1999])   # any rows, shared ones too (common random numbers)
    picked, _ = draws(rows, total)
    assert np.array_equal(picked, whole[:, :, rows])
