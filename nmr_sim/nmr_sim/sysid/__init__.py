"""System identification of a robot's velocity loop (pure numpy/scipy, no rclpy).

``excitation``: the command of an identification experiment (steps, chirp, PRBS on v,
omega and both at once, within amplitude and acceleration limits).
``experiment`` (a record: commands in effect and odometry twist), ``simulate`` (the
batch plant driven by recorded commands), ``model`` (fitted coordinates), ``objective``,
``starts``, ``fit`` (dead time on a grid, the rest by least squares), ``pool`` (many fits
in shared batches), ``identify`` (the result: plant file values, uncertainty, fit figures).
"""
from .excitation import AXES, MIX, SIGNALS, Excitation, Segment, excitation

__all__ = ['excitation', 'Excitation', 'Segment', 'SIGNALS', 'AXES', 'MIX']
