"""Motor drivers: the joint-level PD, the torque limits of each drive and its thermal
protection."""

from __future__ import annotations

import numpy as np

from wheelleg.control.events import Event, EventSink
from wheelleg.control.types import Command
from wheelleg.robot.joints import INDEX
from wheelleg.robot.params import DRIVE_FOLDBACK_START, RobotParams


class Drives:
    """Turns a `Command` into joint torques as the robot's motor drivers would.

    tau = tau_ff + kp (q_ref - q) + kd (dq_ref - dq), evaluated on the drives' own
    encoders every cycle, then limited by the drive's torque limit and a linear
    torque-speed curve (full torque at standstill, none at the no-load speed, full
    braking torque always). The elbows' limits follow the ball screw's angle-dependent
    curve (paper, Figure 4).

    The limit is the peak torque while the drive is cool. Each drive keeps an I^2 t
    thermal state `heat`, (tau / tau_rated)^2 through a first-order lag of its thermal
    time constant: 1 is the winding at the temperature the rated torque holds it at.
    From `DRIVE_FOLDBACK_START` on the drive folds its limit back, linearly to the
    rated torque at 1, as hardware drives do: a demand above the rated torque then
    cannot be held for ever (`folded` says which drives are derating).
    """

    def __init__(self, params: RobotParams, torque_scale: float = 1.0, dt_s: float = 0.001
                 ) -> None:
        joints = params.actuated_joints
        self.names = [j.name for j in joints]
        self.tau_max = torque_scale * np.array([j.torque_max_nm for j in joints])
        self.tau_rated = torque_scale * np.array([j.torque_rated_nm for j in joints])
        self.speed_max = np.array([j.speed_max_radps for j in joints])
        self.elbows = np.array([INDEX[f"{s}_elbow"] for s in params.sides])
        self.elbow_curve = params.elbow_curve
        self.torque_scale = torque_scale
        self._k = dt_s / np.array([j.thermal_tau_s for j in joints])
        self.saturated = np.zeros(len(joints), dtype=bool)
        """Drives at their torque limit in the last cycle."""
        self.heat = np.zeros(len(joints))
        """Thermal state of each drive [-]: 1 at the rated torque's steady state."""
        self.folded = np.zeros(len(joints), dtype=bool)
        """Drives folding their limit back (heat past `DRIVE_FOLDBACK_START`)."""
        self.fold_changed = False
        """`folded` changed in the last cycle ..."""
        self.was_folded = np.zeros(len(joints), dtype=bool)
        """... from this, the cycle before's."""
        self.nonfinite = False
        """The last command had a non-finite entry (dropped to zero torque)."""
        self._peak = self.tau_max.copy()
        self._rated = self.tau_rated.copy()
        self._limit = np.zeros(len(joints))
        self._inv_speed = 1.0 / self.speed_max
        self._fold_span = 1.0 - DRIVE_FOLDBACK_START
        self._tau, self._lo, self._hi, self._fade, self._w = (np.zeros(len(joints))
                                                             for _ in range(5))

    def torques(self, cmd: Command, q: np.ndarray, dq: np.ndarray,
                scale: np.ndarray | None = None) -> np.ndarray:
        """Joint torques [N m] for `cmd` at joint state `q` [rad], `dq` [rad/s]; `scale`
        [-] (per drive) weakens the drives: each gives that share of its limits."""
        # In place on preallocated buffers: this runs every 1 ms cycle.
        tau, lo, hi, fade, w = self._tau, self._lo, self._hi, self._fade, self._w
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
        peak, rated, limit = self._peak, self._rated, self._limit
        for e in self.elbows:
            r = self.torque_scale * self.elbow_curve.rated(float(q[e]))
            rated[e] = r
            peak[e] = self.elbow_curve.peak_over_rated * r
        # Fold-back: from peak at DRIVE_FOLDBACK_START to rated at a heat of 1.
        np.subtract(self.heat, DRIVE_FOLDBACK_START, out=w)
        w /= self._fold_span
        np.minimum(np.maximum(w, 0.0, out=w), 1.0, out=w)
        np.subtract(rated, peak, out=limit)
        limit *= w
        limit += peak
        if scale is not None:
            limit *= scale
        # Torque available in the direction of motion falls with speed.
        np.abs(dq, out=fade)
        fade *= self._inv_speed
        np.subtract(1.0, fade, out=fade)
        # Already <= 1. maximum/minimum, not np.clip: its dispatch costs ten ufuncs.
        np.maximum(fade, 0.0, out=fade)
        fade *= limit
        np.copyto(hi, limit)
        np.negative(limit, out=lo)
        np.copyto(hi, fade, where=dq > 0)
        np.negative(fade, out=fade)
        np.copyto(lo, fade, where=dq < 0)
        out = np.minimum(np.maximum(tau, lo), hi)
        np.not_equal(out, tau, out=self.saturated)
        # The thermal state: heat += (dt / tau_th) ((tau / (s tau_rated))^2 - heat); a
        # weakened drive heats as much for its smaller torque.
        np.divide(out, rated, out=w)
        if scale is not None:
            np.divide(w, scale, out=w, where=scale > 0.0)
        np.multiply(w, w, out=w)
        w -= self.heat
        w *= self._k
        self.heat += w
        if self.fold_changed:  # the change was reported last cycle
            self.was_folded[:] = self.folded
        np.greater(self.heat, DRIVE_FOLDBACK_START, out=self.folded)
        self.fold_changed = not np.array_equal(self.folded, self.was_folded)
        return out

    def fold_events(self, time: float, events: EventSink) -> None:
        """A warning for each drive that starts folding its torque back, an info when
        it has cooled below the fold-back start again (call when `fold_changed`)."""
        for k in np.flatnonzero(self.folded != self.was_folded):
            name = self.names[k]
            if self.folded[k]:
                events.emit(Event(time, "warning", f"drive {name} folds back towards its "
                                  "rated torque: too hot",
                                  {"joint": name, "heat": float(self.heat[k])}))
            else:
                events.emit(Event(time, "info", f"drive {name} has cooled: full torque again",
                                  {"joint": name}))
