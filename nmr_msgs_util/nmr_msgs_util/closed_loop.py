"""The one closed loop of the suite: the order of a step, written once (no rclpy, no numpy).

At t_k = k dt (s), k = 0..n: the run observes the plant (``observe(k)``);
for k < n the law computes its command from the plant's measurement and
the reference of step k, and the plant integrates that command over
[t_k, t_k + dt] (``actuate(k, output)``). The lockstep nodes run the same
order over DDS.

Every loop on the cores calls ``run_steps``, each with its own plant and
records: the per-step core loop (``nmr_sim.core_loop``, one
``DiffDrivePlant``), the batch simulator (``nmr_sim.batch.loop``, N robots
in arrays; the core loop is its N = 1 case to 1e-9, tested) and the law
tests' ideal unicycle (``nmr_controllers/test/closed_loop.py``).

It lives here, in the package both nmr_sim and nmr_controllers depend on,
because nmr_sim already depends on nmr_controllers (its batch forms and the
studies' executables): the controller tests importing nmr_sim's loop would
make the package graph a cycle (nmr_controllers test-depends on nmr_sim,
which depends on nmr_controllers).
"""
from __future__ import annotations

from typing import Any, Callable


def run_steps(law, n: int, dt: float, measure: Callable[[], Any], reference_at: Callable[[int], Any],
              observe: Callable[[int], None], actuate: Callable[[int, Any], None]) -> None:
    """Run ``law`` for ``n`` steps of ``dt`` s from ``law.reset()``.

    ``measure()``: what the law sees of the plant now (a ``RobotState`` or
    its batch form); ``reference_at(k)``: the reference of t_k;
    ``observe(k)``: record the plant at t_k (k = 0..n); ``actuate(k, out)``:
    apply ``law.compute``'s output of step k to the plant over one dt
    (k = 0..n-1).
    """
    law.reset()
    for k in range(n + 1):
        observe(k)
        if k == n:
            return
        actuate(k, law.compute(k * dt, measure(), reference_at(k)))
