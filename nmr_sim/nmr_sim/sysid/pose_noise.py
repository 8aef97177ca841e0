"""The pose sensor's noise, from a bag: what a pose-feedback law (the HGO tracker) is tuned against.

Odometry says nothing of the pose sensor (AMCL, motion capture, the plant's
``pose_measurement``), yet it decides how a pose-feedback law may be tuned:
on ``harsh`` (5 cm, 0.05 rad) HGO gains tuned on a noise-free model swing
metres off on the real plant. So ``identify`` estimates it when a bag holds
the sensor (a ``geometry_msgs/msg/PoseWithCovarianceStamped`` topic named
``pose_measurement``, or ``--pose-topic``):

* with ground truth in the bag (an Odometry topic named ``ground_truth``):
  the residual measured - truth at the measurement stamps (truth linearly
  interpolated, yaw unwrapped; stamps outside the truth's span are left out):
  ``pose_noise_position`` = sqrt(mean(dx^2 + dy^2) / 2) (per axis, m),
  ``pose_noise_yaw`` = RMS of the wrapped yaw residual (rad);
* without it: what the sensor claims, the median of sqrt((cov_xx + cov_yy) / 2)
  and sqrt(cov_yawyaw) of its covariance (row-major 6x6, m^2 and rad^2).

Several bags pool their samples (variances weighted by sample count). The
std of each estimate is its sampling error, sigma / sqrt(2 n).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Dict, NamedTuple, Optional, Sequence

import numpy as np

from nmr_msgs_util.bag_io import read_messages
from nmr_msgs_util.errors import NmrError
from nmr_msgs_util.geometry import quaternion_to_yaw, wrap_array
from nmr_msgs_util.mcap_bag import bag_topics

from .records import ODOMETRY, header_time, topics_named

POSE = 'geometry_msgs/msg/PoseWithCovarianceStamped'


class PoseNoise(NamedTuple):
    """Pose sensor noise of one bag: std per position axis (m), of yaw (rad), samples, and how."""

    position: float
    yaw: float
    samples: int
    source: str   # 'ground truth' or 'covariance'


def _pose_row(msg):
    """(t s, x, y, yaw) of a PoseWithCovarianceStamped or an Odometry (both: msg.pose.pose)."""
    p = msg.pose.pose
    return header_time(msg.header), p.position.x, p.position.y, quaternion_to_yaw(p.orientation)


def read_pose_noise(path, pose_topic: Optional[str] = None) -> Optional[PoseNoise]:
    """The pose noise of one bag (see the module docstring); None when it has no pose sensor."""
    path = Path(path)
    topics = {t: info.msgtype for t, info in bag_topics(path).items()}
    if pose_topic is not None and topics.get(pose_topic) != POSE:
        raise NmrError(f'{path}: no pose topic {pose_topic!r} of type {POSE}')
    found = [pose_topic] if pose_topic else topics_named(topics, (POSE,), 'pose_measurement')
    if not found:
        return None
    if len(found) > 1:
        raise NmrError(f'{path}: several pose topics {found}: choose one with --pose-topic')
    namespace = found[0].rsplit('/', 1)[0]
    truth_topic = f'{namespace}/ground_truth' if topics.get(f'{namespace}/ground_truth') == ODOMETRY else None
    rows: Dict[str, list] = {found[0]: [], truth_topic: []}
    covariance = []
    for m in read_messages(path, [t for t in rows if t]):
        rows[m.topic].append(_pose_row(m.message))
        if m.topic == found[0]:
            c = m.message.pose.covariance
            covariance.append((0.5 * (c[0] + c[7]), c[35]))
    if not rows[found[0]]:
        return None
    measured = np.array(sorted(rows[found[0]]))
    if rows.get(truth_topic):
        truth = np.array(sorted(rows[truth_topic]))
        inside = (measured[:, 0] >= truth[0, 0]) & (measured[:, 0] <= truth[-1, 0])
        m = measured[inside]
        if len(m) >= 2:
            at = [np.interp(m[:, 0], truth[:, 0], a) for a in (truth[:, 1], truth[:, 2], np.unwrap(truth[:, 3]))]
            dx, dy, dyaw = m[:, 1] - at[0], m[:, 2] - at[1], wrap_array(m[:, 3] - at[2])
            return PoseNoise(math.sqrt(float(np.mean(dx * dx + dy * dy)) / 2.0),
                             math.sqrt(float(np.mean(dyaw * dyaw))), len(m), 'ground truth')
    c = np.sqrt(np.maximum(np.array(covariance), 0.0))
    return PoseNoise(float(np.median(c[:, 0])), float(np.median(c[:, 1])), len(c), 'covariance')


def pooled(noises: Sequence[PoseNoise]):
    """(plant fields, their std, a one-line description) of the bags' pose noise, or None if no bag has any."""
    if not noises:
        return None
    n = sum(x.samples for x in noises)
    position = math.sqrt(sum(x.samples * x.position ** 2 for x in noises) / n)
    yaw = math.sqrt(sum(x.samples * x.yaw ** 2 for x in noises) / n)
    sources = ' and '.join(sorted({x.source for x in noises}))
    fields = {'pose_noise_position': position, 'pose_noise_yaw': yaw}
    std = {name: value / math.sqrt(2.0 * n) for name, value in fields.items()}
    return fields, std, f'pose sensor: {position * 1000:.1f} mm, {yaw * 1000:.1f} mrad ({n} samples, from {sources})'
