"""Differential-drive and unicycle kinematics (pure numpy, vectorised).

Conventions: REP-103, yaw counter-clockwise, wheel speeds in rad/s with
positive = driving forward. ``r`` = wheel radius (m), ``b`` = track width
(distance between the wheel contact points, m).

The functions accept floats or equally shaped arrays. The exact unicycle
step lives in ``nmr_msgs_util.geometry`` (shared with the controllers).
"""
from __future__ import annotations

import numpy as np


def body_to_wheels(v, omega, r, b):
    """(v m/s, omega rad/s) -> (omega_left, omega_right) rad/s.

    omega_R = (v + omega b/2) / r,  omega_L = (v - omega b/2) / r.
    """
    v = np.asarray(v, dtype=float)
    omega = np.asarray(omega, dtype=float)
    half = 0.5 * omega * b
    return (v - half) / r, (v + half) / r


def wheels_to_body(omega_left, omega_right, r, b):
    """(omega_left, omega_right) rad/s -> (v m/s, omega rad/s).

    v = r (omega_R + omega_L) / 2,  omega = r (omega_R - omega_L) / b.
    """
    left = np.asarray(omega_left, dtype=float)
    right = np.asarray(omega_right, dtype=float)
    return r * (right + left) * 0.5, r * (right - left) / b
