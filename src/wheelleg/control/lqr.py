"""LQR balance gain (8)-(11) of the wheeled inverted pendulum and its gain schedule (12)-(15).

The paper says (9) is solved as a "discrete-time" Riccati equation, but the equation it
prints, A^T P + P A - P B R^-1 B^T P + Q = 0, is the continuous-time ARE of the
continuous model (7) and cost (8). That is what is solved here: the exact gain comes
from `scipy.linalg.solve_continuous_are`.

The gain schedule recomputes K every 5 control cycles as h, I_theta, I_gamma change
(12)-(14). A 6-state SciPy solve is far too slow for that, so `GainSchedule` uses the
structure of the model: with the robot symmetric and Q, R symmetric in the two wheels,
(7)-(8) split exactly into a 4-state pitch/forward problem and a 2-state yaw problem
(`wheelleg.models.wheeled_inverted_pendulum.SPLIT`), each with one input. The yaw ARE
has a closed form; the pitch ARE is tracked by a Newton-Kleinman iteration warm-started
from the previous gain: one 4x4 Lyapunov solve per update, converging quadratically.

The balance controller replaces the rigid yaw block by a model with the legs' scissor
compliance (`GainSchedule.scissor`): closed on the torso's yaw, which the torque reaches
only through the legs, the rigid block's gains drive that mode unstable (docs/engines.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from math import sqrt

import numpy as np
from scipy.linalg import solve_continuous_are

from wheelleg.control.pitch_newton import pitch_newton
from wheelleg.models.scissor_yaw import ScissorYaw
from wheelleg.models.wheeled_inverted_pendulum import (
    INPUT_SPLIT,
    SPLIT,
    DecoupledLinearization,
    WipParams,
    linearize,
)
from wheelleg.robot.params import DEFAULT, RobotParams


@dataclass(frozen=True)
class LqrWeights:
    """Diagonal Q and R of the cost (8), the same for both wheels (which keeps the pitch
    and yaw problems decoupled). Each weight is 1 / (acceptable excursion)^2, so that the
    cost is dimensionless (Bryson's rule).

    The state of (8) is the error from a reference: the operator drives the robot by
    moving the wheel-angle references at the rim speeds, dphi_L,ref = (v_ref - Omega_ref
    L_3 / 2) / R_w and dphi_R,ref = (v_ref + Omega_ref L_3 / 2) / R_w, integrated into
    phi_i,ref (theta_ref = dtheta_ref = 0). So the wheel-angle weight sets how stiffly the
    robot holds its place on that moving reference: weak, so that a change of reference
    asks for a gentle lean rather than a torque spike.
    """

    theta: float = 1.0 / 0.1**2
    """Weight on the tilt theta [1/rad^2]."""
    wheel_angle: float = 1.0 / 3.0**2
    """Weight on each wheel angle error phi_i - phi_i,ref [1/rad^2] (3 rad: 0.38 m)."""
    theta_rate: float = 1.0 / 1.0**2
    """Weight on the tilt rate [1/(rad/s)^2]."""
    wheel_rate: float = 1.0 / 4.0**2
    """Weight on each wheel rate error [1/(rad/s)^2] (4 rad/s: 0.5 m/s)."""
    torque: float = 1.0 / 16.0**2
    """Weight on each motor torque [1/(N m)^2] (16 N m: 40 % of the hub motor's peak)."""
    heading: float = 1.0 / 0.5**2
    """Weight on the heading error [1/rad^2] (0.5 rad). The tyres scrub when the robot
    turns, so yaw needs a stiffer hold than the weak wheel-angle weight gives; much
    stiffer, and the scrub's stick-slip with a 3 ms sensor delay and slippery floors
    makes the wheels chatter in yaw (seen in campaigns at 0.3 rad)."""
    heading_rate: float = 1.0 / 0.8**2
    """Weight on the yaw-rate error [1/(rad/s)^2] (0.8 rad/s)."""
    scissor_rate: float = 1.0 / 1.0**2
    """Weight on the axle's yaw rate against the torso's, the legs scissoring
    (`wheelleg.models.scissor_yaw`) [1/(rad/s)^2] (1 rad/s, as loose as the yaw rate's
    own. The gain on the model damps the mode without it, at a damping ratio of
    0.37-0.64 over 17-27 ms of delay with the scissor's stiffness off by -30 % to
    +50 %; with it 0.52-0.80, and 0.40-0.75 at 0.5 rad/s: the least damping is largest
    near 1 rad/s)."""
    yaw_lever: float = field(default=DEFAULT.geometry.wheel_distance
                             / (2 * DEFAULT.geometry.wheel_radius), metadata={"tunable": False})
    """phi_d per radian of heading, L_3 / (2 R_w) [-]: heading = 2 R_w phi_d / L_3 (the
    robot's geometry, not a weight: no scenario sets it)."""

    def _wheel_weights(self) -> tuple[float, float, float, float]:
        """Weights of the mean (s) and half-difference (d) wheel angle and rate:
        x'Qx carries 2 w_s phi_s^2 + 2 w_d phi_d^2 and the same for the rates."""
        lever2 = self.yaw_lever**2
        return (self.wheel_angle, self.wheel_rate,
                self.wheel_angle + self.heading / (2 * lever2),
                self.wheel_rate + self.heading_rate / (2 * lever2))

    def q_matrix(self) -> np.ndarray:
        """Q of (8), (6, 6), for x = [theta, phi_L, phi_R, dtheta, dphi_L, dphi_R]: the
        wheel blocks couple left and right so that heading is weighted on its own."""
        ws, wsr, wd, wdr = self._wheel_weights()
        Q = np.diag([self.theta, 0.0, 0.0, self.theta_rate, 0.0, 0.0])
        for i, (s, d) in ((1, (ws, wd)), (4, (wsr, wdr))):
            Q[i:i + 2, i:i + 2] = 0.5 * np.array([[s + d, s - d], [s - d, s + d]])
        return Q

    def r_matrix(self) -> np.ndarray:
        """R of (8), (2, 2), for u = [M_L, M_R]."""
        return self.torque * np.eye(2)

    def pitch(self) -> tuple[np.ndarray, float]:
        """Q (4, 4) and R (scalar) of the pitch block, z_p = [theta, phi_s, dtheta,
        dphi_s], u_s = M_L + M_R: x'Qx = z_p'Q_p z_p + z_y'Q_y z_y since
        phi_L^2 + phi_R^2 = 2 (phi_s^2 + phi_d^2), u'Ru = (u_s^2 + u_d^2) R / 2."""
        ws, wsr, _, _ = self._wheel_weights()
        return np.diag([self.theta, 2.0 * ws, self.theta_rate, 2.0 * wsr]), 0.5 * self.torque

    def yaw(self) -> tuple[np.ndarray, float]:
        """Q (2, 2) and R (scalar) of the yaw block, z_y = [phi_d, dphi_d], u_d = M_R - M_L."""
        _, _, wd, wdr = self._wheel_weights()
        return np.diag([2.0 * wd, 2.0 * wdr]), 0.5 * self.torque

    def scissor_yaw(self) -> tuple[np.ndarray, float]:
        """Q (4, 4) and R (scalar) of the yaw with the legs' scissor, z = [phi_t, phi_c,
        dphi_t, dphi_c] (`wheelleg.models.scissor_yaw`): the yaw block's weights on the
        torso's yaw and rate, `scissor_rate` on the scissor's (in wheel-angle units)."""
        Q_y, r = self.yaw()
        Q = np.diag([Q_y[0, 0], 0.0, Q_y[1, 1], self.scissor_rate / self.yaw_lever**2])
        return Q, r


DEFAULT_WEIGHTS = LqrWeights()


def lqr(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray
        ) -> tuple[np.ndarray, np.ndarray]:
    """Exact LQR of (8): P solving the continuous-time ARE (9) with SciPy, and
    K = R^-1 B^T P (10), so that u = -K x (11)."""
    P = solve_continuous_are(A, B, Q, R)
    return np.linalg.solve(R, B.T @ P), P


def exact_gain(p: WipParams, weights: LqrWeights = DEFAULT_WEIGHTS) -> np.ndarray:
    """K (2, 6) [N m/rad, N m s/rad] of (10) for the full 6-state model (7), by SciPy."""
    A, B = linearize(p)
    return lqr(A, B, weights.q_matrix(), weights.r_matrix())[0]


def _yaw_gains(a: float, beta: float, q1: float, q2: float, r: float) -> tuple[float, float]:
    """Closed-form LQR gains of ddphi_d = a dphi_d + beta u_d with Q = diag(q1, q2),
    R = r: with P = [[p1, p2], [p2, p3]], (9) reads
    beta^2 p2^2 / r = q1,   beta^2 p3^2 / r - 2 a p3 - 2 p2 - q2 = 0,
    whose stabilizing root gives K = beta [p2, p3] / r (10)."""
    k1 = sqrt(q1 / r)
    return k1, (a + sqrt(a * a + beta * beta * (2.0 * k1 / beta + q2 / r))) / beta


def yaw_gain(A: np.ndarray, B: np.ndarray, Q: np.ndarray, r: float) -> np.ndarray:
    """LQR gain (1, 2) of the yaw block A = [[0, 1], [0, a]], B = [0, beta], diagonal Q,
    R = r, in closed form (9)-(10)."""
    return np.array([_yaw_gains(A[1, 1], B[1, 0], Q[0, 0], Q[1, 1], r)])


def _merge_map() -> np.ndarray:
    """(6, 12): K.ravel() = [K_p, K_y] @ map, from u = INPUT_SPLIT^-1 [u_s, u_d] and
    z = SPLIT x, i.e. K = INPUT_SPLIT^-1 diag(K_p, K_y) SPLIT."""
    merge = np.linalg.inv(INPUT_SPLIT)
    rows = []
    for k in range(6):
        K_split = np.zeros((2, 6))
        K_split[int(k >= 4), k] = 1.0
        rows.append((merge @ K_split @ SPLIT).ravel())
    return np.array(rows)


_MERGE = _merge_map()


def assemble_gain(K_pitch: np.ndarray, K_yaw: np.ndarray | tuple[float, float]) -> np.ndarray:
    """The full K (2, 6) of (10) from the pitch (4,) and yaw (2,) block gains."""
    k = np.empty(6)
    k[:4], k[4:] = K_pitch, K_yaw
    return (k @ _MERGE).reshape(2, 6)


# The pitch Lyapunov equation Ac^T P + P Ac + S = 0 in the 10 entries p of P's upper
# triangle: L(Ac) p = -S[_TRIU]. L is linear in Ac, and rows 0, 1 of Ac are the same
# kinematics (d theta/dt = dtheta, d phi_s/dt = dphi_s) whatever the model and gain, so
# L = C + Ac[2:].ravel() @ T with C, T computed once: one small matrix product and one
# 10x10 solve per Newton step (`control/pitch_newton.py`, compiled).
_TRIU = np.triu_indices(4)


def _full_index() -> np.ndarray:
    """Index into p of each entry of P.ravel()."""
    index = np.empty((4, 4), dtype=int)
    index[_TRIU] = index.T[_TRIU] = np.arange(10)
    return index.ravel()


_FULL = _full_index()


def _lyapunov_tensors() -> tuple[np.ndarray, np.ndarray]:
    def operator(Ac: np.ndarray) -> np.ndarray:
        L = np.empty((10, 10))
        for u in range(10):
            P = (u == _FULL).astype(float).reshape(4, 4)
            L[:, u] = (Ac.T @ P + P @ Ac)[_TRIU]
        return L.ravel()

    kinematics = np.zeros((4, 4))
    kinematics[0, 2] = kinematics[1, 3] = 1.0
    free = np.zeros((8, 4, 4))
    free[np.arange(8), 2 + np.arange(8) // 4, np.arange(8) % 4] = 1.0
    return operator(kinematics), np.array([operator(E) for E in free])


_LYAP_C, _LYAP_T = _lyapunov_tensors()


class GainSchedule:
    """Gain scheduling (12)-(15): the LQR gain K~ (2, 6) at the current posture.

    `update` is called every 5 control cycles with the h, I_theta, I_gamma of (12)-(14).
    Pitch block: Newton-Kleinman from the previous gain K_0. Each step solves the
    Lyapunov equation (A - B K_k)^T P + P (A - B K_k) + Q + K_k^T R K_k = 0 and sets
    K_{k+1} = R^-1 B^T P. Its Riccati residual is exactly -(K_{k+1} - K_k)^T R
    (K_{k+1} - K_k) and the gain error after the step is of order |K_{k+1} - K_k|^2, so
    the step is accepted once |K_{k+1} - K_k|_F <= step_tol |K_{k+1}|_F. P must come out
    positive definite, which certifies that K_k still stabilizes the new model (the
    condition for Newton-Kleinman to converge). Otherwise, after `max_newton` steps, or
    on the first call, the pitch ARE is solved exactly by SciPy (cold path, a few hundred
    microseconds: make the first call at start-up). Yaw block: closed form, every update,
on the rigid robot of (7); once `scissor` has given it the model with the legs' scissor
compliance (`wheelleg.models.scissor_yaw`), the gain of that model instead, solved by
warm Newton-Kleinman (SciPy on the first call) only when the posture has moved.

    The gain acts on the state error of `LqrWeights`: u = [M_L, M_R] = -K (x - x_ref).
    """

    def __init__(self, weights: LqrWeights = DEFAULT_WEIGHTS, robot: RobotParams = DEFAULT,
                 b_f_nms: float = 0.0, step_tol: float = 1e-3, max_newton: int = 3) -> None:
        """`b_f_nms` [N m s/rad]: wheel friction of the model; `step_tol` [-]: relative
        Newton step accepted as converged (gain error ~ step_tol^2); `max_newton`: steps
        tried before the exact solve."""
        self.step_tol = step_tol
        self.max_newton = max_newton
        # The robot's constants only: the posture comes with each update.
        self._model = DecoupledLinearization(
            WipParams.from_robot(0.0, 0.0, 0.0, robot, b_f_nms=b_f_nms))
        self._Q_p, self._r_p = weights.pitch()
        Q_y, r_y = weights.yaw()
        self._yaw_weights = (Q_y[0, 0], Q_y[1, 1], r_y)
        self._q_triu = self._Q_p[_TRIU]
        self._Q_s, self._r_s = weights.scissor_yaw()
        self._s_triu = self._Q_s[_TRIU]
        self._K_pitch: np.ndarray | None = None
        self._K_yaw: np.ndarray | None = None
        self._K_torso: tuple[float, float] | None = None
        self.K_scissor = np.zeros(2)
        """Gains on the scissor (phi_c [N m/rad], dphi_c [N m s/rad]) of u_d = M_R - M_L:
        u_d = -K_scissor z_c; zero until `scissor` gives the yaw its model."""
        self.K = np.zeros((2, 6))
        """The latest gain (2, 6) [N m/rad, N m s/rad]: u = -K x."""
        self.last_method = ""
        """How the last update got the pitch gain: 'newton' (warm) or 'exact' (cold)."""
        self.last_steps = 0
        """Newton-Kleinman steps tried by the last update (0: no warm start to try)."""

    def reset(self) -> None:
        """Forget the warm starts: the next update and scissor solve exactly."""
        self._K_pitch = self._K_yaw = None

    def update(self, h_m: float, I_theta_kgm2: float, I_gamma_kgm2: float) -> np.ndarray:
        """K~ (2, 6) of (15) at CoM distance `h_m` [m] (12), pitch inertia about the
        axle `I_theta_kgm2` (13) and yaw inertia `I_gamma_kgm2` (14) [kg m^2]."""
        self.last_steps = 0
        K_p = None
        if self._K_pitch is not None:
            K_p = self._pitch_newton(*self._model.pitch_rows(h_m, I_theta_kgm2))
        if K_p is None:
            A, B = self._model.pitch(h_m, I_theta_kgm2)
            K_p = lqr(A, B, self._Q_p, np.array([[self._r_p]]))[0][0]
            self.last_method = "exact"
        else:
            self.last_method = "newton"
        self._K_pitch = K_p
        K_y = self._K_torso or _yaw_gains(*self._model.yaw_coefficients(I_gamma_kgm2),
                                          *self._yaw_weights)
        self.K = assemble_gain(K_p, K_y)
        return self.K

    def scissor(self, model: ScissorYaw) -> np.ndarray:
        """The yaw gain (4,) of (9)-(10) on the model with the legs' scissor, z = [phi_t,
        phi_c, dphi_t, dphi_c]: from the next `update` on, the torso's yaw and rate take
        its first and third gains in K, and `K_scissor` the other two. Called when the
        posture has moved (the model is the posture's, not a tuning). Its rows 0, 1 are
        kinematics too, so the pitch's warm Newton-Kleinman serves; SciPy when it does
        not certify, and on the first call."""
        A, B = model.linearize()
        K = None
        if self._K_yaw is not None:
            K, _ = self._newton(self._K_yaw, A[2:], B[2:, 0], self._r_s, self._s_triu)
        if K is None:
            K = lqr(A, B, self._Q_s, np.array([[self._r_s]]))[0][0]
        self._K_yaw = K
        self._K_torso = (float(K[0]), float(K[2]))
        self.K_scissor = K[[1, 3]]
        return K

    def _pitch_newton(self, A_free: np.ndarray, b: np.ndarray) -> np.ndarray | None:
        """Warm Newton-Kleinman on the pitch ARE of rows 2, 3 of A (2, 4) and B (2,); None
        when it does not certify (`pitch_newton.pitch_newton`)."""
        K, self.last_steps = self._newton(self._K_pitch, A_free, b, self._r_p, self._q_triu)
        return K

    def _newton(self, K0: np.ndarray, A_free: np.ndarray, b: np.ndarray, r: float,
                q_triu: np.ndarray) -> tuple[np.ndarray | None, int]:
        """Warm Newton-Kleinman from the gain `K0` (4,) on the ARE of a 4-state model whose
        rows 0, 1 are kinematics, rows 2, 3 of A (2, 4) and B (2,) given, R = `r`, Q by
        its upper triangle `q_triu`: the gain (None when it does not certify) and the
        steps tried."""
        K = np.empty(4)
        rows, cols = _TRIU
        try:
            converged, steps = pitch_newton(K0, A_free, b, r, q_triu, rows, cols, _LYAP_C,
                                            _LYAP_T, _FULL, self.step_tol**2,
                                            self.max_newton, K)
        except np.linalg.LinAlgError:  # a singular Lyapunov equation: no certificate
            steps, converged = self.max_newton, False
        return (K if converged else None), steps
