"""The compiled kinematics of `Dynamics.update` (`robot/tree_kinematics.py`) against
Pinocchio, the dynamics library it stands in for on the per-cycle path: the body CoM
and its velocity in Sigma_w, the axle's place, heading and velocity, the wheels' spins
and the joints' rotations to 1e-12 over random attitudes, postures and rates; and
everything still computed by Pinocchio after it (its `data`, the pendulum, the support
torques, the CoM Jacobian, frame positions) as after a Pinocchio update; the pendulum's
inertias (12)-(14) and the support torques from the kernel's placements as from
Pinocchio's composite inertia, generalized gravity and Jacobians."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from as_python import already_python, run_as_python
from wheelleg.robot.dynamics import Dynamics, Pendulum, least_norm
from wheelleg.robot.joints import N_ACTUATED

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class PinocchioDynamics(Dynamics):
    """`Dynamics` with `update` by Pinocchio, as it was before the kernel (the oracle)."""

    def update(self, imu_quat_wxyz, q_act, gyro_radps=None, dq_act=None) -> None:
        q, v = self.q, self.v
        q[3:6] = imu_quat_wxyz[1:]
        q[6] = imu_quat_wxyz[0]
        q[self.q_index] = q_act
        v[3:6] = 0.0 if gyro_radps is None else gyro_radps
        v[self.v_index] = 0.0 if dq_act is None else dq_act
        m, d = self.model, self._data
        pin.centerOfMass(m, d, q, v)
        self._synced = True
        jL, jR = self.wheel_joint_ids
        xL, yL, zL = d.oMi[jL].translation
        xR, yR, zR = d.oMi[jR].translation
        vL = pin.getVelocity(m, d, jL, _LWA).linear
        vR = pin.getVelocity(m, d, jR, _LWA).linear
        ox, oy, oz = 0.5 * (xL + xR), 0.5 * (yL + yR), 0.5 * (zL + zR)
        ax, ay = xL - xR, yL - yR
        n = np.hypot(ax, ay)
        cy, sy = ay / n, -ax / n
        mw, M, Mb = 0.5 * self.wheel_mass_kg, self.total_mass_kg, self.body_mass_kg
        pw = (M * d.com[0] - 2 * mw * np.array((ox, oy, oz))) / Mb - (ox, oy, oz)
        self._com = np.array((cy * pw[0] + sy * pw[1], cy * pw[1] - sy * pw[0], pw[2]))
        vs = vL + vR
        u = (M * d.vcom[0] - mw * vs) / Mb - 0.5 * vs
        self._com_velocity = np.array((cy * u[0] + sy * u[1], cy * u[1] - sy * u[0], u[2]))
        self._origin, self._heading = (ox, oy, oz), (cy, sy)
        self.axle_velocity = tuple(0.5 * vs)
        self.wheel_spin = tuple(d.v[j].angular[1] for j in self.wheel_joint_ids)
        self._jacobians = False

    def rotation(self, joint_id: int) -> np.ndarray:
        return self._data.oMi[joint_id].rotation

    def frame_position(self, name):
        placement = pin.updateFramePlacement(self.model, self.data, self._frame_id[name])
        return self.to_wheel_frame(placement.translation)

    def support_torques(self, feet):
        m, d = self.model, self._data
        self._joint_jacobians()
        g = pin.computeGeneralizedGravity(m, d, self.q)
        Jz = np.asarray([pin.getJointJacobian(m, d, self._joint_id[foot], _LWA)[2]
                         for foot in feet])
        f = least_norm(Jz[:, :6].T, g[:6])
        return (g - Jz.T @ f)[self.v_index], f

    def pendulum(self) -> Pendulum:
        m, d = self.model, self._data
        pin.ccrba(m, d, self.q, self.v)
        body = pin.SE3(np.eye(3), d.com[0]).act(d.Ig)
        for j in self.wheel_joint_ids:
            body = body - d.oMi[j].act(m.inertias[j])
        (Ixx, Ixy, _), (_, Iyy, _), (_, _, Izz) = body.inertia
        c, s = self._heading
        I_axle = s * s * Ixx - 2 * s * c * Ixy + c * c * Iyy
        px, _, pz = self.body_com()
        M = self.body_mass_kg
        return Pendulum(h_m=np.hypot(px, pz), I_theta_kgm2=I_axle + M * (px * px + pz * pz),
                        I_gamma_kgm2=Izz + M * px * px, com_m=self.body_com())


FEET = (["left_wheel", "right_wheel"],
        ["left_wheel", "right_wheel", "left_knee", "right_knee"],
        ["left_wheel", "right_wheel", "left_wrist_wheel", "right_wrist_wheel"])
"""The stances whose support torques the controllers ask for: balancing, kneeling,
crawling."""


def _states(n: int, seed: int = 0):
    """Random attitudes (up to 1 rad of tilt, any heading), postures within the joints'
    ranges, torso rates and joint velocities; and some with no rates."""
    rng = np.random.default_rng(seed)
    dyn = Dynamics()
    lo = dyn.model.lowerPositionLimit[dyn.q_index]
    hi = dyn.model.upperPositionLimit[dyn.q_index]
    lo, hi = np.maximum(lo, -np.pi), np.minimum(hi, np.pi)
    for k in range(n):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        angle = rng.uniform(-1.0, 1.0)
        quat = np.r_[np.cos(0.5 * angle), np.sin(0.5 * angle) * axis]
        yaw = rng.uniform(-np.pi, np.pi)
        quat = np.r_[np.cos(0.5 * yaw) * quat[0] - np.sin(0.5 * yaw) * quat[3],
                     np.cos(0.5 * yaw) * quat[1] - np.sin(0.5 * yaw) * quat[2],
                     np.cos(0.5 * yaw) * quat[2] + np.sin(0.5 * yaw) * quat[1],
                     np.cos(0.5 * yaw) * quat[3] + np.sin(0.5 * yaw) * quat[0]]
        q = rng.uniform(lo, hi)
        if k % 4 == 3:
            yield quat, q, None, None
        else:
            yield quat, q, rng.normal(scale=2.0, size=3), rng.normal(scale=5.0, size=N_ACTUATED)


def _close(a, b, what: str) -> None:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert np.abs(a - b).max() <= 1e-12 * max(1.0, np.abs(b).max()), (what, a, b)


def check(n: int) -> None:
    """The kernel's `Dynamics` and the Pinocchio one over `n` random states."""
    dyn, ref = Dynamics(), PinocchioDynamics()
    knee = dyn.model.getJointId("left_knee")
    for quat, q, gyro, dq in _states(n):
        dyn.update(quat, q, gyro, dq)
        ref.update(quat, q, gyro, dq)
        _close(dyn.body_com(), ref.body_com(), "body CoM")
        _close(dyn.body_com_velocity(), ref.body_com_velocity(), "body CoM velocity")
        _close(dyn.heading, ref.heading, "heading")
        _close(dyn.to_wheel_frame((0.1, -0.2, 0.3)), ref.to_wheel_frame((0.1, -0.2, 0.3)),
               "a point in Sigma_w")
        _close(dyn.axle_velocity, ref.axle_velocity, "axle velocity")
        _close(dyn.wheel_spin, ref.wheel_spin, "wheel spins")
        for j in range(1, dyn.model.njoints):
            _close(dyn.rotation(j), ref.rotation(j), f"joint {j}'s rotation")
        # What Pinocchio computes after the update reads the state the kernel set.
        for feet in FEET:
            for a, b in zip(dyn.support_torques(feet), ref.support_torques(feet), strict=True):
                _close(a, b, f"support torques and forces on {feet}")
        p, r = dyn.pendulum(), ref.pendulum()
        _close((p.h_m, p.I_theta_kgm2, p.I_gamma_kgm2), (r.h_m, r.I_theta_kgm2,
               r.I_gamma_kgm2), "pendulum")
        if gyro is None:
            _close(dyn.com_jacobian(), ref.com_jacobian(), "CoM Jacobian")
            for frame in ("left_wrist_wheel", "right_calf", "torso", "left_thigh"):
                _close(dyn.frame_position(frame), ref.frame_position(frame), frame)
        else:
            _close(dyn.data.oMi[knee].translation, ref.data.oMi[knee].translation, "data")
            _close(dyn.data.v[knee].vector, ref.data.v[knee].vector, "data velocity")
            _close(dyn.subtree_inertia(["left_hip_roll"]).matrix(),
                   ref.subtree_inertia(["left_hip_roll"]).matrix(), "subtree inertia")


def test_the_compiled_kinematics_match_pinocchio():
    check(400)


@already_python
def test_the_kernel_as_python_matches_pinocchio():
    """The kernel's source itself, run as Python (`NUMBA_DISABLE_JIT=1`)."""
    run_as_python("test_tree_kinematics", "check(20)")


def test_the_state_may_come_as_sequences():
    """Callers hand in tuples and lists (a pitch quaternion, a posture's angles) as they
    did to Pinocchio; sizes that do not fit are refused, not written past."""
    quat, q, gyro, dq = next(_states(1, seed=3))
    a, b = Dynamics(), Dynamics()
    a.update(quat, q, gyro, dq)
    b.update(tuple(quat.tolist()), q.tolist(), tuple(gyro.tolist()), dq.tolist())
    assert np.array_equal(a.body_com(), b.body_com())
    assert np.array_equal(a.body_com_velocity(), b.body_com_velocity())
    with pytest.raises(ValueError, match="one per actuated joint"):
        a.update(quat, np.zeros(N_ACTUATED + 2))
