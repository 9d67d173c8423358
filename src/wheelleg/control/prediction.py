"""Prediction over the loop's delay: the balancing robot's state when a command acts.

A reading reaches the controller `L_o` after the sensors sampled it, and the command
made from it reaches the drives `L_c` later: the torque is computed from a state
L_o + L_c old. Over that time the robot moved under torques already sent (those of the
last L_o + L_c cycles), so the state they will meet is the model's answer (a Smith
predictor in state space): with the pendulum (7) discretised at the control period,
x_{k+1} = A_d x_k + B_d u_k,

    x(t + L_c) = A_d^N x(t - L_o) + sum_j A_d^(N-1-j) B_d u_j,   N = (L_o + L_c) / dt,

u_j the wheel torques sent over those N cycles, oldest first. The model is the same
linearisation the gain schedule uses, at the live h, I_theta, I_gamma; (7) matches the
simulated robot within a few per cent (tests/test_wip_vs_mujoco.py), which over 20 ms
leaves errors far below the sensors' noise.

The yaw part of (7) is one rigid inertia; the balance controller gives the predictor the
yaw with the legs' scissor compliance (`yaw_model`, `wheelleg.models.scissor_yaw`), so
that the torso's yaw and the scissor are carried over the delay by the model the yaw
gain is solved on (`predict_yaw`).
"""

from __future__ import annotations

import numpy as np

from wheelleg.models.wheeled_inverted_pendulum import WipParams, linearize
from wheelleg.robot.params import RobotParams

REFRESH_H_M = 0.002
"""The discretised model is rebuilt when h has moved this far since the last time [m]
(the pendulum's parameters change slowly with the posture)."""


class BalancePredictor:
    """The pendulum state, x = [theta, phi_L, phi_R, dtheta, dphi_L, dphi_R], carried
    over the delay of `cycles` control periods with the torques sent."""

    def __init__(self, params: RobotParams, dt_s: float, cycles: int,
                 b_f_nms: float = 0.0) -> None:
        """`cycles`: L_o + L_c in control periods; `b_f_nms` [N m s/rad]: wheel friction."""
        self.params = params
        self.dt = dt_s
        self.cycles = cycles
        self.b_f = b_f_nms
        self._u = np.zeros((cycles, 2))
        """Wheel torques sent [N m], oldest first."""
        self._h: float | None = None
        self._Phi = np.eye(6)
        self._Gamma = np.zeros((6, 2 * cycles))
        self._yaw: tuple[np.ndarray, np.ndarray] | None = None
        """A_d^N (4, 4) and the torques' map (4, 2 N) of the yaw with the scissor."""

    def model(self, h_m: float, I_theta_kgm2: float, I_gamma_kgm2: float) -> None:
        """The pendulum of this posture (12)-(14); rebuilt only when h has moved."""
        if self.cycles == 0 or (self._h is not None and abs(h_m - self._h) < REFRESH_H_M):
            return
        self._h = h_m
        A, B = linearize(WipParams.from_robot(h_m, I_theta_kgm2, I_gamma_kgm2, self.params,
                                              b_f_nms=self.b_f))
        self._Phi, self._Gamma = _over_delay(A, B, self.dt, self.cycles)

    def yaw_model(self, A: np.ndarray, B: np.ndarray) -> None:
        """The yaw with the legs' scissor, dz = A z + B u_d (A (4, 4), B (4, 1),
        `wheelleg.models.scissor_yaw`), for `predict_yaw`."""
        if self.cycles:
            Phi, Gamma = _over_delay(A, B, self.dt, self.cycles)
            # Per torque pair sent: u_d = M_R - M_L.
            self._yaw = (Phi, (Gamma[:, :, None] * np.array((-1.0, 1.0))).reshape(4, -1))

    def sent(self, torques_nm: tuple[float, float]) -> None:
        """Record the wheel torques (left, right) [N m] sent this cycle."""
        if self.cycles:
            u = self._u
            u[:-1] = u[1:]
            u[-1] = torques_nm

    def predict(self, x: np.ndarray) -> np.ndarray:
        """The state `x` (6,) sampled L_o ago, carried to when this cycle's command acts."""
        if self.cycles == 0 or self._h is None:
            return x
        return self._Phi @ x + self._Gamma @ self._u.ravel()

    def predict_yaw(self, z: np.ndarray) -> np.ndarray:
        """The yaw state `z` = [phi_t, phi_c, dphi_t, dphi_c] (4,) sampled L_o ago, carried
        to when this cycle's command acts by the model of `yaw_model` (unchanged without
        one)."""
        if self._yaw is None:
            return z
        Phi, Gamma = self._yaw
        return Phi @ z + Gamma @ self._u.ravel()


def _over_delay(A: np.ndarray, B: np.ndarray, dt: float, n: int
                ) -> tuple[np.ndarray, np.ndarray]:
    """A_d^N and [A_d^(N-1-j) B_d]_j (one column block per input sample, oldest first)
    of dx = A x + B u discretised at `dt` [s], over `n` = N periods."""
    # Exact to third order in dt (1 ms against the 0.27 s of the unstable pole and the
    # 26 ms of the legs' scissor).
    A2 = A @ A
    k = B.shape[1]
    size = A.shape[0]
    Ad = np.eye(size) + dt * A + 0.5 * dt * dt * A2 + dt**3 / 6.0 * A2 @ A
    Bd = (dt * np.eye(size) + 0.5 * dt * dt * A + dt**3 / 6.0 * A2) @ B
    Gamma = np.empty((size, k * n))
    power = np.eye(size)
    for j in range(n - 1, -1, -1):  # A_d^(N-1-j) B_d for the j-th oldest input
        Gamma[:, k * j:k * j + k] = power @ Bd
        power = Ad @ power
    return power, Gamma
