"""``ros2 run nmr_sim reproduce``: every scenario of both seed papers, recorded, plotted, judged.

Runs each case of ``nmr_sim.studies.paper_cases`` as a lockstep closed loop over DDS
(plant, reference, controller and recorder as separate processes), records
its bag under ``--out`` (default bags/reproduce), writes one PNG per figure
of the papers, and prints the papers' claims with the measured number and a
verdict (holds / does not hold / holds only in part); the table is also
written as claims.md and claims.json.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from nmr_msgs_util.errors import NmrError
from nmr_msgs_util.metrics import total_variation_rate
from nmr_msgs_util.series import RunSeries, load_run, tracking_errors
from nmr_sim.studies.demo import fresh_bag_dir, run_scenario
from nmr_sim.studies.process_runner import allocate_domain
from nmr_sim.studies.paper_cases import FIGURES, Case, cases
from nmr_sim.studies.paper_figures import draw

HOLDS, FAILS, PARTLY = 'holds', 'does not hold', 'holds only in part'
Runs = Dict[str, RunSeries]


def steady(run: RunSeries, seconds: float = 10.0):
    """Mean (along, lateral, heading) and the position-error std over the last ``seconds``."""
    t, e = tracking_errors(run)
    m = t >= t[-1] - seconds
    return (float(e.along_track[m].mean()), float(e.lateral[m].mean()), float(e.heading[m].mean()),
            float(np.hypot(e.along_track, e.lateral)[m].std()))


def final_distance(run: RunSeries) -> float:
    t, e = tracking_errors(run)
    return float(math.hypot(e.along_track[-1], e.lateral[-1]))


def lateral_after_distance(run: RunSeries, distance: float) -> float:
    """|dy| / |dy(0)| once the reference has covered ``distance`` metres."""
    t, e = tracking_errors(run)
    covered = np.concatenate([[0.0], np.cumsum(np.abs(np.interp(t[1:], run.reference.t, run.reference.v))
                                                * np.diff(t))])
    i = min(int(np.searchsorted(covered, distance)), len(t) - 1)
    return float(abs(e.lateral[i]) / abs(e.lateral[0]))


@dataclass(frozen=True)
class Claim:
    paper: str
    where: str
    text: str
    judge: Callable[[Runs], Tuple[str, str]]


#: every claim of the papers with its judge, in the table's order (the order of the judges below)
CLAIMS: List[Claim] = []


def claim(paper: str, where: str, text: str):
    """Register the decorated ``judge(runs) -> (measured, verdict)`` as the judge of one claim."""
    def register(judge: Callable[[Runs], Tuple[str, str]]):
        CLAIMS.append(Claim(paper, where, text, judge))
        return judge
    return register


@claim('seed 001', 'Sec. 7, Fig. 9', 'On an ideal MR the initial errors vanish')
def _sim1(r: Runs):
    worst = max(final_distance(r[f'seed001_sim1_v{v}']) for v in (1.0, 0.5, 0.25))
    return f'largest final ‖(dx, dy)‖ = {worst * 1e3:.3f} mm', HOLDS if worst < 1e-3 else FAILS


@claim('seed 001', 'App. B', 'The lateral error converges geometrically: per metre covered, the same for every v_ref')
def _geometric_convergence(r: Runs):
    shrink = [lateral_after_distance(r[f'seed001_sim1_v{v}'], 2.0) for v in (1.0, 0.5, 0.25)]
    spread = max(shrink) / min(shrink)
    text = 'dy after 2 m / dy(0) = ' + ', '.join(f'{s:.3f}' for s in shrink) + ' for v = 1, 0.5, 0.25'
    return text, HOLDS if spread < 1.5 and max(shrink) < 0.3 else FAILS


@claim('seed 001', 'Sec. 7, Fig. 10', 'A velocity deadband on a line gives an along-track error but no lateral or '
       'orientation error')
def _sim2(r: Runs):
    dx, dy, dphi, _ = steady(r['seed001_sim2_v1.0'])
    ok = abs(dx - (-0.05 / 5.0)) < 1e-3 and abs(dy) < 1e-3 and abs(dphi) < 1e-3
    return (f'dx_ss = {dx * 1e3:.2f} mm (closed form -d_v/K_x = -10 mm), dy_ss = {dy * 1e3:.3f} mm, '
            f'dphi_ss = {dphi * 1e3:.3f} mrad', HOLDS if ok else FAILS)


@claim('seed 001', 'Sec. 7, Fig. 11', 'The steady-state error grows as the radius v/omega decreases, until no steady '
       'state exists')
def _sim3(r: Runs):
    ss = [math.hypot(*steady(r[f'seed001_sim3_v{v}'])[:2]) for v in (1.0, 0.5, 0.25)]
    wobble = steady(r['seed001_sim3_v0.03'])[3]
    grows = ss[0] < ss[1] < ss[2]
    text = ('‖p‖_ss = ' + ', '.join(f'{s * 1e3:.1f}' for s in ss) + ' mm for radius 1, 0.5, 0.25 m; '
            f'radius 0.03 m: error std {wobble * 1e3:.1f} mm over the last 10 s')
    return text, HOLDS if grows and wobble > 1e-3 else (PARTLY if grows else FAILS)


@claim('seed 001', 'Sec. 7, Fig. 12', 'For a constant radius the steady state is the same for every v_ref')
def _sim4(r: Runs):
    ss = [math.hypot(*steady(r[f'seed001_sim4_v{v}'])[:2]) for v in (1.0, 0.5, 0.25, 0.03)]
    spread = max(ss) - min(ss)
    text = '‖p‖_ss = ' + ', '.join(f'{s * 1e3:.2f}' for s in ss) + ' mm for v = 1, 0.5, 0.25, 0.03 m/s'
    return text, HOLDS if spread < 1e-3 else FAILS


@claim('seed 001', 'Sec. 1, App. C', "Kanayama's steady-state error grows as v_ref falls (as 1/v_ref)")
def _kanayama(r: Runs):
    dy = [abs(steady(r[f'seed001_kanayama_v{v}'])[1]) for v in (1.0, 0.5, 0.25, 0.03)]
    text = '‖dy_ss‖ = ' + ', '.join(f'{d * 1e3:.2f}' for d in dy) + ' mm for v = 1, 0.5, 0.25, 0.03 m/s'
    return text, HOLDS if dy[-1] > 4 * dy[0] else FAILS


@claim('seed 001', 'Sec. 9, Fig. 17', 'On the MART path the absolute error stays below 1 cm almost all the time')
def _mart(r: Runs):
    shares = {}
    for key in ('seed001_mart', 'seed001_mart_kanayama'):
        t, e = tracking_errors(r[key])
        shares[key] = float(np.mean(np.hypot(e.along_track, e.lateral) < 0.01))
    text = (f'time below 1 cm: geometric {shares["seed001_mart"]:.0%}, '
            f'Kanayama {shares["seed001_mart_kanayama"]:.0%} (mart_like plant)')
    share = shares['seed001_mart']
    return text, HOLDS if share > 0.9 else (PARTLY if share > 0.5 else FAILS)


@claim('seed 000', 'Sec. III.A, Thm. 1, Fig. 2-4', 'The SMC law (17) stabilises the robot at the set-point '
       '(globally)')
def _stabilizer(r: Runs):
    published = final_distance(r['seed000_stabilizer_as_published'])
    converging = final_distance(r['seed000_stabilizer_converging'])
    return (f'as published: {published:.3f} m from the set-point after 20 s (theta -> 0, then stuck); '
            f'Aicardi variant: {converging * 1e3:.3f} mm', FAILS if published > 0.05 else HOLDS)


@claim('seed 000', 'Sec. III.B, Fig. 5-7', 'Eq. (21) with k1 = k2 = -8 tracks the circle from p(0) = (2, 1, 1); '
       'errors go to zero')
def _circle(r: Runs):
    published = final_distance(r['seed000_circle_as_published'])
    corrected = final_distance(r['seed000_circle_corrected'])
    return (f'k = -8 as printed: {published:.2f} m off after 20 s; corrected law: {corrected * 1e3:.4f} mm',
            FAILS if published > 0.05 else HOLDS)


@claim('seed 000', 'Sec. IV, Fig. 9', 'The HGO-based control input has fewer perturbations')
def _hgo_chatter(r: Runs):
    hgo, raw = (total_variation_rate(r[key].cmd_vel.t, r[key].cmd_vel.v, r[key].cmd_vel.omega)
                for key in ('seed000_sine_hgo', 'seed000_sine_smc_noisy'))
    return (f'total variation of (v, omega): HGO {hgo:.2f}/s vs SMC on the raw pose {raw:.2f}/s '
            f'({raw / hgo:.1f}x less)', HOLDS if hgo < raw else FAILS)


@claim('seed 000', 'Sec. IV, Fig. 8', 'The output-feedback (HGO) tracking errors go to zero')
def _hgo_tracking(r: Runs):
    hgo = steady(r['seed000_sine_hgo'], 20.0)
    raw = steady(r['seed000_sine_smc_noisy'], 20.0)
    h, s = math.hypot(*hgo[:2]), math.hypot(*raw[:2])
    return (f'mean ‖(dx, dy)‖ over the last 20 s: HGO {h * 1e3:.2f} mm (std {hgo[3] * 1e3:.2f}), '
            f'raw-pose SMC {s * 1e3:.2f} mm (std {raw[3] * 1e3:.2f}); bounded by the 5 mm noise, not zero',
            PARTLY if h < 0.01 else FAILS)




def judge(runs: Runs) -> List[Dict[str, str]]:
    rows = []
    for claim in CLAIMS:
        measured, verdict = claim.judge(runs)
        rows.append({'paper': claim.paper, 'where': claim.where, 'claim': claim.text,
                     'measured': measured, 'verdict': verdict})
    return rows


def markdown_table(rows: List[Dict[str, str]]) -> str:
    lines = ['| paper | where | claim | measured | verdict |', '|---|---|---|---|---|']
    lines += [f"| {r['paper']} | {r['where']} | {r['claim']} | {r['measured']} | **{r['verdict']}** |" for r in rows]
    return '\n'.join(lines) + '\n'


def run_cases(selected: Dict[str, Case], out: Path, domain: int, reuse: bool = False) -> Runs:
    runs: Runs = {}
    for i, (key, case) in enumerate(selected.items(), 1):
        bag = out / key
        if reuse and (bag / 'metadata.yaml').exists():
            runs[key] = load_run(bag)
            continue
        fresh_bag_dir(bag)
        started = time.monotonic()
        scenario = dataclasses.replace(case.scenario, bag=str(bag))
        run_scenario(scenario, domain, out / 'logs' / key, timeout=scenario.duration * 4 + 90)
        runs[key] = load_run(bag)
        print(f'[{i}/{len(selected)}] {key}: {len(runs[key].ground_truth)} steps in '
              f'{time.monotonic() - started:.1f} s', file=sys.stderr)
    return runs


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog='reproduce', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--out', default='bags/reproduce', help='directory for the bags, figures and tables')
    parser.add_argument('--domain', type=int, default=None, help='preferred ROS_DOMAIN_ID (default: any free one)')
    parser.add_argument('--only', default='', help='run only cases whose key contains this text (no claims table)')
    parser.add_argument('--reuse', action='store_true', help='keep the complete bags already in --out, run the rest')
    opts = parser.parse_args(argv)
    out = Path(opts.out)
    all_cases = cases()
    selected = {k: c for k, c in all_cases.items() if opts.only in k}
    if not selected:
        print(f'reproduce: error: no case matches {opts.only!r}; cases: {", ".join(all_cases)}', file=sys.stderr)
        return 2
    try:
        with allocate_domain(opts.domain) as domain:
            runs = run_cases(selected, out, domain, opts.reuse)
    except NmrError as exc:
        print(f'reproduce: error: {exc}', file=sys.stderr)
        return 1
    figures = [draw(f, all_cases, runs, out / 'figures') for f in FIGURES if all(k in runs for k in f.cases)]
    print('figures: ' + ', '.join(str(p) for p in figures))
    if opts.only:
        return 0
    rows = judge(runs)
    table = markdown_table(rows)
    (out / 'claims.md').write_text(table)
    (out / 'claims.json').write_text(json.dumps(rows, indent=2) + '\n')
    print(table)
    return 0


if __name__ == '__main__':
    sys.exit(main())
