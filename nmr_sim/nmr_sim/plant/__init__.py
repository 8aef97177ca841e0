"""Pure plant core of the simulator (numpy only, no rclpy).

A differential-drive robot behind a non-ideal inner velocity loop
("I + Delta", seed 001 Sec. 2, 7, App. A); see ``diff_drive`` and ``params``.
"""
from .diff_drive import DiffDrivePlant, PlantState
from .params import PRESETS, PlantParams, params_from_preset
from .signal_path import deadband, limit_wheel_speeds, rate_limit, wheel_setpoints, wheels_to_body

__all__ = ['DiffDrivePlant', 'PlantState', 'PlantParams', 'PRESETS', 'params_from_preset',
           'deadband', 'rate_limit', 'wheel_setpoints', 'limit_wheel_speeds', 'wheels_to_body']
