"""The fitted coordinates of the inner-loop models and their map to ``PlantParams`` fields.

Two models of the wheel loop (``PlantParams.inner_loop``, see
``nmr_sim.plant.params``): 'first_order' (lag ``velocity_time_constant``) and
'pi' (``pi_kp``, ``pi_ki``: a second-order loop). Both have Coulomb and
viscous wheel friction, the body deadbands and the acceleration limits.

Only ratios to the wheel inertia J are identifiable from command ->
odometry (``J w' = torque - friction``), so J is fixed (``wheel_inertia``)
and the coordinates are, per kind:

| kind | coordinate u | field |
|---|---|---|
| plain | the field | u |
| per_inertia | field / J (PI gains, PI friction) | u J |
| per_lag | tau field / J: the first-order loop's steady wheel-speed offset (rad/s, Coulomb) or relative speed loss (viscous) | u J / tau |
| inverse | 1 / limit (s^2/m, s^2/rad: how long a unit step takes) | 1/u, 0 = off |

The first-order friction coordinates are what the loop's steady state
shows, so they stay identifiable as tau gets small; tau = 0 (the ideal
loop, where the plant ignores friction) is not continuous with tau > 0, so
the lag's bound is ``MIN_LAG`` and ``fit`` tries the ideal loop apart. The
dead time (``command_delay``) is discrete and gridded by ``fit``.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Dict, Sequence, Tuple

import numpy as np

from nmr_sim.plant import PlantParams

_FIELDS = {f.name: f for f in dataclasses.fields(PlantParams)}
LAG = 'velocity_time_constant'
MIN_LAG = 1e-4   # s: the first-order fit's lag bound (at tau = 0 friction would vanish at once)


def field_range(name: str) -> Tuple[float, float]:
    """[low, high] of a PlantParams field."""
    return _FIELDS[name].metadata['low'], _FIELDS[name].metadata['high']


@dataclass(frozen=True)
class Coordinate:
    """One fitted coordinate: the PlantParams ``field`` it sets and how (``kind``, see the module
    docstring), its typical size ``scale`` (optimiser scaling, finite-difference steps), its start
    value, bounds, and the command axis ('v', 'omega') that must move for it to be
    identifiable (None: either)."""

    field: str
    kind: str
    scale: float
    start: float
    upper: float
    axis: str | None = None
    lower: float = 0.0


def _value(c: Coordinate, u: np.ndarray, inertia: float, lag: np.ndarray) -> np.ndarray:
    high = field_range(c.field)[1]
    if c.kind == 'per_inertia':
        value = u * inertia
    elif c.kind == 'per_lag':
        with np.errstate(divide='ignore', invalid='ignore'):
            value = np.where(lag > 0.0, u * inertia / np.where(lag > 0.0, lag, 1.0), 0.0)
    elif c.kind == 'inverse':
        value = np.where(u > 1.0 / high, 1.0 / np.maximum(u, 1.0 / high), 0.0)
    else:
        value = u
    return np.minimum(value, high)


_LIMITS = (
    Coordinate('deadband_linear', 'plain', 0.01, 0.002, 1.0, 'v'),
    Coordinate('deadband_angular', 'plain', 0.02, 0.004, 2.0, 'omega'),
    Coordinate('accel_limit_v', 'inverse', 0.5, 0.5, 100.0, 'v'),
    Coordinate('accel_limit_omega', 'inverse', 0.2, 0.25, 100.0, 'omega'),
)
_SCALE = Coordinate('odom_scale_error', 'plain', 0.01, 0.0, 0.5, 'v', lower=-0.5)
MODELS: Dict[str, Tuple[Coordinate, ...]] = {
    'first_order': (Coordinate(LAG, 'plain', 0.1, 0.1, 10.0, lower=MIN_LAG),
                    Coordinate('coulomb_friction', 'per_lag', 0.05, 0.0, 10.0),
                    Coordinate('viscous_friction', 'per_lag', 0.02, 0.0, 10.0),
                    Coordinate('odom_track_error', 'plain', 0.01, 0.0, 0.5, 'both', lower=-0.5)) + _LIMITS,
    'pi': (Coordinate('pi_kp', 'per_inertia', 10.0, 10.0, 1e4),
           Coordinate('pi_ki', 'per_inertia', 50.0, 25.0, 1e6),
           Coordinate('coulomb_friction', 'per_inertia', 1.0, 0.1, 1e3),
           Coordinate('viscous_friction', 'per_inertia', 0.2, 0.02, 1e3),
           _SCALE, Coordinate('odom_track_error', 'plain', 0.01, 0.0, 0.5, 'omega', lower=-0.5)) + _LIMITS,
}


def coordinates(inner_loop: str, excited: Sequence[str], off: Sequence[str] = ()) -> Tuple[Coordinate, ...]:
    """The coordinates of a model that the excited command axes ('v', 'omega') make identifiable,
    without the fields in ``off`` (limits switched off)."""
    def identifiable(c: Coordinate) -> bool:
        return c.axis is None or c.axis in excited or (c.axis == 'both' and {'v', 'omega'} <= set(excited))
    return tuple(c for c in MODELS[inner_loop] if identifiable(c) and c.field not in off)


def to_fields(coords: Sequence[Coordinate], x: np.ndarray, inertia: float) -> Dict[str, np.ndarray]:
    """PlantParams field -> (M,) values of coordinate vectors ``x`` (p,) or (M, p)."""
    x = np.atleast_2d(np.asarray(x, dtype=float))
    names = [c.field for c in coords]
    lag = x[:, names.index(LAG)] if LAG in names else np.zeros(len(x))
    return {c.field: _value(c, x[:, i], inertia, lag) for i, c in enumerate(coords)}


def from_fields(coords: Sequence[Coordinate], fields: Dict[str, float], inertia: float) -> np.ndarray:
    """Coordinate vector (p,) of field values (absent fields: 0), the inverse of ``to_fields``."""
    lag = fields.get(LAG, 0.0)
    out = []
    for c in coords:
        value = fields.get(c.field, 0.0)
        if c.kind == 'per_inertia':
            value = value / inertia
        elif c.kind == 'per_lag':
            value = value * lag / inertia
        elif c.kind == 'inverse':
            value = 1.0 / value if value > 0.0 else 0.0
        out.append(value)
    return np.array(out)


def field_jacobian(coords: Sequence[Coordinate], x: np.ndarray, inertia: float) -> np.ndarray:
    """d field / d coordinate (p, p) at ``x`` by central differences of ``to_fields``, one
    coordinate moved at a time (one-sided at its lower bound; a limit that is off has no sensitivity)."""
    h = 1e-6 * np.maximum(np.abs(x), np.array([c.scale for c in coords]))
    plus, minus = x + h, np.maximum(x - h, np.array([c.lower for c in coords]))
    eye = np.eye(len(x), dtype=bool)
    values = to_fields(coords, np.vstack((np.where(eye, plus, x), np.where(eye, minus, x))), inertia)
    p = len(x)
    return np.array([(values[c.field][:p] - values[c.field][p:]) / (plus - minus) for c in coords])
