"""Point stabiliser of seed 000 Sec. III.A (chained form, eq. 2, 9-17), plus a converging law.

The reference is a set-point pose (``ReferenceSample`` with v = omega = 0;
its velocities are ignored). Everything is expressed relative to it:
(x, y) = R(yaw_ref)^T (p - p_ref), theta = wrap(yaw - yaw_ref).

Symbols (seed 000 notation -> meaning, unit):

| paper | here | meaning | unit |
|---|---|---|---|
| x_0 | x0 | theta, heading relative to the set-point | rad |
| x_1 | x1 | x sin(theta) - y cos(theta) | m |
| x_2 | x2 | x cos(theta) + y sin(theta) | m |
| u_0, u_1 | omega, v | chained-form inputs: u_0 = omega, u_1 = v | rad/s, m/s |
| s = C X | sigma | k_1 x_1 + k_2 x_2, eq. (10), Sec. III.A.2 | m |
| k_0 | k_0 | gain of the x_0 subsystem, eq. (15) | rad/s |
| k_1, k_2 | k_1, k_2 | switching-surface coefficients C = [k_1, k_2] | - |
| a | a | reaching gain, eq. (13) | m/s |
| epsilon | boundary_layer | width of beta(x_0) and of the sign/sat boundary layer (paper: 0.5) | rad, m |

Chained form (eq. 2), checked: x0' = u0, x1' = x2 u0, x2' = u1 - x1 u0.

Variant 'as_published' (reading of the garbled eq. 13-17)::

    omega = u0 = -k_0 beta(x0),  beta = sign(x0) if |x0| > eps else x0   (eq. 15)
    v     = u1 = (CB)^-1 (-C A X - a sat(sigma/eps))                      (eq. 14)
             = (-k_1 u0 x2 - a sat(sigma/eps)) / k_2

* Eq. (15) prints u0 = k_0 beta without a minus sign, but Lemma 1's
  V' = -k_0 |x0| (resp. -k_0 x0^2) needs u0 = -k_0 beta; we use the minus.
* beta is implemented literally (jump from |beta| = eps to 1 at |x0| = eps).
* Eq. (14) (u1 = (CB)^-1(-CAX - a sign sigma)) and eq. (17)
  (u = (CB)^-1(CAX - a sign sigma) + k_0 x0) disagree in the sign of CAX
  and eq. (17) adds "k_0 x0"; eq. (14) is the one that gives sigma' = -a sign
  for the model (3), and eq. (9) "u = u0 + u1" is read as stacking (u0, u1),
  so eq. (17)'s k_0 x0 term is taken to be u0. A = [[0, u0], [0, 0]] of eq. (3)
  omits the -x1 u0 term of eq. (2); as printed, we omit it too.
* Remark 1's boundary layer replaces sign by sat(sigma/eps), eps = 0.5
  ("the boundness of the switch function is 0.5"); gains of Sec. III.A.2:
  k_0 = 5, k_1 = k_2 = 6, a = 6.

Why it cannot converge in general: x0 = theta reaches the boundary layer in
finite time and then decays exponentially, so u0 = omega -> 0 and
x1' = x2 u0 -> 0: x1 freezes at (about) its value when theta reached zero,
and sigma -> 0 then parks x2 at -k_1 x1 / k_2. The robot stops at a pose with
theta = 0 but (x, y) != 0 unless x1 happened to be zero. This is an instance
of Brockett's condition (Brockett 1983): no smooth (here: essentially
continuous time-invariant after theta -> 0) feedback stabilises the
nonholonomic unicycle to a point. The test suite measures the final
position error from several start poses.

Variant 'converging': Aicardi, Casalino, Bicchi, Balestrino, "Closed loop
steering of unicycle-like vehicles via Lyapunov techniques", IEEE Robotics &
Automation Magazine 2(1), 1995 (polar coordinates, discontinuous at the
goal, so Brockett does not apply)::

    e     = |(x, y)|                       distance to the set-point
    theta_g = atan2(-y, -x)                direction robot -> goal, set-point frame
    alpha = wrap(theta_g - theta)          that direction relative to the heading
    v     = gamma cos(alpha) e
    omega = k alpha + gamma (cos(alpha) sin(alpha) / alpha) (alpha + h theta_g)

Closed loop: e' = -gamma e cos^2 alpha, alpha' = -k alpha -
gamma h theta_g cos alpha sin alpha / alpha, theta_g' = gamma cos alpha sin alpha;
V = (lambda e^2 + alpha^2 + h theta_g^2)/2 has V' = -lambda gamma e^2 cos^2 alpha
- k alpha^2 <= 0, and (Barbalat + the closed-loop equations) e, alpha,
theta_g -> 0, hence the heading theta = theta_g - alpha -> 0, for every
start with e > 0 and gamma, k, h > 0. (The wrapping of alpha, theta_g to
(-pi, pi] can only act if V(0) > pi^2/2 -- then V jumps down, not up, for
theta_g; for alpha a wrap can occur when the robot points away and is
harmless in practice.) cos(a) sin(a)/a is evaluated as cos(a) sinc(a). At
e < ``goal_tolerance`` the command is zero (theta_g undefined at e = 0).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from nmr_controllers.interface import MemorylessLaw
from nmr_controllers.laws.elementwise import elementwise
from nmr_msgs_util.gains import choice, gain, validate
from nmr_msgs_util.geometry import robot_frame_error, wrap_angle
from nmr_msgs_util.types import ControllerOutput, ReferenceSample, RobotState, VelocityCommand


@dataclass(frozen=True)
class SmcStabilizerGains:
    """Gains of both variants; 'as_published' defaults are Sec. III.A.2, 'converging' Aicardi et al. 1995."""

    variant: str = choice('converging', ('as_published', 'converging'),
                          "'as_published': eq. (14)-(15) as read; 'converging': Aicardi et al. 1995 polar law")
    k_0: float = gain(5.0, 0.0, 100.0, 'rad/s', 'as_published: k_0 of u0 = -k_0 beta(x0), eq. (15)')
    k_1: float = gain(6.0, -100.0, 100.0, '-', 'as_published: C = [k_1, k_2], s = k_1 x1 + k_2 x2')
    k_2: float = gain(6.0, 0.01, 100.0, '-', 'as_published: C = [k_1, k_2] (CB = k_2 must be nonzero)')
    a: float = gain(6.0, 0.0, 100.0, 'm/s', 'as_published: reaching gain a of sigma\' = -a sat(sigma/eps), eq. (13)')
    boundary_layer: float = gain(0.5, 1e-4, 10.0, 'rad, m', 'as_published: epsilon of beta(x0) and of sat (paper: 0.5)')
    gamma: float = gain(1.0, 1e-3, 100.0, '1/s', 'converging: gamma, v = gamma cos(alpha) e')
    k: float = gain(3.0, 1e-3, 100.0, '1/s', 'converging: k, heading-to-goal gain')
    h: float = gain(2.0, 1e-3, 100.0, '-', 'converging: h, weight of the final-orientation angle (linearised poles s^2 + k s + gamma^2 h)')
    # 0 (the paper) spins the robot at max |omega| at the goal, where theta_g flips
    goal_tolerance: float = gain(0.01, 0.0, 1.0, 'm', 'converging: distance below which the command is zero')

    def __post_init__(self):
        validate(self)


def chained_coordinates(state: RobotState, setpoint: ReferenceSample):
    """Eq. (2) for the pose relative to the set-point: ``(x0, x1, x2, x, y)``.

    x0 = theta = wrap(yaw - yaw_sp) (rad), x1 = x sin(theta) - y cos(theta) (m),
    x2 = x cos(theta) + y sin(theta) (m), and (x, y) the position in the
    set-point's frame (m), which the 'converging' variant uses.
    """
    c0, s0 = math.cos(setpoint.yaw), math.sin(setpoint.yaw)
    dx, dy = state.x - setpoint.x, state.y - setpoint.y
    x, y = c0 * dx + s0 * dy, -s0 * dx + c0 * dy
    theta = float(wrap_angle(state.yaw - setpoint.yaw))
    return theta, x * math.sin(theta) - y * math.cos(theta), x * math.cos(theta) + y * math.sin(theta), x, y


class SmcStabilizer(MemorylessLaw):
    """Seed 000 Sec. III.A point stabiliser; see the module docstring."""

    Gains = SmcStabilizerGains
    tracks_path = False   # a set-point law: no large-error regime (``large_error``) around it

    def compute(self, t: float, state: RobotState, reference: ReferenceSample) -> ControllerOutput:
        g = self.gains
        x0, x1, x2, x, y = chained_coordinates(state, reference)
        diagnostics = {'x0': x0, 'x1': x1, 'x2': x2}
        if g.variant == 'as_published':
            eps = g.boundary_layer
            beta = math.copysign(1.0, x0) if abs(x0) > eps else x0
            u0 = -g.k_0 * beta
            sigma = g.k_1 * x1 + g.k_2 * x2
            u1 = (-g.k_1 * u0 * x2 - g.a * elementwise(sigma).sat(sigma / eps)) / g.k_2
            v, omega = u1, u0
            diagnostics['sigma'] = sigma
        else:
            e = math.hypot(x, y)
            if e < max(g.goal_tolerance, 1e-12):
                v = omega = 0.0
                alpha = goal_direction = 0.0
            else:
                goal_direction = math.atan2(-y, -x)
                alpha = float(wrap_angle(goal_direction - x0))
                sinc = math.sin(alpha) / alpha if abs(alpha) > 1e-9 else 1.0
                v = g.gamma * math.cos(alpha) * e
                omega = g.k * alpha + g.gamma * math.cos(alpha) * sinc * (alpha + g.h * goal_direction)
            diagnostics.update({'distance': e, 'alpha': alpha, 'goal_direction': goal_direction,
                                'lyapunov': 0.5 * (e * e + alpha * alpha + g.h * goal_direction ** 2)})
        return ControllerOutput(VelocityCommand(v, omega), robot_frame_error(state, reference), diagnostics)
