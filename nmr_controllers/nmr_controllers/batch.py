"""What the laws' batch forms share: N robots at once, on the laws' own functions.

A law's batch form (``Batch*`` in its module under ``laws/``, named in
``law_table``; ``law_table.batch_law(name, n, gains)``) has an object with ``reset()`` and
``compute(t, odometry, reference) -> (v_d, omega_d)`` on (N,) arrays, where
``odometry`` is the plant's ``Odometry`` (its ``Pose`` from ``measure_pose()``
for a law whose ``measurement`` is 'pose', as in the nodes) and ``reference`` a
``ReferenceStep`` (fields scalars or (N,)). The math is the one function
each law module exports (``geometric_law``, ``kanayama_law``,
``corrected_law`` / ``published_law``), shared with the scalar ``compute``;
only a law's memory (the geometric tracker's along-track integral, the HGO's
observer) lives in its batch class.

Gains are scalars or per-robot (N,) arrays (a string choice such as the SMC
``variant`` is one value for the batch). They are validated by the law's own
gain dataclass, once per distinct combination, so every range and
cross-field rule of the single-robot law applies.

Trigonometry: the heading error's cos and sin come from the plant's carried
(cos, sin) of the odometry yaw and the reference's, by the angle-difference
identities (``frame_error``), so the memoryless laws make no trigonometric
call (the SMC's atan excepted).
"""
from __future__ import annotations

import dataclasses
from typing import Dict, Mapping, NamedTuple, Optional

import numpy as np

from nmr_msgs_util.geometry import to_robot_frame, wrap_array


class ReferenceStep(NamedTuple):
    """The reference at one step: pose (m, m, rad), cos/sin of its yaw, v (m/s),
    omega (rad/s), dv/dt (m/s^2); scalars (one path) or (N,) arrays."""

    x: object
    y: object
    yaw: object
    cos_yaw: object
    sin_yaw: object
    v: object
    omega: object
    v_dot: object


class FrameError(NamedTuple):
    """p - p_ref in the robot frame (as ``robot_frame_error``) plus cos/sin of the heading error."""

    along_track: np.ndarray
    lateral: np.ndarray
    heading: np.ndarray
    cos_heading: np.ndarray
    sin_heading: np.ndarray


def frame_error(x, y, yaw, ref_x, ref_y, ref_yaw, cos_yaw=None, sin_yaw=None,
                ref_cos=None, ref_sin=None) -> FrameError:
    """``robot_frame_error`` of arrays with the cos/sin of the heading error (angle-difference
    identities); cos/sin of yaw and ref_yaw are computed when not given."""
    if cos_yaw is None:
        cos_yaw, sin_yaw = np.cos(yaw), np.sin(yaw)
    if ref_cos is None:
        ref_cos, ref_sin = np.cos(ref_yaw), np.sin(ref_yaw)
    along_track, lateral = to_robot_frame(x - ref_x, y - ref_y, cos_yaw, sin_yaw)
    return FrameError(along_track, lateral, wrap_array(yaw - ref_yaw),
                      cos_yaw * ref_cos + sin_yaw * ref_sin, sin_yaw * ref_cos - cos_yaw * ref_sin)


def odometry_error(odometry, reference: ReferenceStep) -> FrameError:
    return frame_error(odometry.x, odometry.y, odometry.yaw, reference.x, reference.y, reference.yaw,
                       odometry.cos_yaw, odometry.sin_yaw, reference.cos_yaw, reference.sin_yaw)


def gain_arrays(gains_cls, n: int, gains: Optional[Mapping[str, object]]) -> Dict[str, object]:
    """Gains as floats or (N,) arrays (choices as their one string), validated by ``gains_cls``."""
    gains = dict(gains or {})
    fields = {f.name: f for f in dataclasses.fields(gains_cls)}
    unknown = sorted(set(gains) - set(fields))
    if unknown:
        raise ValueError(f'unknown gain(s) {unknown} for {gains_cls.__name__}; known: {sorted(fields)}')
    defaults = gains_cls()
    out: Dict[str, object] = {}
    for name, f in fields.items():
        value = gains.get(name, getattr(defaults, name))
        if 'options' in f.metadata:
            out[name] = value
            continue
        value = np.asarray(value, dtype=float)
        if value.ndim > 1 or (value.ndim == 1 and len(value) != n):
            raise ValueError(f'gain {name} must be a scalar or have {n} values')
        out[name] = value if value.ndim else float(value)
    numeric = [name for name in out if not isinstance(out[name], str)]
    rows = np.column_stack([np.broadcast_to(out[name], (n,)) for name in numeric])
    for row in np.unique(rows, axis=0):
        gains_cls(**{name: float(v) for name, v in zip(numeric, row)},
                  **{name: out[name] for name in out if name not in numeric})
    return out


class MemorylessBatchLaw:
    """Base of the batch laws without state: validated gain arrays, nothing to reset; a
    subclass's ``command(error, reference, gains)`` is its law on the odometry's frame error."""

    Gains: type

    def __init__(self, n: int, gains: Optional[Mapping[str, object]] = None):
        self.n = n
        self.gains = gain_arrays(self.Gains, n, gains)

    def reset(self) -> None:
        pass

    def compute(self, t, odometry, reference: ReferenceStep):
        return self.command(odometry_error(odometry, reference), reference, self.gains)


