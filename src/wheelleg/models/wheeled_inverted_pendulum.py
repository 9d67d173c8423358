"""The two-wheeled inverted pendulum of the upright balanced moving mode, eqs (1)-(4), (7).

The torso, arms and legs are one rigid body on two wheels (paper, Section 3.2.1, Figure
5a); its CoM distance h and inertias I_theta, I_gamma come from the body motion model
(12)-(14) and change with the posture.

Conventions (x forward, y to the robot's left, z up; the left wheel sits at y = +L_3/2):

- phi = [theta, phi_L, phi_R] [rad]. theta is the tilt of the body CoM from the vertical,
  positive when the CoM leans forward (+x), i.e. a rotation about +y. phi_L, phi_R are
  the wheel angles about the axle measured from the vertical, positive rolling forward,
  also a rotation about +y. They are NOT the encoder angles: an encoder measures the
  wheel against the calf carrying it, i.e. phi_i minus the calf's pitch in the world
  (phi_i - theta plus a constant while the posture is held).
- No slip: the axle midpoint moves forward at v = R_w (dphi_L + dphi_R) / 2 and the robot
  yaws (about +z) at Omega = R_w (dphi_R - dphi_L) / L_3; no sideways slip.
- u = tau_LR = [M_L, M_R] [N m]: torque of each hub motor on its wheel about +y
  (positive drives the wheel forward); the reaction -M_L - M_R acts on the body.
- Wheel friction M_f,i = -b_f (dphi_i - dtheta) [N m] on wheel i: viscous friction of the
  hub bearing and motor, so it acts on the wheel's rotation relative to the body, with
  the reaction on the body, exactly like the motor torque (and like MuJoCo's damping on
  the wheel hinge).

With these conventions the generalized force of (4) is
    tau_w = [-(M_L + M_fL) - (M_R + M_fR),  M_L + M_fL,  M_R + M_fR].
The paper prints tau_w = [M_f - M_L - M_R, M_f - M_L, M_f - M_R]: a motor torque enters
its body row and its wheel row with the same sign, which action and reaction cannot give
when theta and phi turn in the same sense (here both about +y); it fits wheel angles
counted positive rolling backward. The form above follows from the virtual work
M_i (dphi_i - dtheta) of each motor.

Derivation (by Euler-Lagrange, (1)-(3)). With s = sin(theta), c = cos(theta), M the total
mass M_b + 2 M_w and J(theta) the yaw inertia of the whole robot about the vertical through
the axle midpoint,
    T = 1/2 M v^2 + M_b h c v dtheta + 1/2 I_theta dtheta^2 + 1/2 J Omega^2
        + 1/2 I_w (dphi_L^2 + dphi_R^2),
    J = (M_b h^2 + I_x) s^2 + I_gamma c^2 + M_w L_3^2 / 2 + 2 I_wd,
    V = M_b g h c.
The no-sideways-slip constraint is not integrable, so Euler-Lagrange in (theta, phi_L,
phi_R) alone misses two gyroscopic terms; they are the Lagrange-d'Alembert (Hamel) terms
of the constrained planar motion: -M_b h s Omega^2 (centrifugal force on the CoM ahead
of the axle) in the forward equation and M_b h s v Omega in the yaw equation. Both do
no work, so T + V is conserved without input and friction. The test suite re-derives
the equations numerically from the Lagrangian of the unconstrained robot in the plane.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import cos, sin

import numpy as np

from wheelleg.robot.params import DEFAULT, GRAVITY_MPS2, RobotParams


@dataclass(frozen=True)
class WipParams:
    """Physical parameters of the wheeled inverted pendulum (paper, Table 2 and (12)-(14))."""

    M_b_kg: float
    """Body mass M_b: everything but the two drive wheels [kg]."""
    M_w_kg: float
    """Mass of one drive wheel M_w [kg]."""
    R_w_m: float
    """Drive wheel radius R_w [m]."""
    I_w_kgm2: float
    """Inertia of one wheel about its axle I_w [kg m^2]."""
    I_wd_kgm2: float
    """Inertia of one wheel about a diameter, through its centre [kg m^2] (adds to yaw)."""
    L_3_m: float
    """Distance between the wheels L_3 [m]."""
    h_m: float
    """Distance from the wheel axis to the body CoM h (12) [m]."""
    I_theta_kgm2: float
    """Body pitch inertia about the wheel axis I_theta = I_CoMy + M_b h^2 (13) [kg m^2]."""
    I_gamma_kgm2: float
    """Body yaw inertia about the vertical through the axle midpoint, upright, I_gamma (14)
    [kg m^2]. The body is upright when theta = 0, so this is also its inertia about its
    own z axis through the CoM."""
    I_x_kgm2: float
    """Body roll inertia about the CoM [kg m^2]. Enters only the nonlinear yaw/tilt
    coupling J(theta), not the linearization (7)."""
    b_f_nms: float = 0.0
    """Viscous wheel friction coefficient b_f, M_f,i = -b_f (dphi_i - dtheta) [N m s/rad]."""
    g_mps2: float = GRAVITY_MPS2
    """Gravitational acceleration [m/s^2]."""

    def __post_init__(self) -> None:
        if self.I_theta_kgm2 < self.M_b_kg * self.h_m**2:
            raise ValueError(
                f"I_theta = {self.I_theta_kgm2} kg m^2 is below M_b h^2 = "
                f"{self.M_b_kg * self.h_m**2} kg m^2: (13) needs I_CoMy >= 0")

    @property
    def total_mass_kg(self) -> float:
        """Total mass M_b + 2 M_w [kg]."""
        return self.M_b_kg + 2.0 * self.M_w_kg

    @classmethod
    def from_robot(cls, h_m: float, I_theta_kgm2: float, I_gamma_kgm2: float,
                   robot: RobotParams = DEFAULT, I_x_kgm2: float | None = None,
                   b_f_nms: float = 0.0) -> WipParams:
        """The pendulum of `robot` in a posture with CoM distance `h_m` [m], pitch inertia
        `I_theta_kgm2` about the axle and yaw inertia `I_gamma_kgm2` [kg m^2].

        `I_x_kgm2` [kg m^2] defaults to the body pitch inertia about the CoM,
        I_theta - M_b h^2 (a body about as deep in roll as in pitch); `b_f_nms`
        [N m s/rad] is the wheel friction coefficient (zero: frictionless).
        """
        m, g = robot.masses, robot.geometry
        if I_x_kgm2 is None:
            I_x_kgm2 = I_theta_kgm2 - m.body_kg * h_m**2
        return cls(M_b_kg=m.body_kg, M_w_kg=m.wheel_kg, R_w_m=g.wheel_radius,
                   I_w_kgm2=m.wheel_axle_inertia_kgm2,
                   I_wd_kgm2=robot.links()["wheel"].inertia_kgm2[0],
                   L_3_m=g.wheel_distance, h_m=h_m, I_theta_kgm2=I_theta_kgm2,
                   I_gamma_kgm2=I_gamma_kgm2, I_x_kgm2=I_x_kgm2, b_f_nms=b_f_nms)


def rolling_velocity(p: WipParams, dphi: np.ndarray) -> tuple[float, float]:
    """Forward speed v [m/s] of the axle midpoint and yaw rate Omega [rad/s] about +z,
    from dphi = [dtheta, dphi_L, dphi_R] [rad/s] by the no-slip constraint under T of (1)."""
    v = 0.5 * p.R_w_m * (dphi[1] + dphi[2])
    omega = p.R_w_m * (dphi[2] - dphi[1]) / p.L_3_m
    return float(v), float(omega)


def _yaw_inertia(p: WipParams, theta: float) -> tuple[float, float]:
    """J(theta) [kg m^2], yaw inertia of the robot about the axle midpoint's vertical,
    and dJ/dtheta [kg m^2/rad]."""
    s, c = sin(theta), cos(theta)
    tilt = p.M_b_kg * p.h_m**2 + p.I_x_kgm2 - p.I_gamma_kgm2
    J = tilt * s * s + p.I_gamma_kgm2 + 0.5 * p.M_w_kg * p.L_3_m**2 + 2.0 * p.I_wd_kgm2
    return J, 2.0 * tilt * s * c


def energy(p: WipParams, phi: np.ndarray, dphi: np.ndarray) -> float:
    """Total energy T + V [J] of (1), potential zero with the CoM at the axle height,
    at phi [rad] and dphi [rad/s]."""
    theta, dtheta = phi[0], dphi[0]
    v, omega = rolling_velocity(p, dphi)
    J, _ = _yaw_inertia(p, theta)
    T = (0.5 * p.total_mass_kg * v * v + p.M_b_kg * p.h_m * cos(theta) * v * dtheta
         + 0.5 * p.I_theta_kgm2 * dtheta**2 + 0.5 * J * omega**2
         + 0.5 * p.I_w_kgm2 * (dphi[1] ** 2 + dphi[2] ** 2))
    return float(T + p.M_b_kg * p.g_mps2 * p.h_m * cos(theta))


def mass_matrix(p: WipParams, phi: np.ndarray) -> np.ndarray:
    """D_w(phi) of (4), (3, 3) [kg m^2], rows and columns [theta, phi_L, phi_R], at
    phi [rad]."""
    R, L = p.R_w_m, p.L_3_m
    J, _ = _yaw_inertia(p, phi[0])
    a = 0.5 * p.M_b_kg * p.h_m * R * cos(phi[0])
    forward = 0.25 * p.total_mass_kg * R * R
    yaw = J * R * R / (L * L)
    d1 = forward + yaw + p.I_w_kgm2
    d2 = forward - yaw
    return np.array([[p.I_theta_kgm2, a, a], [a, d1, d2], [a, d2, d1]])


def bias(p: WipParams, phi: np.ndarray, dphi: np.ndarray) -> np.ndarray:
    """C_w(phi, dphi) dphi + G_w(phi) of (4), (3,) [N m], at phi [rad], dphi [rad/s]."""
    R, L = p.R_w_m, p.L_3_m
    theta, dtheta = phi[0], dphi[0]
    s = sin(theta)
    v, omega = rolling_velocity(p, dphi)
    _, dJ = _yaw_inertia(p, theta)
    mhs = p.M_b_kg * p.h_m * s
    forward = -0.5 * R * mhs * (dtheta**2 + omega**2)
    yaw = (R / L) * (dJ * dtheta * omega + mhs * v * omega)
    return np.array([-0.5 * dJ * omega**2 - p.g_mps2 * mhs, forward - yaw, forward + yaw])


def generalized_force(p: WipParams, dphi: np.ndarray, tau_LR: np.ndarray) -> np.ndarray:
    """tau_w of (4), (3,) [N m], from the motor torques tau_LR = [M_L, M_R] [N m] on the
    wheels and the wheel friction at dphi [rad/s] (signs: module docstring)."""
    wheel = np.asarray(tau_LR, dtype=float) - p.b_f_nms * (dphi[1:] - dphi[0])
    return np.array([-wheel[0] - wheel[1], wheel[0], wheel[1]])


def forward_dynamics(p: WipParams, phi: np.ndarray, dphi: np.ndarray,
                     tau_LR: np.ndarray) -> np.ndarray:
    """ddphi [rad/s^2] solving D_w ddphi + C_w dphi + G_w = tau_w, eq (4), at phi [rad],
    dphi [rad/s] and motor torques tau_LR = [M_L, M_R] [N m]."""
    return np.linalg.solve(mass_matrix(p, phi),
                           generalized_force(p, dphi, tau_LR) - bias(p, phi, dphi))


def linearize(p: WipParams) -> tuple[np.ndarray, np.ndarray]:
    """A (6, 6) and B (6, 2) of the state equation (7) about the upright at rest,
    x = [theta, phi_L, phi_R, dtheta, dphi_L, dphi_R], u = [M_L, M_R] [N m].

    At theta = 0 every velocity term of C_w is quadratic and vanishes; G_w linearizes to
    -M_b g h theta, and the friction is linear already.
    """
    D_inv = np.linalg.inv(mass_matrix(p, np.zeros(3)))
    stiffness = np.zeros((3, 3))
    stiffness[0, 0] = p.M_b_kg * p.g_mps2 * p.h_m
    b = p.b_f_nms
    damping = b * np.array([[-2.0, 1.0, 1.0], [1.0, -1.0, 0.0], [1.0, 0.0, -1.0]])
    torque = np.array([[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0]])
    A = np.zeros((6, 6))
    A[:3, 3:] = np.eye(3)
    A[3:, :3] = D_inv @ stiffness
    A[3:, 3:] = D_inv @ damping
    B = np.zeros((6, 2))
    B[3:] = D_inv @ torque
    return A, B


# The symmetric robot splits (7) exactly into a pitch/forward subsystem and a yaw
# subsystem. Coordinates: phi_s = (phi_L + phi_R)/2 (mean wheel angle, forward position
# x = R_w phi_s), phi_d = (phi_R - phi_L)/2 (yaw gamma = 2 R_w phi_d / L_3); inputs
# u_s = M_L + M_R, u_d = M_R - M_L.
SPLIT = np.array([
    [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.0, 0.5, 0.5, 0.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, 0.0, 0.5, 0.5],
    [0.0, -0.5, 0.5, 0.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, 0.0, -0.5, 0.5],
])
"""z = SPLIT @ x: z = [theta, phi_s, dtheta, dphi_s | phi_d, dphi_d] (pitch | yaw)."""
INPUT_SPLIT = np.array([[1.0, 1.0], [-1.0, 1.0]])
"""[u_s, u_d] = INPUT_SPLIT @ [M_L, M_R]."""


class DecoupledLinearization:
    """The pitch and yaw blocks of (7) in closed form, for any posture of one robot.

    The constants of `p` (masses, wheels, friction, gravity) are fixed here; the posture
    (h, I_theta, I_gamma) is given per call, so that the gain schedule can re-linearize
    every few cycles at the cost of a few scalar operations.

    Pitch block, z_p = [theta, phi_s, dtheta, dphi_s], u_s = M_L + M_R:
        [[I_theta, M_b h R_w], [M_b h R_w, M R_w^2 + 2 I_w]] [ddtheta, ddphi_s]
            = [M_b g h theta - u_s + 2 b_f (dphi_s - dtheta), u_s - 2 b_f (dphi_s - dtheta)].
    Yaw block, z_y = [phi_d, dphi_d], u_d = M_R - M_L:
        (4 J(0) R_w^2 / L_3^2 + 2 I_w) ddphi_d = u_d - 2 b_f dphi_d.
    """

    def __init__(self, p: WipParams) -> None:
        R, L = p.R_w_m, p.L_3_m
        self._MbR = p.M_b_kg * R
        self._Mbg = p.M_b_kg * p.g_mps2
        self._d22 = p.total_mass_kg * R * R + 2.0 * p.I_w_kgm2
        self._b2 = 2.0 * p.b_f_nms
        # Yaw: J(0) = I_gamma + wheels' share, seen at the wheel angle through 2 R_w / L_3.
        self._J_wheels = 0.5 * p.M_w_kg * L * L + 2.0 * p.I_wd_kgm2
        self._yaw_lever = 4.0 * R * R / (L * L)
        self._yaw_axle = 2.0 * p.I_w_kgm2

    def pitch_rows(self, h_m: float, I_theta_kgm2: float) -> tuple[np.ndarray, np.ndarray]:
        """Rows 2, 3 of A (2, 4) and of B (2,) of the pitch block at CoM distance `h_m` [m]
        and pitch inertia about the axle `I_theta_kgm2` [kg m^2]: the rows the posture
        changes (rows 0, 1 are the kinematics d theta/dt = dtheta, d phi_s/dt = dphi_s)."""
        d12 = self._MbR * h_m
        det = I_theta_kgm2 * self._d22 - d12 * d12
        # D^-1 = [[i11, i12], [i12, i22]] applied to the right-hand side, term by term.
        i11, i12, i22 = self._d22 / det, -d12 / det, I_theta_kgm2 / det
        mgh = self._Mbg * h_m
        f1, f2 = self._b2 * (i11 - i12), self._b2 * (i12 - i22)
        return (np.array(((i11 * mgh, 0.0, -f1, f1), (i12 * mgh, 0.0, -f2, f2))),
                np.array((i12 - i11, i22 - i12)))

    def pitch(self, h_m: float, I_theta_kgm2: float) -> tuple[np.ndarray, np.ndarray]:
        """A (4, 4), B (4, 1) of the pitch block at CoM distance `h_m` [m] and pitch
        inertia about the axle `I_theta_kgm2` [kg m^2]."""
        A, B = np.zeros((4, 4)), np.zeros((4, 1))
        A[0, 2] = A[1, 3] = 1.0
        A[2:], B[2:, 0] = self.pitch_rows(h_m, I_theta_kgm2)
        return A, B

    def yaw_coefficients(self, I_gamma_kgm2: float) -> tuple[float, float]:
        """(a [1/s], beta [1/(kg m^2)]) of the yaw block ddphi_d = a dphi_d + beta u_d at
        yaw inertia `I_gamma_kgm2` [kg m^2]."""
        d = (I_gamma_kgm2 + self._J_wheels) * self._yaw_lever + self._yaw_axle
        return -self._b2 / d, 1.0 / d

    def yaw(self, I_gamma_kgm2: float) -> tuple[np.ndarray, np.ndarray]:
        """A (2, 2), B (2, 1) of the yaw block at yaw inertia `I_gamma_kgm2` [kg m^2]."""
        a, beta = self.yaw_coefficients(I_gamma_kgm2)
        return np.array([[0.0, 1.0], [0.0, a]]), np.array([[0.0], [beta]])
