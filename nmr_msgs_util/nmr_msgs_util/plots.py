"""PNG plots of a run (matplotlib imported here only, headless Agg backend)."""
from __future__ import annotations

from pathlib import Path
from typing import List, Sequence, Tuple

import numpy as np

from nmr_msgs_util.series import RunSeries, tracking_errors


def _pyplot():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def plot_run(run: RunSeries, out_dir: Path | str, title: str = '') -> List[Path]:
    """Writes xy.png, errors.png and velocities.png into out_dir; returns their paths."""
    plt = _pyplot()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    truth, ref = run.ground_truth, run.reference
    paths = []

    fig, ax = plt.subplots(figsize=(6, 6))
    ax.plot(ref.x, ref.y, 'k--', lw=1, label='reference')
    ax.plot(truth.x, truth.y, 'C0', lw=1.5, label='robot (ground truth)')
    if len(run.odom):
        ax.plot(run.odom.x, run.odom.y, 'C1:', lw=1, label='odometry')
    marks = np.arange(np.ceil(truth.t[0]), truth.t[-1], 1.0)
    if len(marks):
        ax.plot(np.interp(marks, truth.t, truth.x), np.interp(marks, truth.t, truth.y), 'C0.', ms=4,
                label='1 s marks')
        ax.plot(np.interp(marks, ref.t, ref.x), np.interp(marks, ref.t, ref.y), 'k.', ms=3)
    ax.set(xlabel='x [m]', ylabel='y [m]', title=title or 'path')
    ax.set_aspect('equal', 'datalim')
    ax.grid(True, alpha=0.3)
    ax.legend(loc='best', fontsize=8)
    paths.append(out / 'xy.png')
    fig.savefig(paths[-1], dpi=110, bbox_inches='tight')
    plt.close(fig)

    t, error = tracking_errors(run)
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    axes[0].plot(t, error.along_track, label='along track')
    axes[0].plot(t, error.lateral, label='lateral')
    axes[0].set_ylabel('error [m]')
    axes[1].semilogy(t, np.maximum(np.hypot(error.along_track, error.lateral), 1e-6))
    axes[1].axhline(0.01, color='k', ls=':', lw=1)
    axes[1].set_ylabel('|p - p_ref| [m]')
    axes[2].plot(t, error.heading)
    axes[2].set(ylabel='heading [rad]', xlabel='t [s]')
    for a in axes:
        a.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[0].set_title(title or 'tracking error (robot frame)')
    paths.append(out / 'errors.png')
    fig.savefig(paths[-1], dpi=110, bbox_inches='tight')
    plt.close(fig)

    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    axes[0].plot(run.cmd_vel.t, run.cmd_vel.v, 'C1', lw=1, label='commanded')
    axes[0].plot(truth.t, truth.v, 'C0', lw=1, label='actual')
    axes[0].plot(ref.t, ref.v, 'k--', lw=1, label='reference')
    axes[0].set_ylabel('v [m/s]')
    axes[1].plot(run.cmd_vel.t, run.cmd_vel.omega, 'C1', lw=1)
    axes[1].plot(truth.t, truth.omega, 'C0', lw=1)
    axes[1].plot(ref.t, ref.omega, 'k--', lw=1)
    axes[1].set(ylabel='omega [rad/s]', xlabel='t [s]')
    for a in axes:
        a.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    paths.append(out / 'velocities.png')
    fig.savefig(paths[-1], dpi=110, bbox_inches='tight')
    plt.close(fig)
    return paths


def plot_comparison(runs: Sequence[Tuple[str, RunSeries]], out_dir: Path | str, title: str = '') -> List[Path]:
    """Overlay of several runs: compare_xy.png, compare_errors.png, compare_velocities.png."""
    plt = _pyplot()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []

    fig, ax = plt.subplots(figsize=(6, 6))
    for i, (label, run) in enumerate(runs):
        ref, truth = run.reference, run.ground_truth
        if i == 0:
            ax.plot(ref.x, ref.y, 'k--', lw=1, label='reference')
        ax.plot(truth.x, truth.y, f'C{i}', lw=1.2, label=label)
        marks = np.arange(np.ceil(truth.t[0]), truth.t[-1], 1.0)
        if len(marks):
            ax.plot(np.interp(marks, truth.t, truth.x), np.interp(marks, truth.t, truth.y), f'C{i}.', ms=4)
    ax.set(xlabel='x [m]', ylabel='y [m]', title=title or 'paths (dots: 1 s marks)')
    ax.set_aspect('equal', 'datalim')
    ax.grid(True, alpha=0.3)
    ax.legend(loc='best', fontsize=8)
    paths.append(out / 'compare_xy.png')
    fig.savefig(paths[-1], dpi=110, bbox_inches='tight')
    plt.close(fig)

    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i, (label, run) in enumerate(runs):
        t, error = tracking_errors(run)
        axes[0].semilogy(t, np.maximum(np.hypot(error.along_track, error.lateral), 1e-6), f'C{i}', label=label)
        axes[1].plot(t, error.heading, f'C{i}')
    axes[0].axhline(0.01, color='k', ls=':', lw=1)
    axes[0].set_ylabel('|p - p_ref| [m]')
    axes[1].set(ylabel='heading error [rad]', xlabel='t [s]')
    for a in axes:
        a.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[0].set_title(title or 'tracking error')
    paths.append(out / 'compare_errors.png')
    fig.savefig(paths[-1], dpi=110, bbox_inches='tight')
    plt.close(fig)

    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for i, (label, run) in enumerate(runs):
        axes[0].plot(run.cmd_vel.t, run.cmd_vel.v, f'C{i}', lw=1, label=f'{label} commanded')
        axes[0].plot(run.ground_truth.t, run.ground_truth.v, f'C{i}:', lw=1, label=f'{label} actual')
        axes[1].plot(run.cmd_vel.t, run.cmd_vel.omega, f'C{i}', lw=1)
        axes[1].plot(run.ground_truth.t, run.ground_truth.omega, f'C{i}:', lw=1)
    axes[0].set_ylabel('v [m/s]')
    axes[1].set(ylabel='omega [rad/s]', xlabel='t [s]')
    for a in axes:
        a.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7)
    paths.append(out / 'compare_velocities.png')
    fig.savefig(paths[-1], dpi=110, bbox_inches='tight')
    plt.close(fig)
    return paths
