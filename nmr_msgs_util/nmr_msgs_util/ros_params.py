"""Map validated dataclasses (``nmr_msgs_util.gains``) to declared ROS parameters.

One helper for every node: each dataclass field becomes a parameter with a
descriptor (description with unit, range or allowed values, read-only flag).
Invalid start-up values raise ``ParameterError`` naming the parameter and its
range; live changes are validated as a whole set before they are accepted.
"""
from __future__ import annotations

import dataclasses
import difflib
import math
import weakref
from typing import Any, Callable, Iterable, List, Optional

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import InvalidParameterTypeException, ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter

from nmr_msgs_util.errors import NmrError


class ParameterError(NmrError, ValueError):
    """A parameter value refused at start-up (the message names it)."""


def descriptor(description: str, unit: str = '', low: Optional[float] = None,
               high: Optional[float] = None, options: Iterable[str] = (),
               read_only: bool = False, integer: bool = False) -> ParameterDescriptor:
    text = f'{description} [{unit}]' if unit else description
    d = ParameterDescriptor(description=text, read_only=read_only)
    options = tuple(options)
    if options:
        d.additional_constraints = f'one of {list(options)}'
    if low is not None and high is not None:
        d.additional_constraints = f'range [{low}, {high}] {unit}'.strip()
        if integer:
            d.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=1)]
        elif math.isfinite(low) and math.isfinite(high):
            d.floating_point_range = [FloatingPointRange(from_value=float(low), to_value=float(high), step=0.0)]
    return d


# rclpy keeps the start-up overrides (-p, --params-file) in Node._parameter_overrides: the one
# place to read them (no public accessor in Jazzy); without it the two features below are off.
def _overrides(node: Node) -> dict:
    return getattr(node, '_parameter_overrides', {})


def _as_float(parameter: Parameter) -> Optional[Parameter]:
    """An integer (array) parameter as the double (array) a float parameter needs, else None."""
    if parameter.type_ == Parameter.Type.INTEGER:
        return Parameter(parameter.name, value=float(parameter.value))
    if parameter.type_ == Parameter.Type.INTEGER_ARRAY:
        return Parameter(parameter.name, value=[float(v) for v in parameter.value])
    return None


_COERCING = weakref.WeakSet()  # nodes whose live integer sets of float parameters are converted


def _accept_integers(node: Node) -> None:
    """``ros2 param set /n k_x 2`` (an integer) on a float parameter: set 2.0, as users mean."""
    if node in _COERCING:
        return
    _COERCING.add(node)

    def coerce(parameters: List[Parameter]) -> List[Parameter]:
        out = []
        for p in parameters:
            floats = node.has_parameter(p.name) and node.get_parameter(p.name).type_ in (
                Parameter.Type.DOUBLE, Parameter.Type.DOUBLE_ARRAY)
            out.append((_as_float(p) or p) if floats else p)
        return out

    node.add_pre_set_parameters_callback(coerce)


def warn_unknown_overrides(node: Node) -> None:
    """One warning per start-up override the node did not declare (a typo is otherwise
    silently ignored), naming the closest declared parameter."""
    declared = list(node.list_parameters([], 0).names)
    for name in sorted(_overrides(node)):
        if node.has_parameter(name) or name.startswith('qos_overrides.'):
            continue
        close = difflib.get_close_matches(name, declared, n=1, cutoff=0.5)
        hint = f"; did you mean '{close[0]}'?" if close else ''
        node.get_logger().warn(f"parameter '{name}' is not a parameter of this node: ignored{hint}")


def parameters_help(cls, title: str) -> str:
    """The fields of a parameters dataclass as '--help' lines: name, default, unit, range, meaning."""
    lines = [f'{title}:']
    for f in dataclasses.fields(cls):
        m = f.metadata
        bounds = f" in [{m['low']}, {m['high']}]" if m.get('low') is not None else ''
        choice = f" one of {list(m['options'])}" if m.get('options') else ''
        unit = f" {m['unit']}" if m.get('unit') and m['unit'] != '-' else ''
        lines.append(f"  {f.name} = {f.default!r}{unit}{bounds}{choice}: {m.get('description', '')}")
    return '\n'.join(lines)


def declare(node: Node, name: str, default: Any, description: str, unit: str = '',
            low=None, high=None, options: Iterable[str] = (), read_only: bool = False):
    """Declare one parameter and return its value, refusing it when out of range.

    An integer given for a float parameter (``-p k_x:=2``, ``[0, 0, 0]``) is taken as
    that float, at start-up and in live sets.
    """
    options = tuple(options)
    floats = isinstance(default, float) or (isinstance(default, (list, tuple)) and default
                                            and all(isinstance(v, float) for v in default))
    if floats:
        overrides = _overrides(node)
        converted = _as_float(overrides[name]) if name in overrides else None
        if converted is not None:
            overrides[name] = converted
        _accept_integers(node)
    integer = isinstance(default, int) and not isinstance(default, bool)
    desc = descriptor(description, unit, low, high, options, read_only, integer)
    try:
        value = node.declare_parameter(name, default, desc).value
    except ParameterException as exc:
        # rclpy's text names the value and the bound it broke (Min/Max), or only the type it
        # expected: then add the kind and the allowed range/options, so every refusal tells both
        allowed = ''
        if isinstance(exc, InvalidParameterTypeException):
            allowed = f'; expects {_KINDS.get(type(default), type(default).__name__)}'
            if desc.additional_constraints:
                allowed += f' in {desc.additional_constraints}'
        raise ParameterError(f'parameter {name!r}: {exc}{allowed}') from None
    check(name, value, unit, low, high, options)
    return value


_KINDS = {bool: 'a bool', int: 'an integer', float: 'a float (e.g. 1.0, not 1)', str: 'a string',
          list: 'a list', tuple: 'a list'}


def check(name: str, value: Any, unit: str = '', low=None, high=None, options=()) -> None:
    if options and value not in options:
        raise ParameterError(f'parameter {name!r}={value!r} is not one of {list(options)}')
    if low is not None and high is not None and not isinstance(value, (str, list)):
        if not (math.isfinite(value) or math.isinf(high)) or not low <= value <= high:
            raise ParameterError(f'parameter {name!r}={value!r} is outside [{low}, {high}] {unit}'.rstrip())


class DataclassParameters:
    """Declares the fields of a ``gains``-style dataclass as ``prefix + field``.

    ``value`` is the current validated instance. Live changes of these
    parameters are accepted only if the whole updated set validates; then
    ``on_change(new_instance)`` is called.
    """

    def __init__(self, node: Node, cls, prefix: str = '', read_only: bool = False,
                 on_change: Optional[Callable[[Any], None]] = None):
        self._cls, self._prefix, self._on_change = cls, prefix, on_change
        values = {}
        for f in dataclasses.fields(cls):
            meta = f.metadata
            values[f.name] = declare(
                node, prefix + f.name, f.default, meta.get('description', f.name), meta.get('unit', ''),
                meta.get('low'), meta.get('high'), meta.get('options', ()), read_only)
        self.value = self._build(values)
        if not read_only:
            node.add_on_set_parameters_callback(self._on_set)

    def _build(self, values):
        try:
            return self._cls(**values)
        except ValueError as exc:
            raise ParameterError(f'parameter {self._prefix}{exc}') from None

    def _on_set(self, parameters) -> SetParametersResult:
        names = {f.name for f in dataclasses.fields(self._cls)}
        mine = {p.name[len(self._prefix):]: p.value for p in parameters
                if p.name.startswith(self._prefix) and p.name[len(self._prefix):] in names}
        if not mine:
            return SetParametersResult(successful=True)
        try:
            new = dataclasses.replace(self.value, **mine)
        except (ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=f'{self._prefix}{exc}')
        self.value = new
        if self._on_change is not None:
            self._on_change(new)
        return SetParametersResult(successful=True)
