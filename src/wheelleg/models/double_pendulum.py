"""The underactuated double pendulum of standing recovery (paper, Section 4.2.1, Figure 9):
the dynamics (28) and the angular momentum about the wheel contact (32), (33).

Once the knee pads have left the ground, the robot is two rigid links in the sagittal
plane on its drive wheels: link 1 the legs (thighs and calves at the knee angle of the
moment), link 2 the upper body (torso, hips, head and arms in their posture of the
moment), joined at the hip pitch axis. With the wheels held against the calves, as the
paper has them, the wheels roll with the calves and link 1 turns about the wheel-ground
contact as about a hinge: the hinge of (28). The model is exact at every instant for the
mass matrix and gravity: a wheel rolling on flat ground turns about its contact point,
straight below the axle, so the kinetic energy and the gravity torque are those of a
hinge there. Only the hinge moves along the ground as the wheel rolls (the axle advances
R_w times the wheels' turn): the Coriolis terms below include that rolling.

The paper's model locks the wheels to the calves. This one keeps the wheel joint as a
third coordinate, so that the same equations serve with the hub motors driving (the
stand-up's second stage uses them, `control/standup_qp.py`); locking it (dq_w = 0) gives
(28) exactly as the paper has it (`locked`).

Coordinates, in the wheel-axis frame Sigma_w (x forward, z up, origin the axle midpoint):
- q1 [rad]: the pitch of link 1, the calves' pitch from the vertical (their +z axis, ankle
  to knee), positive forward: 0 with the calves upright, about 106 deg when kneeling. It
  is the underactuated coordinate: no motor acts on it.
- q2 [rad]: the hip pitch joint angle (both hips alike, the robot's joint sign: positive
  swings the thighs back against the torso). The upper body's pitch is
  theta2 = q1 + HIP_SIGN q2 + upper_offset_rad, the offset being minus the knee angle.
- q_w [rad]: the wheel joint angle (both wheels alike, the encoder: the wheel against the
  calf). The wheels' absolute pitch is q1 + q_w, and the axle advances R_w (dq1 + dq_w).
A link vector r (CoM, hip) is fixed in its link's frame; in Sigma_w it is Rot(pitch) r,
Rot(phi) acting on (x, z) as [[cos, sin], [-sin, cos]] (a pitch tips +z toward +x;
`wheelleg.robot.rotations.pitch_rotation_xz`).

(28), D(q) qdd + C(q, qd) qd + G(q) = S_r tau, follows from the Lagrangian T - V of the
links by Euler-Lagrange: each link's CoM velocity from the Jacobians below and its spin
about y, the wheels' spin about their axle, tau = [0, tau_hip, tau_wheel] (S_r =
diag(0, 1, 1): nothing drives the hinge). The hip drives' reflected rotor inertia
(armature) adds to D[1, 1].
"""

from __future__ import annotations

from dataclasses import dataclass
from math import atan2, cos, sin

import numba
import numpy as np

from wheelleg.robot.dynamics import Dynamics
from wheelleg.robot.params import GRAVITY_MPS2
from wheelleg.robot.rotations import pitch_in_frame, pitch_rotation_xz

HIP_SIGN = -1.0
"""d theta2 / d q2: a positive hip pitch turns the thighs back against the torso, so with
the legs held the torso pitches back [-]."""
S_R = np.diag([0.0, 1.0, 1.0])
"""The selection matrix S_r of (28): the hips and the hub motors are driven, the hinge
at the contact is not."""
LOCKED = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]])
"""dq = LOCKED [dq1, dq2]: the wheels held against the calves, the paper's (28)."""


@dataclass(frozen=True, eq=False)
class DoublePendulum:
    """(28) for one posture of the knees and arms (`from_dynamics`)."""

    m1_kg: float
    """Mass of link 1: thighs, calves and drive wheels [kg] (the wheels' CoM is on the
    axle, link 1's pivot)."""
    m2_kg: float
    """Mass of link 2: torso, hips, head and arms [kg]."""
    I1_kgm2: float
    """Inertia of link 1 about its CoM, about the axle direction, the wheels' spin about
    their axle excluded [kg m^2]."""
    I2_kgm2: float
    """Inertia of link 2 about its CoM, about the axle direction [kg m^2]."""
    Iw_kgm2: float
    """Both drive wheels' inertia about their axle [kg m^2]."""
    r1_m: np.ndarray
    """Link 1's CoM from the axle midpoint, link 1 frame (x, z) [m], (2,)."""
    hip_m: np.ndarray
    """The hip axis midpoint from the axle midpoint, link 1 frame (x, z) [m], (2,)."""
    r2_m: np.ndarray
    """Link 2's CoM from the hip axis, link 2 frame (x, z) [m], (2,)."""
    upper_offset_rad: float
    """theta2 - q1 - HIP_SIGN q2 [rad]: minus the knee angle."""
    wheel_radius_m: float
    """R_w [m]."""
    hip_armature_kgm2: float = 0.0
    """Both hip drives' reflected rotor inertia [kg m^2]."""
    gravity_mps2: float = GRAVITY_MPS2

    @classmethod
    def from_dynamics(cls, dyn: Dynamics) -> tuple[DoublePendulum, np.ndarray]:
        """The model of the posture `dyn` was last updated with (attitude and joints), and
        that posture's q = [q1, q2, q_w] [rad]: link masses, CoMs and inertias lumped by
        the dynamics library. The posture is taken as symmetric (both sides' mean)."""
        params = dyn.params
        sides = params.sides
        R_w = dyn.R_w
        model, oMi = dyn.model, dyn.data.oMi
        ids = {name: model.getJointId(name) for name in model.names}
        q1 = float(np.mean([pitch_in_frame(R_w, oMi[ids[f"{s}_knee"]].rotation)
                            for s in sides]))
        q2, qw = (float(np.mean([dyn.q[model.idx_qs[ids[f"{s}_{j}"]]] for s in sides]))
                  for j in ("hip_pitch", "wheel"))
        theta2 = pitch_in_frame(R_w, oMi[ids["root"]].rotation)
        hip = np.mean([dyn.frame_position(f"{s}_thigh")[[0, 2]] for s in sides], axis=0)
        hips = [f"{s}_hip_pitch" for s in sides]
        legs = dyn.subtree_inertia(hips)
        upper = dyn.subtree_inertia(["root"]) - legs
        axle = R_w[:, 1]

        def lumped(Y) -> tuple[float, np.ndarray, float]:
            com = dyn.to_wheel_frame(Y.lever.tolist())[[0, 2]]
            return float(Y.mass), com, float(axle @ Y.inertia @ axle)

        m1, c1, I1 = lumped(legs)
        m2, c2, I2 = lumped(upper)
        # The wheels' inertia about their own axle spins with the wheels, not the calves.
        Iw = float(sum(model.inertias[ids[f"{s}_wheel"]].inertia[1, 1] for s in sides))
        R1, R2 = pitch_rotation_xz(q1), pitch_rotation_xz(theta2)
        armature = float(sum(model.armature[model.idx_vs[ids[n]]] for n in hips))
        pendulum = cls(m1_kg=m1, m2_kg=m2, I1_kgm2=I1 - Iw, I2_kgm2=I2, Iw_kgm2=Iw,
                       r1_m=R1.T @ c1, hip_m=R1.T @ hip, r2_m=R2.T @ (c2 - hip),
                       upper_offset_rad=theta2 - q1 - HIP_SIGN * q2,
                       wheel_radius_m=params.geometry.wheel_radius,
                       hip_armature_kgm2=armature)
        return pendulum, np.array((q1, q2, qw))

    def __post_init__(self) -> None:
        object.__setattr__(self, "_packed", np.array(
            (*self.r1_m.tolist(), *self.hip_m.tolist(), *self.r2_m.tolist(),
             self.wheel_radius_m, self.m1_kg, self.m2_kg, self.I1_kgm2, self.I2_kgm2,
             self.Iw_kgm2, self.hip_armature_kgm2, self.gravity_mps2,
             self.upper_offset_rad)))

    @property
    def packed(self) -> np.ndarray:
        """The parameters in `terms_kernel`'s order, for the numba kernels that evaluate (28)
        (`wheelleg.control.standup_prediction`) [SI units] (15,)."""
        return self._packed

    @property
    def key(self) -> tuple[float, ...]:
        """Every parameter, as a hashable tuple (for caches of what depends on them)."""
        return (self.m1_kg, self.m2_kg, self.I1_kgm2, self.I2_kgm2, self.Iw_kgm2,
                *self.r1_m.tolist(), *self.hip_m.tolist(), *self.r2_m.tolist(),
                self.upper_offset_rad, self.wheel_radius_m, self.hip_armature_kgm2,
                self.gravity_mps2)

    # -- kinematics ------------------------------------------------------------------

    @property
    def mass_kg(self) -> float:
        """Both links [kg]."""
        return self.m1_kg + self.m2_kg

    def theta2(self, q: np.ndarray) -> float:
        """Pitch of link 2 (the torso) [rad]."""
        return float(q[0] + HIP_SIGN * q[1] + self.upper_offset_rad)

    def points(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Link 1's CoM, the hip and link 2's CoM from the axle midpoint, Sigma_w (x, z)
        [m], each (2,)."""
        R1 = pitch_rotation_xz(q[0])
        hip = R1 @ self.hip_m
        return R1 @ self.r1_m, hip, hip + pitch_rotation_xz(self.theta2(q)) @ self.r2_m

    def com(self, q: np.ndarray) -> np.ndarray:
        """The CoM of both links from the axle midpoint, Sigma_w (x, z) [m], (2,). The
        mechanical median position is x = 0."""
        p1, _, p2 = self.points(q)
        return (self.m1_kg * p1 + self.m2_kg * p2) / self.mass_kg

    def jacobians(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """d(CoM velocity)/d(qd) of link 1 and of link 2 (2, 3) [m/rad], over the
        ground: the axle's rolling R_w (dq1 + dq_w) included. A link vector p = Rot r
        moves at Rot E r dphi = (p_z, -p_x) dphi."""
        p1, hip, p2 = self.points(q)
        r2 = p2 - hip
        R, s = self.wheel_radius_m, HIP_SIGN
        J1 = np.array(((R + p1[1], 0.0, R), (-p1[0], 0.0, 0.0)))
        J2 = np.array(((R + p2[1], s * r2[1], R), (-p2[0], -s * r2[0], 0.0)))
        return J1, J2

    def com_jacobian(self, q: np.ndarray) -> np.ndarray:
        """d(CoM from the axle)/dq (2, 3) [m/rad]: (29) for the two links."""
        J1, J2 = self.jacobians(q)
        J = (self.m1_kg * J1 + self.m2_kg * J2) / self.mass_kg
        J[0] -= (self.wheel_radius_m, 0.0, self.wheel_radius_m)  # the axle's own rolling
        return J

    # -- (28) ------------------------------------------------------------------------

    def terms(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """D(q) (3, 3) [kg m^2], C(q, qd) (3, 3) [kg m^2/s] and G(q) (3,) [N m] of (28),
        from one evaluation of the Jacobians (this runs every control cycle).

        D: the sum of m J^T J and I w w^T of both links and the wheels' spin, the hip
        armature on the hip's diagonal. C, with C qd = sum of m J^T (dJ/dt qd): the
        centripetal accelerations -p dq1^2 of link 1's CoM and of the hip, -r2 dtheta2^2
        of link 2's CoM about the hip (spins add none in the plane, and the rolling
        column is constant). G: the gradient of m1 g z1 + m2 g z2 (the axle's height
        does not change as the wheels roll). Evaluated by the kernel `terms_kernel`."""
        return terms_kernel(self._packed, float(q[0]), float(q[1]), float(dq[0]), float(dq[1]))

    def kinetic_gradient(self, q: np.ndarray, dq: np.ndarray) -> float:
        """dT/dq1 [N m]: how the kinetic energy changes as the legs pitch at fixed rates,
        for the momentum balance of the unactuated row, d/dt (D[0] dq) = dT/dq1 - G_1.
        Pitching the legs turns both links' CoM vectors p: their Jacobian columns turn
        by -p per radian, so dT/dq1 = -m1 v1 . p1 dq1 - m2 v2 . (p2 dq1 + s r2 dq2), v
        the CoMs' velocities and r2 link 2's CoM from the hip."""
        p1, hip, p2 = self.points(q)
        J1, J2 = self.jacobians(q)
        v1, v2 = J1 @ dq, J2 @ dq
        w1, w2 = float(dq[0]), float(dq[1])
        return float(-self.m1_kg * (v1 @ p1) * w1
                     - self.m2_kg * (v2 @ (p2 * w1 + HIP_SIGN * (p2 - hip) * w2)))

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """D(q) of (28) [kg m^2], (3, 3) (`terms`)."""
        return self.terms(q, np.zeros(3))[0]

    def coriolis(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """C(q, qd) of (28) [kg m^2/s], (3, 3) (`terms`)."""
        return self.terms(q, dq)[1]

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """G(q) of (28) [N m], (3,) (`terms`)."""
        return self.terms(q, np.zeros(3))[2]

    def accelerations(self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """qdd [rad/s^2] of (28) under tau = [0, hip, wheels] [N m] (S_r drops tau[0])."""
        D, C, G = self.terms(q, dq)
        return np.linalg.solve(D, S_R @ tau - C @ dq - G)

    def locked(self, q: np.ndarray, dq: np.ndarray | None = None
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(28) as the paper has it, the wheels held against the calves: D_r (2, 2),
        C_r (2, 2) and G_r (2,) of q1 and q2, at `q` (3,) and [dq1, dq2] `dq`."""
        T = LOCKED
        D, C, G = self.terms(q, T @ (np.zeros(2) if dq is None else dq))
        return T.T @ D @ T, T.T @ C @ T, T.T @ G

    # -- (32), (33) ------------------------------------------------------------------

    def inertia_split(self, q: np.ndarray) -> tuple[float, float]:
        """(I1, I2) of (32) [kg m^2], the wheels held: the angular momentum about the
        wheel contact is I1 omega1 + I2 omega2, omega1 = dq1 and omega2 = dtheta2 the
        links' pitch rates. It is the momentum conjugate to q1, D_r11 dq1 + D_r12 dq2, so
        I2 = HIP_SIGN D_r12 and I1 = D_r11 - I2: I = I1 + I2 = D_r11 is the whole robot's
        inertia about the contact, the I of (32)."""
        D = self.mass_matrix(q)
        I2 = HIP_SIGN * D[0, 1]
        return float(D[0, 0] - I2), float(I2)

    def angular_momentum(self, q: np.ndarray, dq: np.ndarray) -> float:
        """Angular momentum about the wheel-ground contact [N m s], positive pitching
        forward: (32)'s sum, D[0] dq."""
        return float(self.mass_matrix(q)[0] @ dq)

    def hip_rate_ratio(self, q: np.ndarray) -> float:
        """kappa [-]: dq2 = kappa dq1 turns the torso against the legs so that the links'
        momenta about the contact cancel, omega2 = -k omega1 with k = I1 / I2 (33); in
        joint terms dq2 = HIP_SIGN (omega2 - omega1) = -HIP_SIGN (1 + k) dq1."""
        I1, I2 = self.inertia_split(q)
        return -HIP_SIGN * (1.0 + I1 / I2)

    def median_q1(self, q2: float, q1_guess: float) -> float:
        """q1 [rad] that puts the CoM straight above the axle with the hip at `q2` [rad]
        (the mechanical median position): with q2 held, q1 turns the whole robot rigidly
        about the axle, so one step from any guess is exact."""
        x, z = self.com(np.array((q1_guess, q2, 0.0)))
        return float(q1_guess - atan2(x, z))


@numba.njit(cache=True)
def terms_kernel(p: np.ndarray, q1: float, q2: float, w1: float, dq2: float
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """D, C, G of (28) (`DoublePendulum.terms`) for the parameters `p`
    (`DoublePendulum.packed`) at q1, q2 [rad] and dq1 = w1, dq2 [rad/s] (q_w and dq_w
    enter none of them): a kernel, so that a prediction over many periods
    (`wheelleg.control.standup_prediction`) costs arithmetic, not numpy's per-call time."""
    r1x, r1z, hx, hz, r2x, r2z, R, m1, m2, I1, I2, Iw, armature, gravity, offset = p
    sg = HIP_SIGN
    c1, s1 = cos(q1), sin(q1)
    t2 = q1 + sg * q2 + offset
    c2, s2 = cos(t2), sin(t2)
    p1x, p1z = c1 * r1x + s1 * r1z, -s1 * r1x + c1 * r1z
    hipx, hipz = c1 * hx + s1 * hz, -s1 * hx + c1 * hz
    rx, rz = c2 * r2x + s2 * r2z, -s2 * r2x + c2 * r2z
    p2x, p2z = hipx + rx, hipz + rz
    # Jacobian columns (x, z rows): link 1 (a, b), 0, (R, 0); link 2 (e, f), (g, h),
    # (R, 0).
    a, b = R + p1z, -p1x
    e, f = R + p2z, -p2x
    g, h = sg * rz, -sg * rx
    d01 = m2 * (e * g + f * h) + sg * I2
    d02 = (m1 * a + m2 * e) * R + Iw
    d12 = m2 * g * R
    D = np.empty((3, 3))
    D[0, 0] = m1 * (a * a + b * b) + m2 * (e * e + f * f) + I1 + I2 + Iw
    D[1, 1] = m2 * (g * g + h * h) + I2 + armature
    D[2, 2] = (m1 + m2) * R * R + Iw
    D[0, 1] = D[1, 0] = d01
    D[0, 2] = D[2, 0] = d02
    D[1, 2] = D[2, 1] = d12
    w2 = w1 + sg * dq2
    u0, u1 = -w1 * p1x, -w1 * p1z                  # link 1's CoM, per dq1
    v0, v1 = -w1 * hipx - w2 * rx, -w1 * hipz - w2 * rz  # link 2's CoM, per dq1
    y0, y1 = -sg * w2 * rx, -sg * w2 * rz          # link 2's CoM, per dq2
    C = np.zeros((3, 3))
    C[0, 0] = m1 * (a * u0 + b * u1) + m2 * (e * v0 + f * v1)
    C[0, 1] = m2 * (e * y0 + f * y1)
    C[1, 0] = m2 * (g * v0 + h * v1)
    C[1, 1] = m2 * (g * y0 + h * y1)
    C[2, 0] = (m1 * u0 + m2 * v0) * R
    C[2, 1] = m2 * y0 * R
    G = np.zeros(3)
    G[0] = (m1 * b + m2 * f) * gravity
    G[1] = m2 * h * gravity
    return D, C, G
