"""Hot swap over DDS: every tracker started against a loop that is already running
converges, from the robot's current state and motion.

A real-time circle loop runs with the geometric tracker; it is killed, and until
the new law's first command a probe drives the robot: off the circle at speed for
OVERRIDE_S (v 0.6 m/s, omega -0.6 rad/s: a manual override), then at the
reference's own (v, omega) (a last command held), so the new law meets a moving
robot decimetres to metres off (0.3-2.4 m measured: the open-loop part drifts on
mart_like for as long as the process takes to start), and its limiter starts from
the robot's measured motion.

The default plant, mart_like (80 ms wheel lag, 1 m/s^2 and 2 rad/s^2 setpoint rate
limits, wheel speed limit, deadbands, noise), behind the 10-30 ms of transport and
timer delay of a real-time DDS loop. There every law at its bare default gains
limit-cycled 1-3 m off from such a start (the rate limits cannot follow a 3 rad/s
correction; nmr_sim/test/test_hot_swap_core.py has the mechanism on the cores);
the controller node runs each tracking law in its large-error regime
(nmr_controllers.large_error) and Kanayama at gains its yaw loop can follow."""
from __future__ import annotations

import dataclasses
import math
import signal

import pytest
from geometry_msgs.msg import TwistStamped, Vector3Stamped
from nav_msgs.msg import Odometry

from nmr_msgs_util import conversions as conv
from nmr_msgs_util.types import VelocityCommand
from nmr_sim.studies.scenario import Scenario, closed_loop_nodes
from ros_probe import stamp_s

pytestmark = pytest.mark.integration

TRACKERS = ('geometric_tracker', 'kanayama_tracker', 'smc_tracker', 'hgo_smc_tracker')
SETTLE_S = 16.0    # s after the new law's first command (measured: 6-14 s on mart_like)
WINDOW_S = 4.0     # s over which it must then stay close
# output feedback on the noisy 20 Hz pose: 38-85 mm measured (the most from 1.8 m off); the others
# 0.04 m. Far from the 1-3 m limit cycles without the large-error regime
BOUND_M = {'hgo_smc_tracker': 0.1}
OVERRIDE = VelocityCommand(0.6, -0.6)
OVERRIDE_S = 1.0   # s of override after the kill; then the reference's (v, omega) in open loop
# radius 1 m at 0.6 m/s: the wheels (1.5 m/s) leave the robot room to catch up. The default
# circle (1 m/s) needs 97 % of it, so a robot a metre behind takes ~30 s
# (nmr_sim/test/test_hot_swap_core.py swaps in on that one, 0.3-0.8 m off)
CIRCLE = {'circle.speed': 0.6, 'circle.yaw_rate': 0.6}


def position_error(msg: Vector3Stamped) -> float:
    return math.hypot(msg.vector.x, msg.vector.y)


@pytest.mark.parametrize('law', TRACKERS)
def test_law_swapped_in_at_speed_converges(nodes, probe, law):
    scenario = Scenario(trajectory='circle', preset='mart_like', duration=0.0, reference_parameters=CIRCLE)
    specs = {s.name: s for s in closed_loop_nodes(scenario)}
    for spec in specs.values():
        nodes.start(spec)
    errors = probe.subscribe(Vector3Stamped, 'tracking_error', 100)
    references = probe.subscribe(Odometry, 'reference', 10)
    override = probe.publisher(TwistStamped, 'cmd_vel')
    assert probe.collect(errors, lambda ms: len(ms) > 500, timeout=60.0), nodes.log('controller')
    nodes.stop('controller', sig=signal.SIGKILL)
    killed = probe.now_ns()
    del nodes.processes['controller']
    errors.clear()
    nodes.start(dataclasses.replace(specs['controller'], executable=law))

    def drive_off():
        command = OVERRIDE
        if (probe.now_ns() - killed) * 1e-9 > OVERRIDE_S:
            twist = references.messages[-1].twist.twist
            command = VelocityCommand(twist.linear.x, twist.angular.z)
        override.publish(conv.make_cmd_vel(command, probe.now_ns(), 'base_link', True))

    def new_law(ms):
        """The new law's errors: stamped after the kill (the killed controller's last samples
        can still arrive after the clear; one of 7 mm once stood in for the swap's start)."""
        return [m for m in ms if conv.stamp_to_ns(m.header.stamp) > killed]

    assert probe.collect(errors, lambda ms: bool(new_law(ms)), timeout=30.0, every=drive_off), nodes.log('controller')
    assert probe.collect(errors, lambda ms: stamp_s(ms[-1]) - stamp_s(new_law(ms)[0]) > SETTLE_S + WINDOW_S,
                         timeout=60.0), nodes.log('controller')
    swapped = new_law(errors.messages)
    t0 = stamp_s(swapped[0])
    start = position_error(swapped[0])
    late = [position_error(m) for m in swapped if stamp_s(m) - t0 > SETTLE_S]
    print(f'{law}: swapped in {start:.3f} m off, then at most {max(late) * 1000:.1f} mm')
    assert max(late) < BOUND_M.get(law, 0.04), (law, start, max(late), nodes.log('controller')[-2000:])
    # how far off depends on how long the process takes to start (the open-loop part)
    assert 0.1 < start < 3.0, f'the swap met {start:.3f} m, not decimetres to metres'
