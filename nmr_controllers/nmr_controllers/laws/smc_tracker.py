"""Sliding-mode tracker of seed 000 (Yousuf & Memon, ANZCC 2018), Sec. III.B, eq. (19)-(21).

Symbols (seed 000 notation -> meaning, unit):

| paper | here | meaning | unit |
|---|---|---|---|
| e_jx, e_jy, e_jtheta | e_x, e_y, e_theta | pose error in the robot frame (sign: see below) | m, m, rad |
| v_jr, w_jr, v_jr-dot | reference.v, .omega, .v_dot | reference velocities and dv_ref/dt | m/s, rad/s, m/s^2 |
| v_j, w_j | command.v, command.omega | commanded body velocities | m/s, rad/s |
| s_1 = sigma_1 | sigma_1 | e_x, eq. (20) | m |
| s_2 = sigma_2 | sigma_2 | e_theta + atan(v_r e_y), eq. (20) | rad |
| k_1, k_2 | k_1, k_2 | reaching gains, eq. (21) | m/s, rad/s |
| sat(.) | sat(sigma/boundary_layer) | unit saturation with boundary layer | - |
| (none) | boundary_layer | boundary-layer width phi (same for both sigmas) | m, rad |

Re-derivation of the error dynamics (ideal unicycle, eq. 1 and 4):

* Eq. (6) defines e = R(theta)^T (p_ref - p) (reference minus robot). Its
  true derivative is e_x' = omega e_y - v + v_r cos e_theta,
  e_y' = -omega e_x + v_r sin e_theta, e_theta' = omega_r - omega.
* Eq. (7) prints e_x' = omega e_y + v - v_r cos e_theta,
  e_y' = -omega e_x + v_r sin e_theta, e_theta' = omega - omega_r. That is
  *not* the derivative of eq. (6) (signs of v, v_r in e_x' and of e_theta'
  differ) but it *is* exactly the derivative of the opposite error
  e = R(theta)^T (p - p_ref) (robot minus reference, = seed 001's error and
  ``robot_frame_error``): with e -> -e all three lines of eq. (7) follow.
  So eq. (6) and eq. (7) disagree; eq. (7) with p - p_ref is consistent.

Variant 'as_published' (eq. 21 as printed, literal reading)::

    v     = e_y w + v_r cos e_theta + k_1 sat(sigma_1)
    omega = omega_r + v_r-dot e_y / (1 + (v_r e_y)^2)
                    + v_r sin e_theta / (1 + (v_r e_y)^2) + k_2 sat(sigma_2)

  with e from eq. (6) (p_ref - p), sigma from eq. (20), the "w" in the v line
  read as the commanded omega of the second line (computed first), the OCR
  "vjr-dot ... e_jy v_jr" fraction read as v_r-dot e_y / (1 + (v_r e_y)^2),
  and the paper's simulation gains k_1 = k_2 = -8 (``PAPER_GAINS``). Under
  the true dynamics of eq. (6) this gives sigma_1' = -k_1 sat(sigma_1) =
  +8 sat(sigma_1): the along-track error is pushed *away* from zero, so the
  published law diverges from the Sec. III.B scenario (documented by a
  test). Missing terms besides the sign: the -v_r omega e_x / (1+(v_r e_y)^2)
  part of d/dt atan(v_r e_y) (it contains omega, so the law is implicit in
  omega) and the second factor v_r of v_r^2 sin e_theta / (1 + (v_r e_y)^2).
  Measured (tests): with k_1 = k_2 = -8 the Sec. III.B circle run ends
  388 m from the reference after 20 s (sigma_1 slope -8 m/s, the robot
  spins at 9 rad/s); the same printed law with k_1 = k_2 = +8 converges
  (the omitted terms are then a bounded perturbation that vanishes with e).
  The invariant manifold is printed as "sigma' = k sat(sigma)" (negative k
  needed for attraction), eq. (22) as "V' = sigma^T[-k sat(sigma)]"; the two
  are only compatible with the same sign of k under opposite conventions.

Variant 'corrected' (derived here from ONE error, e = p - p_ref in the robot
frame, i.e. eq. (7), positive gains, every term)::

    D      = 1 + (v_r e_y)^2
    sigma_1 = e_x,   sigma_2 = e_theta + atan(v_r e_y)
    omega  = [omega_r - (v_r-dot e_y + v_r^2 sin e_theta)/D - k_2 sat(sigma_2/phi)]
             / (1 - v_r e_x / D)
    v      = v_r cos e_theta - omega e_y - k_1 sat(sigma_1/phi)

  so that, for the kinematic unicycle executing (v, omega),
  sigma_i' = -k_i sat(sigma_i/phi) exactly (finite-time reaching of the
  boundary layer, then exponential with rate k_i/phi), and V = sigma^T sigma/2
  is non-increasing. On sigma = 0: e_x = 0, e_theta = -atan(v_r e_y) and
  e_y' = -v_r sin(atan(v_r e_y)), so V_y = e_y^2/2 decreases whenever
  v_r != 0 (eq. 19), for either sign of v_r.

  Singularity: the omega line divides by 1 - v_r e_x / D (the omega-dependence
  of d/dt atan(v_r e_y)); it vanishes when v_r e_x = 1 + (v_r e_y)^2 (robot far
  *ahead* of the reference). Where |1 - v_r e_x/D| < ``min_denominator`` the
  denominator is clamped to that magnitude (keeping its sign) and the
  diagnostic ``denominator_clamped`` is 1; there sigma_2' = -k_2 sat is not
  exact. Since sigma_1 = e_x -> 0 in finite time, the clamp can only be
  active during the initial transient.

The reported ``TrackingError`` is always the shared p - p_ref robot-frame one.
"""
from __future__ import annotations

from dataclasses import dataclass

from nmr_controllers.batch import FrameError, MemorylessBatchLaw, ReferenceStep
from nmr_controllers.interface import MemorylessLaw
from nmr_controllers.laws.elementwise import elementwise
from nmr_msgs_util.gains import choice, gain, validate
from nmr_msgs_util.geometry import robot_frame_error
from nmr_msgs_util.types import ControllerOutput, ReferenceSample, RobotState, VelocityCommand


@dataclass(frozen=True)
class SmcTrackerGains:
    """Gains of eq. (21). Defaults: the 'corrected' law; ``PAPER_GAINS`` is the paper's set."""

    variant: str = choice('corrected', ('as_published', 'corrected'),
                          "'as_published': eq. (21) as printed; 'corrected': re-derived, exact sigma' = -k sat(sigma/phi)")
    k_1: float = gain(8.0, -100.0, 100.0, 'm/s', 'k_1: reaching gain of sigma_1 = e_x (corrected: > 0; paper: -8)')
    k_2: float = gain(8.0, -100.0, 100.0, 'rad/s', 'k_2: reaching gain of sigma_2 = e_theta + atan(v_r e_y) (corrected: > 0; paper: -8)')
    boundary_layer: float = gain(1.0, 1e-4, 10.0, 'm, rad', 'phi: width of the saturation sat(sigma/phi) (paper: sat(sigma), i.e. 1)')
    min_denominator: float = gain(0.1, 1e-3, 1.0, '-', "corrected only: clamp of |1 - v_r e_x/(1+(v_r e_y)^2)|")

    def __post_init__(self):
        validate(self)
        if self.variant == 'corrected' and (self.k_1 <= 0.0 or self.k_2 <= 0.0):
            raise ValueError(f"variant 'corrected' needs k_1, k_2 > 0 (got {self.k_1}, {self.k_2})")


#: The paper's Sec. III.B simulation set (k_1 = k_2 = -8) with the printed law.
PAPER_GAINS = SmcTrackerGains(variant='as_published', k_1=-8.0, k_2=-8.0)


def corrected_law(error, reference, k_1, k_2, boundary_layer, min_denominator,
                  cos_heading=None, sin_heading=None):
    """The 'corrected' law on a p - p_ref robot-frame error; returns (v, omega, diagnostics).

    ``error`` has ``along_track, lateral, heading``, ``reference`` has ``v,
    omega, v_dot``: floats (one robot) or (N,) arrays (the batch simulator),
    gains alike. ``cos_heading``, ``sin_heading``: cos and sin of the heading
    error if the caller has them already.
    """
    e_x, e_y, e_theta = error.along_track, error.lateral, error.heading
    v_r = reference.v
    f = elementwise(e_x, e_theta, v_r)
    if cos_heading is None:
        cos_heading, sin_heading = f.cos(e_theta), f.sin(e_theta)
    v_r_e_y = v_r * e_y
    d = 1.0 + v_r_e_y ** 2
    sigma_1 = e_x
    sigma_2 = e_theta + f.atan(v_r_e_y)
    denominator = 1.0 - v_r * e_x / d
    clamped = abs(denominator) < min_denominator
    if f.any(clamped):   # (the common case, no clamp, skips the select on arrays)
        denominator = f.select(clamped, f.copysign(min_denominator, denominator), denominator)
    omega = (reference.omega - (reference.v_dot * e_y + v_r ** 2 * sin_heading) / d
             - k_2 * f.sat(sigma_2 / boundary_layer)) / denominator
    v = v_r * cos_heading - omega * e_y - k_1 * f.sat(sigma_1 / boundary_layer)
    return v, omega, {'sigma_1': sigma_1, 'sigma_2': sigma_2, 'denominator': denominator,
                      'denominator_clamped': clamped * 1.0}


def published_law(error, reference: ReferenceSample, k_1: float, k_2: float, boundary_layer: float):
    """Eq. (21) as printed, on eq. (6)'s error p_ref - p; returns (v, omega, diagnostics)."""
    e_x, e_y, e_theta = -error.along_track, -error.lateral, -error.heading
    v_r = reference.v
    d = 1.0 + (v_r * e_y) ** 2
    sigma_1 = e_x
    f = elementwise(e_theta)
    sigma_2 = e_theta + f.atan(v_r * e_y)
    omega = (reference.omega + reference.v_dot * e_y / d + v_r * f.sin(e_theta) / d
             + k_2 * f.sat(sigma_2 / boundary_layer))
    v = e_y * omega + v_r * f.cos(e_theta) + k_1 * f.sat(sigma_1 / boundary_layer)
    return v, omega, {'sigma_1': sigma_1, 'sigma_2': sigma_2}


class SmcTracker(MemorylessLaw):
    """Seed 000 eq. (20)-(21) sliding-mode tracker; see the module docstring."""

    Gains = SmcTrackerGains

    def compute(self, t: float, state: RobotState, reference: ReferenceSample) -> ControllerOutput:
        g = self.gains
        error = robot_frame_error(state, reference)
        if g.variant == 'corrected':
            v, omega, diagnostics = corrected_law(error, reference, g.k_1, g.k_2,
                                                  g.boundary_layer, g.min_denominator)
        else:
            v, omega, diagnostics = published_law(error, reference, g.k_1, g.k_2, g.boundary_layer)
        return ControllerOutput(VelocityCommand(v, omega), error, diagnostics)


# ------------------------------------------------------------------ N robots

class BatchSmc(MemorylessBatchLaw):
    """Eq. (21), corrected or as published, for N robots: the same two functions on arrays."""

    name = 'smc_tracker'
    Gains = SmcTrackerGains

    @staticmethod
    def command(e: FrameError, reference: ReferenceStep, g):
        if g['variant'] == 'corrected':
            v, omega, _ = corrected_law(e, reference, g['k_1'], g['k_2'], g['boundary_layer'],
                                        g['min_denominator'], e.cos_heading, e.sin_heading)
        else:
            v, omega, _ = published_law(e, reference, g['k_1'], g['k_2'], g['boundary_layer'])
        return v, omega
