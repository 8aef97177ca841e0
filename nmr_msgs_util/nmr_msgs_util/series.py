"""A recorded run as numpy time series, keyed by header stamp (no rclpy).

Times are seconds relative to the first reference sample (``RunSeries.t0``
holds that stamp), so real-time and lockstep runs plot alike.

Topics are looked up under a namespace (``''`` for the root, ``'/robot2'``),
so one bag of many robots yields one ``RunSeries`` per robot.
"""
from __future__ import annotations

from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Dict, List

import numpy as np

from nmr_msgs_util.bag_io import BagError, read_messages
from nmr_msgs_util.conversions import NS_PER_S, quaternion_to_yaw, stamp_to_ns
from nmr_msgs_util.geometry import robot_frame_error
from nmr_msgs_util.types import ReferenceSample, RobotState


class _Stamped:
    """A series of samples at stamps ``t`` (s); its length is their number."""

    t: np.ndarray

    def __len__(self) -> int:
        return len(self.t)

    def until(self, end: float):
        """The samples stamped at or before ``end`` (s)."""
        keep = self.t <= end
        return replace(self, **{f.name: getattr(self, f.name)[keep] for f in fields(self)})


@dataclass(frozen=True)
class PoseSeries(_Stamped):
    """Planar poses (m, m, rad) and body velocities (m/s, rad/s) at stamps t (s)."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    v: np.ndarray
    omega: np.ndarray


@dataclass(frozen=True)
class CommandSeries(_Stamped):
    """Velocity commands v (m/s), omega (rad/s) at stamps t (s)."""

    t: np.ndarray
    v: np.ndarray
    omega: np.ndarray


@dataclass(frozen=True)
class RunSeries:
    ground_truth: PoseSeries
    odom: PoseSeries
    reference: PoseSeries
    cmd_vel: CommandSeries
    counts: Dict[str, int]
    t0: float


def _pose_series(rows: List[tuple]) -> PoseSeries:
    rows.sort(key=lambda r: r[0])
    a = np.array(rows, dtype=float).reshape(-1, 6)
    return PoseSeries(a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4], a[:, 5])


def _odometry_row(msg) -> tuple:
    p, tw = msg.pose.pose, msg.twist.twist
    return (stamp_to_ns(msg.header.stamp) / NS_PER_S, p.position.x, p.position.y,
            quaternion_to_yaw(p.orientation), tw.linear.x, tw.angular.z)


def load_run(path: Path | str, namespace: str = '') -> RunSeries:
    """Ground truth, odometry, reference and commands of one robot of a bag."""
    ns = namespace.rstrip('/')
    names = {f'{ns}/{t}': t for t in ('ground_truth', 'odom', 'reference', 'cmd_vel')}
    rows: Dict[str, list] = {t: [] for t in names.values()}
    counts: Dict[str, int] = {}
    for m in read_messages(path):
        counts[m.topic] = counts.get(m.topic, 0) + 1
        key = names.get(m.topic)
        if key is None:
            continue
        if key == 'cmd_vel':
            twist = getattr(m.message, 'twist', m.message)
            stamp = m.message.header.stamp if hasattr(m.message, 'header') else None
            t = stamp_to_ns(stamp) / NS_PER_S if stamp is not None else m.timestamp_ns / NS_PER_S
            rows[key].append((t, twist.linear.x, twist.angular.z))
        else:
            rows[key].append(_odometry_row(m.message))
    missing = [f'{ns}/{t}' for t in ('ground_truth', 'reference', 'cmd_vel') if not rows[t]]
    if missing:
        raise BagError(f'{path}: no messages on {", ".join(missing)}')
    t0 = min(r[0] for r in rows['reference'])
    shifted = {k: [(r[0] - t0,) + tuple(r[1:]) for r in v] for k, v in rows.items()}
    cmd = np.array(sorted(shifted['cmd_vel']), dtype=float).reshape(-1, 3)
    return RunSeries(_pose_series(shifted['ground_truth']), _pose_series(shifted['odom']),
                     _pose_series(shifted['reference']), CommandSeries(cmd[:, 0], cmd[:, 1], cmd[:, 2]),
                     counts, t0)


def reference_at(reference: PoseSeries, t: np.ndarray) -> PoseSeries:
    """The reference interpolated at stamps t (linear, yaw unwrapped)."""
    yaw = np.unwrap(reference.yaw)
    return PoseSeries(t, *(np.interp(t, reference.t, a) for a in (reference.x, reference.y, yaw,
                                                                    reference.v, reference.omega)))


def tracking_errors(run: RunSeries):
    """(t, TrackingError arrays) of ground truth against the reference, where both exist."""
    truth = run.ground_truth
    inside = (truth.t >= run.reference.t[0]) & (truth.t <= run.reference.t[-1])
    t = truth.t[inside]
    ref = reference_at(run.reference, t)
    state = RobotState(truth.x[inside], truth.y[inside], truth.yaw[inside])
    return t, robot_frame_error(state, ReferenceSample(ref.x, ref.y, ref.yaw))
