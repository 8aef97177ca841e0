"""Kanayama et al. (1990) tracker, as restated in seed 001 App. C, eq. (21a,b).

Kanayama, Kimura, Miyazaki, Noguchi, "A stable tracking control method for
an autonomous mobile robot", Proc. IEEE ICRA 1990, pp. 384-389.

Symbols (Kanayama / seed 001 notation -> meaning, unit):

| paper | here | meaning | unit |
|---|---|---|---|
| e_x, e_y, e_theta (Kanayama) | -error.along_track, -error.lateral, -error.heading | R(theta)^T (p_ref - p): reference minus robot, robot frame | m, m, rad |
| dx^v, dy^v, dphi^v (seed 001) | error.along_track, .lateral, .heading | p - p_ref in the robot frame, seed 001 eq. (2), (6) | m, m, rad |
| K_x | k_x | along-track gain | 1/s |
| K_y | k_y | lateral gain (multiplied by v_ref) | 1/m^2 |
| K_theta (seed 001: K_phi) | k_theta | heading gain (multiplied by v_ref) | 1/m |
| v_r, omega_r | reference.v, reference.omega | reference velocities | m/s, rad/s |

Law (Kanayama's own error e = R(theta)^T (p_ref - p))::

    v     = v_r cos(e_theta) + K_x e_x
    omega = omega_r + v_r (K_y e_y + K_theta sin(e_theta))

which is seed 001 eq. (21a,b) written in seed 001's error dp = p - p_ref
(dx^v = -e_x, dy^v = -e_y, dphi^v = -e_theta)::

    dv     = -K_x dx^v - (1 - cos dphi^v) v_ref          (v = v_ref + dv)
    domega = -(K_y dy^v + K_theta sin dphi^v) v_ref       (omega = omega_ref + domega)

Lyapunov function (Kanayama 1990, Prop. 3)::

    V = (e_x^2 + e_y^2)/2 + (1 - cos e_theta)/K_y
    dV/dt = -K_x e_x^2 - v_r K_theta sin^2(e_theta)/K_y  <= 0   for v_r >= 0

(derived from e_x' = omega e_y - v + v_r cos e_theta,
e_y' = -omega e_x + v_r sin e_theta, e_theta' = omega_r - omega for the
ideal unicycle; checked numerically in the tests).

Interpretations and checks:

* Gains. ``KANAYAMA_1990``: K_x = 10 1/s, K_y = 64 1/m^2, K_theta = 16 1/m,
  the values of Kanayama et al. 1990 (their simulations); the paper cases and
  the Monte Carlo study use them. The defaults are K_x = 4, K_y = 9,
  K_theta = 6 (critically damped too, natural frequency 3 v_r rad/s): the
  1990 set asks for a heading correction of 16 v_r rad/s per rad, which a
  robot whose yaw acceleration is limited (``mart_like``: 2 rad/s^2, 80 ms
  lag) cannot follow; on the 1 m/s circle it limit-cycles 2-4 m off from a
  start 3 cm off, with or without delay, where the defaults converge (from
  0.1-1 m off and +-pi/2 as well, ``large_error``). Linearising about e = 0 with
  constant v_r > 0 gives e_y'' + v_r K_theta e_y' + v_r^2 K_y e_y = 0, which is
  critically damped iff K_y = K_theta^2 / 4 (16^2/4 = 64: yes), for *every*
  v_r > 0 (the natural frequency v_r sqrt(K_y) = 8 v_r rad/s scales with v_r);
  the along-track error decays independently with rate K_x. The paper
  describes the choice for v_r = 1 m/s (natural frequency 8 v_r rad/s).
* Seed 001's OCR prints "K_x Ax*" and "K_, psin": read as K_x dx^v and
  K_phi sin(dphi^v) with K_phi = Kanayama's K_theta.
* The error is computed with the shared ``robot_frame_error`` (p - p_ref,
  robot frame) and sign-flipped into Kanayama's e; the reported
  ``TrackingError`` is the shared p - p_ref one.
* Stability needs v_r >= 0 (Kanayama's assumption v_r > 0). With v_r = 0 the
  law only corrects the along-track error (omega = omega_r); this is
  implemented as printed, no sign(v_r) extension.
* The law needs no measured velocity (pure pose feedback plus reference).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nmr_controllers.batch import FrameError, MemorylessBatchLaw, ReferenceStep
from nmr_controllers.interface import MemorylessLaw
from nmr_controllers.laws.elementwise import elementwise
from nmr_msgs_util.gains import gain, validate
from nmr_msgs_util.geometry import robot_frame_error
from nmr_msgs_util.types import ControllerOutput, ReferenceSample, RobotState, VelocityCommand


@dataclass(frozen=True)
class KanayamaGains:
    """Gains of Kanayama's law; ``KANAYAMA_1990`` is the paper's set (see the module docstring)."""

    k_x: float = gain(4.0, 0.0, 1000.0, '1/s', 'K_x: along-track error gain')
    k_y: float = gain(9.0, 0.0, 100000.0, '1/m^2', 'K_y: lateral error gain, times v_ref (critically damped: K_theta^2/4)')
    k_theta: float = gain(6.0, 0.0, 1000.0, '1/m', 'K_theta: heading error gain, times v_ref')

    def __post_init__(self):
        validate(self)


#: Kanayama et al. 1990's simulation gains (the defaults are gentler: see the module docstring)
KANAYAMA_1990 = KanayamaGains(k_x=10.0, k_y=64.0, k_theta=16.0)


def lyapunov(error, k_y: float) -> float:
    """Kanayama's V = (e_x^2 + e_y^2)/2 + (1 - cos e_theta)/K_y (sign-free in e)."""
    return 0.5 * (error.along_track ** 2 + error.lateral ** 2) + (1.0 - math.cos(error.heading)) / k_y


def kanayama_law(along_track, lateral, heading, v_ref, omega_ref, k_x, k_y, k_theta,
                 cos_heading=None, sin_heading=None):
    """Kanayama's law on floats or broadcastable numpy arrays.

    Inputs: the shared p - p_ref robot-frame error (m, m, rad), v_ref (m/s),
    omega_ref (rad/s) and the gains; returns ``(v, omega)`` (floats for scalar
    input). The one implementation, used by ``KanayamaTracker.compute`` and
    the batch simulator. ``cos_heading``, ``sin_heading``: cos and sin of
    ``heading`` if the caller has them already (the batch plant carries them).
    """
    if cos_heading is None:
        f = elementwise(heading)
        cos_heading, sin_heading = f.cos(heading), f.sin(heading)
    e_x, e_y = -along_track, -lateral
    # Kanayama's e_theta = -heading: cos e_theta = cos heading, sin e_theta = -sin heading
    v = v_ref * cos_heading + k_x * e_x
    omega = omega_ref + v_ref * (k_y * e_y - k_theta * sin_heading)
    if np.ndim(v) == 0 and np.ndim(omega) == 0:
        return float(v), float(omega)
    return v, omega


class KanayamaTracker(MemorylessLaw):
    """Kanayama et al. 1990 tracker (seed 001 App. C eq. 21); see the module docstring."""

    Gains = KanayamaGains

    def compute(self, t: float, state: RobotState, reference: ReferenceSample) -> ControllerOutput:
        g = self.gains
        error = robot_frame_error(state, reference)
        v, omega = kanayama_law(error.along_track, error.lateral, error.heading, reference.v, reference.omega,
                                g.k_x, g.k_y, g.k_theta)
        return ControllerOutput(VelocityCommand(v, omega), error, {
            'lyapunov': lyapunov(error, g.k_y) if g.k_y > 0 else float('nan')})


# ------------------------------------------------------------------ N robots

class BatchKanayama(MemorylessBatchLaw):
    """Kanayama's law for N robots: ``kanayama_law`` on arrays."""

    name = 'kanayama_tracker'
    Gains = KanayamaGains

    @staticmethod
    def command(e: FrameError, reference: ReferenceStep, g):
        return kanayama_law(e.along_track, e.lateral, e.heading, reference.v, reference.omega,
                            g['k_x'], g['k_y'], g['k_theta'], e.cos_heading, e.sin_heading)
