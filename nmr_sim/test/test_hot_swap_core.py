"""Hot swap on the pure cores: every tracker, at its default parameters, taken over a moving
robot decimetres to a metre off on the default plant (``mart_like``) with dead time, converges.

The loop is the node's: the law runs in its large-error regime
(``nmr_controllers.large_error``, default limits) and its commands pass the
default ``CommandLimiter``, started from the robot's measured motion. Until
the swap an override drives the robot (a last command, a manual drive); the
plant's ``command_delay`` stands for the 10-30 ms of transport and timer
delay of a real-time DDS loop. Without the regime (today's main) every law
limit-cycles 1-3 m off in these cases; Kanayama's 1990 gains do from 3 cm.
"""
from __future__ import annotations

import pytest

from nmr_controllers.interface import law_class
from nmr_controllers.large_error import LargeErrorRegime
from nmr_controllers.limits import CommandLimiter, CommandLimits
from nmr_msgs_util.geometry import pose_from_robot_frame_error
from nmr_msgs_util.types import ControllerOutput, VelocityCommand
from nmr_sim.core_loop import run_closed_loop
from nmr_sim.plant import DiffDrivePlant, params_from_preset
from nmr_sim.reference import make_reference

TRACKERS = ('geometric_tracker', 'kanayama_tracker', 'smc_tracker', 'hgo_smc_tracker')
DT = 0.01
BOUND_M = {'hgo_smc_tracker': 0.08}   # output feedback on the noisy pose; the others 0.04 m


class SwappedIn:
    """The geometric tracker (as the node runs it) until ``swap_at - len(override)`` s, then
    ``override`` (v, omega, seconds), then a fresh law ``name`` as the node runs it."""

    def __init__(self, name: str, plant: DiffDrivePlant, swap_at: float, override):
        self.first, self.law = NodeLaw('geometric_tracker', plant), NodeLaw(name, plant)
        self.measurement = self.law.measurement
        self.override = VelocityCommand(override[0], override[1])
        self.swap_at, self.override_from = swap_at, swap_at - override[2]

    def reset(self) -> None:
        self.first.reset()
        self.law.reset()

    def compute(self, t, state, reference):
        if t >= self.swap_at - 1e-9:
            return self.law.compute(t, state, reference)
        if t >= self.override_from - 1e-9:
            return ControllerOutput(self.override, None)
        return self.first.compute(t, state, reference)


class NodeLaw:
    """A law at its defaults in its large-error regime, then the default ``CommandLimiter``
    started from the robot's measured motion (odometry): the controller node's path."""

    def __init__(self, name: str, plant: DiffDrivePlant):
        self.regime = LargeErrorRegime(law_class(name)())
        self.measurement = self.regime.measurement
        self.limiter = CommandLimiter(CommandLimits())
        self.plant = plant

    def reset(self) -> None:
        self.regime.reset()
        self.limiter.reset()

    def compute(self, t, state, reference):
        if not self.limiter.started:
            s = self.plant.state
            self.limiter.reset(VelocityCommand(s.odom_v, s.odom_omega))
        out = self.regime.compute(t, state, reference)
        return ControllerOutput(self.limiter.limit(out.command, DT), out.error)


def swap_run(law, trajectory, swap_at, override, delay, start_error=None, settle=18.0, window=4.0):
    """The run from the swap on: (position error at the swap, max error over the window after ``settle``)."""
    reference = make_reference(trajectory)
    start = reference.sample(0.0)
    pose = (start.x, start.y, start.yaw) if start_error is None else pose_from_robot_frame_error(start, *start_error)
    plant = DiffDrivePlant(params_from_preset('mart_like', command_delay=delay, odom_delay=0.01), pose)
    run = run_closed_loop(SwappedIn(law, plant, swap_at, override), plant, reference,
                          swap_at + settle + window, DT, measurement=None if law == 'hgo_smc_tracker' else 'odom')
    error = run.position_error
    late = run.t >= swap_at + settle - 1e-9
    return float(error[run.t >= swap_at - 1e-9][0]), float(error[late].max())


CASES = {
    # (trajectory, swap time s, override (v m/s, omega rad/s, s) before it, command delay s, start error)
    'circle, turned away': ('circle', 8.0, (0.6, -0.6, 1.0), 0.03, None),
    'circle, turned away at pi/2': ('circle', 8.0, (0.3, -1.0, 1.5), 0.02, None),
    'sine, slowed and turned': ('sine', 3.0, (0.6, -0.6, 1.0), 0.04, None),
    'mart, fresh at -pi/2': ('mart', 0.0, (0.0, 0.0, 0.0), 0.03, (-0.3, 0.3, -1.5)),
}


@pytest.mark.parametrize('case', sorted(CASES))
@pytest.mark.parametrize('law', TRACKERS)
def test_tracker_swapped_in_on_mart_like_converges(law, case):
    trajectory, swap_at, override, delay, start_error = CASES[case]
    start, late = swap_run(law, trajectory, swap_at, override, delay, start_error)
    assert 0.1 < start < 1.2, f'the swap met {start:.3f} m, not decimetres to a metre'
    assert late < BOUND_M.get(law, 0.04), (law, case, start, late)
