"""The one interface every outer-loop law implements, and the law registry.

A law is a pure object (no rclpy, no clock, no parameters server):

* ``Law.Gains``: a frozen dataclass of its gains (``nmr_msgs_util.gains``);
* ``Law(gains)``: construct;
* ``reset()``: forget internal state (integrators, observers, filters);
* ``compute(t, state, reference) -> ControllerOutput``: one control step at
  time ``t`` (s) from the measured ``RobotState`` and the ``ReferenceSample``
  of the same time. ``dt`` for internal integrators is derived from
  successive ``t`` values.

``measurement`` tells the base node which input the law consumes:
``'odom'`` (pose and velocity) or ``'pose'`` (pose only, for output feedback).
``tracks_path`` (default True): the node runs a tracking law inside the
large-error regime (``nmr_controllers.large_error``); a set-point law sets False.

The registry is the one law table, ``nmr_controllers.law_table``.
"""
from __future__ import annotations

from typing import ClassVar, Protocol, Type

from nmr_controllers import law_table

from nmr_msgs_util.types import ControllerOutput, ReferenceSample, RobotState


class Law(Protocol):
    Gains: ClassVar[type]
    measurement: ClassVar[str]

    def reset(self) -> None: ...

    def compute(self, t: float, state: RobotState,
                reference: ReferenceSample) -> ControllerOutput: ...


class MemorylessLaw:
    """Base of the laws without internal state: keeps the gains; ``reset`` has nothing to do."""

    Gains: ClassVar[type]
    measurement: ClassVar[str] = 'odom'

    def __init__(self, gains=None):
        self.gains = self.Gains() if gains is None else gains

    def reset(self) -> None:
        pass


def law_class(name: str) -> Type[Law]:
    """The law named ``name`` in ``law_table``; ValueError listing the known names."""
    return law_table.law_class(name)


def law_names():
    """Every law name, sorted."""
    return sorted(law_table.names())
