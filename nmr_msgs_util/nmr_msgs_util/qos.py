"""The QoS of the suite's recorded streams (plant state, reference, commands, tracking errors).

In lockstep, nothing waits for a recorder: it is not in the chain, and a loaded one lags
behind. Two ways it lost samples, and what each needs:

- a reliable KEEP_LAST writer drops its oldest unacknowledged sample when its history is
  full (a depth of 10 lost ground_truth stamps under load): a history of ``LOCKSTEP_DEPTH``
  steps;
- a reader that matches the writer late loses what came before, although the writer already
  counted it as a subscriber (the plant's lockstep gate): discovery is two-sided, and a
  *volatile* reader that matches a writer after its first samples starts at the writer's
  newest. The first 42 steps of a robot's tracking_error were missing from its bag in a
  44-process fleet, recorded from before the chain's first step. A TRANSIENT_LOCAL writer hands a late reader
  its history instead; the recorder subscribes TRANSIENT_LOCAL where every publisher is
  (record.py), so it gets every step from the first.

Subscribers that ask for VOLATILE (the controllers, the plant) match as before and get no
history. Real time keeps VOLATILE with a smaller history: a sample there is worth only its
period, and a late subscriber wants the present.
"""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, QoSProfile

LOCKSTEP_DEPTH = 1000  # steps of history per lockstep stream (10 s at 100 Hz; a few MiB per robot)


def stream_qos(lockstep: bool, real_time_depth: int) -> QoSProfile:
    """Reliable, KEEP_LAST: in lockstep ``LOCKSTEP_DEPTH`` deep and TRANSIENT_LOCAL, else
    ``real_time_depth`` deep and VOLATILE."""
    if lockstep:
        return QoSProfile(depth=LOCKSTEP_DEPTH, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    return QoSProfile(depth=real_time_depth)
