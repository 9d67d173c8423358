"""Fault injection: a scenario's sensor and actuator faults, each in its time window.

A fault acts while t_s <= t < t_s + duration_s on what the robot's drivers report and
do, never on the controllers (which must cope, or go safe):

- `imu_freeze`: the IMU keeps sending its last reading (a hung device). The driver
  cannot tell: rates and specific force repeat, reported as fresh.
- `imu_dropout`: the IMU sends nothing. As real drivers do, the last reading is kept
  (not NaN) and its age is known: the observation's `imu_age_s`, 1 ms in the window's
  first cycle, growing by 1 ms a cycle.
- `encoder_spike`: a joint encoder's position reads off by `offset_deg`, for the whole
  window or in single-cycle spikes at `spike_rate_hz`. The drive's position loop and
  the controller read the same encoder, so both see it; the velocity reading (motor
  side) is unaffected.
- `joint_stuck`: the joint seizes where it is at t_s (a jammed gearbox), whatever its
  drive does: a joint-lock equality constraint that MuJoCo's solver enforces.
- `joint_weak`: one drive gives at most `torque_scale` of its torque limit;
  `actuator_saturation`: every drive does. Overlapping scales multiply.

Faults act after the scenario's latency and noise: a frozen IMU repeats exactly the
reading the controller last received. Each start is logged as a 'fault' event and
each end as 'info', into the list the simulation hands in, for the runner to write.
"""

from __future__ import annotations

from collections.abc import Sequence
from math import degrees, inf, radians

import mujoco
import numpy as np

from wheelleg.control.events import Event, EventSink
from wheelleg.control.types import Command, Observation
from wheelleg.robot.joints import INDEX, N_ACTUATED
from wheelleg.scenarios.schema import Fault
from wheelleg.sim.drives import Drives

IMU_FAULTS = ("imu_freeze", "imu_dropout")
"""Fault kinds that hold the IMU reading."""
LOCK_SOLREF = (0.002, 1.0)
"""Time constant [s] and damping ratio of the seized-joint constraint: two physics
steps, the stiffest MuJoCo recommends, so the joint gives well under a milliradian
to a drive at its full torque; critically damped, so it stops without ringing."""


def lock_name(index: int) -> str:
    """Name of the equality constraint that seizes fault `index`'s joint."""
    return f"fault_{index}_joint_lock"


def add_joint_locks(spec: mujoco.MjSpec, faults: Sequence[Fault]) -> None:
    """Add an inactive joint-lock constraint for each `joint_stuck` fault; the
    injector turns it on at the fault's start (the angle is known only then)."""
    for i, f in enumerate(faults):
        if f.kind == "joint_stuck":
            spec.add_equality(name=lock_name(i), type=mujoco.mjtEq.mjEQ_JOINT,
                              objtype=mujoco.mjtObj.mjOBJ_JOINT, name1=f.joint,
                              active=False, solref=LOCK_SOLREF)


def describe(fault: Fault, angle_rad: float = 0.0) -> str:
    """One line for the event log: what goes wrong, for how long; a joint_stuck fault
    says the angle `angle_rad` [rad] it seized at."""
    k, d = fault.kind, f"for {fault.duration_s:g} s"
    if k == "imu_freeze":
        return f"imu_freeze: the IMU repeats its last reading {d}"
    if k == "imu_dropout":
        return f"imu_dropout: no IMU reading {d} (the last one is kept, with its age)"
    if k == "encoder_spike":
        how = (f" in single-cycle spikes at {fault.spike_rate_hz:g} Hz"
               if fault.spike_rate_hz is not None else "")
        return f"encoder_spike: {fault.joint} reads {fault.offset_deg:+g} deg off{how} {d}"
    if k == "joint_weak":
        return (f"joint_weak: {fault.joint} drive at {100 * fault.torque_scale:g} % of its "
                f"torque limit {d}")
    if k == "actuator_saturation":
        return (f"actuator_saturation: every drive at {100 * fault.torque_scale:g} % of its "
                f"torque limit {d}")
    return f"joint_stuck: {fault.joint} seized at {degrees(angle_rad):.1f} deg {d}"


class FaultInjector:
    """Applies a scenario's faults to one simulation's observations and drives.

    `observe` corrupts an observation, `torques` stands in for `Drives.torques`; both
    first bring the faults to the current time (`tick`), once per control cycle.
    """

    def __init__(self, faults: Sequence[Fault], model: mujoco.MjModel, data: mujoco.MjData,
                 qadr: np.ndarray, dt_s: float, rng: np.random.Generator,
                 events: EventSink) -> None:
        """`qadr`: qpos addresses of the actuated joints; `dt_s` [s]: the control
        period; `rng`: draws the spikes; `events`: where start and end are logged."""
        self.faults = list(faults)
        self.events = events
        self._model, self._data, self._qadr, self._rng = model, data, qadr, rng
        self._joint = [INDEX[f.joint] if f.joint is not None else -1 for f in self.faults]
        self._lock = {i: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, lock_name(i))
                      for i, f in enumerate(self.faults) if f.kind == "joint_stuck"}
        # Probability of a spike in one cycle (None: the offset holds all window).
        self._spike_p = [f.spike_rate_hz * dt_s if f.spike_rate_hz is not None else None
                         for f in self.faults]
        # Window edges half a cycle early: MuJoCo's clock gathers rounding errors, and
        # this rounds each window to whole cycles (a 50 ms fault lasts 50 cycles).
        self._start_s = [f.t_s - dt_s / 2 for f in self.faults]
        self._end_s = [f.t_s + f.duration_s - dt_s / 2 for f in self.faults]
        self._active = [False] * len(self.faults)
        self._spikes = [0] * len(self.faults)
        self._t = -inf
        self._watch_imu = any(f.kind in IMU_FAULTS for f in self.faults)
        self._imu: tuple[np.ndarray, np.ndarray] | None = None
        self._imu_t = 0.0
        self._imu_held = self._dropout = False
        self._encoders: list[int] = []
        self._scaled = False
        self.q_offset = np.zeros(N_ACTUATED)
        """This cycle's encoder position errors [rad]."""
        self.torque_scale = np.ones(N_ACTUATED)
        """Factor on each drive's torque limit now [-]."""

    # -- time -----------------------------------------------------------------------

    def tick(self, t: float) -> None:
        """Bring the faults to time `t` [s]: windows that open or close, this cycle's
        spikes. Calls at the same `t` after the first do nothing."""
        if t == self._t:
            return
        self._t = t
        changed = False
        for i in range(len(self.faults)):
            on = self._start_s[i] <= t < self._end_s[i]
            if on != self._active[i]:
                self._active[i] = on
                changed = True
                if on:
                    self._start(i, t)
                else:
                    self._end(i, t)
        if changed:
            self._windows()
        if self._encoders:
            self._draw_encoders()

    def _start(self, i: int, t: float) -> None:
        f = self.faults[i]
        data: dict[str, object] = {"injected": True, "fault": f.kind, "index": i,
                                   "phase": "start"}
        q = 0.0
        if f.kind == "joint_stuck":
            # Seized where it is now: the constraint holds q = qpos0 + eq_data[0].
            a = self._qadr[self._joint[i]]
            q = float(self._data.qpos[a])
            self._model.eq_data[self._lock[i], 0] = q - self._model.qpos0[a]
            self._data.eq_active[self._lock[i]] = 1
            data["angle_rad"] = q
        self.events.emit(Event(t, "fault", f"injected fault {i}, {describe(f, q)}", data))

    def _end(self, i: int, t: float) -> None:
        f = self.faults[i]
        data: dict[str, object] = {"injected": True, "fault": f.kind, "index": i,
                                   "phase": "end"}
        if f.kind == "joint_stuck":
            self._data.eq_active[self._lock[i]] = 0
        if self._spike_p[i] is not None:
            data["spikes"] = self._spikes[i]
        self.events.emit(Event(t, "info", f"injected fault {i} ({f.kind}) ended", data))

    def _windows(self) -> None:
        """The combined effect of the faults active now."""
        on = [(i, f) for i, f in enumerate(self.faults) if self._active[i]]
        self._imu_held = any(f.kind in IMU_FAULTS for _, f in on)
        self._dropout = any(f.kind == "imu_dropout" for _, f in on)
        self._encoders = [i for i, f in on if f.kind == "encoder_spike"]
        if not self._encoders:
            self.q_offset[:] = 0.0
        s = self.torque_scale
        s[:] = 1.0
        for i, f in on:
            if f.kind == "joint_weak":
                s[self._joint[i]] *= f.torque_scale
            elif f.kind == "actuator_saturation":
                s *= f.torque_scale
        self._scaled = bool((s != 1.0).any())

    def _draw_encoders(self) -> None:
        off = self.q_offset
        off[:] = 0.0
        for i in self._encoders:
            p = self._spike_p[i]
            if p is not None:
                if self._rng.random() >= p:
                    continue
                self._spikes[i] += 1
            off[self._joint[i]] += radians(self.faults[i].offset_deg)

    # -- the hooks ------------------------------------------------------------------

    def observe(self, obs: Observation) -> None:
        """Corrupt this cycle's observation. Its arrays are replaced, never written
        into: they may be views of MuJoCo's sensor data, which the drives also read."""
        self.tick(obs.time_s)
        if self._imu_held:
            if self._imu is None:  # held from the very first reading: that one repeats
                self._keep_imu(obs)
            obs.imu_gyro_radps, obs.imu_accel_mps2 = self._imu
            # A freeze is reported as fresh: the driver cannot tell.
            obs.imu_age_s = obs.time_s - self._imu_t if self._dropout else 0.0
        elif self._watch_imu:
            self._keep_imu(obs)
        if self._encoders:
            obs.q = obs.q + self.q_offset

    def _keep_imu(self, obs: Observation) -> None:
        self._imu = (obs.imu_gyro_radps.copy(), obs.imu_accel_mps2.copy())
        self._imu_t = obs.time_s

    def torques(self, drives: Drives, cmd: Command, q: np.ndarray,
                dq: np.ndarray) -> np.ndarray:
        """`drives.torques(cmd, q, dq)` [N m] with the faulty encoders and the scaled
        torque limits."""
        self.tick(self._data.time)
        if self._encoders:
            q = q + self.q_offset
        return drives.torques(cmd, q, dq, self.torque_scale if self._scaled else None)
