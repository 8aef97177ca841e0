"""The walking skeleton over DDS: plant, reference, controller and recorder as
separate processes; everything asserted from the recorded bag."""
import math

import numpy as np
import pytest
from rosbags.interfaces import QosDurability
from rosbags.rosbag2 import Reader

from nmr_msgs_util.mcap_bag import bag_topics
from nmr_msgs_util.metrics import tracking_metrics
from nmr_msgs_util.series import tracking_errors

pytestmark = pytest.mark.integration

# Closed-form steady state of the geometric tracker (seed 001 eq. 13, 14) on the
# `paper_deadband` plant (d_v = 0.07 m/s, d_omega = 0.05 rad/s), circle v = omega = 1,
# K_x = K_z = 5, alpha = 1:
#   dx = -d_v / K_x = -0.014 m, dz = -d_omega / K_z = -0.01 rad,
#   dphi = asin(omega dx / v) = -0.014 rad, dy = dz - dphi = 0.004 m,
#   |p - p_ref| = hypot(dx, dy) = 14.56 mm.
STEADY_ERROR = math.hypot(0.014, 0.004)


def test_real_time_circle_converges_to_the_closed_form_steady_state(closed_loop):
    run, codes, bag = closed_loop(trajectory='circle', preset='paper_deadband', duration=14.0)
    assert set(codes.values()) == {0}, codes  # every process shut down cleanly
    with Reader(bag) as reader:
        topics = {c.topic: c.msgcount for c in reader.connections}
    for topic in ('/cmd_vel', '/odom', '/ground_truth', '/reference'):
        assert topics.get(topic, 0) > 500, topics
    m = tracking_metrics(run, settle_time=8.0)
    # Real time adds up to one control period of actuation delay (10 ms at 1 m/s):
    # allow 3 mm around the closed form; unconverged or unstable loops are cm off.
    assert m['rms_position_error_m'] == pytest.approx(STEADY_ERROR, abs=3e-3), m
    # a loaded machine delays single ticks (a spike, not a trend): bound the 95th percentile
    t, e = tracking_errors(run)
    assert np.percentile(np.hypot(e.along_track, e.lateral)[t >= 8.0], 95) < STEADY_ERROR + 6e-3
    assert m['control_steps'] > 0.8 * 100 * 14.0 * (m['duration_s'] / 14.0)


def test_lockstep_run_matches_the_closed_form_and_records_every_step(closed_loop):
    run, codes, bag = closed_loop(trajectory='circle', preset='paper_deadband', duration=15.0, lockstep=True)
    assert set(codes.values()) == {0}, codes
    # every recorded lockstep stream is transient-local (nmr_msgs_util.qos): a recorder that
    # matched a writer late still gets its first samples
    durability = {t: {q.durability for q in info.qos} for t, info in bag_topics(bag).items()}
    streams = ('/odom', '/ground_truth', '/wheel_states', '/cmd_vel', '/tracking_error', '/reference')
    assert all(durability[t] == {QosDurability.TRANSIENT_LOCAL} for t in streams), durability
    # one state per 10 ms step from 0 to 15 s, a command for each, no gaps (the
    # controller may also answer the final state before the plant exits)
    steps = np.round(np.arange(1501) * 0.01, 6)
    assert np.array_equal(np.round(run.ground_truth.t, 6), steps)
    assert np.array_equal(np.round(run.cmd_vel.t[:1500], 6), steps[:1500])
    m = tracking_metrics(run, settle_time=10.0)
    assert m['rms_position_error_m'] == pytest.approx(STEADY_ERROR, abs=3e-4), m
