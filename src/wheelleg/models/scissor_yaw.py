"""The balancing robot's yaw with the legs' scissor compliance: two inertias on a spring.

The pendulum (7) takes the robot as one rigid body, so its yaw block is one inertia
driven by u_d = M_R - M_L. But the hub motors' torques reach the torso, which carries
most of the yaw inertia, only through the legs, held by the position loops of the hips
and knees: the axle can yaw against the torso, the wheels moving fore and aft in
antiphase (the legs scissoring). Two degrees of freedom, in the wheel-angle units of (7)
(phi = L_3 / (2 R_w) times a yaw angle), z = [phi_t, phi_c, dphi_t, dphi_c]:

- phi_t, the torso's yaw (the robot turning rigidly about the vertical through the axle
  midpoint, every wheel rolling);
- phi_c, the axle's yaw against the torso, the torso held (the scissor: each wheel
  centre moved fore and aft by -y_i per radian, y_i its lateral place, its height
  kept, by the hip pitch and knee; each wheel rolling). The wheels' half-difference
  angle of (7) is phi_d = phi_t + phi_c.

With T the generalized velocities of the two motions (columns), M the multibody mass
matrix, K, C the joints' position-loop stiffness and damping (and the wheel friction
b_f on the wheel hinges), and S the wheel hinges' selection:

    T' M T ddz = -T' K T z - T' C T dz + T' S [M_L, M_R],

the Lagrange equations (1)-(3) restricted to the two motions (the rolling contacts do
no work on them). The rigid limit (K infinite) is (7)'s yaw block: T' M T's first entry
is its inertia, I_gamma (14) and the wheels' share, in wheel-angle units. At the 0.72 m
stance the model's mode is at 6.17 Hz, damping ratio 0.39 (5.7 Hz damped); MuJoCo's, with
the yaw loop open, rings at 5.69 Hz, 0.30; PyBullet's at 7.26 Hz, 0.031
(`benchmarks/scissor_mode.py`, docs/engines.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pinocchio as pin

from wheelleg.robot.dynamics import Dynamics
from wheelleg.robot.joints import INDEX

_WORLD = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class ScissorYaw:
    """The two-inertia yaw model, z = [phi_t, phi_c, dphi_t, dphi_c] in wheel-angle units
    [rad, rad/s], input u_d = M_R - M_L [N m]."""

    mass: np.ndarray
    """T' M T (2, 2) [kg m^2 in wheel-angle units: N m s^2/rad]."""
    stiffness: np.ndarray
    """T' K T (2, 2) [N m/rad]: the scissor's, from the hip and knee position gains."""
    damping: np.ndarray
    """T' C T (2, 2) [N m s/rad]: the hip and knee speed gains, the wheels' friction."""
    input: np.ndarray
    """T' S (2,) per unit u_d [-]."""

    def linearize(self) -> tuple[np.ndarray, np.ndarray]:
        """A (4, 4), B (4, 1) of dz = A z + B u_d."""
        Mi = np.linalg.inv(self.mass)
        A = np.zeros((4, 4))
        A[:2, 2:] = np.eye(2)
        A[2:, :2] = -Mi @ self.stiffness
        A[2:, 2:] = -Mi @ self.damping
        B = np.zeros((4, 1))
        B[2:, 0] = Mi @ self.input
        return A, B

    def turning(self, rate: float, accel: float) -> tuple[float, float]:
        """The scissor phi_c [rad] and the torque u_d [N m] with which the model turns
        rigidly at wheel-angle rate `rate` [rad/s] and acceleration `accel` [rad/s^2]
        (ddphi_c = dphi_c = 0): the first row gives u_d, the second the deflection that
        carries the torso's share through the legs."""
        m_t, m_c, c_t, c_c, b_t, b_c, k_c = self._turning_terms
        u = (m_t * accel + c_t * rate) / b_t
        return (b_c * u - m_c * accel - c_c * rate) / k_c, u

    @cached_property
    def _turning_terms(self) -> tuple[float, ...]:
        """`turning`'s coefficients as floats, read once per model: it runs every cycle."""
        return (*self.mass[:, 0].tolist(), *self.damping[:, 0].tolist(),
                *self.input.tolist(), float(self.stiffness[1, 1]))

    def mode(self) -> tuple[float, float]:
        """The scissor mode's natural frequency [Hz] and damping ratio [-]."""
        ev = np.linalg.eigvals(self.linearize()[0])
        e = ev[np.argmax(np.abs(ev.imag))]
        return float(abs(e) / (2 * np.pi)), float(-e.real / abs(e))


class ScissorModel:
    """`ScissorYaw` of the posture a `Dynamics` was last updated with (its own
    Pinocchio data: the estimator's stays as it is)."""

    def __init__(self, dynamics: Dynamics, kp: np.ndarray, kd: np.ndarray,
                 b_f_nms: float) -> None:
        """`kp` [N m/rad], `kd` [N m s/rad]: the joints' position-loop gains (`joints`
        order); `b_f_nms` [N m s/rad]: the wheel hinges' friction."""
        self.dyn = dynamics
        m = dynamics.model
        self._data = m.createData()
        params = dynamics.params
        self._sides = params.sides
        self._lever = params.geometry.wheel_distance / (2.0 * params.geometry.wheel_radius)
        self._R = params.geometry.wheel_radius
        col = dynamics.v_index
        self._legs = [(col[INDEX[f"{s}_hip_pitch"]], col[INDEX[f"{s}_knee"]]) for s in
                      self._sides]
        self._wheels = [col[INDEX[f"{s}_wheel"]] for s in self._sides]
        self._stiff = np.zeros(m.nv)
        self._damp = np.zeros(m.nv)
        self._stiff[col], self._damp[col] = kp, kd
        self._damp[self._wheels] = b_f_nms

    def __call__(self) -> ScissorYaw:
        dyn, d = self.dyn, self._data
        m, q = dyn.model, dyn.q
        pin.crba(m, d, q)
        M = np.triu(d.M) + np.triu(d.M, 1).T
        pin.computeJointJacobians(m, d, q)
        c, s = dyn.heading
        ex, ey, ez = np.array((c, s, 0.0)), np.array((-s, c, 0.0)), np.array((0.0, 0.0, 1.0))
        jw = dyn.wheel_joint_ids
        wheels = [d.oMi[j].translation for j in jw]
        axle = 0.5 * (wheels[0] + wheels[1])
        base = d.oMi[1]
        T = np.zeros((m.nv, 2))
        # Rigid yaw about the axle midpoint's vertical (base velocity in its own frame).
        T[3:6, 0] = base.rotation.T @ ez
        T[0:3, 0] = base.rotation.T @ np.cross(ez, base.translation - axle)
        for k, (hip, knee) in enumerate(self._legs):
            y = float(ey @ (wheels[k] - axle))
            T[self._wheels[k], 0] = -y / self._R
            # The scissor: the wheel centre at -y fore and aft, its height kept.
            J = pin.getJointJacobian(m, d, jw[k], _WORLD)
            rates = np.linalg.solve(np.array(((ex @ J[:3, hip], ex @ J[:3, knee]),
                                              (ez @ J[:3, hip], ez @ J[:3, knee]))),
                                    np.array((-y, 0.0)))
            T[[hip, knee], 1] = rates
            # The wheel rolls: its hinge turns by the rolling less the calf's pitch.
            T[self._wheels[k], 1] = -y / self._R - float(ey @ (J[3:, [hip, knee]] @ rates))
        T /= self._lever  # per wheel-angle unit
        u = np.zeros(m.nv)
        u[self._wheels[0]], u[self._wheels[1]] = -0.5, 0.5  # [M_L, M_R] of a unit u_d
        return ScissorYaw(mass=T.T @ M @ T, stiffness=(T.T * self._stiff) @ T,
                          damping=(T.T * self._damp) @ T, input=T.T @ u)
