"""The crawling controller (paper, Section 3.3.2): four wheels on the ground, no balance
control, only the motion.

- Drive wheels in speed control (kp = 0, kd > 0) tracking v_ref.
- Limb joints in position control holding the crawling posture (16)-(21) of the current
  torso height, which moves to the operator's H_torso at a bounded rate, with the
  posture's static support torques as feed-forward (the elbow's ball screw has little
  margin at the low end, Figure 4: without it the front would sag).
- Turning by hip roll for radii down to the minimum the geometry allows, (17)-(20);
  for tighter curves the hip roll stays at its limit and the wheels drive
  differentially (`plan_turn`). The wrist wheels are passive.
- With a path, the speed and the curvature come from the path follower on the robot's
  pose estimate (`control/pose.py`); without one, from the operator's v and yaw rate (or hip roll).

Everything runs on the `Observation`. The per-cycle work is table look-ups: the
validated postures of `crawl_posture` and their support torques are computed once, on
a grid of torso heights (and hip rolls for the torques), when the controller is built.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import inf

import numpy as np

from wheelleg.control.estimator import IDX, Estimator
from wheelleg.control.events import Event, EventList, EventSink
from wheelleg.control.joint_hold import joint_gains
from wheelleg.control.path_follower import CrawlPath, PathFollower
from wheelleg.control.posture import support_feet
from wheelleg.control.types import Command, Observation, OperatorCommand
from wheelleg.models.crawl_kinematics import (
    CRAWL_TORSO_PITCH_RAD,
    RANGE_TOL_RAD,
    crawl_posture,
    max_turn_hip_roll,
    min_turn_radius,
    plan_turn,
    reach,
    torso_height,
    turn_radius,
    wheel_speeds_for_turn,
)
from wheelleg.models.reachability import Unreachable
from wheelleg.robot.dynamics import Dynamics
from wheelleg.robot.joints import INDEX, N_ACTUATED, WHEELS
from wheelleg.robot.params import SIDE_SIGN, RobotParams
from wheelleg.robot.rotations import pitch_quat

HEIGHT_STEP_M = 0.001
"""Grid of the posture table [m]."""
COARSE_HEIGHT_STEP_M = 0.005
"""Grid in torso height of the feed-forward and turn tables [m] (both smooth in it)."""
FF_ROLL_POINTS = 9
"""Hip rolls of the feed-forward table, over the whole range."""
TURN_POINTS = 41
"""Curvatures of the turn table, over +-1 / `CrawlConfig.min_radius_m` (odd: zero is one
of them)."""
HEIGHT_TOL_M = 1e-6
"""Slack on the reach [m] so that a commanded H_min or H_max is accepted."""


@dataclass(frozen=True)
class CrawlConfig:
    """Tuning of the crawling controller (assumed values, each with its reason)."""

    height_rate_mps: float = 0.05
    """Fastest change of the torso height [m/s] (assumed: the elbows then turn at most
    0.15 rad/s and the hips 0.7 rad/s near the top of the reach, slow next to the drives'
    8-12 rad/s, so the posture stays quasi-static and the feed-forward holds)."""
    accel_mps2: float = 0.5
    """Bound on the change of the speed reference [m/s^2] (assumed: well inside the grip of
    four wheels, and the pitch of the long body stays quiet)."""
    hip_roll_rate_radps: float = 0.5
    """Fastest change of the turning hip roll [rad/s] (assumed: the drive wheels are
    dragged sideways as the legs swing; slowly enough that they roll into it)."""
    turn_min_speed_mps: float = 0.02
    """Below this speed a yaw-rate command is not turned into a curvature [m/s]: with the
    wrist wheels passive the crawling robot cannot turn on the spot."""
    min_radius_m: float = 2.0
    """Tightest turn radius commanded with the differential drive [m]. The wrist wheels
    carry 55-60 % of the weight and grip sideways (friction 1): skidding them round needs
    some 250 N m of yaw moment, the drive wheels' grip (about 110 N each) gives 40 N m. So
    the differential drive only adds a few per cent to the yaw rate of hip roll alone
    (measured at H = 0.35 m and 0.3 m/s, asking for 1.5 m: 3.18 m instead of 3.21 m, and
    3.09 m with five times the wheel gain); asked for more, the drive wheels just slip, and
    so does the odometry."""
    wheel_kd_nmsprad: float = 8.0
    """Speed-control gain of the drive wheels [N m s/rad] (assumed: a 0.05 s time constant
    for the 55 kg robot on 0.127 m wheels)."""


@dataclass(frozen=True)
class CrawlTables:
    """The crawling model tabulated for one robot: postures (16)-(21), their static
    support torques, and the hip roll of `plan_turn`, so that a cycle only looks up."""

    heights_m: np.ndarray
    """Torso heights of the posture grid [m], (n,)."""
    q_rad: np.ndarray
    """`crawl_posture` joint angles at each height, no hip roll [rad], (n, 14)."""
    limb_angles_rad: np.ndarray
    """Its alpha2 and beta2 [rad], (n, 2)."""
    roll_gain: np.ndarray
    """d q / d beta1 [-], (14,): the hip rolls' share of a turn (joint angles are
    affine in beta1)."""
    coarse_heights_m: np.ndarray
    """Heights of the feed-forward and turn grids [m], (nh,)."""
    ff_rolls_rad: np.ndarray
    """Hip rolls of the feed-forward grid [rad], (nb,)."""
    tau_ff_nm: np.ndarray
    """Static support torques on the four wheels [N m], (nh, nb, 14); the drive wheels'
    entries are zero (they are speed-controlled)."""
    curvatures_per_m: np.ndarray
    """Curvatures of the turn grid [1/m], (nk,), + turning left."""
    turn_roll_rad: np.ndarray
    """Hip roll beta1 of `plan_turn` for each height and curvature [rad], (nh, nk)."""
    min_radius_m: np.ndarray
    """Tightest hip-roll turn (17) at each height [m], (nh,)."""

    @classmethod
    def build(cls, params: RobotParams, dynamics: Dynamics, min_radius_m: float) -> CrawlTables:
        h_min, h_max = reach(params)
        heights = np.linspace(h_min, h_max, round((h_max - h_min) / HEIGHT_STEP_M) + 1)
        postures = [crawl_posture(float(h), params) for h in heights]
        q = np.array([p.q_rad for p in postures])
        limbs = np.array([(p.alpha2_rad, p.beta2_rad) for p in postures])
        b_max = max_turn_hip_roll(params)
        roll_gain = (np.asarray(crawl_posture(h_min, params, beta1=b_max).q_rad) - q[0]) / b_max
        coarse = np.linspace(h_min, h_max, round((h_max - h_min) / COARSE_HEIGHT_STEP_M) + 1)
        rolls = np.linspace(-b_max, b_max, FF_ROLL_POINTS)
        kappas = np.linspace(-1.0 / min_radius_m, 1.0 / min_radius_m, TURN_POINTS)
        feet = support_feet("crawl", params)
        quat = pitch_quat(CRAWL_TORSO_PITCH_RAD)
        tau = np.zeros((len(coarse), len(rolls), N_ACTUATED))
        beta = np.zeros((len(coarse), len(kappas)))
        r_min = np.zeros(len(coarse))
        for i, h in enumerate(coarse):
            posture = crawl_posture(float(h), params)
            for j, b in enumerate(rolls):
                dynamics.update(quat, np.asarray(posture.q_rad) + roll_gain * b)
                tau[i, j] = dynamics.support_torques(feet)[0]
            # Left and right turns mirror each other: plan the left ones only.
            left = [plan_turn(1.0, 1.0 / k if k else inf, posture, params).beta1_rad
                    for k in kappas[TURN_POINTS // 2:]]
            beta[i] = np.concatenate((-np.asarray(left[:0:-1]), left))
            r_min[i] = min_turn_radius(posture.alpha2_rad, posture.beta2_rad, params)
        tau[:, :, list(WHEELS)] = 0.0
        return cls(heights, q, limbs, roll_gain, coarse, rolls, tau, kappas, beta, r_min)


_TABLES: dict[tuple[RobotParams, float], CrawlTables] = {}


def crawl_tables(params: RobotParams, dynamics: Dynamics, min_radius_m: float) -> CrawlTables:
    """The tables of `params` for turns down to `min_radius_m` [m], built once per
    process (a few tenths of a second)."""
    key = (params, min_radius_m)
    if key not in _TABLES:
        _TABLES[key] = CrawlTables.build(params, dynamics, min_radius_m)
    return _TABLES[key]


class _Grid:
    """A uniform grid x0 + k dx, k < n: cell index and weight of a point, clamped."""

    def __init__(self, x: np.ndarray) -> None:
        self.x0, self.dx, self.n = float(x[0]), float(x[1] - x[0]), len(x)

    def cell(self, x: float) -> tuple[int, float]:
        u = min(max((x - self.x0) / self.dx, 0.0), self.n - 1.0)
        i = min(int(u), self.n - 2)
        return i, u - i


def _toward(x: float, target: float, step: float) -> float:
    """`x` moved toward `target` by at most `step`."""
    return min(max(target, x - step), x + step)


class CrawlController:
    """`step(observation, command) -> Command` while crawling; refusals go to `events`.

    `path`: the operator's path (points on the map, speed) to follow from the
    estimator's pose; None to drive from the operator's v and yaw rate, or hip roll.
    """

    def __init__(self, estimator: Estimator, path: CrawlPath | None = None,
                 events: EventSink | None = None, config: CrawlConfig | None = None) -> None:
        self.estimator = estimator
        self.params = params = estimator.params
        self.config = c = config or CrawlConfig()
        t = self.tables = crawl_tables(params, estimator.dyn, c.min_radius_m)
        self.h_min_m, self.h_max_m = float(t.heights_m[0]), float(t.heights_m[-1])
        self.beta_max_rad = max_turn_hip_roll(params)
        self._fine, self._coarse = _Grid(t.heights_m), _Grid(t.coarse_heights_m)
        self._rolls, self._kappas = _Grid(t.ff_rolls_rad), _Grid(t.curvatures_per_m)
        self.events = EventList() if events is None else events
        self.follower = None if path is None else PathFollower(path.points_m, path.speed_mps)
        self._wrists = tuple(f"{s}_wrist_wheel" for s in params.sides)
        self.command = Command()
        kp, kd = joint_gains(params)
        kd[list(WHEELS)] = c.wheel_kd_nmsprad
        self.command.kp, self.command.kd = kp, kd
        self._wheels = list(WHEELS)
        self._shoulder = [INDEX[f"{s}_shoulder_pitch"] for s in params.sides]
        self._hip = [INDEX[f"{s}_hip_pitch"] for s in params.sides]
        self._roll = [(INDEX[f"{s}_hip_roll"], SIDE_SIGN[s]) for s in params.sides]
        self._started = False
        self._following = False
        self._t = 0.0
        self.height_target_m = 0.0
        """Accepted torso height the posture moves to [m]."""
        self.height_m = 0.0
        """Torso height of the posture held now (rate-limited) [m]."""
        self.hip_roll_rad = 0.0
        """Turning hip roll beta1 held now (rate-limited) [rad]."""
        self.v_ref_mps = 0.0
        """Speed reference of the drive wheels' midpoint, acceleration-limited [m/s]."""
        self.turn_radius_m = inf
        """Signed radius being driven (+ left, inf straight) [m]."""
        self.differential = False
        """The curve is tighter than hip roll allows: the wheels drive differentially."""
        self._refusing = {"torso_height_m": False, "hip_roll_rad": False}

    # -- set-up -----------------------------------------------------------------------

    def start(self, observation: Observation) -> None:
        """Take over from the current posture: its torso height (16) from the measured
        upper arm and thigh angles, its hip roll. Where it is on the map is the
        estimator's pose, carried through the modes before."""
        q = observation.q
        alpha2 = -float(np.mean(q[self._shoulder]))
        beta2 = -float(np.mean(q[self._hip]))
        h = float(np.mean(torso_height(alpha2, beta2, self.params)))
        self.height_m = self.height_target_m = min(max(h, self.h_min_m), self.h_max_m)
        beta = float(np.mean([sign * q[i] for i, sign in self._roll]))
        self.hip_roll_rad = min(max(beta, -self.beta_max_rad), self.beta_max_rad)
        self.v_ref_mps = 0.0
        self.command.q_ref[:] = self._posture_q()
        self.command.dq_ref[:] = 0.0
        self._t = observation.time_s
        self._started = True

    # -- the operator's setpoints -------------------------------------------------------

    def _refuse(self, t: float, key: str, value: float, reason: str, kept: str) -> None:
        """Log a refusal, once for a run of refused commands."""
        if not self._refusing[key]:
            self.events.emit(Event(t, "refused", f"{key} = {value:.3f} refused: {reason}; "
                                     f"keeping {kept}",
                                     {"request": key, "value": value, "reason": reason}))
        self._refusing[key] = True

    def _set_height(self, t: float, h: float | None) -> None:
        if h is None:
            return
        if self.h_min_m - HEIGHT_TOL_M <= h <= self.h_max_m + HEIGHT_TOL_M:
            self.height_target_m = min(max(h, self.h_min_m), self.h_max_m)
            self._refusing["torso_height_m"] = False
            return
        if self._refusing["torso_height_m"]:
            return
        try:
            crawl_posture(h, self.params)
            reason = f"outside the reach [{self.h_min_m:.3f}, {self.h_max_m:.3f}] m"
        except Unreachable as e:
            reason = str(e)
        self._refuse(t, "torso_height_m", h, reason, f"H_torso = {self.height_target_m:.3f} m")

    def _operator_hip_roll(self, t: float, beta: float) -> float | None:
        """The operator's hip roll if the joints can take it, else None (refused)."""
        if abs(beta) <= self.beta_max_rad + RANGE_TOL_RAD:
            self._refusing["hip_roll_rad"] = False
            return beta
        self._refuse(t, "hip_roll_rad", beta, f"|beta1| must be at most "
                     f"{self.beta_max_rad:.3f} rad (Table 1's adduction limit)",
                     "steering by the path or the yaw rate")
        return None

    # -- the cycle --------------------------------------------------------------------

    def _posture_q(self) -> np.ndarray:
        t = self.tables
        i, w = self._fine.cell(self.height_m)
        return t.q_rad[i] + w * (t.q_rad[i + 1] - t.q_rad[i]) + t.roll_gain * self.hip_roll_rad

    def _tau_ff(self, out: np.ndarray) -> None:
        """The static support torques at the held height and hip roll, bilinear in the
        feed-forward grid, into `out` [N m]."""
        i, u = self._coarse.cell(self.height_m)
        j, w = self._rolls.cell(self.hip_roll_rad)
        a, b = 1.0 - u, 1.0 - w
        corners = self.tables.tau_ff_nm[i:i + 2, j:j + 2].reshape(4, N_ACTUATED)
        np.dot((a * b, a * w, u * b, u * w), corners, out=out)

    def _turn(self, kappa: float) -> tuple[float, bool]:
        """Hip roll [rad] of `plan_turn` for curvature `kappa` [1/m] at the held height,
        and whether the curve is tighter than hip roll allows."""
        t = self.tables
        i, u = self._coarse.cell(self.height_m)
        j, w = self._kappas.cell(kappa)
        beta = t.turn_roll_rad
        lo = beta[i, j] + w * (beta[i, j + 1] - beta[i, j])
        hi = beta[i + 1, j] + w * (beta[i + 1, j + 1] - beta[i + 1, j])
        r_min = t.min_radius_m[i] + u * (t.min_radius_m[i + 1] - t.min_radius_m[i])
        return lo + u * (hi - lo), abs(kappa) * r_min > 1.0

    def _motion(self, obs: Observation, command: OperatorCommand) -> tuple[float, float]:
        """Speed [m/s] and curvature [1/m] asked for, by the path or the operator."""
        if self.follower is not None:
            # The followed point is the wrist wheels' axle midpoint: the unsteered axle.
            est = self.estimator
            if not est.calibrated:
                return 0.0, 0.0  # standing still while the gyro's bias is learnt
            if not self._following:
                self._following = True
                self.events.emit(Event(obs.time_s, "info", "crawl: following the path "
                                         f"({self.follower.length_m:.1f} m) from the pose "
                                         "estimate", {"path_length_m": self.follower.length_m}))
            x, y = est.on_map(self._wrists)
            v, kappa = self.follower.command(x, y, est.x[IDX["heading_rad"]])
        else:
            v = command.v_mps
            kappa = command.yaw_rate_radps / v if abs(v) >= self.config.turn_min_speed_mps else 0.0
        if command.speed_limit_mps is not None:
            v = min(v, command.speed_limit_mps)
        limit = 1.0 / self.config.min_radius_m
        return v, min(max(kappa, -limit), limit)

    def step(self, observation: Observation, command: OperatorCommand) -> Command:
        if not self._started:
            self.start(observation)
        t = observation.time_s
        dt = max(t - self._t, 0.0)
        self._t = t
        self.estimator.update(observation)
        self._set_height(t, command.torso_height_m)
        c = self.config
        self.height_m = _toward(self.height_m, self.height_target_m, c.height_rate_mps * dt)
        v, kappa = self._motion(observation, command)
        self.v_ref_mps = _toward(self.v_ref_mps, v, self.config.accel_mps2 * dt)
        beta = None if command.hip_roll_rad is None else \
            self._operator_hip_roll(t, command.hip_roll_rad)
        if beta is None:
            beta, self.differential = self._turn(kappa)
            radius = 1.0 / kappa if kappa else inf
        else:
            i, w = self._fine.cell(self.height_m)
            alpha2, beta2 = self.tables.limb_angles_rad[i + round(w)]
            radius = turn_radius(beta, alpha2, beta2, self.params)
            self.differential = False
        self.turn_radius_m = radius
        self.hip_roll_rad = _toward(self.hip_roll_rad, beta, self.config.hip_roll_rate_radps * dt)
        cmd = self.command
        q_ref = self._posture_q()
        if dt > 0.0:
            np.subtract(q_ref, cmd.q_ref, out=cmd.dq_ref)
            cmd.dq_ref /= dt
        cmd.q_ref[:] = q_ref
        self._tau_ff(cmd.tau_ff)
        # The wheels follow the turn of the hip roll held now, not of its target.
        cmd.dq_ref[self._wheels] = wheel_speeds_for_turn(self.v_ref_mps, radius, self.params,
                                                         self.hip_roll_rad)
        cmd.q_ref[self._wheels] = 0.0
        return cmd
