"""Motor drivers: the joint-level PD and the torque limits of each drive."""

from __future__ import annotations

import numpy as np

from wheelleg.control.types import Command
from wheelleg.robot.joints import INDEX
from wheelleg.robot.params import RobotParams


class Drives:
    """Turns a `Command` into joint torques as the robot's motor drivers would.

    tau = tau_ff + kp (q_ref - q) + kd (dq_ref - dq), evaluated on the drives' own
    encoders every cycle, then limited by a linear torque-speed curve (full torque at
    standstill, none at the no-load speed, full braking torque always) and, for the
    elbows, by the ball-screw's angle-dependent limit (paper, Figure 4).
    """

    def __init__(self, params: RobotParams, torque_scale: float = 1.0) -> None:
        joints = params.actuated_joints
        self.tau_max = torque_scale * np.array([j.torque_max_nm for j in joints])
        self.speed_max = np.array([j.speed_max_radps for j in joints])
        self.elbows = np.array([INDEX[f"{s}_elbow"] for s in params.sides])
        self.elbow_curve = params.elbow_curve
        self.torque_scale = torque_scale
        self.saturated = np.zeros(len(joints), dtype=bool)
        """Drives at their torque limit in the last cycle."""
        self.nonfinite = False
        """The last command had a non-finite entry (dropped to zero torque)."""
        self._limit = self.tau_max.copy()
        self._inv_speed = 1.0 / self.speed_max
        self._tau, self._lo, self._hi, self._fade = (np.zeros(len(joints)) for _ in range(4))

    def torques(self, cmd: Command, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """Joint torques [N m] for `cmd` at joint state `q` [rad], `dq` [rad/s]."""
        # In place on preallocated buffers: this runs every 1 ms cycle.
        tau, lo, hi, fade = self._tau, self._lo, self._hi, self._fade
        np.subtract(cmd.q_ref, q, out=tau)
        tau *= cmd.kp
        np.subtract(cmd.dq_ref, dq, out=lo)
        lo *= cmd.kd
        tau += lo
        tau += cmd.tau_ff
        # A driver drops a non-finite command rather than pass it to the motor.
        self.nonfinite = not np.isfinite(tau.sum())
        if self.nonfinite:
            tau[~np.isfinite(tau)] = 0.0
        for e in self.elbows:
            self._limit[e] = self.torque_scale * self.elbow_curve.limit(float(q[e]))
        # Torque available in the direction of motion falls with speed.
        np.abs(dq, out=fade)
        fade *= self._inv_speed
        np.subtract(1.0, fade, out=fade)
        # Already <= 1. maximum/minimum, not np.clip: its dispatch costs ten ufuncs.
        np.maximum(fade, 0.0, out=fade)
        fade *= self._limit
        np.copyto(hi, self._limit)
        np.negative(self._limit, out=lo)
        np.copyto(hi, fade, where=dq > 0)
        np.negative(fade, out=fade)
        np.copyto(lo, fade, where=dq < 0)
        out = np.minimum(np.maximum(tau, lo), hi)
        np.not_equal(out, tau, out=self.saturated)
        return out
