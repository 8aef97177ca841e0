"""Pure plant core of the simulator (numpy only, no rclpy).

A differential-drive robot behind a non-ideal inner velocity loop
("I + Delta", seed 001 Sec. 2, 7, App. A); see ``diff_drive`` and ``params``.
"""
from .diff_drive import DiffDrivePlant, PlantState
from .kinematics import body_to_wheels, wheels_to_body
from .params import PRESETS, PlantParams, params_from_preset
from .signals import deadband, rate_limit

__all__ = ['DiffDrivePlant', 'PlantState', 'PlantParams', 'PRESETS', 'params_from_preset',
           'deadband', 'rate_limit', 'body_to_wheels', 'wheels_to_body']
