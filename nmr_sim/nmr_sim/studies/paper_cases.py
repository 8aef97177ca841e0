"""Every simulated scenario of both seed papers, as lockstep closed-loop runs.

Interpretations (the OCR of both papers is partly garbled; each choice is
written here once and used by ``reproduce``):

Seed 001 (geometric tracker, "I + Delta" robot), Sec. 7:
* sim 1: ideal robot, K_x = K_z = 5, alpha = 1, K_i = 0; straight line with
  the Fig. 8 ramp (0 until 2 s, smooth to v_end by 4 s); initial errors
  dx^v = 0.04 m, dy^v = -0.08 m, dphi^v = -0.02 rad (printed "Axe---0.04;
  Af=-0.08; Atp+=-0.02"); v_end in {1.0, 0.5, 0.25} m/s ("three or four
  simulations" with different reference signals; the values are not legible);
  each run lasts 4 s + 10 m / v_end.
* sim 2: as sim 1 with d_v = 0.05 m/s, v_end in {1.0, 0.5} (legend of Fig. 10).
* sim 3: d_v = 0.07, d_omega = 0.05, K_x = K_z = 2, omega_end = 1 rad/s,
  v_end in {1.0, 0.5, 0.25, 0.03} (0.03 < omega |dx_ss| = 0.035: eq. 14 has
  no solution, "the steady state bifurcates into a limit cycle"), no initial error.
* sim 4: as sim 3 with omega_end = v_end (radius 1 m).
* Kanayama (App. C) on the sim-4 references, with Kanayama's own gains.
* MART (Sec. 9, Fig. 16-17): the designed MART path (nmr_sim.reference.mart)
  on the ``mart_like`` plant, K_x = K_z = 10, alpha = 1, no integral.
Seed 000 (SMC, HGO):
* Sec. III.A stabilisation: set-point at the origin; the start pose is not
  printed: the Sec. III.B start p(0) = (2, 1, 1) is used; gains k0 = 5,
  k1 = k2 = 6, a = 6, boundary 0.5 ('as_published') and the Aicardi et al.
  1995 law ('converging').
* Sec. III.B circle v = omega = 1 (no ramp) from p(0) = (2, 1, 1); eq. (21)
  with k1 = k2 = -8 ('as_published') and the corrected law (k = 8).
* Sec. IV HGO on the eq. (25) sine (v = 1 + sin(0.005 pi t), omega =
  0.1 sin(0.02 pi t)), pose noise 5 mm / 5 mrad, gains 10, h = 6, from a
  start 0.3 m beside the reference (the start is not printed); compared with
  the corrected SMC fed the same noisy pose directly.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Dict, List

from nmr_controllers.interface import law_class
from nmr_controllers.large_error import OFF
from nmr_controllers.laws.kanayama import KANAYAMA_1990
from nmr_msgs_util.geometry import pose_from_robot_frame_error
from nmr_msgs_util.types import ReferenceSample
from nmr_sim.studies.scenario import Scenario

TOPICS = ('cmd_vel', 'ground_truth', 'reference', 'tracking_error')


@dataclass(frozen=True)
class Case:
    key: str
    label: str
    scenario: Scenario
    alpha: float = 1.0  # for dz = dphi + alpha dy sign(v_ref) in the figures


@dataclass(frozen=True)
class Figure:
    key: str
    paper: str
    caption: str
    kind: str  # 'errors' | 'xy' | 'inputs' | 'abs_error' | 'states'
    cases: List[str] = field(default_factory=list)


#: the laws as published: no large-error regime (``nmr_controllers.large_error``)
AS_PUBLISHED = dataclasses.asdict(OFF)


def _lockstep(**fields) -> Scenario:
    if getattr(law_class(fields['controller']), 'tracks_path', True):
        fields['controller_parameters'] = {**AS_PUBLISHED, **fields.get('controller_parameters', {})}
    return Scenario(**{'lockstep': True, 'recorded_topics': TOPICS, 'compress': True, **fields})


_KANAYAMA = dataclasses.asdict(KANAYAMA_1990)   # Kanayama's own gains (App. C), not the defaults


def _geometric(k: float) -> Dict[str, object]:
    return {'k_x': k, 'k_z': k, 'alpha': 1.0, 'k_i': 0.0}


def cases() -> Dict[str, Case]:
    out: Dict[str, Case] = {}

    def add(key, label, **fields):
        out[key] = Case(key, label, _lockstep(**fields))

    start = pose_from_robot_frame_error(ReferenceSample(0.0, 0.0, 0.0), 0.04, -0.08, -0.02)   # the line starts at the origin, heading 0
    for v in (1.0, 0.5, 0.25):
        # long enough for 10 m of travel: the lateral error decays per metre, not per second
        add(f'seed001_sim1_v{v}', f'v_end = {v} m/s', controller='geometric_tracker', trajectory='line',
            preset='ideal', duration=4.0 + 10.0 / v, initial_pose=start, controller_parameters=_geometric(5.0),
            reference_parameters={'line.speed': v})
    for v in (1.0, 0.5):
        add(f'seed001_sim2_v{v}', f'v_end = {v} m/s', controller='geometric_tracker', trajectory='line',
            preset='ideal', duration=20.0, initial_pose=start, controller_parameters=_geometric(5.0),
            plant_parameters={'deadband_linear': 0.05}, reference_parameters={'line.speed': v})
    for v in (1.0, 0.5, 0.25, 0.03):
        add(f'seed001_sim3_v{v}', f'v_end = {v} m/s, omega_end = 1', controller='geometric_tracker',
            trajectory='circle', preset='paper_deadband', duration=40.0, controller_parameters=_geometric(2.0),
            # radius 0.03 m is beyond the default curvature limit (10 1/m): the paper uses it on purpose
            reference_parameters={'circle.speed': v, 'circle.yaw_rate': 1.0, 'limits.max_curvature': 100.0})
        for law, params in (('geometric_tracker', _geometric(2.0)), ('kanayama_tracker', _KANAYAMA)):
            name = 'sim4' if law == 'geometric_tracker' else 'kanayama'
            add(f'seed001_{name}_v{v}', f'v_end = omega_end = {v}', controller=law, trajectory='circle',
                preset='paper_deadband', duration=40.0, controller_parameters=params,
                reference_parameters={'circle.speed': v, 'circle.yaw_rate': v})
    add('seed001_mart', 'geometric tracker', controller='geometric_tracker', trajectory='mart',
        preset='mart_like', duration=32.0, controller_parameters=_geometric(10.0))
    add('seed001_mart_kanayama', 'Kanayama', controller='kanayama_tracker', trajectory='mart',
        preset='mart_like', duration=32.0, controller_parameters=_KANAYAMA)

    for variant in ('as_published', 'converging'):
        add(f'seed000_stabilizer_{variant}', variant, controller='smc_stabilizer', trajectory='setpoint',
            preset='ideal', duration=20.0, initial_pose=(2.0, 1.0, 1.0),
            controller_parameters={'variant': variant, 'max_linear': 10.0, 'max_angular': 10.0,
                                   'goal_tolerance': 0.0})  # the paper's law: no dead zone at the goal
    circle = {'circle.speed': 1.0, 'circle.yaw_rate': 1.0, 'circle.ramp_start': 0.0, 'circle.ramp_end': 0.0}
    add('seed000_circle_as_published', 'eq. (21) as printed, k = -8', controller='smc_tracker',
        trajectory='circle', preset='ideal', duration=20.0, initial_pose=(2.0, 1.0, 1.0),
        reference_parameters=circle,
        controller_parameters={'variant': 'as_published', 'k_1': -8.0, 'k_2': -8.0,
                               'max_linear': 20.0, 'max_angular': 20.0})
    add('seed000_circle_corrected', 'corrected, k = 8', controller='smc_tracker', trajectory='circle',
        preset='ideal', duration=20.0, initial_pose=(2.0, 1.0, 1.0), reference_parameters=circle,
        controller_parameters={'variant': 'corrected', 'k_1': 8.0, 'k_2': 8.0,
                               'max_linear': 20.0, 'max_angular': 20.0})
    noisy = {'pose_noise_position': 0.005, 'pose_noise_yaw': 0.005}
    for key, label, law, params in (
            ('seed000_sine_hgo', 'HGO-SMC (pose only)', 'hgo_smc_tracker',
             {'k_1': 10.0, 'k_2': 10.0, 'h': 6.0}),
            ('seed000_sine_smc_noisy', 'SMC fed the noisy pose', 'smc_tracker',
             {'variant': 'corrected', 'k_1': 10.0, 'k_2': 10.0, 'measurement': 'pose'})):
        add(key, label, controller=law, trajectory='sine', preset='ideal', duration=40.0,
            initial_pose=(0.0, 0.3, 0.0), plant_parameters=noisy,
            controller_parameters={**params, 'max_linear': 20.0, 'max_angular': 20.0},
            recorded_topics=TOPICS + ('pose_measurement',))
    return out


def _keys(prefix: str, values) -> List[str]:
    return [f'{prefix}_v{v}' for v in values]


FIGURES = [
    Figure('seed001_fig09', 'seed 001', 'Fig. 9: simulations 1, straight line, ideal MR', 'errors',
           _keys('seed001_sim1', (1.0, 0.5, 0.25))),
    Figure('seed001_fig10', 'seed 001', 'Fig. 10: simulations 2, straight line, deadband d_v = 0.05', 'errors',
           _keys('seed001_sim2', (1.0, 0.5))),
    Figure('seed001_fig11', 'seed 001', 'Fig. 11: simulations 3, constant angular velocity (omega = 1)', 'errors',
           _keys('seed001_sim3', (1.0, 0.5, 0.25, 0.03))),
    Figure('seed001_fig12', 'seed 001', 'Fig. 12: simulations 4, constant radius of curvature (1 m)', 'errors',
           _keys('seed001_sim4', (1.0, 0.5, 0.25, 0.03))),
    Figure('seed001_appC', 'seed 001', 'App. C: Kanayama on the simulation-4 references', 'errors',
           _keys('seed001_kanayama', (1.0, 0.5, 0.25, 0.03))),
    Figure('seed001_fig16', 'seed 001', 'Fig. 16: MART reference trajectory (1 s marks)', 'xy',
           ['seed001_mart', 'seed001_mart_kanayama']),
    Figure('seed001_fig17', 'seed 001', 'Fig. 17: absolute error |(dx, dy)| along the MART path', 'abs_error',
           ['seed001_mart', 'seed001_mart_kanayama']),
    Figure('seed000_fig02', 'seed 000', 'Fig. 2: stabilisation, state trajectories', 'states',
           ['seed000_stabilizer_as_published', 'seed000_stabilizer_converging']),
    Figure('seed000_fig03', 'seed 000', 'Fig. 3: stabilisation, control inputs', 'inputs',
           ['seed000_stabilizer_as_published', 'seed000_stabilizer_converging']),
    Figure('seed000_fig04', 'seed 000', 'Fig. 4: stabilisation in the X-Y plane', 'xy',
           ['seed000_stabilizer_as_published', 'seed000_stabilizer_converging']),
    Figure('seed000_fig05', 'seed 000', 'Fig. 5: circle tracking, error trajectories', 'errors',
           ['seed000_circle_corrected', 'seed000_circle_as_published']),
    Figure('seed000_fig06', 'seed 000', 'Fig. 6: circle tracking, control inputs', 'inputs',
           ['seed000_circle_corrected', 'seed000_circle_as_published']),
    Figure('seed000_fig07', 'seed 000', 'Fig. 7: circle tracking in the X-Y plane', 'xy',
           ['seed000_circle_corrected', 'seed000_circle_as_published']),
    Figure('seed000_fig08', 'seed 000', 'Fig. 8: sine tracking errors with the high-gain observer', 'errors',
           ['seed000_sine_hgo', 'seed000_sine_smc_noisy']),
    Figure('seed000_fig09', 'seed 000', 'Fig. 9: control inputs with the HGO', 'inputs',
           ['seed000_sine_hgo', 'seed000_sine_smc_noisy']),
    Figure('seed000_fig10', 'seed 000', 'Fig. 10: time-varying (sine) reference tracking', 'xy',
           ['seed000_sine_hgo', 'seed000_sine_smc_noisy']),
]
