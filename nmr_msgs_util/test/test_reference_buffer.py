"""The controller's reference history: exact stamps, arcs in between, gaps refused."""
import math

import pytest

from nmr_msgs_util.reference_buffer import ReferenceBuffer
from nmr_msgs_util.types import ReferenceSample

MS = 1_000_000


def circle(t):  # radius 1, v = omega = 1, centre (0, 1)
    return ReferenceSample(math.sin(t), 1 - math.cos(t), t, 1.0, 1.0)


def test_exact_stamp_and_arc_between_stamps():
    buf = ReferenceBuffer()
    for k in range(0, 100, 10):
        buf.add(k * MS, circle(k / 1000))
    sample, gap = buf.at(30 * MS)
    assert gap == 0 and sample == circle(0.03)
    sample, gap = buf.at(35 * MS)
    assert gap == 5 * MS
    assert (sample.x, sample.y) == pytest.approx((math.sin(0.035), 1 - math.cos(0.035)), abs=1e-12)


def test_out_of_order_insert_capacity_and_gap():
    buf = ReferenceBuffer(capacity=3, max_gap_ns=50 * MS)
    for k in (30, 10, 20, 40):
        buf.add(k * MS, circle(k / 1000))
    assert len(buf) == 3 and buf.newest_stamp() == 40 * MS
    assert buf.at(10 * MS)[1] == -10 * MS  # oldest kept is 20 ms: moved back along the arc
    assert buf.at(200 * MS) is None
    buf.clear()
    assert buf.at(0) is None
