"""Batch simulation: N robots x T steps in numpy, no per-robot Python loop (no rclpy).

``BatchPlant`` (the 'first_order' DiffDrivePlant, per-robot parameter
arrays), ``batch_law`` (geometric tracker, Kanayama, SMC and HGO-SMC on
arrays, sharing the laws' own math), ``run_batch`` / ``summarise_batch`` (the closed loop),
``monte_carlo`` (randomised robustness runs, distributions per controller).
"""
from nmr_controllers.law_table import batch_law, batch_names

from .loop import run_batch, summarise_batch
from .montecarlo import PERTURBATIONS, monte_carlo
from .plant import BatchPlant, stack_params

BATCH_LAWS = batch_names()   # the laws with a batch form, in law-table order

__all__ = ['BatchPlant', 'stack_params', 'batch_law', 'BATCH_LAWS', 'run_batch', 'summarise_batch',
           'monte_carlo', 'PERTURBATIONS']
