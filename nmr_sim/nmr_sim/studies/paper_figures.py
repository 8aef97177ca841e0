"""One PNG per figure of the seed papers, from recorded runs (matplotlib, Agg)."""
from __future__ import annotations

from pathlib import Path
from typing import Dict

import numpy as np

from nmr_msgs_util.plots import pyplot, save
from nmr_msgs_util.series import RunSeries, tracking_errors
from nmr_sim.studies.paper_cases import Case, Figure


def _errors(ax_column, run: RunSeries, case: Case, label: str) -> None:
    t, e = tracking_errors(run)
    ref_v = np.interp(t, run.reference.t, run.reference.v)
    dz = e.heading + case.alpha * e.lateral * np.sign(ref_v)
    for ax, series in zip(ax_column, (e.along_track, e.lateral, dz)):
        ax.plot(t, series, lw=1.2, label=label)


def draw(figure: Figure, cases: Dict[str, Case], runs: Dict[str, RunSeries], out_dir: Path) -> Path:
    """The figure's PNG; its first case is drawn last, i.e. on top."""
    plt = pyplot()
    kind = figure.kind
    figure = Figure(figure.key, figure.paper, figure.caption, kind, list(reversed(figure.cases)))
    if kind == 'errors':
        fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
        for key in figure.cases:
            _errors(axes, runs[key], cases[key], cases[key].label)
        for ax, name in zip(axes, ('dx^v [m]', 'dy^v [m]', 'dz^v [rad]')):
            ax.set_ylabel(name)
        axes[-1].set_xlabel('t [s]')
    elif kind == 'xy':
        fig, ax = plt.subplots(figsize=(6.5, 6))
        ref = runs[figure.cases[0]].reference
        ax.plot(ref.x, ref.y, 'k--', lw=1, label='reference')
        marks = np.arange(0.0, ref.t[-1], 1.0)
        ax.plot(np.interp(marks, ref.t, ref.x), np.interp(marks, ref.t, ref.y), 'k.', ms=4, label='1 s marks')
        for key in figure.cases:
            truth = runs[key].ground_truth
            ax.plot(truth.x, truth.y, lw=1.2, label=cases[key].label)
        ax.set(xlabel='x [m]', ylabel='y [m]')
        ax.set_aspect('equal', 'datalim')
        axes = [ax]
    elif kind == 'abs_error':
        fig, ax = plt.subplots(figsize=(8, 4))
        for key in figure.cases:
            t, e = tracking_errors(runs[key])
            ax.plot(t, 1000 * np.hypot(e.along_track, e.lateral), lw=1.2, label=cases[key].label)
        ax.axhline(10.0, color='k', ls=':', lw=1, label='1 cm')
        ax.set(xlabel='t [s]', ylabel='|(dx, dy)| [mm]')
        axes = [ax]
    elif kind == 'inputs':
        fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
        for key in figure.cases:
            cmd = runs[key].cmd_vel
            axes[0].plot(cmd.t, cmd.v, lw=1, label=cases[key].label)
            axes[1].plot(cmd.t, cmd.omega, lw=1)
        axes[0].set_ylabel('v [m/s]')
        axes[1].set(ylabel='omega [rad/s]', xlabel='t [s]')
    elif kind == 'states':
        fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
        for key in figure.cases:
            truth = runs[key].ground_truth
            for ax, series in zip(axes, (truth.x, truth.y, truth.yaw)):
                ax.plot(truth.t, series, lw=1.2, label=cases[key].label)
        for ax, name in zip(axes, ('x [m]', 'y [m]', 'yaw [rad]')):
            ax.set_ylabel(name)
        axes[-1].set_xlabel('t [s]')
    else:
        raise ValueError(f'unknown figure kind {kind!r}')
    axes[0].set_title(f'{figure.paper}, {figure.caption}', fontsize=10)
    out_dir.mkdir(parents=True, exist_ok=True)
    return save(fig, axes, out_dir / f'{figure.key}.png', dpi=100)
