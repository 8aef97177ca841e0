"""Reference trajectories for outer-loop pose control (pure numpy, no rclpy).

See ``base`` for the interface and time conventions, ``registry`` for
construction by name. One module per reference: line, circle, sine, mart,
file, setpoint.
"""
from .base import InfeasibleReference, Limits, Reference, Scheduled
from .registry import REFERENCES, make_reference

__all__ = ['InfeasibleReference', 'Limits', 'Reference', 'Scheduled', 'REFERENCES',
           'make_reference']
