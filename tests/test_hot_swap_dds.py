"""Hot swap over DDS: every tracker started against a loop that is already running
converges, from the robot's current state and motion.

A real-time MART loop on the mart_like plant runs with the geometric tracker; it is
killed and another law started while the robot keeps driving on its last command
(cmd_vel_timeout 3 s), so the new law meets a moving robot some centimetres to a
metre off. Before the observer started from the robot's motion, hgo_smc_tracker sat
at its command limits for over a minute, 0.65-2.8 m off."""
from __future__ import annotations

import dataclasses
import math
import signal

import pytest
from geometry_msgs.msg import Vector3Stamped

from nmr_sim.studies.scenario import Scenario, closed_loop_nodes
from ros_probe import nodes, probe, stamp_s  # noqa: F401 (fixtures)

pytestmark = pytest.mark.integration

TRACKERS = ('geometric_tracker', 'kanayama_tracker', 'smc_tracker', 'hgo_smc_tracker')
SETTLE_S = 8.0     # s after the new law's first command
WINDOW_S = 5.0     # s over which it must then stay close
BOUND_M = {'hgo_smc_tracker': 0.06}  # output feedback on the noisy pose; the others 0.03 m


def position_error(msg: Vector3Stamped) -> float:
    return math.hypot(msg.vector.x, msg.vector.y)


@pytest.mark.parametrize('law', TRACKERS)
def test_law_swapped_in_at_speed_converges(nodes, probe, law):
    scenario = Scenario(trajectory='mart', preset='mart_like', duration=0.0,
                        plant_parameters={'cmd_vel_timeout': 3.0})
    specs = {s.name: s for s in closed_loop_nodes(scenario)}
    for spec in specs.values():
        nodes.start(spec)
    errors = probe.subscribe(Vector3Stamped, 'tracking_error', 100)
    assert probe.collect(errors, lambda ms: len(ms) > 300, timeout=60.0), nodes.log('controller')
    nodes.stop('controller', sig=signal.SIGKILL)  # no goodbye: the plant drives on its last command
    del nodes.processes['controller']
    errors.clear()
    nodes.start(dataclasses.replace(specs['controller'], executable=law))
    assert probe.collect(errors, lambda ms: bool(ms) and stamp_s(ms[-1]) - stamp_s(ms[0]) > SETTLE_S + WINDOW_S,
                         timeout=60.0), nodes.log('controller')
    t0 = stamp_s(errors.messages[0])
    start = position_error(errors.messages[0])
    late = [position_error(m) for m in errors.messages if stamp_s(m) - t0 > SETTLE_S]
    assert start > 0.02, f'the swap did not meet an error to correct ({start:.3f} m)'
    assert max(late) < BOUND_M.get(law, 0.03), (law, start, max(late), nodes.log('controller')[-2000:])

