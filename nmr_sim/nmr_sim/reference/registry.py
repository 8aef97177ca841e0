"""Name -> (parameter dataclass, factory) for every reference.

``make_reference(name, params, limits)`` builds a reference from a dict of
field values (as read from ROS parameters ``<trajectory>.<field>``) or from a
ready params dataclass. Unknown names and unknown parameter keys raise
ValueError listing what is known.
"""
from __future__ import annotations

import dataclasses
from typing import Callable

from .base import Limits, Reference
from .circle import Circle, CircleParams
from .file import FileParams, FileReference
from .line import Line, LineParams
from .mart import Mart, MartParams
from .path_topic import PathTopic, PathTopicParams
from .setpoint import Setpoint, SetpointParams
from .sine import Sine, SineParams

Factory = Callable[[object, Limits], Reference]

REFERENCES: dict[str, tuple[type, Factory]] = {
    'line': (LineParams, Line),
    'circle': (CircleParams, Circle),
    'sine': (SineParams, Sine),
    'mart': (MartParams, Mart),
    'file': (FileParams, FileReference),
    'path_topic': (PathTopicParams, PathTopic),
    'setpoint': (SetpointParams, Setpoint),
}


def make_reference(name: str, params=None, limits: Limits | None = None) -> Reference:
    """Build reference ``name`` from ``params`` (dict, dataclass or None = defaults)."""
    if name not in REFERENCES:
        raise ValueError(f'unknown reference {name!r}; known: {sorted(REFERENCES)}')
    params_cls, factory = REFERENCES[name]
    if params is None:
        params = params_cls()
    elif isinstance(params, dict):
        fields = {f.name for f in dataclasses.fields(params_cls)}
        unknown = sorted(set(params) - fields)
        if unknown:
            raise ValueError(f'unknown parameter(s) {unknown} for reference {name!r}; '
                             f'known: {sorted(fields)}')
        params = params_cls(**params)
    elif not isinstance(params, params_cls):
        raise ValueError(f'reference {name!r} takes {params_cls.__name__} or a dict, '
                         f'got {type(params).__name__}')
    return factory(params, limits or Limits())
