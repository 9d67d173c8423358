"""Kneeling down from balanced standing (paper, Section 4.1.2, Experiment 5.3; Figures 8,
14, 15).

The robot falls forward onto its knee pads, the way the paper does it, in phases:

1. `lower`: the balance controller lowers the CoM to `lower_com_height_m` (its stance
   table: the CoM stays over the axle). This is what makes the landing soft: the fall
   that follows is uncontrolled in pitch, and its energy is the CoM height it loses,
   M g (h - P_CoM_z(beta)). From standing (h = 0.72 m) that is 0.48 m of drop, some
   240 J; from the squat it is 0.12 m, and the joints absorb most of that on the way.
2. `tip`: the wheels, now position-controlled against the calves, turn back by
   `tip_angle_rad` (paper, Experiment 5.3: "rotate backward by a small angle, so that
   the robot has a tendency to fall forward"; the jump of v_x in Figure 15).
3. `fall`: the wheels stop (held against the calves) and the joints move, along a
   minimum-jerk path, to the optimal kneeling posture of (27). The hips swing the torso
   back while the legs fold forward: the CoM stays near the axle while the calves turn
   down, and reaches the stable region (24) as the pads meet the ground. The fold is
   timed by the fall, closed on the estimated CoM and its rate: it runs at full speed
   while the capture point x + v_x sqrt(z / g) (where the falling pendulum is headed)
   is `go_capture_m` or more ahead of the axle, slows as it comes back and stops at
   `stall_capture_m`; it also slows as it runs ahead of the stage that the measured
   tilt says the fall has reached (`fold_tilt`), to a stop `fold_lead` ahead, and
   speeds up (`fold_catchup`) as it falls behind. A push against the fall
   thus holds the fold back, instead of swinging the torso back over a CoM that has
   stopped falling, or finishing the fold upright and dropping the folded robot onto
   its knees from high up. Should the capture point go `abort_capture_m` behind the
   axle early in the fold, the balance controller catches the robot and kneeling
   starts over from the lowering.
4. `land`: the leg joints (hip pitch and knee) turn soft just before touch-down, when
   the pads would reach the ground within `soften_s` at their estimated height (from
   the IMU attitude and the joint angles) and descent rate: the pads then meet the
   ground with the legs' inertia, not the whole body behind knees that sit at their
   joint limit (stiff, the impact is some 3.5 body weights). Should the pads stop
   short of the ground (a push against the fall), the legs turn stiff again where they
   are (`rearm_s`) until the fall brings the pads down again. Knee contact is detected
   from the same estimate; the damping then rises at once to catch the torso's swing,
   which would otherwise rock the robot off its knees, and the stiffness returns over
   `landing_s`. A landing hard enough to rock the robot back onto its wheels, the pads
   lifted, is caught by the wheels rolling back under it.
5. `kneeling`: the posture is held with the static torques on wheels and knee pads as
   feed-forward (the wheels catching a rock back as in `land`); `done` once the
   estimated CoM is still.

Started with the knee pads already on the ground (after `crawl_to_kneel`, or a run that
starts kneeling), it goes straight to `kneeling`. Everything runs on the `Observation`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from math import hypot, sqrt

import numpy as np

from wheelleg.control.balance import BalanceController
from wheelleg.control.estimator import IDX, Estimator
from wheelleg.control.events import Event, EventList, EventSink
from wheelleg.control.joint_hold import joint_gains
from wheelleg.control.posture import knee_clearance, support_feet
from wheelleg.control.time_law import min_jerk
from wheelleg.control.types import Command, Observation, OperatorCommand
from wheelleg.models.kneel import kneel_target
from wheelleg.robot.joints import INDEX, N_ACTUATED, WHEELS
from wheelleg.robot.params import GRAVITY_MPS2

PHASES = ("lower", "tip", "fall", "land", "kneeling")
"""The phases, in order."""


@dataclass(frozen=True)
class KneelConfig:
    """Tuning of the kneeling controller (assumed values, each with its reason)."""

    lower_com_height_m: float = 0.36
    """CoM height the balance controller lowers to first [m]: near its lowest stance
    (0.34 m, knees at their 135 degree limit), leaving the knees a little travel."""
    still_speed_mps: float = 0.02
    """The lowered robot is still when its estimated speed is below this [m/s] ..."""
    still_rate_radps: float = 0.02
    """... and its CoM tilt rate below this [rad/s]."""
    retry_wait_s: float = 1.0
    """After a fall that went back, the next tip waits at least this long [s]: whatever
    pushed the robot back is over, and the balance controller has it again."""
    retry_speed_mps: float = 0.05
    """After a fall that went back, the next tip waits only for the speed below this
    [m/s] ..."""
    retry_rate_radps: float = 0.05
    """... and the tilt rate below this [rad/s]: the balance controller has caught it."""
    tip_angle_rad: float = 0.15
    """Backward wheel turn that starts the forward fall [rad] (2 cm of rolling)."""
    tip_s: float = 0.25
    """Duration of that turn [s]."""
    fall_s: float = 0.5
    """Duration of the joint path to the kneeling posture at full speed [s]. This fast,
    the torso swings back while the legs fold, the CoM stays near the axle and the knee
    pads meet the ground at some 2 body weights (0.6 s: 2.4); slower leaves the torso
    forward and lets gravity speed up the fall (1.3 s: the CoM comes down at 0.5 m/s,
    and the robot rocks back off its knees)."""
    fold_tilt: tuple[tuple[float, float], ...] = field(
        default=((0.0, 0.0), (0.4, 0.035), (0.6, 0.073), (0.8, 0.14), (1.0, 0.234)),
        metadata={"tunable": False})
    """(progress of the fold [-], CoM tilt forward since the fall began [rad]) of an
    undisturbed fall (the `kneel` scenario's): the tilt grows slowly while the torso
    swings back, and fast once the legs are folded."""
    fold_lead: float = 0.15
    """How far ahead of the stage the tilt has reached the fold slows to a stop [-]: level
    with it the fold runs at full speed, ahead of it slower in proportion. An undisturbed
    fall lags its own stage by 0.02-0.04 and never slows; a slower one (a robot whose
    fall starts with its capture point at 12-15 mm, not 19) is held to its tilt, and one
    held back by a push waits for the body to fall, instead of finishing the fold upright
    (whence the folded robot would drop onto its knees from high up). Let run at full
    speed up to 0.15 ahead and stopped there, a slow fall finished the fold 0.1 ahead of
    its tilt: the legs went soft 0.45-0.6 s before the touch-down and the torso flopped
    forward over the hovering pads (21 of the `kneel` campaign's 200 robots went over
    their knees); stopped short at 0.05 ahead, the torso's swing halted and threw ten
    falls back over the axle, whose second tries hit the knees hard."""
    fold_catchup: float = 1.3
    """Speed of the fold, relative to full, once it lags the stage the tilt has reached by
    1.25 `fold_lead` (faster in proportion from a quarter of it) [-]: a fall faster than
    the fold (pushed from behind as the wheels turn back) would reach the knees before
    the torso has swung back, and hit them at up to 3.9 body weights. At 1.3 the hips
    peak at 7.8 rad/s, where the torque-speed line to 12 rad/s leaves them 35 % of their
    torque."""
    go_capture_m: float = 0.012
    """Capture point of the CoM ahead of the axle at which the fold runs at full speed
    [m]: an undisturbed fall starts with it at 16 mm and only gains."""
    stall_capture_m: float = 0.004
    """... and at which it stops [m]: a pendulum headed this close to the axle hovers
    over it."""
    abort_capture_m: float = 0.005
    """A capture point this far behind the axle means a fall going back [m]: up to
    `abort_fold_max` of the fold, the balance controller takes the robot back and
    kneeling starts again."""
    abort_fold_max: float = 0.7
    """Farthest into the fold a fall is given back to balance [-]: beyond it the knees are
    nearer the ground than the balanced stance. The scenario's push against the fall
    reaches the fold at 0.6-0.65 of it, and on a robot whose torso CoM lies 8 mm
    behind the nominal one it sends the fall back over the axle there (at 0.6 such a
    robot tipped backward, braked, into the safe mode)."""
    wheel_kp_nmprad: float = 300.0
    """Position gain of the wheels against the calves [N m/rad]."""
    wheel_kd_nmsprad: float = 6.0
    """Speed gain of the wheels [N m s/rad]."""
    contact_clearance_m: float = 0.004
    """Estimated knee pad height above the ground that counts as touching [m] (a few
    millimetres of tyre and pad compression)."""
    kneeling_clearance_m: float = 0.01
    """At start, pads this close to the ground mean the robot already kneels [m]."""
    soften_s: float = 0.25
    """The legs turn soft for the touch-down when the knee pads, at their estimated
    height and descent rate, would reach the ground within this [s]. Stiff until the
    touch-down, the pads hit the ground with the whole body behind them, 3.5 times the
    robot's weight; soft for longer, the torso flops forward onto its hands."""
    rearm_s: float = 0.5
    """Soft, the legs turn stiff again, holding the posture they have reached, when the
    pads at their estimated height and descent rate would not reach the ground within
    this [s]; they turn soft again by `soften_s`. The fold lowers the pads faster than
    the fall does, and a push against the fall can stop them a few centimetres up: on
    soft legs the torso then flops forward over them, and the robot went over its knees
    (37 of `push_during_kneel`'s 44 failures of 200 before this)."""
    descent_tau_s: float = 0.01
    """Time constant of the low-pass on the pads' estimated descent rate [s]."""
    landing_stiffness: float = 0.02
    """Factor on the leg joints' position gain for the touch-down [-]: 2 % leaves the
    legs limp but not loose."""
    landing_damping: float = 0.1
    """Factor on their speed gain [-]: a tenth, so that the hips pass little of the
    torso's momentum to the pads at once."""
    catch_s: float = 0.05
    """After touch-down, the damping rises to `catch_damping` within this [s]: the impact
    is over in 10 ms, the torso's swing onto the pads takes some 0.2 s."""
    catch_damping: float = 2.0
    """Factor on the leg joints' speed gain that catches the torso's swing [-]."""
    landing_s: float = 1.5
    """Time over which the gains return to normal after touchdown [s]: the torso sags
    onto the hips for some 0.3 s and comes back up with them."""
    still_com_speed_mps: float = 0.01
    """The kneeling robot has settled when its estimated CoM speed stays below this
    [m/s] ..."""
    still_s: float = 0.2
    """... for this long [s]."""
    fall_timeout_s: float = 3.0
    """No knee contact this long after the fall began is a fault [s]. A push against the
    fall can bring the CoM back over the axle, where it hovers before it goes on: on
    braked wheels it leaves the top like an inverted pendulum, in some
    sqrt(h / g) ln(theta_end / theta_0): a second from a milliradian at h = 0.36 m. In the
    `push_during_kneel` campaign such falls landed up to 2.1 s after they began; at
    1.5 s the fault sent them to the safe mode, whose damping let them drop. A fall
    tipping backward is caught at once, by the tilt."""
    overturned_com_fraction: float = field(default=0.5, metadata={"tunable": False})
    """Landed, an estimated CoM height below this fraction of the kneeling posture's
    (27) means the robot went over its knees onto its front [-]: on its pads the CoM
    stays within a few centimetres of the posture's 0.24 m; face down the estimate puts
    it at -0.24 m."""
    support_period: int = 5
    """Control cycles between two updates of the static feed-forward."""
    posture_tolerance_rad: float = 0.05
    """Started with the knees down, a posture whose joints are all this close to the
    kneeling posture's is held as it is [rad]; a farther one moves into it."""


class KneelController:
    """Balanced standing to kneeling; `step(observation, command) -> Command`.

    `phase` is one of `PHASES`; `done` once kneeling and still. `falling()` says the
    kneel went wrong (no knee contact in time, or the robot tipping backward), for the
    supervisor to stop.
    """

    def __init__(self, estimator: Estimator, balance: BalanceController,
                 config: KneelConfig | None = None, events: EventSink | None = None) -> None:
        self.estimator = estimator
        self.balance = balance
        self.params = params = estimator.dyn.params
        self.config = c = config or KneelConfig()
        b = balance.config
        if not b.h_min_m <= c.lower_com_height_m <= b.h_max_m:
            raise ValueError(f"lower_com_height_m {c.lower_com_height_m} m is outside the "
                             f"balanced stances {b.h_min_m}-{b.h_max_m} m")
        self.solution = kneel_target(params)
        """The kneeling posture of (27)."""
        self.q_kneel = np.asarray(self.solution.q_rad)
        self.kp, self.kd = joint_gains(params)
        self.kp[list(WHEELS)], self.kd[list(WHEELS)] = c.wheel_kp_nmprad, c.wheel_kd_nmsprad
        self.command = Command(kp=self.kp.copy(), kd=self.kd.copy())
        # What balance is asked while lowering, whatever the operator asks: stand still.
        self._lowering = OperatorCommand(com_height_m=c.lower_com_height_m)
        self._wheels = list(WHEELS)
        self._body = np.array([i for i in range(N_ACTUATED) if i not in WHEELS])
        self._legs = [INDEX[f"{s}_{j}"] for s in params.sides for j in ("hip_pitch", "knee")]
        self._on_wheels = support_feet("stand", params)
        self._kneeling = support_feet("kneel", params)
        self.events = EventList() if events is None else events
        self.phase = PHASES[0]
        self.done = False
        self.impact_com_velocity_mps: tuple[float, float] | None = None
        """Estimated CoM velocity (v_x, v_z) in Sigma_w at knee contact [m/s]."""
        self._t_phase = self._elapsed = 0.0
        self._fold = 0.0
        """Progress of the fold along the joint path [-], 0 to 1."""
        self._fall_tilt = 0.0
        """The CoM tilt when the fall began [rad]."""
        self._com_x_still = 0.0
        """The estimated CoM x over the axle when the tip began, balanced and still [m]."""
        self._clearance: float | None = None
        """The knee pads' estimated height in the last cycle [m]."""
        self._descent = 0.0
        """Their estimated descent rate, low-passed [m/s]."""
        self._soft = False
        """The legs are soft for the touch-down."""
        self._held: np.ndarray | None = None
        """The legs' posture held stiff after a touch-down that did not come [rad]."""
        self._retry = False
        """The lowering is another try, after a fall that went back."""
        self._q_start = self.q_kneel.copy()
        self._wheel_hold = np.zeros(2)
        self._cycle = 0
        self._still_since: float | None = None

    # -- state ----------------------------------------------------------------------

    def knee_clearance(self) -> float:
        """Estimated height of the lower knee pad above the ground [m] (call after the
        estimator's `update`): `posture.knee_clearance`."""
        return knee_clearance(self.estimator.dyn)

    @property
    def balancing(self) -> bool:
        """Lowering is balancing (the estimator predicts with the pendulum model)."""
        return self.phase == "lower"

    @property
    def needs_imu(self) -> bool:
        """Kneeling down stands on the IMU until the knees are down and still."""
        return self.phase != "kneeling"

    def falling(self) -> bool:
        """The kneel has failed: tipping backward while falling, no knee contact
        `fall_timeout_s` after the fall began, or, landed from the fall, gone over the
        knees or rocked back over the wheels (a posture reached by a motion, or the
        start's, is not judged so), which it says in an event."""
        x = self.estimator.x
        backward = x[IDX["theta_rad"]] < -self.balance.config.fall_theta_rad
        if self.phase in ("land", "kneeling") and self.impact_com_velocity_mps is not None:
            z, z_kneel = float(x[IDX["com_z_m"]]), self.solution.com_m[1]
            over = z < self.config.overturned_com_fraction * z_kneel
            # A hard landing can rock the robot back off its pads: behind the axle by the
            # balance's own fall tilt, nothing but the torso itself stops it.
            if over or backward:
                t = self._t_phase + self._elapsed
                where = "over the knees" if over else "back over the wheels"
                self.events.emit(Event(t, "info", f"kneel: {where}, CoM at z {z:.2f} m, tilt "
                                       f"{float(x[IDX['theta_rad']]):+.2f} rad (kneeling "
                                       f"{z_kneel:.2f} m)", {"phase": self.phase, "com_z_m": z}))
            return bool(over or backward)
        if self.phase not in ("tip", "fall"):
            return False
        late = self.phase == "fall" and self._elapsed > self.config.fall_timeout_s
        return bool(backward or late)

    def _enter(self, t: float, phase: str, message: str, **data) -> None:
        self.phase = phase
        self._t_phase = t
        self.events.emit(Event(t, "info", f"kneel: {message}", {"phase": phase, **data}))

    # -- the loop -------------------------------------------------------------------

    def start(self, observation: Observation) -> None:
        """Take over from balance, or hold on if the knees are already down: in the
        kneeling posture, or, from another posture (a stand-up that came back down),
        moving into it along the landing's joint path and gains."""
        self.estimator.update(observation)
        self.done = False
        self._retry = False
        self._still_since = None
        self._cycle = 0
        self.impact_com_velocity_mps = None
        t = observation.time_s
        # The balance controller lowers the robot now: its identification sway stops.
        self.balance.sway = False
        if self.knee_clearance() < self.config.kneeling_clearance_m:
            body = self._body
            away = np.abs(observation.q[body] - self.q_kneel[body]).max()
            if away <= self.config.posture_tolerance_rad:
                self._hold(observation, self.q_kneel)
                self._enter(t, "kneeling", "already kneeling, holding the posture")
            else:
                self._hold(observation, observation.q)
                self._t_fall = t
                self._enter(t, "land", f"knees down {np.degrees(away):.0f} deg from the "
                            "kneeling posture, moving into it")
        else:
            self._enter(t, "lower", f"lowering the CoM to {self.config.lower_com_height_m} m")

    def step(self, observation: Observation, command: OperatorCommand) -> Command:
        c = self.config
        t = observation.time_s
        x = self.estimator.update(observation)
        self._elapsed = t - self._t_phase
        if self.phase == "lower":
            return self._lower(observation, x)
        cmd = self.command
        self._cycle += 1
        if self._cycle % c.support_period == 1:
            feet = self._kneeling if self.phase in ("land", "kneeling") else self._on_wheels
            cmd.tau_ff[:] = self.estimator.dyn.support_torques(feet)[0]
            cmd.tau_ff[self._wheels] = 0.0
        if self.phase == "tip":
            s, ds, _ = min_jerk(self._elapsed / c.tip_s)
            cmd.q_ref[self._wheels] = self._wheel_hold - c.tip_angle_rad * s
            cmd.dq_ref[self._wheels] = -c.tip_angle_rad * ds / c.tip_s
            if self._elapsed >= c.tip_s:
                self._wheel_hold -= c.tip_angle_rad
                cmd.q_ref[self._wheels], cmd.dq_ref[self._wheels] = self._wheel_hold, 0.0
                self._enter(t, "fall", "wheels stopped, folding into the kneeling posture")
                self._fold = 0.0
                self._clearance, self._descent = None, 0.0
                self._soft, self._held = False, None
                self._fall_tilt = float(x[IDX["theta_rad"]])
            return cmd
        if self.phase == "fall" and self._fold < c.abort_fold_max \
                and self.capture_point(x) < -c.abort_capture_m:
            # Pushed back over the axle: the balance controller catches the robot, and
            # kneeling starts again from the lowering.
            self.balance.start(observation)
            self.balance.sway = False
            self._retry = True
            self._enter(t, "lower", "the fall heads back over the axle: balancing again "
                        "before another try", capture_m=self.capture_point(x),
                        fold=self._fold)
            return self._lower(observation, x)
        if self.phase in ("fall", "land"):
            self._fall(cmd, x, observation)
        if self.phase == "fall" and self.knee_clearance() < c.contact_clearance_m:
            v = (float(x[IDX["com_vx_mps"]]), float(x[IDX["com_vz_mps"]]))
            self.impact_com_velocity_mps = v
            self._enter(t, "land", f"knee contact, CoM at v_x {v[0]:+.2f} m/s, "
                        f"v_z {v[1]:+.2f} m/s", com_velocity_mps=v)
        if self.phase == "land":
            # Soft for the impact, then damped at once to catch the torso's swing, then
            # stiff again over `landing_s`.
            since = t - self._t_phase
            w, _, _ = min_jerk(since / c.landing_s)
            catch, _, _ = min_jerk(since / c.catch_s)
            damping = c.landing_damping + catch * (c.catch_damping - c.landing_damping)
            legs = self._legs
            cmd.kp[legs] = self.kp[legs] * (c.landing_stiffness + w * (1 - c.landing_stiffness))
            cmd.kd[legs] = self.kd[legs] * (damping + w * (1 - damping))
            if t - self._t_phase >= c.landing_s and self._fold >= 1.0:
                self._enter(t, "kneeling", "kneeling, holding the posture")
        if self.phase == "kneeling":
            cmd.q_ref[self._body], cmd.dq_ref[self._body] = self.q_kneel[self._body], 0.0
            self._settle(t, x)
        if self.phase in ("land", "kneeling"):
            self._rock_back(cmd, observation, x)
        return cmd

    def _rock_back(self, cmd: Command, observation: Observation, x: np.ndarray) -> None:
        """Landed and rocked back onto the wheels, the pads lifted: the wheels are asked
        for the axle speed that would put the capture point x + v_x T (T = sqrt(z / g),
        v_x counted against the axle) back where the kneeling posture's CoM (27) rests.
        A hard landing pivots the robot onto its pads, the wheels lifting; it swings back
        onto its wheels and lifts the pads, and on braked wheels it went on over them,
        its head to the floor behind (11 of 19 `push_during_kneel` failures of 200). On
        its wheels alone it is a wheeled pendulum again, and the axle moved back under
        it tips it forward onto its pads. The wheels' speed gain alone acts (their
        position reference follows them), so the torque grows with how far the capture
        point is short. On the pads, or pivoted onto them with the wheels lifted (the
        estimate then puts the pads below the ground), the wheels stay where they are."""
        c, wheels = self.config, self._wheels
        z = float(x[IDX["com_z_m"]])
        T = sqrt(max(z, 0.0) / GRAVITY_MPS2)
        capture = float(x[IDX["com_x_m"]]) + float(x[IDX["com_vx_mps"]]) * T
        short = self.solution.com_m[0] - capture
        if z > 0.0 and short > 0.0 and self.knee_clearance() > c.contact_clearance_m:
            self._wheel_hold = observation.q[wheels].copy()
            rate = observation.dq[wheels] - short / (T * self.params.geometry.wheel_radius)
        else:
            rate = 0.0
        cmd.q_ref[wheels], cmd.dq_ref[wheels] = self._wheel_hold, rate

    def capture_point(self, x: np.ndarray) -> float:
        """Where the falling CoM is headed, ahead of the axle [m]: the capture point
        x + v_x sqrt(z / g) of the pendulum, from the estimate `x`, x counted from where
        the estimate put the CoM when the tip began. Balanced and still, the true CoM is
        over the axle; what the estimate read there is the nominal model's own error (a
        torso CoM 8.7 mm forward read 5.7 mm behind the axle), which would otherwise
        shift the fold's stall and abort by as much as their 4-5 mm thresholds."""
        z = max(float(x[IDX["com_z_m"]]), 0.05)
        return (float(x[IDX["com_x_m"]]) - self._com_x_still
                + float(x[IDX["com_vx_mps"]]) * sqrt(z / GRAVITY_MPS2))

    def _fall(self, cmd: Command, x: np.ndarray, observation: Observation) -> None:
        """The fold along the joint path, timed by the fall, and the legs' impedance for
        the touch-down."""
        c, dt = self.config, self.balance.dt
        # The fold keeps to the stage the CoM's forward tilt has reached (an undisturbed
        # fall's tilt at each stage of the fold, `fold_tilt`): slower as it runs ahead,
        # faster as it falls behind; and it slows while the capture point says the fall
        # is not heading forward.
        tilt = float(x[IDX["theta_rad"]]) - self._fall_tilt
        stages, tilts = zip(*c.fold_tilt, strict=True)
        stage = float(np.interp(tilt, tilts, stages))
        go = (self.capture_point(x) - c.stall_capture_m) / (c.go_capture_m - c.stall_capture_m)
        # The fold's lead over the stage, in `fold_lead`s: full speed at 0, stopped at 1;
        # the catch-up ramps in from a lag of 0.25 to its full speed at 1.25.
        lead = (self._fold - stage) / c.fold_lead
        speed = min(max(1.0 - lead, 0.0), max(go, 0.0), 1.0)
        rate = (speed + (c.fold_catchup - 1.0) * min(max(-lead - 0.25, 0.0), 1.0)) / c.fall_s
        self._fold = min(self._fold + rate * dt, 1.0)
        # The joint path, min-jerk in the fold's progress, runs on through the landing.
        s, ds, _ = min_jerk(self._fold)
        delta = self.q_kneel[self._body] - self._q_start[self._body]
        cmd.q_ref[self._body] = self._q_start[self._body] + s * delta
        cmd.dq_ref[self._body] = ds * rate * delta
        # Just before touch-down the legs go soft, so that the pads meet the ground
        # with the legs' inertia, not the torso's (which the soft hips then catch).
        clearance = self.knee_clearance()
        descent = (self._clearance - clearance) / dt if self._clearance is not None else 0.0
        self._clearance = clearance
        self._descent += dt / c.descent_tau_s * (descent - self._descent)
        if self.phase != "fall":
            return
        legs, descent = self._legs, max(self._descent, 0.0)
        if not self._soft and clearance < c.soften_s * descent:
            self._soft = True
            cmd.kp[legs] = self.kp[legs] * c.landing_stiffness
            cmd.kd[legs] = self.kd[legs] * c.landing_damping
        elif self._soft and clearance > c.rearm_s * descent:
            # The touch-down did not come: stiff where the legs are, not back to the
            # fold's path, which would throw the torso forward.
            self._soft, self._held = False, observation.q[legs].copy()
            cmd.kp[legs], cmd.kd[legs] = self.kp[legs], self.kd[legs]
        if not self._soft and self._held is not None:
            cmd.q_ref[legs], cmd.dq_ref[legs] = self._held, 0.0

    def _lower(self, observation: Observation, x: np.ndarray) -> Command:
        c = self.config
        balance = self.balance
        cmd = balance.step(observation, self._lowering, follow_path=False)
        lowered = abs(balance.h_ref - c.lower_com_height_m) < 1e-9
        # Another try goes as soon as the balance controller has caught the robot.
        speed, rate = ((c.retry_speed_mps, c.retry_rate_radps) if self._retry
                       else (c.still_speed_mps, c.still_rate_radps))
        waited = not self._retry or self._elapsed >= c.retry_wait_s
        if lowered and waited and abs(x[IDX["v_mps"]]) < speed \
                and abs(x[IDX["theta_dot_radps"]]) < rate:
            self._hold(observation, cmd.q_ref)
            self._com_x_still = float(x[IDX["com_x_m"]])
            self._enter(observation.time_s, "tip", f"turning the wheels back by "
                        f"{c.tip_angle_rad:.2f} rad", com_x_still_m=self._com_x_still)
        return cmd

    def _hold(self, observation: Observation, q: np.ndarray) -> None:
        """Take the joints to position control at `q` [rad], the wheels where they are."""
        self._q_start = np.array(q, dtype=float)
        self._wheel_hold = observation.q[self._wheels].copy()
        cmd = self.command
        cmd.q_ref[:], cmd.dq_ref[:] = self._q_start, 0.0
        cmd.q_ref[self._wheels] = self._wheel_hold
        cmd.kp[:], cmd.kd[:] = self.kp, self.kd
        self._cycle = 0

    def _settle(self, t: float, x: np.ndarray) -> None:
        if self.done:
            return
        speed = hypot(x[IDX["com_vx_mps"]], x[IDX["com_vz_mps"]])
        if speed >= self.config.still_com_speed_mps:
            self._still_since = None
        elif self._still_since is None:
            self._still_since = t
        elif t - self._still_since >= self.config.still_s:
            self.done = True
            com = (float(x[IDX["com_x_m"]]), float(x[IDX["com_z_m"]]))
            self.events.emit(Event(t, "info", f"kneel: settled, CoM at x {com[0]:.3f} m, "
                                     f"z {com[1]:.3f} m", {"phase": "kneeling", "com_m": com}))
