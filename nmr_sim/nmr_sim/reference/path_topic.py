"""A reference that follows paths as they come (nav_msgs/Path from a planner or RViz).

Each path (x, y points) is time-parameterised as the ``file`` trajectory is:
natural cubic spline, arc length, speed profile under ``speed``, ``accel``,
``lateral_accel`` and the ``Limits``, ending at rest. A path that arrives at
reference time t0 replaces the current one from the current reference state:
the new spline starts at the reference position of t0, leaves along its
heading (two more points 1 and 2 ``lead`` ahead, lead = max(5 cm, v0 * 0.5 s))
and its speed profile starts at the current speed v0 (v continuous, v_dot
restarts at 0; the curvature may jump where the paths meet). Before the first
path, and after the last one ends, the reference holds its pose at rest.
A path the limits do not allow is refused and the current one goes on.

Parameters: speed m/s, accel m/s^2, lateral_accel m/s^2 (as ``file``), x0 m,
y0 m, yaw0 rad (the pose held before the first path).
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import List, Optional, Tuple

import numpy as np

from nmr_msgs_util.gains import gain

from .base import FIELDS, Limits, Reference, pack
from .file import FileReference, ProfileParams, WaypointError

MIN_LEAD = 0.05  # m: the second point of a replacement path, along the current heading
LEAD_TIME = 0.5  # s of travel at the current speed for that point


@dataclass(frozen=True)
class PathTopicParams(ProfileParams):
    x0: float = gain(0.0, -1e6, 1e6, 'm', 'x held until the first path')
    y0: float = gain(0.0, -1e6, 1e6, 'm', 'y held until the first path')
    yaw0: float = gain(0.0, -10.0, 10.0, 'rad', 'heading held until the first path')


class PathTopic(Reference):
    """Unbounded: holds, then follows each path given to ``replace`` from the time it came."""

    duration = math.inf

    def __init__(self, params: PathTopicParams, limits: Optional[Limits] = None):
        self.params = params
        self.limits = limits or Limits()
        self._starts: List[float] = []
        self._segments: List[FileReference] = []
        self._hold = (params.x0, params.y0, params.yaw0)

    @property
    def has_path(self) -> bool:
        return bool(self._segments)

    def replace(self, points: np.ndarray, t0: float) -> Tuple[float, float]:
        """Follow ``points`` ((n, 2), m) from reference time ``t0``; (length m, duration s) of the new path.

        Raises ``WaypointError`` / ``InfeasibleReference`` (the current path goes on).
        """
        now = self.sample(float(t0))
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        start = np.array([[now.x, now.y]])
        lead = max(MIN_LEAD, abs(now.v) * LEAD_TIME)
        heading = np.array([[math.cos(now.yaw), math.sin(now.yaw)]])
        ahead = np.vstack([start + lead * heading, start + 2 * lead * heading])
        rest = points[np.hypot(*(points - start).T) > 2 * lead]  # points the robot is at or about to pass
        if rest.shape[0] == 0:
            raise WaypointError(f'path of {len(points)} poses ends within {2 * lead:.3g} m of the reference')
        moving = abs(now.v) > 1e-9
        route = np.vstack([start, ahead, rest]) if moving else np.vstack([start, rest])
        segment = FileReference(self.params, self.limits, points=route, v_start=max(0.0, now.v))
        index = bisect.bisect_right(self._starts, t0)
        del self._starts[index:], self._segments[index:]
        self._starts.append(float(t0))
        self._segments.append(segment)
        return segment.length, segment.duration

    def _evaluate(self, t: np.ndarray) -> dict:
        out = {k: np.zeros_like(t) for k in FIELDS}
        out['x'][:], out['y'][:], out['yaw'][:] = self._hold
        for i, (t0, segment) in enumerate(zip(self._starts, self._segments)):
            t1 = self._starts[i + 1] if i + 1 < len(self._starts) else math.inf
            mask = (t >= t0) & (t < t1)
            if np.any(mask):
                part = segment.sample(t[mask] - t0)
                for k in FIELDS:
                    out[k][mask] = getattr(part, k)
        return out

    def path(self, step: float = 0.05):
        """The path being followed (or the held pose)."""
        if not self._segments:
            return pack({k: np.array([v]) for k, v in zip(FIELDS, (*self._hold, 0, 0, 0, 0))}, False)
        return self._segments[-1].path(step)
