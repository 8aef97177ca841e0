"""What ``tune`` prints and writes: default vs tuned side by side, the gains file's comment (pure)."""
from __future__ import annotations

from typing import Dict, List, Mapping

import numpy as np

from nmr_sim.studies.trials import ERRORS, ChunkFigures

#: (figure, label, scale to the printed unit, worst is the largest)
ROWS = (('max', 'max [mm]', 1000.0, True), ('rms', 'rms [mm]', 1000.0, True), ('below', 'time below [%]', 100.0, False))
LABELS = ('default', 'tuned')


def figures_json(figures: ChunkFigures) -> Dict[str, object]:
    """The per-draw figures of one candidate ((1, D) arrays) as lists."""
    out: Dict[str, object] = {name: {key: figures.error(name)[key][0].tolist() for key, *_ in ROWS}
                              for name in ERRORS}
    out['survived'] = figures.survived[0].tolist()
    return out


def draw_statistics(values: np.ndarray, worst_is_largest: bool):
    """(nominal = draw 0, median, worst) of one candidate's per-draw values."""
    return values[0], float(np.median(values)), float(values.max() if worst_is_largest else values.min())


def _figure_rows(figures: Mapping[str, ChunkFigures], threshold_mm: float) -> List[str]:
    lines = []
    for name in ERRORS:
        for key, label, scale, largest in ROWS:
            label = label.replace('time below', f'< {threshold_mm:g} mm')
            stats = {k: draw_statistics(figures[k].error(name)[key][0] * scale, largest) for k in LABELS}
            cells = ''.join(f'{v:>9.1f}' for k in LABELS for v in stats[k])
            ratio = stats['default'][2] / stats['tuned'][2] if largest and stats['tuned'][2] > 0 else None
            lines.append(f'{name:<9} {label:<16}{cells}' + (f'{ratio:>10.1f} x' if ratio is not None else ''))
    diverged = {k: int(figures[k].diverged.sum()) for k in LABELS}
    draws = figures['tuned'].survived.shape[1]
    lines.append(f'{"diverged":<9} {"draws":<16}{diverged["default"]:>27d}{diverged["tuned"]:>27d}   (of {draws})')
    return lines


def comparison_table(record: Mapping[str, object], figures: Mapping[str, ChunkFigures]) -> str:
    """The settings, the gains and the figures of default vs tuned (nominal / median / worst draw)."""
    s = record['settings']
    lines = [f'tune {s["controller"]}: plant {s["plant"]}, {s["feedback"]} feedback, {s["trajectory"]} '
             f'({s["duration_s"]:g} s), {_draws(s["draws"])} ({s["draw_note"]})',
             f'cost: {s["robust"]} over the draws of the {s["objective"]} {s["error"]} error after '
             f'{s["settle_time_s"]:g} s; {record["evaluations"]} evaluations (population {record["population"]}) '
             f'({s["ran_on"]}): {record["wall_s"]:.0f} s wall, {record["cpu_s"]:.1f} s CPU of this process '
             f'({record["evaluations_per_cpu_s"]:.2f} evaluations per CPU s, '
             f'{record["evaluations"] / max(record["wall_s"], 1e-9):.2f} per wall s)',
             f'{"gain":<24}{"default":>12}{"tuned":>12}']
    for name, tuned in record['tuned_gains'].items():
        default = record['default_gains'][name]
        mark = '  *' if name in s['searched'] else ('  fixed' if name in s['fixed'] else '')
        lines.append(f'{name:<24}{_value(default):>12}{_value(tuned):>12}{mark}')
    lines.append('(* searched)')
    lines.append(f'{"":<26}{"-------- default --------":>27}{"--------- tuned ---------":>27}')
    lines.append(f'{"error":<9} {"figure":<16}' + f'{"nominal":>9}{"median":>9}{"worst":>9}' * 2
                 + f'{"worst ratio":>14}')
    lines.extend(_figure_rows(figures, 1000.0 * s['threshold_m']))
    return '\n'.join(lines)


def _draws(n: int) -> str:
    return f'{n} plant draw' + ('' if n == 1 else 's')


def _value(value) -> str:
    return value if isinstance(value, str) else f'{value:.4g}'


def gains_comment(record: Mapping[str, object]) -> str:
    """The gains file's header: what was tuned on what, and the cost it reached."""
    s = record['settings']
    return (f'{s["controller"]} gains tuned by `ros2 run nmr_sim tune` on plant {s["plant"]} ({s["feedback"]} feedback),\n'
            f'{s["trajectory"]} path, {_draws(s["draws"])}, cost {record["cost"]:.4g} ({s["robust"]} {s["objective"]} {s["error"]} error '
            f'after {s["settle_time_s"]:g} s), seed {s["seed"]}, {record["evaluations"]} evaluations.\n'
            f'load: ros2 run nmr_controllers {s["controller"]} --ros-args --params-file FILE')
