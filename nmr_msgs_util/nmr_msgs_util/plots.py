"""PNG plots of a run (matplotlib imported on first use only, headless Agg backend).

``pyplot()`` and ``save()`` are the one figure set-up of the suite (also used by
the studies' figures): Agg backend, grid, legend, PNG, figure closed.
"""
from __future__ import annotations

from pathlib import Path
from typing import List, Optional, Sequence, Tuple

import numpy as np

from nmr_msgs_util.series import PoseSeries, RunSeries, tracking_errors


def pyplot():
    """``matplotlib.pyplot`` on the headless Agg backend (imported here, so the cores run without it)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def save(fig, axes, path: Path, legend_fontsize: Optional[float] = 8, dpi: int = 110) -> Path:
    """Grid on every axis, the legend on the first (default size if ``legend_fontsize`` is None),
    the PNG at ``path``; closes the figure and returns ``path``."""
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=legend_fontsize, loc='best')
    fig.savefig(path, dpi=dpi, bbox_inches='tight')
    pyplot().close(fig)
    return path


def _marks(ax, series: PoseSeries, style: str, span: Optional[PoseSeries] = None, **kwargs) -> None:
    """Dots on ``series`` at every whole second of ``span`` (default: of itself)."""
    span = series if span is None else span
    marks = np.arange(np.ceil(span.t[0]), span.t[-1], 1.0)
    if len(marks):
        ax.plot(np.interp(marks, series.t, series.x), np.interp(marks, series.t, series.y), style, **kwargs)


def _xy_frame(ax, title: str) -> None:
    ax.set(xlabel='x [m]', ylabel='y [m]', title=title)
    ax.set_aspect('equal', 'datalim')


def _position_error(ax, t, error, *style, **kwargs) -> None:
    """|p - p_ref| on a log axis (floored at 1 um), with the 1 cm line."""
    ax.semilogy(t, np.maximum(np.hypot(error.along_track, error.lateral), 1e-6), *style, **kwargs)
    ax.axhline(0.01, color='k', ls=':', lw=1)
    ax.set_ylabel('|p - p_ref| [m]')


def _out(out_dir: Path | str) -> Path:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return out


def plot_run(run: RunSeries, out_dir: Path | str, title: str = '') -> List[Path]:
    """Writes xy.png, errors.png and velocities.png into out_dir; returns their paths."""
    plt, out = pyplot(), _out(out_dir)
    truth, ref = run.ground_truth, run.reference

    fig, ax = plt.subplots(figsize=(6, 6))
    ax.plot(ref.x, ref.y, 'k--', lw=1, label='reference')
    ax.plot(truth.x, truth.y, 'C0', lw=1.5, label='robot (ground truth)')
    if len(run.odom):
        ax.plot(run.odom.x, run.odom.y, 'C1:', lw=1, label='odometry')
    _marks(ax, truth, 'C0.', ms=4, label='1 s marks')
    _marks(ax, ref, 'k.', span=truth, ms=3)
    _xy_frame(ax, title or 'path')
    paths = [save(fig, [ax], out / 'xy.png')]

    t, error = tracking_errors(run)
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    axes[0].plot(t, error.along_track, label='along track')
    axes[0].plot(t, error.lateral, label='lateral')
    axes[0].set_ylabel('error [m]')
    _position_error(axes[1], t, error)
    axes[2].plot(t, error.heading)
    axes[2].set(ylabel='heading [rad]', xlabel='t [s]')
    axes[0].set_title(title or 'tracking error (robot frame)')
    paths.append(save(fig, axes, out / 'errors.png'))

    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for ax, name in zip(axes, ('v', 'omega')):
        ax.plot(run.cmd_vel.t, getattr(run.cmd_vel, name), 'C1', lw=1, label='commanded')
        ax.plot(truth.t, getattr(truth, name), 'C0', lw=1, label='actual')
        ax.plot(ref.t, getattr(ref, name), 'k--', lw=1, label='reference')
    axes[0].set_ylabel('v [m/s]')
    axes[1].set(ylabel='omega [rad/s]', xlabel='t [s]')
    paths.append(save(fig, axes, out / 'velocities.png'))
    return paths


def plot_comparison(runs: Sequence[Tuple[str, RunSeries]], out_dir: Path | str, title: str = '') -> List[Path]:
    """Overlay of several runs: compare_xy.png, compare_errors.png, compare_velocities.png."""
    plt, out = pyplot(), _out(out_dir)

    fig, ax = plt.subplots(figsize=(6, 6))
    ref = runs[0][1].reference if runs else None
    if ref is not None:
        ax.plot(ref.x, ref.y, 'k--', lw=1, label='reference')
    for i, (label, run) in enumerate(runs):
        ax.plot(run.ground_truth.x, run.ground_truth.y, f'C{i}', lw=1.2, label=label)
        _marks(ax, run.ground_truth, f'C{i}.', ms=4)
    _xy_frame(ax, title or 'paths (dots: 1 s marks)')
    paths = [save(fig, [ax], out / 'compare_xy.png')]

    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i, (label, run) in enumerate(runs):
        t, error = tracking_errors(run)
        _position_error(axes[0], t, error, f'C{i}', label=label)
        axes[1].plot(t, error.heading, f'C{i}')
    axes[1].set(ylabel='heading error [rad]', xlabel='t [s]')
    axes[0].set_title(title or 'tracking error')
    paths.append(save(fig, axes, out / 'compare_errors.png'))

    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for i, (label, run) in enumerate(runs):
        for ax, name, labels in ((axes[0], 'v', True), (axes[1], 'omega', False)):
            ax.plot(run.cmd_vel.t, getattr(run.cmd_vel, name), f'C{i}', lw=1,
                    label=f'{label} commanded' if labels else None)
            ax.plot(run.ground_truth.t, getattr(run.ground_truth, name), f'C{i}:', lw=1,
                    label=f'{label} actual' if labels else None)
    axes[0].set_ylabel('v [m/s]')
    axes[1].set(ylabel='omega [rad/s]', xlabel='t [s]')
    paths.append(save(fig, axes, out / 'compare_velocities.png', legend_fontsize=7))
    return paths
