"""Which gains a tuning run searches, over which box, on which scale (pure).

``BOXES`` is the default search box per batch law: a few decades around
gains that make sense on a slow, lagging robot, far narrower than the
declared ranges (which only say what the law accepts). Rates and gains are
searched on a log scale; an integral gain that may be 0, linearly. Safety
settings (the SMC's denominator clamp, the HGO's warm-up, peaking limits,
guards) are not searched; ``--gain NAME=LOW:HIGH[:log|:lin]`` adds or
narrows a dimension, ``--fix NAME=VALUE`` holds a gain (or a choice such as
``variant``) at a value.

Search coordinates: log10(gain) on a log dimension, the gain itself on a
linear one; differential evolution works in these, ``SearchSpace.gains``
maps a population back to per-candidate gain arrays.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Dict, Mapping, NamedTuple, Optional, Sequence, Tuple

import numpy as np

from nmr_controllers.law_table import batch_names, law_class
from nmr_msgs_util.errors import NmrError

LOG, LINEAR = 'log', 'lin'
#: law -> gain -> (low, high, scale): the default search box
BOXES: Dict[str, Dict[str, Tuple[float, float, str]]] = {
    'geometric_tracker': {'k_x': (0.05, 20.0, LOG), 'k_z': (0.05, 20.0, LOG), 'alpha': (0.05, 20.0, LOG),
                          'k_i': (0.0, 10.0, LINEAR)},
    'kanayama_tracker': {'k_x': (0.05, 20.0, LOG), 'k_y': (0.1, 400.0, LOG), 'k_theta': (0.05, 50.0, LOG)},
    'smc_tracker': {'k_1': (0.01, 10.0, LOG), 'k_2': (0.01, 10.0, LOG), 'boundary_layer': (0.005, 5.0, LOG)},
    'hgo_smc_tracker': {'epsilon': (0.01, 2.0, LOG), 'h': (1.0, 50.0, LOG), 'k_1': (0.01, 10.0, LOG),
                        'k_2': (0.01, 10.0, LOG), 'boundary_layer': (0.005, 5.0, LOG)},
}


class Dimension(NamedTuple):
    """One searched gain: its box [low, high] (gain units) and scale ('log' or 'lin')."""

    name: str
    low: float
    high: float
    scale: str

    def bounds(self) -> Tuple[float, float]:
        """The box in search coordinates."""
        if self.scale == LOG:
            return math.log10(self.low), math.log10(self.high)
        return self.low, self.high

    def gain(self, coordinate):
        return 10.0 ** coordinate if self.scale == LOG else coordinate

    def coordinate(self, gain: float) -> float:
        """``gain`` in search coordinates, clipped into the box."""
        value = min(max(float(gain), self.low), self.high)
        return math.log10(value) if self.scale == LOG else value


@dataclasses.dataclass(frozen=True)
class SearchSpace:
    """The searched dimensions of law ``law`` and the gains held fixed (name -> value)."""

    law: str
    dimensions: Tuple[Dimension, ...]
    fixed: Mapping[str, object]

    @property
    def names(self) -> Tuple[str, ...]:
        return tuple(d.name for d in self.dimensions)

    def bounds(self) -> list:
        return [d.bounds() for d in self.dimensions]

    def gains(self, coordinates) -> Dict[str, np.ndarray]:
        """Gain name -> (S,) values of a population in search coordinates, shape (dims, S) or (dims,)."""
        x = np.atleast_2d(np.asarray(coordinates, dtype=float).T).T
        return {d.name: np.asarray(d.gain(x[i]), dtype=float) for i, d in enumerate(self.dimensions)}

    def coordinates(self, gains: Mapping[str, float]) -> np.ndarray:
        """(dims,) search coordinates of one gain set (clipped into the box)."""
        return np.array([d.coordinate(gains[d.name]) for d in self.dimensions])

    def defaults(self) -> Dict[str, object]:
        """The law's default gains with the fixed ones applied (every gain of the law)."""
        return {**law_defaults(self.law), **self.fixed}


def law_defaults(law: str) -> Dict[str, object]:
    """Every gain of batch law ``law`` at its default (what the node runs without a parameters file)."""
    return dataclasses.asdict(gains_class(law)())


def gains_class(law: str):
    """The gain dataclass of batch law ``law``; NmrError for a law without a batch form."""
    if law not in batch_names():
        raise NmrError(f'controller {law!r} has no batch form; choose from {sorted(batch_names())}')
    return law_class(law).Gains


def _number(text: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise NmrError(f'{what}: {text!r} is not a number') from None
    if not math.isfinite(value):
        raise NmrError(f'{what}: {text!r} is not finite')
    return value


def parse_box(text: str, law: str) -> Dimension:
    """'NAME=LOW:HIGH[:log|:lin]' -> Dimension (scale: the default box's, else log if LOW > 0)."""
    name, sep, spec = text.partition('=')
    parts = spec.split(':')
    if not sep or len(parts) not in (2, 3) or (len(parts) == 3 and parts[2] not in (LOG, LINEAR)):
        raise NmrError(f'--gain {text!r}: expected NAME=LOW:HIGH, NAME=LOW:HIGH:log or NAME=LOW:HIGH:lin')
    low, high = (_number(p, f'--gain {text}') for p in parts[:2])
    default_scale = BOXES.get(law, {}).get(name, (0, 0, LOG if low > 0 else LINEAR))[2]
    return Dimension(name.strip(), low, high, parts[2] if len(parts) == 3 else default_scale)


def parse_fix(text: str) -> Tuple[str, object]:
    """'NAME=VALUE' -> (name, float, or the text for a choice such as variant)."""
    name, sep, value = text.partition('=')
    if not sep or not name.strip() or not value.strip():
        raise NmrError(f'--fix {text!r}: expected NAME=VALUE')
    try:
        return name.strip(), float(value)
    except ValueError:
        return name.strip(), value.strip()


def search_space(law: str, boxes: Sequence[Dimension] = (), fixed: Optional[Mapping[str, object]] = None
                 ) -> SearchSpace:
    """The default box of ``law`` with ``boxes`` added/replacing and ``fixed`` gains removed."""
    gains_class(law)
    fixed = dict(fixed or {})
    default_box = {name: Dimension(name, *box) for name, box in BOXES.get(law, {}).items()}
    given = {d.name: d for d in boxes}
    both = sorted(set(given) & set(fixed))
    if both:
        raise NmrError(f'{both}: both searched (--gain) and fixed (--fix)')
    dims = {**default_box, **given}
    dims = tuple(d for name, d in dims.items() if name not in fixed)
    if not dims:
        raise NmrError(f'nothing to search for {law}: no default box; give --gain NAME=LOW:HIGH')
    space = SearchSpace(law, dims, fixed)
    _check(space)
    return space


def _check(space: SearchSpace) -> None:
    """Every name a gain of the law, every box inside its declared range; the corners valid."""
    cls = gains_class(space.law)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted((set(space.names) | set(space.fixed)) - set(fields))
    if unknown:
        raise NmrError(f'unknown gain(s) {unknown} of {space.law}; known: {sorted(fields)}')
    for d in space.dimensions:
        meta = fields[d.name].metadata
        if 'options' in meta:
            raise NmrError(f'{d.name} is a choice {list(meta["options"])}: fix it with --fix {d.name}=VALUE')
        if not meta['low'] <= d.low < d.high <= meta['high']:
            raise NmrError(f'--gain {d.name}={d.low:g}:{d.high:g}: need {meta["low"]:g} <= LOW < HIGH <= '
                           f'{meta["high"]:g} {meta["unit"]}')
        if d.scale == LOG and d.low <= 0.0:
            raise NmrError(f'--gain {d.name}: a log box needs LOW > 0 (use :lin)')
    base = space.defaults()
    for corner in ('low', 'high'):
        try:
            cls(**{**base, **{d.name: getattr(d, corner) for d in space.dimensions}})
        except (TypeError, ValueError) as exc:
            raise NmrError(f'{space.law}: gains at the box corner ({corner}): {exc}') from None
