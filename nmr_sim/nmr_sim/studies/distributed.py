"""Chunked work on dask.distributed: the one place the studies talk to dask (no rclpy).

A study cuts its work into *chunks* (e.g. slices of a robot population for the
batch simulator, or candidates x plant draws for a tuner) and writes one *chunk
function* ``function(chunk, progress)`` returning the result of one chunk.
``ChunkRunner.map(function, chunks, progress)`` returns the results in chunk
order, wherever the chunks ran:

- ``workers=0`` and no scheduler: in this process, one chunk after the other;
  dask is not even imported. The chunk function gets a within-chunk
  ``progress(k, n)`` callback, so a single chunk still draws a fine bar.
- ``workers=N``: a ``distributed.LocalCluster`` of N single-threaded worker
  processes on this host, started when the runner is entered, closed on exit.
- ``scheduler='tcp://HOST:8786'``: a ``distributed.Client`` to a running
  cluster (``dask scheduler`` on one host, ``dask worker tcp://HOST:8786`` on
  each host, every host with this workspace's packages importable).

Workers call the chunk function with ``progress=None``; the runner's
``progress(done, total)`` then counts finished chunks. Before a worker's first chunk,
``keep_freed_memory`` undoes the malloc trim threshold dask's nanny gives its workers.
Chunk functions must be module-level (picklable) and deterministic, and their chunks plain data (numbers,
strings, numpy arrays, dataclasses): a chunk's result must not depend on where it
ran, which is what lets a study promise results identical to one process.

An iterative study (e.g. ``tune``: per iteration, candidates x plant draws cut
into chunks) enters one runner and calls ``map`` once per iteration; the
cluster stays up in between. ``chunk_slices`` cuts a population of robots into
contiguous slices sized for the batch simulator.
"""
from __future__ import annotations

import ctypes
import functools
import gc
import logging
import math
from typing import Callable, List, Optional, Sequence, Tuple

from nmr_msgs_util.errors import NmrError, one_line

#: robots per chunk below which the batch simulator's per-step overhead dominates
MIN_CHUNK = 500
#: seconds to wait for a scheduler to answer and for its first worker to join
CONNECT_TIMEOUT = 10.0

Progress = Optional[Callable[[float, int], None]]

# glibc's mallopt parameters (malloc.h) and the values a worker sets: arrays up to 32 MiB (glibc's
# ceiling) come from the heap, and its top is given back to the system only past 256 MiB free
M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3
HEAP_MMAP_THRESHOLD, HEAP_TRIM_THRESHOLD = 32 * 2 ** 20, 256 * 2 ** 20


@functools.lru_cache(maxsize=None)
def keep_freed_memory() -> bool:
    """Let this process's malloc reuse freed numpy arrays (once per process; True when set).

    dask's nanny starts every worker, local or remote, with MALLOC_TRIM_THRESHOLD_=65536
    (``distributed.nanny.pre-spawn-environ``). That also fixes glibc's mmap threshold at 128 KiB:
    every temporary array from 16,384 doubles up is then mmap'd, faulted in page by page and
    unmapped again. A batch step of 20,000 robots makes dozens of them: a Monte Carlo chunk of
    20,000 ran 36 s instead of 4.4 s (20 M page faults instead of 4 k), so 2 workers were 4x
    slower than one process. Not glibc (no ``mallopt``): nothing to do."""
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False
    return bool(mallopt(M_MMAP_THRESHOLD, HEAP_MMAP_THRESHOLD) and mallopt(M_TRIM_THRESHOLD, HEAP_TRIM_THRESHOLD))


def _on_worker(function: Callable, chunk, progress: Progress):
    """A chunk on a cluster worker: the worker's heap set up first (``keep_freed_memory``)."""
    keep_freed_memory()
    return function(chunk, progress)


def chunk_slices(total: int, workers: int = 1, chunk_size: int = 0, min_size: int = MIN_CHUNK) -> List[Tuple[int, int]]:
    """Contiguous (offset, n) slices covering ``total`` robots, in order.

    ``chunk_size`` > 0 fixes the slice length (the last may be shorter).
    Otherwise one slice per worker (``workers`` <= 1: a single slice), each of
    at least ``min_size`` robots: as few, as large chunks as keep every worker
    busy, since each batch step has a fixed cost (a chunk draws the noise of the
    1,000-robot blocks it touches, ``batch.noise``).
    """
    if total < 1:
        raise ValueError(f'a population needs at least 1 robot, got {total}')
    if chunk_size < 0:
        raise NmrError(f'--chunk-size must be >= 0 (0: automatic), got {chunk_size}')
    if not chunk_size:
        pieces = max(1, min(workers, total // max(min_size, 1)))
        chunk_size = math.ceil(total / pieces)
    return [(offset, min(chunk_size, total - offset)) for offset in range(0, total, chunk_size)]


class ChunkRunner:
    """Where chunks run: this process, a LocalCluster of ``workers`` processes, or the
    cluster at ``scheduler``; see the module docstring. Use as a context manager."""

    def __init__(self, workers: int = 0, scheduler: Optional[str] = None,
                 connect_timeout: float = CONNECT_TIMEOUT):
        if workers < 0:
            raise NmrError(f'--workers must be >= 0 (0: this process only), got {workers}')
        if workers and scheduler:
            raise NmrError('give --workers N (a local cluster) or --scheduler ADDRESS (an existing one), not both')
        self.requested_workers, self.scheduler = int(workers), scheduler or None
        self.connect_timeout = connect_timeout
        self._cluster = self._client = None

    @property
    def local(self) -> bool:
        """True when chunks run in this process."""
        return not self.requested_workers and not self.scheduler

    @property
    def workers(self) -> int:
        """Worker threads the chunks are spread over (1 in this process)."""
        if self._client is None:
            return 1
        return max(1, sum(self._client.nthreads().values()))

    @property
    def address(self) -> Optional[str]:
        """The scheduler's address (None in this process): other runners may connect to it."""
        return None if self._client is None else self._client.scheduler.address

    def __enter__(self) -> 'ChunkRunner':
        if self.local:
            return self
        import distributed   # only here: a one-process run pays no dask import
        if self.requested_workers:
            # no dashboard (its port would clash between runs); a chunk's error reaches the caller
            # as an exception, so the workers' own log of it is silenced
            self._cluster = distributed.LocalCluster(n_workers=self.requested_workers, threads_per_worker=1,
                                                     processes=True, dashboard_address=None,
                                                     silence_logs=logging.CRITICAL)
            self._client = distributed.Client(self._cluster)
            return self
        self._client = _connect(distributed, self.scheduler, self.connect_timeout)
        return self

    def __exit__(self, *exc) -> None:
        for part in (self._client, self._cluster):
            if part is not None:
                part.close()
        self._cluster = self._client = None

    def describe(self) -> str:
        if self.local:
            return 'this process'
        where = 'a local cluster' if self._cluster is not None else f'the scheduler {self.scheduler}'
        return f'{self.workers} workers of {where}'

    def map(self, function: Callable, chunks: Sequence, progress: Progress = None) -> list:
        """``[function(chunk, ...) for chunk in chunks]``, in chunk order; ``progress(done, total)``
        counts chunks (fractions in this process). A chunk's exception is raised here."""
        chunks = list(chunks)
        total = len(chunks)
        if self.local:
            return [function(chunk, _within(progress, i, total)) for i, chunk in enumerate(chunks)]
        if self._client is None:
            raise RuntimeError('enter the ChunkRunner (with ...) before mapping over a cluster')
        from distributed import as_completed
        futures = self._client.map(functools.partial(_on_worker, function), chunks, [None] * total, pure=False)
        for done, _ in enumerate(as_completed(futures), start=1):
            if progress is not None:
                progress(done, total)
        return self._client.gather(futures)


def _within(progress: Progress, index: int, total: int):
    """The chunk function's ``progress(k, n)`` for chunk ``index`` of ``total``, as overall chunks done."""
    if progress is None:
        return None
    return lambda k, n: progress(index + k / max(n, 1), total)


def _connect(distributed, address: str, timeout: float):
    """A Client to the scheduler at ``address`` with at least one worker, or NmrError."""
    try:
        client = distributed.Client(address, timeout=timeout)
    except (OSError, ValueError, TypeError) as exc:
        failure = one_line(exc)
    else:
        failure = None
    if failure is not None:
        # The half-built Client closes in its __del__. Collected later, at whatever allocation
        # the collector picked, that ran inside the next Client's start and deadlocked on
        # distributed's LoopRunner lock (the suite hung in 2 of 3 runs of test_distributed).
        # So: no exception context keeps it alive, and it goes here.
        gc.collect()
        raise NmrError(f'--scheduler {address}: cannot reach a dask scheduler ({failure})')
    try:
        client.wait_for_workers(1, timeout=timeout)
    except (OSError, TimeoutError) as exc:
        client.close()
        raise NmrError(f'--scheduler {address}: no dask worker joined within {timeout:g} s '
                       f'(start one: dask worker {address}) ({one_line(exc)})') from None
    return client


def map_chunks(function: Callable, chunks: Sequence, workers: int = 0, scheduler: Optional[str] = None,
               progress: Progress = None) -> list:
    """One-shot ``ChunkRunner(workers, scheduler).map(function, chunks, progress)``."""
    with ChunkRunner(workers, scheduler) as runner:
        return runner.map(function, chunks, progress)
