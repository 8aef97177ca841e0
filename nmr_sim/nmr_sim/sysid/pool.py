"""Many independent fits at the cost of about one: their simulations share batches.

Each fit runs scipy's ``least_squares`` in its own thread; its simulator
(``Problem.simulator``) hands the candidates to a ``SharedBatch`` and waits.
When every fit still running has handed in, one ``simulate_jobs`` call runs
them all (the batch plant's cost grows slowly with the number of robots), and
each fit goes on with its own result. A fit's numbers are those it gets
alone: the robots of a batch do not interact.
"""
from __future__ import annotations

import dataclasses
import threading
from typing import Callable, Dict, List, Sequence

from .fit import Problem, fit_models
from .simulate import Prediction, simulate_jobs


class SharedBatch:
    """Collects one simulation request from each running fit, then runs them as one batch."""

    def __init__(self, fits: int):
        self._running = fits
        self._pending: Dict[int, tuple] = {}
        self._results: Dict[int, List[Prediction]] = {}
        self._ready = threading.Condition()

    def simulator(self, fit: int) -> Callable:
        """The ``Problem.simulator`` of fit number ``fit``."""
        def simulate(base, candidates, experiments) -> List[Prediction]:
            with self._ready:
                self._pending[fit] = (base, candidates, experiments)
                self._run_if_complete()
                while fit not in self._results:
                    self._ready.wait()
                result = self._results.pop(fit)
            if isinstance(result, Exception):
                raise result
            return result
        return simulate

    def finished(self) -> None:
        """A fit ended (or failed): the others no longer wait for it."""
        with self._ready:
            self._running -= 1
            self._run_if_complete()

    def _run_if_complete(self) -> None:
        if self._pending and len(self._pending) >= self._running:
            fits = list(self._pending)
            try:
                predictions = simulate_jobs([self._pending.pop(i) for i in fits])
            except Exception as error:   # every waiting fit raises it
                predictions = [error] * len(fits)
            self._results.update(zip(fits, predictions))
            self._ready.notify_all()


def fit_many(problems: Sequence[Problem], fit: Callable = fit_models) -> list:
    """``fit(problem)`` of every problem, their simulations batched together; in order."""
    shared = SharedBatch(len(problems))
    results: list = [None] * len(problems)
    errors: list = []

    def run(i: int) -> None:
        try:
            results[i] = fit(dataclasses.replace(problems[i], simulator=shared.simulator(i)))
        except BaseException as error:  # re-raised in the caller's thread below
            errors.append(error)
        finally:
            shared.finished()

    threads = [threading.Thread(target=run, args=(i,), daemon=True) for i in range(len(problems))]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    if errors:
        raise errors[0]
    return results
