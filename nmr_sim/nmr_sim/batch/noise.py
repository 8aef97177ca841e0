"""Standard normal draws for the robots of a population, one stream per block of robots.

A batch plant may hold a slice (or any rows) of a larger population, so that a study cut
into chunks (``studies.distributed``) gives the numbers one batch of all robots gives. Each
block of ``BLOCK`` robots (the last may be shorter) has its own generator: block 0 the
stream's seed itself, block b its child b - 1 (``SeedSequence.spawn``). Each call draws a
(block size, width) array from every block the plant's rows fall in, whole, and keeps the
plant's rows. So a population of up to ``BLOCK`` robots, the single plant's N = 1 included,
draws exactly what one generator drawing (total, width) per call would; and a chunk draws
only its own blocks, not the whole population's (which had cost a chunk of 2,000 robots of
4,000 12 % more CPU than 2,000 alone: the speed-up of two workers was capped by it).
"""
from __future__ import annotations

import numpy as np

BLOCK = 1000  # robots per noise stream (a Monte Carlo study's default population is one block)


class PopulationNoise:
    """Draws (width, n) standard normals per call for ``rows`` (a slice or an index array of
    n rows) of a population of ``total`` robots, from the streams of ``seed`` (see the module
    docstring)."""

    def __init__(self, seed: np.random.SeedSequence, rows, total: int, width: int):
        index = np.arange(total)[rows]
        blocks = np.unique(index // BLOCK)
        self.blocks = tuple(int(b) for b in blocks)   # the blocks drawn, each whole, per call
        seeds = [seed] + seed.spawn(int(blocks[-1]))   # every block's seed up to the last used
        self._generators = [np.random.default_rng(seeds[b]) for b in blocks]
        sizes = [min(BLOCK, total - b * BLOCK) for b in blocks]
        starts = np.concatenate(([0], np.cumsum(sizes)))
        self._buffer = np.empty((starts[-1], width))
        self._parts = [self._buffer[a:b] for a, b in zip(starts[:-1], starts[1:])]
        # the rows' positions in the buffer: a slice (no copy) when they are one run
        block_of = np.searchsorted(blocks, index // BLOCK)
        position = starts[block_of] + index - blocks[block_of] * BLOCK
        contiguous = len(position) > 0 and np.array_equal(position, np.arange(position[0], position[0] + len(position)))
        self._select = slice(int(position[0]), int(position[0]) + len(position)) if contiguous else position

    def draw(self) -> np.ndarray:
        """The next (width, n) standard normals (a view for contiguous rows: use before the next call)."""
        for generator, part in zip(self._generators, self._parts):
            generator.standard_normal(out=part)
        return self._buffer[self._select].T
