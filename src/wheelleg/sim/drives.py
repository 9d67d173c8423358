"""Motor drivers: the joint-level PD, the torque limits of each drive and its thermal
protection."""

from __future__ import annotations

import numba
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

    The model runs as one compiled kernel (`drive_torques`) over the drives each cycle.
    """

    def __init__(self, params: RobotParams, torque_scale: float = 1.0, dt_s: float = 0.001
                 ) -> None:
        joints = params.actuated_joints
        self.names = [j.name for j in joints]
        self.elbows = np.array([INDEX[f"{s}_elbow"] for s in params.sides])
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
        # The kernel's constants, per drive: peak and rated torque [N m], 1 / no-load
        # speed [s/rad], dt / thermal time constant [-].
        self._drive = np.array([
            torque_scale * np.array([j.torque_max_nm for j in joints]),
            torque_scale * np.array([j.torque_rated_nm for j in joints]),
            1.0 / np.array([j.speed_max_radps for j in joints]),
            dt_s / np.array([j.thermal_tau_s for j in joints])])
        c = params.elbow_curve
        self._elbow = np.array([torque_scale, c.best_angle_rad, c.half_width_rad,
                                c.rated_best_nm, c.rated_best_nm - c.rated_at_edges_nm,
                                c.rated_floor_nm, c.peak_over_rated, DRIVE_FOLDBACK_START,
                                1.0 - DRIVE_FOLDBACK_START])
        self._full = np.ones(len(joints))

    def torques(self, cmd: Command, q: np.ndarray, dq: np.ndarray,
                scale: np.ndarray | None = None) -> np.ndarray:
        """Joint torques [N m] for `cmd` at joint state `q` [rad], `dq` [rad/s]; `scale`
        [-] (per drive) weakens the drives: each gives that share of its limits."""
        out = np.empty(len(self.names))
        self.nonfinite, self.fold_changed = drive_torques(
            cmd.q_ref, cmd.dq_ref, cmd.kp, cmd.kd, cmd.tau_ff, q, dq,
            self._full if scale is None else scale, self._drive, self.elbows, self._elbow,
            self.heat, self.folded, self.was_folded, self.fold_changed, self.saturated, out)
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


@numba.njit(cache=True)
def drive_torques(q_ref: np.ndarray, dq_ref: np.ndarray, kp: np.ndarray, kd: np.ndarray,
                  tau_ff: np.ndarray, q: np.ndarray, dq: np.ndarray, scale: np.ndarray,
                  drive: np.ndarray, elbows: np.ndarray, elbow: np.ndarray, heat: np.ndarray,
                  folded: np.ndarray, was_folded: np.ndarray, fold_changed: bool,
                  saturated: np.ndarray, out: np.ndarray) -> tuple[bool, bool]:
    """`Drives.torques` as one compiled loop over the drives (numba; `NUMBA_DISABLE_JIT=1`
    runs it as Python): the torques into `out` [N m], `heat`, `folded`, `was_folded` and
    `saturated` updated in place; returns (a non-finite command was dropped, `folded`
    changed). `drive` (4, n): peak and rated torque [N m], 1 / no-load speed [s/rad],
    dt / thermal time constant [-]; `elbow`: the torque scale [-] and the
    `ElbowTorqueCurve` (best angle, half width [rad], rated best, its drop to the edges,
    floor [N m], peak over rated [-]), the fold-back's start and span [-]."""
    n = out.size
    nonfinite = False
    for j in range(n):
        t = (q_ref[j] - q[j]) * kp[j] + (dq_ref[j] - dq[j]) * kd[j] + tau_ff[j]
        # A driver drops a non-finite command rather than pass it to the motor.
        if not np.isfinite(t):
            t = 0.0
            nonfinite = True
        out[j] = t
    if fold_changed:  # the change was reported last cycle
        was_folded[:] = folded
    torque_scale, best, half, rated_best, drop = elbow[0], elbow[1], elbow[2], elbow[3], elbow[4]
    floor, peak_over_rated, start, span = elbow[5], elbow[6], elbow[7], elbow[8]
    changed = False
    for j in range(n):
        peak, rated = drive[0, j], drive[1, j]
        for e in elbows:
            if e == j:  # the ball screw's angle-dependent curve (Figure 4)
                u = (q[j] - best) / half
                r = rated_best - drop * u * u
                rated = torque_scale * (r if r >= floor else floor)
                peak = peak_over_rated * rated
        # Fold-back: from peak at the fold-back start to rated at a heat of 1.
        w = (heat[j] - start) / span
        w = min(max(w, 0.0), 1.0)
        limit = ((rated - peak) * w + peak) * scale[j]
        # Torque available in the direction of motion falls with speed (full braking).
        fade = 1.0 - abs(dq[j]) * drive[2, j]
        fade = (fade if fade >= 0.0 else 0.0) * limit
        hi = fade if dq[j] > 0.0 else limit
        lo = -fade if dq[j] < 0.0 else -limit
        t = out[j]
        tau = t if t >= lo else lo
        tau = tau if tau <= hi else hi
        saturated[j] = tau != t
        out[j] = tau
        # The thermal state: heat += (dt / tau_th) ((tau / (s tau_rated))^2 - heat); a
        # weakened drive heats as much for its smaller torque.
        x = tau / rated
        if scale[j] > 0.0:
            x /= scale[j]
        heat[j] += (x * x - heat[j]) * drive[3, j]
        folded[j] = heat[j] > start
        changed |= folded[j] != was_folded[j]
    return nonfinite, changed
