"""Waypoint file -> smooth, time-parameterised reference (no paper equation).

Input: a CSV file (two columns x, y in m; an optional header row; if the
header names columns ``x`` and ``y`` those are used, else the first two) or a
YAML file (a list of ``[x, y]`` or ``{x: .., y: ..}``, optionally under a
top-level ``waypoints:`` key). Format by extension (.csv/.txt, .yaml/.yml)
unless ``format`` says otherwise.

Construction (interpretations made):

1. Curve: natural cubic spline through all waypoints (C2 in position, so
   heading and curvature are continuous), parametrised by cumulative chord
   length u; curvature is zero at both ends (natural end conditions).
2. Arc length s(u) by 8-point Gauss-Legendre quadrature on 16 sub-intervals
   per segment; u(s) by Newton iteration (to ~1e-13 m).
3. Corner check: if max |curvature| exceeds ``Limits.max_curvature`` the
   reference is rejected (``InfeasibleReference``) naming the waypoint
   nearest to the violation.
4. Speed profile: v_lim(s) = min(speed, sqrt(lateral_accel/|k|),
   max_yaw_rate/|k|) and the standard forward-backward pass with tangential
   acceleration ``accel`` (both scaled by a safety margin, 0.9 first),
   starting and ending at rest. The resulting v(t) (piecewise linear in t)
   is smoothed into a uniform cubic B-spline in time (knot spacing 0.2 s,
   control points = samples of v(t)), which makes v C2, v_dot continuous,
   keeps |v_dot| <= accel and v <= speed (convex combinations), starts and
   ends at rest with v_dot = 0; the control points are rescaled (by ~1e-3)
   so that the distance is exactly the path length. If the smoothed profile
   violates a limit the margin is reduced (0.8, 0.7, 0.6, 0.5) and retried.
5. yaw = heading of the spline (unwrapped, continuous), omega = k v,
   omega_dot = dk/ds v^2 + k v_dot. dk/ds contains the spline's third
   derivative, which jumps at interior waypoints, so omega_dot has finite
   jumps there (omega itself is continuous).

Errors (one line each): ``WaypointError`` (a ValueError) for a missing
file, unreadable format, fewer than 2 points, non-finite values, duplicate
consecutive points; ``InfeasibleReference`` for too-sharp corners.

Parameters (units): path (file name), format {'auto', 'csv', 'yaml'},
speed m/s, accel m/s^2, lateral_accel m/s^2.
"""
from __future__ import annotations

import csv
import dataclasses
import math
import os
from dataclasses import dataclass

import numpy as np

from nmr_msgs_util.gains import choice, gain, validate
from nmr_msgs_util.geometry import wrap_angle

from ._quadrature import _GL_W, _GL_X
from .base import InfeasibleReference, Limits, Reference

KNOT_SPACING = 0.2  # s, B-spline smoothing of the speed profile
SUBDIVISIONS = 16   # arc-length sub-intervals per spline segment


class WaypointError(ValueError):
    """The waypoint file is missing, unreadable or its points are unusable."""


@dataclass(frozen=True)
class ProfileParams:
    """The speed profile's limits (the waypoint file's and a path topic's)."""

    speed: float = gain(0.5, 0.01, 10.0, 'm/s', 'maximum (cruise) speed')
    accel: float = gain(0.5, 0.01, 10.0, 'm/s^2', 'maximum tangential acceleration')
    lateral_accel: float = gain(0.5, 0.01, 10.0, 'm/s^2', 'maximum lateral acceleration v^2 |k|')

    def __post_init__(self):
        validate(self)


@dataclass(frozen=True)
class FileParams(ProfileParams):
    path: str = dataclasses.field(default='', metadata={
        'unit': '', 'description': 'waypoint file (.csv with x,y columns or .yaml list of [x, y])'})
    format: str = choice('auto', ('auto', 'csv', 'yaml'), 'file format (auto: by extension)')


# ------------------------------------------------------------------- loading
def _to_float(value, where):
    try:
        return float(value)
    except (TypeError, ValueError):
        raise WaypointError(f'{where}: {value!r} is not a number') from None


def load_waypoints(path: str, fmt: str = 'auto') -> np.ndarray:
    """(n, 2) array of waypoints from a CSV or YAML file, validated."""
    if not path or not os.path.isfile(path):
        raise WaypointError(f'waypoint file not found: {path!r}')
    if fmt == 'auto':
        ext = os.path.splitext(path)[1].lower()
        fmt = {'.csv': 'csv', '.txt': 'csv', '.yaml': 'yaml', '.yml': 'yaml'}.get(ext)
        if fmt is None:
            raise WaypointError(f'{path}: unknown waypoint file extension {ext!r} '
                                '(use .csv, .txt, .yaml or .yml, or set format)')
    try:
        points = _read_csv(path) if fmt == 'csv' else _read_yaml(path)
    except WaypointError:
        raise
    except Exception as exc:  # parser errors of any kind -> one clear line
        raise WaypointError(f'{path}: cannot read as {fmt}: {str(exc).splitlines()[0]}') from None
    return check_waypoints(np.array(points, dtype=float).reshape(-1, 2), path)


def _read_csv(path):
    with open(path, newline='') as handle:
        rows = [r for r in csv.reader(handle) if r and any(c.strip() for c in r)]
    if not rows:
        return []
    cols = (0, 1)
    header = [c.strip().lower() for c in rows[0]]
    try:
        [float(c) for c in header[:2]]
    except ValueError:
        if 'x' in header and 'y' in header:
            cols = (header.index('x'), header.index('y'))
        rows = rows[1:]
    points = []
    for n, row in enumerate(rows, start=1):
        if len(row) <= max(cols):
            raise WaypointError(f'{path}: data row {n} has {len(row)} column(s), need x and y')
        points.append([_to_float(row[c], f'{path}: data row {n}') for c in cols])
    return points


def _read_yaml(path):
    from ruamel.yaml import YAML   # the suite's one YAML library (also the bags' metadata)
    with open(path) as handle:
        data = YAML(typ='safe', pure=True).load(handle)
    if isinstance(data, dict) and 'waypoints' in data:
        data = data['waypoints']
    if data is None:
        return []
    if not isinstance(data, list):
        raise WaypointError(f'{path}: expected a list of [x, y] or {{x:, y:}}, got {type(data).__name__}')
    points = []
    for i, item in enumerate(data):
        if isinstance(item, dict) and 'x' in item and 'y' in item:
            pair = (item['x'], item['y'])
        elif isinstance(item, (list, tuple)) and len(item) == 2:
            pair = item
        else:
            raise WaypointError(f'{path}: waypoint {i} is {item!r}, expected [x, y] or {{x:, y:}}')
        points.append([_to_float(v, f'{path}: waypoint {i}') for v in pair])
    return points


def check_waypoints(points: np.ndarray, source: str = 'waypoints') -> np.ndarray:
    if points.shape[0] < 2:
        raise WaypointError(f'{source}: need at least 2 waypoints, got {points.shape[0]}')
    bad = np.nonzero(~np.all(np.isfinite(points), axis=1))[0]
    if bad.size:
        raise WaypointError(f'{source}: waypoint {bad[0]} has a non-finite value {points[bad[0]].tolist()}')
    gaps = np.hypot(*np.diff(points, axis=0).T)
    dup = np.nonzero(gaps < 1e-9)[0]
    if dup.size:
        raise WaypointError(f'{source}: waypoints {dup[0]} and {dup[0] + 1} are duplicates '
                            f'({points[dup[0]].tolist()})')
    return points


# -------------------------------------------------------------------- spline
class NaturalSpline:
    """Natural cubic spline p(u) through ``points`` at chord-length knots."""

    def __init__(self, points: np.ndarray):
        self.points = points
        h = np.hypot(*np.diff(points, axis=0).T)
        self.knots = np.concatenate([[0.0], np.cumsum(h)])
        n = len(points)
        M = np.zeros((n, 2))
        if n > 2:  # Thomas algorithm for the interior second derivatives
            slope = np.diff(points, axis=0) / h[:, None]
            rhs = 6.0 * np.diff(slope, axis=0)
            diag = 2.0 * (h[:-1] + h[1:])
            lower, upper = h[1:-1], h[1:-1]
            c, d = np.zeros(n - 2), np.zeros((n - 2, 2))
            c[0], d[0] = upper[0] / diag[0] if n > 3 else 0.0, rhs[0] / diag[0]
            for i in range(1, n - 2):
                m = diag[i] - lower[i - 1] * c[i - 1]
                c[i] = upper[i] / m if i < n - 3 else 0.0
                d[i] = (rhs[i] - lower[i - 1] * d[i - 1]) / m
            for i in range(n - 4, -1, -1):
                d[i] -= c[i] * d[i + 1]
            M[1:-1] = d
        self.h = h
        self.c0 = points[:-1]
        self.c1 = (points[1:] - points[:-1]) / h[:, None] - h[:, None] * (2 * M[:-1] + M[1:]) / 6.0
        self.c2 = M[:-1] / 2.0
        self.c3 = (M[1:] - M[:-1]) / (6.0 * h[:, None])

    @property
    def end(self):
        return self.knots[-1]

    def segment(self, u):
        return np.clip(np.searchsorted(self.knots, u, side='right') - 1, 0, len(self.h) - 1)

    def derivs(self, u):
        """p, p', p'', p''' at u, each (len(u), 2)."""
        i = self.segment(u)
        d = (u - self.knots[i])[:, None]
        c0, c1, c2, c3 = self.c0[i], self.c1[i], self.c2[i], self.c3[i]
        return (c0 + d * (c1 + d * (c2 + d * c3)), c1 + d * (2 * c2 + 3 * d * c3),
                2 * c2 + 6 * d * c3, 6 * c3)

    def speed(self, u):
        return np.hypot(*self.derivs(u)[1].T)


def curvature(d1, d2, d3):
    """Signed curvature k and dk/du of a planar curve from its u-derivatives."""
    cross = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    dot = d1[:, 0] * d2[:, 0] + d1[:, 1] * d2[:, 1]
    sq = d1[:, 0] ** 2 + d1[:, 1] ** 2
    cross3 = d1[:, 0] * d3[:, 1] - d1[:, 1] * d3[:, 0]
    k = cross / sq**1.5
    dk = (cross3 * sq - 3.0 * cross * dot) / sq**2.5
    return k, dk


# ---------------------------------------------------------- B-spline in time
def _bspline(x):
    """Centred cubic B-spline N(x), N'(x), int_-2^x N."""
    a = np.abs(x)
    inner, outer = a < 1.0, (a >= 1.0) & (a < 2.0)
    N = np.where(inner, 2.0 / 3.0 - a**2 + 0.5 * a**3, np.where(outer, (2.0 - a) ** 3 / 6.0, 0.0))
    dN = np.sign(x) * np.where(inner, -2.0 * a + 1.5 * a**2, np.where(outer, -0.5 * (2.0 - a) ** 2, 0.0))
    m = -a  # I(x) for x <= 0 at m, mirrored for x > 0
    neg = np.where(m <= -2.0, 0.0, np.where(m <= -1.0, (2.0 + m) ** 4 / 24.0,
                                             0.5 + 2.0 * m / 3.0 - m**3 / 3.0 - m**4 / 8.0))
    I = np.where(x <= 0.0, neg, 1.0 - neg)
    return N, dN, I


class SmoothTimeLaw:
    """s(t), v(t), v_dot(t) from control points c_j of a cubic B-spline in time.

    v(t) = sum_j c_j N(t/tau - 1 - j); zero for t >= (M + 2) tau, and
    ``v_start`` for t <= 0 (the control points before the first are ``v_start``;
    with c_0 = v_start, v(0) = v_start and v_dot(0) = 0). s(0) = 0.
    """

    PAD = 4

    def __init__(self, control: np.ndarray, tau: float, v_start: float = 0.0):
        self.tau = tau
        self.c = np.concatenate([np.full(self.PAD, float(v_start)), control, np.zeros(self.PAD)])
        self.cum = np.concatenate([[0.0], np.cumsum(self.c)])  # cum[i] = sum c[:i]
        self.duration = (len(control) + 1) * tau
        self._s0 = 0.0
        self._s0 = float(self(np.zeros(1))[0][0])

    def __call__(self, t):
        x = np.clip(t, 0.0, self.duration) / self.tau - 1.0
        j0 = np.floor(x).astype(int)
        s = self.tau * self.cum[j0 - 1 + self.PAD]  # basis functions j <= j0 - 2, fully passed
        v = np.zeros_like(x)
        vd = np.zeros_like(x)
        for off in (-1, 0, 1, 2):
            j = j0 + off
            cj = self.c[j + self.PAD]
            N, dN, I = _bspline(x - j)
            s, v, vd = s + self.tau * cj * I, v + cj * N, vd + cj * dN / self.tau
        return s - self._s0, v, vd


# ----------------------------------------------------------------- reference
class FileReference(Reference):
    """The waypoints of ``params.path`` (or ``points``) as a reference from rest, or from
    speed ``v_start`` (m/s, a path that replaces another while it moves), to rest."""

    def __init__(self, params: FileParams | ProfileParams, limits: Limits | None = None,
                 points: np.ndarray | None = None, v_start: float = 0.0):
        self.params = p = params
        self.v_start = float(v_start)
        limits = limits or Limits()
        name = f'file {p.path}' if points is None else 'waypoints'
        if points is None:
            points = load_waypoints(p.path, p.format)
        else:
            points = check_waypoints(np.asarray(points, dtype=float).reshape(-1, 2), name)
        self.spline = sp = NaturalSpline(points)
        # arc-length table on sub-nodes
        U = np.linspace(sp.knots[:-1], sp.knots[1:], SUBDIVISIONS + 1, axis=1)[:, :-1].ravel()
        self.U = np.append(U, sp.end)
        pieces = self._gl(self.U[:-1], self.U[1:])
        self.S = np.concatenate([[0.0], np.cumsum(pieces)])
        self.length = self.S[-1]
        d1 = sp.derivs(self.U)[1]
        self.theta = np.unwrap(np.arctan2(d1[:, 1], d1[:, 0]))
        # corner check on a fine grid in u
        uf = np.linspace(sp.knots[:-1], sp.knots[1:], 65, axis=1).ravel()
        _, f1, f2, f3 = sp.derivs(uf)
        if np.min(np.hypot(*f1.T)) < 1e-9 * max(1.0, sp.end):
            raise WaypointError(f'{name}: spline has a cusp (zero tangent)')
        kf, _ = curvature(f1, f2, f3)
        i = int(np.argmax(np.abs(kf)))
        if abs(kf[i]) > limits.max_curvature:
            w = int(np.argmin(np.abs(sp.knots - uf[i])))
            raise InfeasibleReference(
                f'{name}: corner at waypoint {w} ({points[w, 0]:g}, {points[w, 1]:g}) too sharp: '
                f'path curvature {abs(kf[i]):.4g} 1/m exceeds max_curvature = '
                f'{limits.max_curvature:.4g} 1/m')
        error = None
        for margin in (0.9, 0.8, 0.7, 0.6, 0.5):
            self._build_time_law(limits, margin)
            try:
                self._check_feasibility(limits, name)
                self._check_lateral(name)
                return
            except InfeasibleReference as exc:
                error = exc
        raise error

    # arc length ---------------------------------------------------------------
    def _gl(self, a, b):
        half, mid = 0.5 * (b - a), 0.5 * (b + a)
        x = mid[:, None] + half[:, None] * _GL_X[None, :]
        return (self.spline.speed(x.ravel()).reshape(x.shape) @ _GL_W) * half

    def arc_length(self, u):
        k = np.clip(np.searchsorted(self.U, u, side='right') - 1, 0, len(self.U) - 2)
        return self.S[k] + self._gl(self.U[k], u)

    def u_of_s(self, s):
        s = np.clip(s, 0.0, self.length)
        u = np.interp(s, self.S, self.U)
        for _ in range(8):
            step = (self.arc_length(u) - s) / self.spline.speed(u)
            u = np.clip(u - step, 0.0, self.spline.end)
            if np.max(np.abs(step), initial=0.0) < 1e-14 * max(1.0, self.spline.end):
                break
        return u

    def _geometry(self, s):
        u = self.u_of_s(s)
        p, d1, d2, d3 = self.spline.derivs(u)
        k, dk_du = curvature(d1, d2, d3)
        speed_u = np.hypot(*d1.T)
        node = np.clip(np.searchsorted(self.U, u, side='right') - 1, 0, len(self.U) - 1)
        yaw = self.theta[node] + wrap_angle(np.arctan2(d1[:, 1], d1[:, 0]) - self.theta[node])
        return p, yaw, k, dk_du / speed_u

    # speed profile --------------------------------------------------------------
    def _build_time_law(self, limits: Limits, margin: float):
        p = self.params
        n = int(min(20000, max(400, math.ceil(self.length / 0.005))))
        s = np.linspace(0.0, self.length, n)
        _, _, k, _ = self._geometry(s)
        ak = np.maximum(np.abs(k), 1e-12)
        vmax = min(p.speed, limits.max_speed)
        vlim = margin * np.minimum(vmax, np.minimum(np.sqrt(p.lateral_accel / ak), limits.max_yaw_rate / ak))
        acc = margin * min(p.accel, limits.max_accel)
        w = vlim**2
        w[0], w[-1] = self.v_start**2, 0.0  # the speed it had on the path it replaces
        ds2a = 2.0 * acc * np.diff(s)
        for i in range(n - 1):
            w[i + 1] = min(w[i + 1], w[i] + ds2a[i])
        for i in range(n - 2, -1, -1):
            w[i] = min(w[i], w[i + 1] + ds2a[i])
        v = np.sqrt(w)
        t = np.concatenate([[0.0], np.cumsum(2.0 * np.diff(s) / (v[:-1] + v[1:]))])
        tau = KNOT_SPACING
        m = int(math.ceil(t[-1] / tau))
        control = np.interp(np.arange(m + 1) * tau, t, v, right=0.0)
        if not self.v_start:
            control *= self.length / (tau * control.sum())
            self.time_law = SmoothTimeLaw(control, tau)
        else:  # the distance is linear in control[2:] (c_0 = v(0) stays): scale those to the length
            control[0] = v[0]
            fixed = SmoothTimeLaw(np.concatenate([control[:2], 0.0 * control[2:]]), tau, v[0])
            s_fixed = fixed(np.array([fixed.duration]))[0][0]
            s_all = SmoothTimeLaw(control, tau, v[0])
            s_one = s_all(np.array([s_all.duration]))[0][0]
            control[2:] *= (self.length - s_fixed) / (s_one - s_fixed)
            self.time_law = SmoothTimeLaw(control, tau, v[0])
        self.duration = self.time_law.duration
        self.window = self.duration

    def _check_lateral(self, name):
        t = np.linspace(0.0, self.duration, int(min(200000, self.duration / 0.005 + 2)))
        smp = self.sample(t)
        lat = np.abs(smp.omega * smp.v)
        i = int(np.argmax(lat))
        if lat[i] > self.params.lateral_accel * (1 + 1e-9):
            raise InfeasibleReference(
                f'{name}: lateral acceleration |v omega| = {lat[i]:.6g} m/s^2 exceeds '
                f'lateral_accel = {self.params.lateral_accel:.6g} m/s^2 at t = {t[i]:.3f} s')

    def _evaluate(self, t):
        s, v, v_dot = self.time_law(t)
        pos, yaw, k, dk_ds = self._geometry(s)
        return dict(x=pos[:, 0], y=pos[:, 1], yaw=yaw, v=v, omega=k * v, v_dot=v_dot,
                    omega_dot=dk_ds * v**2 + k * v_dot)
