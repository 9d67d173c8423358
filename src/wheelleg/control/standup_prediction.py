"""Prediction over the loop's delay for the stand-up: the double pendulum's state (28)
when a command acts.

A reading reaches the controller `L_o` after the sensors sampled it, and the command
made from it reaches the drives `L_c` later, so a torque computed on the estimate meets
a robot that has moved on for L_o + L_c under the torques already sent. Balancing, the
linear pendulum (7) carries the state over that time (`wheelleg.control.prediction`);
standing up, the posture moves too far within a stage for one linearisation (the hips
turn some 100 deg in two seconds, and the robot swings back off its knees at up to
3 rad/s of CoM tilt rate), so the model (28) itself is integrated over the delay, from
the estimate at the sampling time and the hips' and hub motors' torques of the last
N = (L_o + L_c) / dt cycles, oldest first (a Smith predictor on the nonlinear model):

    D(q) qdd + C(q, qd) qd + G(q) = S_r tau_j - B qd + [M g e, 0, 0],

tau_j the torques of the commands sent j cycles back as the drives deliver them: their
law, feed-forward plus position and rate gains, closed on the predicted state (the
drives close it on their own, fresh encoders, not on the delayed reading), within their
peak torque, which falls linearly to none at the no-load speed in the direction of
motion (`wheelleg.robot.params.JointSpec`; a catch at the limit is what the prediction
must get right). B is the drives' viscous damping and e the CoM error of the model the
momentum observer finds (`standup_observer`: the true CoM lies e ahead of the model's,
which adds M g e to the unactuated row's gravity torque). It is stepped by
semi-implicit Euler at the control period. Over 17 ms (15 ms of observation and 2 ms of
command latency) it runs 17 steps of (28); as a numba kernel that costs 42 us a cycle
(p50, on a host loaded to 6.6, where one call from Python of
`wheelleg.models.double_pendulum.DoublePendulum.terms` costs 8 us).

This prediction is over the delay only; the stand-up then predicts the CoM deviation
one more cycle ahead from the predicted state, as (30)'s text says
(`standup_catch.Catch`).
"""

from __future__ import annotations

import numba
import numpy as np

from wheelleg.control.types import Command
from wheelleg.models.double_pendulum import DoublePendulum, terms_kernel
from wheelleg.robot.joints import INDEX, WHEELS
from wheelleg.robot.params import RobotParams


def drive_law(cmd: Command, joints: list[int]) -> tuple[float, float, float, float, float]:
    """The drives' law of `cmd` on `joints` (both sides), summed, for joints that move
    alike at q: tau = f + a - kp q + b - kd dq, as (f, kp, a, kd, b) = (sum tau_ff [N m],
    sum kp [N m/rad], sum kp q_ref [N m], sum kd [N m s/rad], sum kd dq_ref [N m])."""
    kp, kd = cmd.kp[joints], cmd.kd[joints]
    return (float(cmd.tau_ff[joints].sum()), float(kp.sum()), float(kp @ cmd.q_ref[joints]),
            float(kd.sum()), float(kd @ cmd.dq_ref[joints]))


class StandupPredictor:
    """q = [q1, q2, q_w] [rad] and qd [rad/s] of (28) carried over `cycles` control
    periods of `dt_s` [s] with the torques sent (`sent`, every cycle of the stand-up)."""

    def __init__(self, params: RobotParams, cycles: int, dt_s: float) -> None:
        """`cycles`: L_o + L_c in control periods (the estimator's)."""
        self.cycles = cycles
        self.dt = dt_s
        self._hips = [INDEX[f"{s}_hip_pitch"] for s in params.sides]
        self._wheels = list(WHEELS)
        joints = {j.name: j for j in params.joints}
        self.damping = np.array((0.0, *(sum(joints[f"{s}_{j}"].damping_nms for s in params.sides)
                                        for j in ("hip_pitch", "wheel"))))
        """B of the prediction: the hinge's none, both hips', both wheels' [N m s/rad]."""
        self.peak = np.array((0.0, *(sum(joints[f"{s}_{j}"].torque_max_nm for s in params.sides)
                                     for j in ("hip_pitch", "wheel"))))
        """Both hips' and both wheels' peak torque [N m] ..."""
        self.speed = np.array((np.inf, *(joints[f"{params.sides[0]}_{j}"].speed_max_radps
                                         for j in ("hip_pitch", "wheel"))))
        """... and their drives' no-load speed [rad/s]."""
        self._u = np.zeros((cycles, 3, 5))
        """The drives' laws sent (`drive_law`) of [nothing, the hips, the wheels], oldest
        first."""

    def sent(self, cmd: Command) -> None:
        """Record this cycle's command."""
        if self.cycles:
            u = self._u
            u[:-1] = u[1:]
            u[-1, 1] = drive_law(cmd, self._hips)
            u[-1, 2] = drive_law(cmd, self._wheels)

    def predict(self, model: DoublePendulum, q: np.ndarray, dq: np.ndarray,
                com_error_m: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """The state `q`, `dq` sampled L_o ago, carried to when this cycle's command acts;
        `com_error_m` [m]: the true CoM's distance ahead of the model's."""
        if self.cycles == 0:
            return np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
        extra = com_error_m * model.mass_kg * model.gravity_mps2
        return _rollout(model.packed, np.asarray(q, dtype=float), np.asarray(dq, dtype=float),
                        self._u, self.damping, self.peak, self.speed, extra, self.dt)


@numba.njit(cache=True)
def _rollout(p, q, dq, u, damping, peak, speed, extra, dt):
    """Semi-implicit Euler steps of (28), one per row of `u` (module docstring)."""
    q, dq = q.copy(), dq.copy()
    tau = np.zeros(3)
    for k in range(u.shape[0]):
        D, C, G = terms_kernel(p, q[0], q[1], dq[0], dq[1])
        for j in range(1, 3):
            f, kp, a, kd, b = u[k, j]
            t = f + a - kp * q[j] + b - kd * dq[j]
            # The drives' torque-speed curve (`wheelleg.sim.drives`' law).
            fade = peak[j] * max(1.0 - abs(dq[j]) / speed[j], 0.0)
            hi = fade if dq[j] > 0.0 else peak[j]
            lo = -fade if dq[j] < 0.0 else -peak[j]
            tau[j] = min(max(t, lo), hi)
        rhs = tau - damping * dq - C @ dq - G
        rhs[0] += extra
        dq += dt * _solve3(D, rhs)
        q += dt * dq
    return q, dq


@numba.njit(cache=True)
def _solve3(D, b):
    """D^-1 b for the symmetric 3 x 3 mass matrix D of (28), by its adjugate (LAPACK's
    call costs more than the arithmetic here)."""
    a00 = D[1, 1] * D[2, 2] - D[1, 2] * D[1, 2]
    a01 = D[0, 2] * D[1, 2] - D[0, 1] * D[2, 2]
    a02 = D[0, 1] * D[1, 2] - D[0, 2] * D[1, 1]
    a11 = D[0, 0] * D[2, 2] - D[0, 2] * D[0, 2]
    a12 = D[0, 1] * D[0, 2] - D[0, 0] * D[1, 2]
    a22 = D[0, 0] * D[1, 1] - D[0, 1] * D[0, 1]
    det = D[0, 0] * a00 + D[0, 1] * a01 + D[0, 2] * a02
    x = np.empty(3)
    x[0] = (a00 * b[0] + a01 * b[1] + a02 * b[2]) / det
    x[1] = (a01 * b[0] + a11 * b[1] + a12 * b[2]) / det
    x[2] = (a02 * b[0] + a12 * b[1] + a22 * b[2]) / det
    return x
