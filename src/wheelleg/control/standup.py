"""Standing recovery: from kneeling back to balanced standing (paper, Section 4.2,
equations (28)-(33); Experiment 5.4, Figures 9, 17, 18).

Two stages, as in the paper, then the hand-over:

1. `lean` (`standup_lean`): the upper body swings back along a planned CoM trajectory
   mapped to the hips through the CoM Jacobian (29), wheels braked, until the knees
   leave the ground (told by the knee pads' estimated clearance and the ankle force
   sensors).
2. `catch` (`standup_catch`): every cycle the state of (28) is predicted over the loop's
   delay (observation and command latency) from the estimate and the torques sent since
   (`standup_prediction`), then the CoM deviation from the mechanical median position
   one cycle ahead of that, the posture plan re-planned,
   and the QP (30)-(31) on the underactuated model (28) solved by quadprog for the hips'
   and hub motors' torques; the posture rises into the balance mode's lowest stance.
3. The hand-over: once the plan has arrived and the predicted CoM deviation, the CoM's
   velocity and the CoM tilt rate have stayed inside their thresholds for `dwell_s`,
   `done` is set and the supervisor hands over to the balance mode, which raises the CoM
   to the requested height.

A stand-up that fails says why in `failure` and leaves the robot to the supervisor:
no lift-off in time, the knees coming back down, the QP failing too long, or no
hand-over in time return the robot to a safe kneel; a fall (`falling`) goes to the safe
mode. Everything runs on the estimate and the sensors; nothing reads ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from wheelleg.control.balance import BalanceController
from wheelleg.control.estimator import IDX, Estimator
from wheelleg.control.events import Event, EventList, EventSink
from wheelleg.control.posture import balanced_stance, knee_clearance
from wheelleg.control.standup_catch import Catch, CatchConfig
from wheelleg.control.standup_lean import Lean, LeanConfig
from wheelleg.control.standup_prediction import StandupPredictor
from wheelleg.control.types import Command, Observation, OperatorCommand
from wheelleg.models.double_pendulum import DoublePendulum
from wheelleg.models.kneel import kneel_target
from wheelleg.robot.dynamics import Dynamics
from wheelleg.robot.joints import INDEX
from wheelleg.robot.rotations import pitch_quat

PHASES = ("lean", "catch", "balanced", "failed")
"""The phases, in order; `failed` ends a stand-up that did not make it."""


@dataclass(frozen=True)
class HandoverConfig:
    """When stage two hands over to the balance mode (the paper: "the predicted deviation
    of the centroid position from the mechanical median position is small enough to be
    within a certain threshold range")."""

    com_x_m: float = 0.004
    """|P_CoM_x| predicted over the delay and one cycle ahead [m]: under the 5 mm the
    balance mode holds once balancing (Figures 18, 20), less what the estimate may be
    off."""
    vx_mps: float = 0.02
    """|v_x| of the CoM in Sigma_w, predicted over the delay [m/s]: under the 0.03 m/s
    of Figure 20."""
    pitch_rate_radps: float = 0.06
    """|omega| of (32), the whole robot's angular velocity about the wheel contact
    [rad/s]: 0.02 m/s of CoM speed at the stance's 0.34 m. It is nil exactly when the
    links turn in (33)'s ratio omega2 = -k omega1, k = I1 / I2 (the paper's "angular
    velocity of the system as small as possible")."""
    dwell_s: float = 0.1
    """All three must hold this long [s]: a CoM passing through the median at speed is
    not at rest there."""


@dataclass(frozen=True)
class StandupConfig:
    """Tuning of the stand-up (assumed values, each with its reason)."""

    lean: LeanConfig = field(default_factory=LeanConfig)
    """Stage one, the lean back until the knees leave the ground."""
    catch: CatchConfig = field(default_factory=CatchConfig)
    """Stage two, the QP (30)-(31) to the mechanical median."""
    handover: HandoverConfig = field(default_factory=HandoverConfig)
    """When stage two hands over to the balance mode."""
    target_height_m: float = 0.72
    """CoM height the balance mode rises to after the hand-over when the operator has
    asked for none [m] (Figure 20's end)."""
    recontact_clearance_m: float = 0.002
    """Estimated knee pad clearance, after lift-off, that counts as the knees back down
    [m]."""
    recontact_grace_s: float = 0.05
    """Time after lift-off before re-contact is watched [s]: the pads leave the ground
    over the first few milliseconds."""
    fall_theta_rad: float = 0.6
    """CoM tilt beyond which stage two is a fall [rad] (the balance mode's)."""
    qp_failures_max: int = 50
    """Consecutive failed QP solves (each falling back to the unconstrained law) that
    end the stand-up [-]: 50 ms."""
    handover_timeout_s: float = 3.0
    """No hand-over this long after the posture plan's nominal end (`posture_s` after the
    lift-off) is a failed stand-up [s], whether or not the plan got there: a plan held
    back by a CoM that cannot be brought to the median (a weak hip drive) waits for
    ever."""


class StandupController:
    """Kneeling to balanced standing; `step(observation, command) -> Command`.

    `phase` is one of `PHASES`; `done` once it may hand over to balance; `failure` the
    reason when it failed (the robot is then kneeling, or on its knees again);
    `falling()` when it fell.
    """

    def __init__(self, estimator: Estimator, balance: BalanceController,
                 config: StandupConfig | None = None, dt_s: float = 0.001,
                 events: EventSink | None = None) -> None:
        self.estimator = estimator
        self.balance = balance
        self.config = c = config or StandupConfig()
        params = estimator.dyn.params
        kneel = kneel_target(params)
        self.q_kneel = np.asarray(kneel.q_rad)
        b = balance.config
        if not b.h_min_m <= c.target_height_m <= b.h_max_m:
            raise ValueError(f"target_height_m {c.target_height_m} m is outside the balanced "
                             f"stances {b.h_min_m}-{b.h_max_m} m")
        # The model of (28) for the kneeling knees and arms: both stages hold them.
        dyn = Dynamics(params)
        dyn.update(pitch_quat(kneel.torso_pitch_rad), self.q_kneel)
        self.model, _ = DoublePendulum.from_dynamics(dyn)
        stance = balanced_stance(b.h_min_m, dyn)
        hips = [INDEX[f"{s}_hip_pitch"] for s in params.sides]
        lo, hi = next(j.range_rad for j in params.joints if j.name == "left_hip_pitch")
        margin = c.lean.hip_margin_rad
        self.lean = Lean(estimator, self.q_kneel, c.lean, dt_s)
        self.catch = Catch(estimator, self.model, self.q_kneel, float(stance[hips[0]]),
                           (lo + margin, hi - margin), c.catch, dt_s)
        self.dt = dt_s
        self.predictor = StandupPredictor(params, 0, dt_s)
        """(28)'s state over the delay; rebuilt at `start` with the estimator's delay."""
        self.events = EventList() if events is None else events
        self.phase = PHASES[0]
        self.done = False
        self.failure: str | None = None
        self.target_height_m = c.target_height_m
        self._t_phase = 0.0
        self._ok_since: float | None = None
        self._failed_run = 0
        self._fell = False

    needs_imu = True
    """Both stages stand on the IMU's attitude and rates."""

    def _enter(self, t: float, phase: str, message: str, kind: str = "info", **data) -> None:
        self.phase = phase
        self._t_phase = t
        self.events.emit(Event(t, kind, f"standup: {message}", {"phase": phase, **data}))

    def _state(self, x: np.ndarray | None = None) -> dict[str, float]:
        """The estimate's CoM figures for the log (`x`: stage two's prediction)."""
        x = self.estimator.x if x is None else x
        return {"com_x_m": float(x[IDX["com_x_m"]]), "com_z_m": float(x[IDX["com_z_m"]]),
                "vx_mps": float(x[IDX["com_vx_mps"]]),
                "pitch_rate_radps": float(x[IDX["theta_dot_radps"]])}

    def accept(self, command: OperatorCommand, ready: bool = True) -> str | None:
        """Why a `stand` asked with `command` cannot go ahead (None: it can, and the
        balance mode will rise to the command's CoM height, or `target_height_m` without
        one): a height outside the balanced stances; with `ready`, the knees not down
        (call after the estimator's `update`). `ready` False: the request goes through
        kneeling first, and the knees are checked when it gets there."""
        b = self.balance.config
        h = self.config.target_height_m if command.com_height_m is None \
            else command.com_height_m
        if not b.h_min_m <= h <= b.h_max_m:
            return (f"CoM height {h:.3f} m out of reach: balanced stances span "
                    f"{b.h_min_m:.3f}-{b.h_max_m:.3f} m")
        clearance = knee_clearance(self.estimator.dyn)
        if ready and clearance > self.config.lean.lift_clearance_m:
            return f"the knees are not down ({1e3 * clearance:.0f} mm up)"
        self.target_height_m = h
        return None

    def start(self, observation: Observation) -> None:
        """Begin stage one from kneeling."""
        self.estimator.update(observation)
        self.done = False
        self.failure = None
        self._ok_since = None
        self._failed_run = 0
        self._fell = False
        cycles = self.estimator.predictor.cycles if self.estimator.predictor else 0
        self.predictor = StandupPredictor(self.estimator.params, cycles, self.dt)
        self.lean.start(observation)
        s = self._state()
        self._enter(observation.time_s, "lean", f"leaning back from CoM x {s['com_x_m']:.3f} m, "
                    f"target height {self.target_height_m:.2f} m", **s)

    def falling(self) -> bool:
        """Stage two has lost the robot: the CoM tilt is past `fall_theta_rad`."""
        return self._fell

    def step(self, observation: Observation, command: OperatorCommand) -> Command:
        cmd = self._step(observation)
        self.predictor.sent(cmd)
        return cmd

    def _step(self, observation: Observation) -> Command:
        t = observation.time_s
        self.estimator.update(observation)
        if self.phase == "lean":
            cmd = self.lean.step(observation)
            if self.lean.lifted:
                self.catch.start(observation, self.predictor)
                s = self._state()
                self._enter(t, "catch", f"knees up at CoM x {s['com_x_m']:.3f} m, v_x "
                            f"{s['vx_mps']:+.2f} m/s, tilt rate {s['pitch_rate_radps']:+.2f} "
                            "rad/s", **s)
                return self.catch.step(observation)
            if self.lean.timed_out:
                self._fail(t, "no lift-off: the knees stayed down")
            return cmd
        if self.phase == "catch":
            cmd = self.catch.step(observation)
            self._watch(t)
            return cmd
        return self.catch.command if self.phase == "balanced" else self.lean.command

    def _fail(self, t: float, why: str) -> None:
        self.failure = why
        self._summary(t)
        self._enter(t, "failed", f"failed: {why}", kind="warning")

    def _summary(self, t: float) -> None:
        """The QP's solve times and failures, for the run log."""
        solves = np.asarray(self.catch.solve_us)
        if solves.size == 0:
            return
        self.events.emit(Event(t, "info", f"standup: {solves.size} QP solves, p50 "
                                 f"{np.percentile(solves, 50):.0f} us, p99 "
                                 f"{np.percentile(solves, 99):.0f} us, "
                                 f"{self.catch.failed_solves} failed",
                                 {"qp_solves": int(solves.size),
                                  "qp_solve_us": {"p50": float(np.percentile(solves, 50)),
                                                  "p99": float(np.percentile(solves, 99)),
                                                  "max": float(solves.max())},
                                  "qp_failed": self.catch.failed_solves}))

    def _watch(self, t: float) -> None:
        """Stage two's checks: a fall, the knees back down, the QP, the hand-over, on the
        estimate predicted over the delay (the knees' clearance as read)."""
        c = self.config
        catch = self.catch
        x = catch.x
        if abs(x[IDX["theta_rad"]]) > c.fall_theta_rad:
            self._fell = True
            self._summary(t)
            return
        if catch.fell_back:
            if self._failed_run == 0:
                self.events.emit(Event(t, "warning", f"standup: QP failed ({catch.last_failure}),"
                                         " falling back to the unbounded law",
                                         {"phase": "catch", "message": catch.last_failure}))
            self._failed_run += 1
            if self._failed_run > c.qp_failures_max:
                self._fail(t, f"the QP failed {self._failed_run} cycles in a row")
                return
        else:
            self._failed_run = 0
        if t - self._t_phase > c.recontact_grace_s \
                and knee_clearance(self.estimator.dyn) < c.recontact_clearance_m:
            self._fail(t, "the knees came back down")
            return
        h = c.handover
        inside = (catch.plan.done and abs(catch.com_deviation_m()) <= h.com_x_m
                  and abs(x[IDX["com_vx_mps"]]) <= h.vx_mps
                  and abs(catch.spin_radps) <= h.pitch_rate_radps)
        if not inside:
            self._ok_since = None
        elif self._ok_since is None:
            self._ok_since = t
        elif t - self._ok_since >= h.dwell_s:
            self.done = True
            self.balance.rise_to(self.target_height_m)
            self._summary(t)
            s = self._state(x)
            self._enter(t, "balanced", f"at the mechanical median: CoM x {s['com_x_m']:+.4f} m, "
                        f"v_x {s['vx_mps']:+.3f} m/s, tilt rate {s['pitch_rate_radps']:+.3f} "
                        f"rad/s; handing over to balance", **s)
            return
        if t - self._t_phase > c.catch.posture_s + c.handover_timeout_s:
            self._fail(t, "no hand-over: the CoM did not settle at the median")
