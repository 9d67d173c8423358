"""State estimator: IMU and encoders to the wheeled-inverted-pendulum state x_hat.

From the IMU attitude and rates and the joint encoders, through the dynamics library:
the body CoM and its velocity in Sigma_w, the CoM tilt theta (paper, Section 3.1: the
angle of the CoM from the z axis about the wheel axis) and its rate, the absolute
angles and rates of the wheels (encoder plus the calf's own pitch), the forward speed
R_w * (wheel spin) and the yaw rate. Nothing here reads simulator ground truth.

Rates (gyro, joint velocities) pass a first-order low-pass before use: differentiated
encoders are noisy, and the LQR's rate gains would turn that noise into torque. Angles
are used as measured.
"""

from __future__ import annotations

from math import atan2

import numpy as np

from wheelleg.control.odometry import yaw_rate
from wheelleg.control.types import Observation
from wheelleg.robot.dynamics import Dynamics
from wheelleg.robot.joints import WHEELS

ESTIMATE_FIELDS = ("theta_rad", "theta_dot_radps", "com_x_m", "com_z_m", "com_vx_mps",
                   "com_vz_mps", "v_mps", "yaw_rate_radps", "phi_left_rad", "phi_right_rad",
                   "phi_dot_left_radps", "phi_dot_right_radps")
"""Fields of the estimate vector, in order (SI units in each name)."""
IDX = {name: i for i, name in enumerate(ESTIMATE_FIELDS)}


class Estimator:
    """x_hat from one `Observation` per cycle."""

    def __init__(self, dynamics: Dynamics, rate_cutoff_hz: float = 40.0,
                 dt_s: float = 0.001) -> None:
        """`rate_cutoff_hz` [Hz]: corner of the rate low-pass, well above the balance
        loop's fastest pole (~8 Hz); `dt_s` [s]: the control period."""
        tau = 1.0 / (2 * np.pi * rate_cutoff_hz)
        self._alpha = dt_s / (tau + dt_s)
        self._gyro: np.ndarray | None = None
        self._dq: np.ndarray | None = None
        self.dyn = dynamics
        self.wheel_radius = dynamics.params.geometry.wheel_radius
        self.x = np.zeros(len(ESTIMATE_FIELDS))
        self._last: Observation | None = None
        m = dynamics.model
        self._knees = [m.getJointId(f"{s}_knee") for s in dynamics.params.sides]

    def update(self, obs: Observation) -> np.ndarray:
        """The estimate vector (`ESTIMATE_FIELDS` order) for this observation.

        Computed once per observation: the supervisor and the mode controller may both
        ask in the same cycle.
        """
        if obs is self._last:
            return self.x
        self._last = obs
        if self._gyro is None:
            self._gyro, self._dq = obs.imu_gyro_radps.copy(), obs.dq.copy()
        else:
            self._gyro += self._alpha * (obs.imu_gyro_radps - self._gyro)
            self._dq += self._alpha * (obs.dq - self._dq)
        dyn = self.dyn
        dyn.update(obs.imu_quat, obs.q, self._gyro, self._dq)
        px, _, pz = dyn.body_com().tolist()
        vx, _, vz = dyn.body_com_velocity().tolist()
        x = self.x
        x[0] = atan2(px, pz)
        x[1] = (pz * vx - px * vz) / (px * px + pz * pz)
        x[2], x[3], x[4], x[5] = px, pz, vx, vz
        oMi, velocities = dyn.data.oMi, dyn.data.v
        cos_h, sin_h = dyn.heading
        q = obs.q
        for k, qi in enumerate(WHEELS):
            # The wheel's angular velocity about its own axle (local y) is its absolute
            # spin; its absolute angle is the encoder plus the calf's pitch about the
            # axle, atan2 of the Sigma_w x and z components of the calf's z axis.
            zx, zy, zz = oMi[self._knees[k]].rotation[:, 2].tolist()
            x[8 + k] = q[qi] + atan2(cos_h * zx + sin_h * zy, zz)
            x[10 + k] = velocities[dyn.wheel_joint_ids[k]].angular[1]
        x[6] = self.wheel_radius * 0.5 * (x[10] + x[11])
        x[7] = yaw_rate(obs.imu_quat, self._gyro)  # about the world vertical
        return x
