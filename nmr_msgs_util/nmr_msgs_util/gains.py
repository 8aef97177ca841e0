"""Declarative, validated parameter sets for pure cores (no rclpy).

A core's gains are a frozen dataclass whose fields are made with
``gain(...)``: each carries its description, unit and closed range. The
dataclass calls ``validate(self)`` in ``__post_init__``, so an invalid set can
never be constructed; nodes map the same metadata to declared ROS parameters
with descriptors (see ``nmr_msgs_util.ros_params``), so the law never touches
the parameter API.

Example::

    @dataclass(frozen=True)
    class GeometricGains:
        k_x: float = gain(5.0, 0.0, 100.0, '1/s', 'along-track gain K_x')

        def __post_init__(self):
            validate(self)
"""
from __future__ import annotations

import dataclasses
import math
from typing import Any, Sequence


def gain(default: float, low: float, high: float, unit: str, description: str):
    """A float field with range [low, high] (inclusive), unit and description."""
    return dataclasses.field(default=default, metadata={
        'low': low, 'high': high, 'unit': unit, 'description': description})


def choice(default: str, options: Sequence[str], description: str):
    """A string field restricted to ``options``."""
    return dataclasses.field(default=default, metadata={
        'options': tuple(options), 'unit': '', 'description': description})


def validate(instance: Any) -> None:
    """Raise ValueError naming the field and its range when a value is invalid."""
    for f in dataclasses.fields(instance):
        value = getattr(instance, f.name)
        meta = f.metadata
        if 'options' in meta:
            if value not in meta['options']:
                raise ValueError(f"{f.name}={value!r} is not one of {list(meta['options'])}")
        elif 'low' in meta:
            try:
                number = float(value)
            except (TypeError, ValueError):
                raise ValueError(f'{f.name}={value!r} is not a number') from None
            if not math.isfinite(number) or not meta['low'] <= number <= meta['high']:
                raise ValueError(
                    f"{f.name}={value!r} is outside [{meta['low']}, {meta['high']}] {meta['unit']}")
