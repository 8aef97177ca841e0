"""What ``identify`` writes besides the plant file: the uncertainty JSON, the text summary, the plots."""
from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Dict, List

import numpy as np

from nmr_msgs_util.plots import pyplot, save
from nmr_sim.plant import PlantParams
from nmr_sim.sysid.identify import AXES, Identification

UNITS = {f.name: f.metadata.get('unit', '') for f in dataclasses.fields(PlantParams)}
AXIS_UNITS = {'v': 'm/s', 'omega': 'rad/s'}


def uncertainty_json(result: Identification, sources: List[str]) -> Dict[str, object]:
    """The ``<stem>.uncertainty.json`` document (the format ``tune`` reads): every fitted field
    with its value and one std; the fit per axis; the model and the costs of those tried."""
    return {'source': sources, 'model': result.inner_loop,
            'parameters': {name: {'value': float(result.fields[name]), 'std': std}
                           for name, std in sorted(result.std.items())},
            'fit': {axis: {'r2': f['r2'], 'rms': f['rms']} for axis, f in result.axes.items()},
            'axes': result.axes, 'model_costs': result.model_costs}


def write_uncertainty(path: Path, result: Identification, sources: List[str]) -> Path:
    path.write_text(json.dumps(uncertainty_json(result, sources), indent=2) + '\n')
    return path


def summary(result: Identification) -> str:
    """The fitted fields with their std and unit, then the fit per axis."""
    lines = [f'model: {result.inner_loop} wheel loop (costs: '
             + ', '.join(f'{k} {v:.4g}' for k, v in result.model_costs.items()) + ')',
             f'{"parameter":<30} {"value":>11} {"std":>10}  unit']
    for name, std in sorted(result.std.items()):
        lines.append(f'{name:<30} {result.fields[name]:>11.5g} {std:>10.2g}  {UNITS.get(name, "")}')
    lines.append(f'{"axis":<6} {"R^2":>7} {"RMS":>9} {"gain":>7} {"dead time":>10} {"deadband":>9} {"accel limit":>12}')
    for axis, f in result.axes.items():
        lines.append(f'{axis:<6} {f["r2"]:>7.4f} {f["rms"]:>9.4g} {f["static_gain"]:>7.4f} {f["dead_time"]:>9.3f}s '
                     f'{f["deadband"]:>9.4g} {f["accel_limit"]:>12.4g}  ({AXIS_UNITS[axis]})')
    return '\n'.join(lines)


def plot_fits(result: Identification, out_dir: Path) -> List[Path]:
    """Per record: measured vs simulated v and omega, and the residuals (one PNG each)."""
    plt = pyplot()
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for i, (e, (v, omega)) in enumerate(zip(result.experiments, result.predictions)):
        t = e.t[1:] - e.t[0]
        fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
        for ax, axis, simulated in ((axes[0], 'v', v), (axes[1], 'omega', omega)):
            ax.plot(t, getattr(e, f'{axis}_cmd'), color='0.7', lw=0.8, label='command')
            ax.plot(t, getattr(e, axis), lw=0.8, label='measured (odometry)')
            ax.plot(t, simulated, lw=0.8, label='identified plant')
            r2 = result.axes.get(axis, {}).get('r2', np.nan)
            ax.set_ylabel(f'{axis} ({AXIS_UNITS[axis]})')
            ax.set_title(f'{axis}: R^2 = {r2:.4f}', fontsize=9)
        for axis, simulated in zip(AXES, (v, omega)):
            axes[2].plot(t, getattr(e, axis) - simulated, lw=0.6, label=f'{axis} residual')
        axes[2].set_ylabel('measured - simulated')
        axes[2].set_xlabel('t (s)')
        axes[2].legend(fontsize=8)
        fig.suptitle(f'{Path(e.source).name}: {result.inner_loop} loop', fontsize=10)
        paths.append(save(fig, axes, out_dir / f'fit_{i}_{Path(e.source).name or "record"}.png'))
    return paths
