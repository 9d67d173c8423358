"""Upright balanced moving on two wheels (paper, Section 3.2.2, Figure 6).

Two layers, as in the paper. The balance controller is the LQR on the wheeled inverted
pendulum, u = -K~ (x_hat - x_ref) (15), with K~ rescheduled every 5 cycles from the
live h, I_theta, I_gamma (12)-(14); it drives the hub motors in torque. Its yaw part
is solved (9)-(10) on a model the paper's rigid body has not: the torso yawing on the
legs' position loops against the axle, where the torques act (the legs' scissor,
`models/scissor_yaw.py`, rebuilt when h has moved 2 mm). Closed on the torso's yaw
alone, the rigid gain drives that 6-8 Hz mode unstable; on the model, the gain damps
it from the scissor the estimator measures in the legs' joints, and the heading stays
the torso's. The body motion controller holds hips, knees and arms in position control
on the balanced stance of the current CoM height reference (the CoM straight over the
axle, found through the CoM Jacobian (29)), with the static joint torques as
feed-forward.

The operator moves the references: the wheel-angle references advance at the speeds of
the rate-limited v_ref and yaw rate, and a steady acceleration adds the tilt and torque
that hold it (so the robot leans into it instead of lagging; a yaw acceleration, the
torque and the scissor that turn the yaw model with it). The CoM height reference
moves at a limited rate between the lowest and highest balanced stance; a height out of
that range is refused with a logged reason. With a path on the map, the path moves them
instead (`control/path_tracker.py`, from the pose estimate), and the operator's speed
and yaw rate are refused, with a logged reason, until its end.

The CoM height reference is the true height: the stance is chosen for the reference
less the identified model error e_z (`control/com_height.py`). The identifier learns
from a small sway of the body that the reference adds (`sway_pitch_rad` at the
identifier's frequency) once the operator has asked for a height and the estimator has
calibrated (not on an attitude still settling), while the robot is
asked to stand still, for `identify_s` after each stance change, and as long as `sway`
is on (the kneeling controller turns it off). The gain schedule and the estimator stay
on the model.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import copysign, cos, pi, sin

import numba
import numpy as np

from wheelleg.control.com_height import ComHeightConfig, ComHeightIdentifier
from wheelleg.control.estimator import IDX, Estimator
from wheelleg.control.events import Event, EventList, EventSink
from wheelleg.control.joint_hold import joint_gains
from wheelleg.control.lqr import DEFAULT_WEIGHTS, GainSchedule, LqrWeights
from wheelleg.control.path_follower import CrawlPath
from wheelleg.control.path_tracker import CurvatureTracker
from wheelleg.control.posture import balanced_stance
from wheelleg.control.prediction import REFRESH_H_M
from wheelleg.control.time_law import min_jerk
from wheelleg.control.types import Command, Observation, OperatorCommand
from wheelleg.models.scissor_yaw import ScissorModel
from wheelleg.robot.dynamics import Dynamics
from wheelleg.robot.joints import WHEELS
from wheelleg.robot.params import GRAVITY_MPS2

_THETA, _THETA_DOT = IDX["theta_rad"], IDX["theta_dot_radps"]
_PHI_L, _PHI_R = IDX["phi_left_rad"], IDX["phi_right_rad"]
_RATE_L, _RATE_R = IDX["phi_dot_left_radps"], IDX["phi_dot_right_radps"]
_SCISSOR, _SCISSOR_RATE = IDX["scissor_rad"], IDX["scissor_rate_radps"]
_WHEEL_L, _WHEEL_R = WHEELS


@dataclass(frozen=True)
class BalanceConfig:
    """Tuning of the balance mode (assumed values, each with its reason)."""

    schedule_period: int = 5
    """Control cycles between gain updates (paper, Section 3.2.2: every five periods)."""
    accel_max_mps2: float = 1.5
    """Acceleration limit of the speed command [m/s^2]: 0.15 g keeps the lean under
    ~10 degrees."""
    smoothing_s: float = 0.12
    """Time constant of each of the three lags that smooth the speed reference [s]: the
    reference trajectory needs four derivatives (see `FlatReference`)."""
    yaw_accel_max_radps2: float = 3.0
    """Rate limit of the yaw-rate reference [rad/s^2]."""
    height_rate_mps: float = 0.06
    """Speed of the CoM height reference [m/s] (Figure 20: 0.24 m in about 4 s)."""
    wheel_error_max_rad: float = 2.5
    """Largest wheel-angle error the LQR sees [rad] (0.32 m): after a push the robot
    comes to rest where it can instead of racing back to where it was."""
    fall_theta_rad: float = 0.6
    """CoM tilt beyond which the robot is falling and the mode gives up [rad]."""
    h_min_m: float = 0.34
    """Lowest balanced CoM height offered [m] (knees near their 135 degree limit)."""
    h_max_m: float = 0.73
    """Highest balanced CoM height offered [m] (knees just bent)."""
    stance_max_m: float = 0.735
    """Highest stance of the table, by the model [m] (knees 4 deg from straight): the
    room a robot shorter than its model needs to stand at `h_max_m` in truth."""
    h_step_m: float = 0.0025
    """Spacing of the precomputed stance table [m]."""
    start_blend_s: float = 1.0
    """Taking over a posture that is not a balanced stance (after standing up, say), the
    joints' offset from the stance fades out over this long [s], along a minimum-jerk
    law: stepping to the stance at once would jerk the body."""
    sway_pitch_rad: float = 0.003
    """Amplitude of the identification sway, as the pendulum's tilt [rad]: 3 mrad moves
    the CoM 2 mm over the axle, within Figure 20's +-2 mm and well above the gyro's
    in-band noise."""
    sway_fade_s: float = 1.0
    """The sway fades in and out over this long [s]."""
    identify_s: float = 5.0
    """Once the operator has asked for a CoM height, the sway runs while the robot is
    asked to stand still, until the identifier has learned this long at the current
    stance [s]."""
    scissor_corner_hz: float = 1.0
    """Corner of the high-pass on the legs' scissor deflection the yaw gain acts on [Hz].
    A turn's resistance, the tyres' scrub, reaches the torso through the legs' rigid yaw
    while the hub motors' reactions bend them: a steady deflection (2 degrees at 1 rad/s
    on the spot, MuJoCo) that the model cannot know, which the gain would fight. Between
    the yaw loop's slowest pole (0.25 Hz) and the scissor's 5-8 Hz: 10 degrees of phase
    lead on the mode, a quarter of the deflection at the former."""


_STANCES: dict[tuple, np.ndarray] = {}


class StanceTable:
    """Balanced stances q*(h) precomputed over the CoM height range, interpolated.

    Each entry comes from `balanced_stance` (Newton on the CoM Jacobian (29)); linear
    interpolation between 2.5 mm steps is exact to well under a millimetre of CoM.
    """

    def __init__(self, estimator: Estimator, config: BalanceConfig) -> None:
        self.h = np.arange(config.h_min_m, config.stance_max_m + 1e-9, config.h_step_m)
        # Built once per process and robot: some 150 Newton solves, seconds of start-up,
        # on a dynamics library of their own, so that a balance controller built in the
        # middle of a run leaves the estimator's as it found it.
        params = estimator.dyn.params
        key = (params, config.h_min_m, config.stance_max_m, config.h_step_m)
        if key not in _STANCES:
            dyn = Dynamics(params)
            q = np.array([balanced_stance(h, dyn) for h in self.h])
            q.setflags(write=False)  # shared by every controller of this robot
            _STANCES[key] = q
        self.q = _STANCES[key]
        self.dq_dh = np.gradient(self.q, self.h, axis=0)
        self._step = config.h_step_m
        self._dq = np.diff(self.q, axis=0)

    def write(self, h_m: float, dh_mps: float, q_out: np.ndarray, dq_out: np.ndarray) -> None:
        """Write the stance at `h_m` [m], moving at `dh_mps` [m/s], into position [rad] and
        velocity [rad/s] targets (in place: this runs every cycle)."""
        stance_write(self.h, self._step, self.q, self._dq, self.dq_dh, h_m, dh_mps, q_out,
                     dq_out)


@numba.njit(cache=True)
def stance_write(h: np.ndarray, h_step: float, q: np.ndarray, dq: np.ndarray,
                 dq_dh: np.ndarray, h_m: float, dh_mps: float, q_out: np.ndarray,
                 dq_out: np.ndarray) -> None:
    """`StanceTable.write` on its table (heights `h` [m] `h_step` apart, stances `q`,
    their differences `dq` and slopes `dq_dh`): the stance linearly interpolated at
    `h_m` [m] into `q_out` [rad], its rate at `dh_mps` [m/s] into `dq_out` [rad/s].
    `NUMBA_DISABLE_JIT=1` runs it as Python."""
    # The last height not above h_m (bisect_right less one), within the table's ends.
    lo, hi = 0, h.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        if h_m < h[mid]:
            hi = mid
        else:
            lo = mid + 1
    k = min(max(lo - 1, 0), h.shape[0] - 2)
    frac = (h_m - h[k]) / h_step
    for i in range(q_out.shape[0]):
        q_out[i] = dq[k, i] * frac + q[k, i]
        dq_out[i] = dq_dh[k, i] * dh_mps


def _toward(value: float, target: float, max_step: float) -> float:
    step = target - value
    return target if abs(step) <= max_step else value + copysign(max_step, step)


_toward_compiled = numba.njit(cache=True)(_toward)
"""`_toward` for the kernels."""


class FlatReference:
    """A reference trajectory of the pitch block of (7) that the linear model can follow
    exactly, so the LQR only corrects disturbances instead of lagging behind a ramp.

    The pitch block, with phi the mean wheel angle and u_s = M_L + M_R:
        I_theta ddtheta + m12 ddphi = M_b g h theta - u_s,   m12 ddtheta + m22 ddphi = u_s,
    m12 = M_b h R_w, m22 = M R_w^2 + 2 I_w. Its sum makes y = (m12 + m22) phi +
    (I_theta + m12) theta a flat output: ddy = M_b g h theta. A speed s(t) with three
    continuous derivatives (the rate-limited command through three lags) gives
    dy = (m12 + m22) s / R_w, and from y's derivatives the tilt, wheel rate and torque
    references follow algebraically. In steady acceleration a the robot leans
    theta = (m12 + m22) a / (R_w M_b g h), about a / g.
    """

    def __init__(self, params, config: BalanceConfig, dt_s: float) -> None:
        m, g = params.masses, params.geometry
        self.R = g.wheel_radius
        self.M_b = m.body_kg
        self.m22 = (m.body_kg + 2 * m.wheel_kg) * self.R**2 + 2 * m.wheel_axle_inertia_kgm2
        self.a_max = config.accel_max_mps2
        self.tau = config.smoothing_s
        self.dt = dt_s
        self.reset(0.0)

    def reset(self, v_mps: float) -> None:
        """Rest at speed `v_mps` [m/s]."""
        self.v_limited = v_mps
        self.lags = (v_mps, v_mps, v_mps)

    def step(self, v_cmd_mps: float, h_m: float, I_theta_kgm2: float,
             sway: tuple[float, float, float] = (0.0, 0.0, 0.0)
             ) -> tuple[float, float, float, float]:
        """theta_ref [rad], dtheta_ref [rad/s], dphi_ref [rad/s] (mean wheel rate) and the
        total wheel torque u_s [N m] of the reference at this cycle. `sway` (amplitude
        [rad], phase [rad], angular frequency [rad/s]) adds a sinusoidal tilt to it: a
        speed oscillation of the flat output whose lean has that amplitude."""
        dt, tau = self.dt, self.tau
        amplitude, phase, w = sway
        # The powers as Python takes them (C's pow), outside the kernel.
        self.v_limited, s1, s2, s3, theta, dtheta, dphi, u_s = flat_step(
            self.v_limited, *self.lags, v_cmd_mps, self.a_max * dt, dt, tau, tau**2, tau**3,
            h_m, I_theta_kgm2, self.M_b, self.R, self.m22, amplitude, phase, w, w**3)
        self.lags = (s1, s2, s3)
        return theta, dtheta, dphi, u_s


@numba.njit(cache=True)
def flat_step(v_limited: float, s1: float, s2: float, s3: float, v_cmd_mps: float,
              max_step: float, dt: float, tau: float, tau2: float, tau3: float, h_m: float,
              I_theta_kgm2: float, M_b: float, R: float, m22: float, amplitude: float,
              phase: float, w: float, w3: float
              ) -> tuple[float, float, float, float, float, float, float, float]:
    """`FlatReference.step`'s cycle: the rate-limited speed [m/s] (by `max_step` a cycle)
    and its three lags (time constant `tau` [s], `tau2`, `tau3` its powers), the tilt
    [rad], its rate [rad/s], the mean wheel rate [rad/s] and the total torque [N m] of the
    reference; the sway (`amplitude` [rad], `phase` [rad], angular frequency `w`
    [rad/s], `w3` its cube). `NUMBA_DISABLE_JIT=1` runs it as Python."""
    v_limited = _toward_compiled(v_limited, v_cmd_mps, max_step)
    k = dt / tau
    s1, s2, s3 = s1 + k * (v_limited - s1), s2 + k * (s1 - s2), s3 + k * (s2 - s3)
    e0, e1, e2 = v_limited - s1, s1 - s2, s2 - s3
    ds = e2 / tau
    dds = (e1 - e2) / tau2
    ddds = (e0 - 2 * e1 + e2) / tau3
    m12 = M_b * h_m * R
    c = (m12 + m22) / R
    mgh = M_b * GRAVITY_MPS2 * h_m
    lags_s3 = s3
    if amplitude:
        # s += A sin(phase): the lean c ds / mgh then swings by `amplitude`.
        A = amplitude * mgh / (c * w)
        sn, cs = sin(phase), cos(phase)
        s3 += A * sn
        ds += A * w * cs
        dds -= A * w * w * sn
        ddds -= A * w3 * cs
    theta, dtheta, ddtheta = c * ds / mgh, c * dds / mgh, c * ddds / mgh
    lever = I_theta_kgm2 + m12
    dphi = (c * s3 - lever * dtheta) / (m12 + m22)
    ddphi = (c * ds - lever * ddtheta) / (m12 + m22)
    return v_limited, s1, s2, lags_s3, theta, dtheta, dphi, m12 * ddtheta + m22 * ddphi


class BalanceController:
    """Two-wheeled balance with the body motion controller; `step(observation, command)`."""

    def __init__(self, estimator: Estimator, config: BalanceConfig | None = None,
                 dt_s: float = 0.001, events: EventSink | None = None,
                 weights: LqrWeights = DEFAULT_WEIGHTS,
                 com_height: ComHeightConfig | None = None,
                 path: CrawlPath | None = None) -> None:
        """`path`: the operator's path, followed from the pose estimate (or refused, with
        its reason, at the first start)."""
        self.estimator = estimator
        self.path = path
        self.tracker = None if path is None or path.balance_refusal is not None else \
            CurvatureTracker(path.points_m, path.speed_mps)
        """The path being followed; None without a path, or one refused."""
        self._path_refused = False
        self._setpoints_refused = False
        self._following = False
        self.params = estimator.dyn.params
        self.config = config or BalanceConfig()
        self.dt = dt_s
        self.schedule = GainSchedule(weights, robot=self.params,
                                     b_f_nms=self.params.joints[3].damping_nms)
        self.stances = StanceTable(estimator, self.config)
        g = self.params.geometry
        self.R = g.wheel_radius
        self.yaw_lever = g.wheel_distance / (2 * self.R)
        """Wheel angle per radian of yaw [-], L_3 / (2 R_w): the yaw model's and the
        scissor reference's units (`models/scissor_yaw.py`)."""
        self.reference = FlatReference(self.params, self.config, dt_s)
        self.kp, self.kd = joint_gains(self.params)
        self.kp[list(WHEELS)] = self.kd[list(WHEELS)] = 0.0
        self._scissor = ScissorModel(estimator.dyn, self.kp, self.kd,
                                     self.params.joints[3].damping_nms)
        """The yaw with the legs' scissor, on these position loops' gains."""
        self._scissor_h: float | None = None
        self._scissor_gain = dt_s / (dt_s + 1.0 / (2 * pi * self.config.scissor_corner_hz))
        self._feet = [f"{s}_wheel" for s in self.params.sides]
        self.events = EventList() if events is None else events
        self.command = Command(kp=self.kp.copy(), kd=self.kd.copy())
        self._body = np.array([i for i in range(len(self.kp)) if i not in WHEELS])
        self._joint_offset = np.zeros(len(self._body))
        self._t_start = self._t_last = -np.inf
        self._handed_height: float | None = None
        self._keep_asked = False
        self.com_height = ComHeightIdentifier(estimator.dyn, com_height, dt_s)
        """Learns the true minus the model's CoM height (`control/com_height.py`)."""
        self.sway = True
        """The identification sway runs (the kneeling controller stops it)."""
        self._sway_w = 2 * pi * self.com_height.config.sway_hz

    # -- references -----------------------------------------------------------------

    def rise_to(self, h_m: float) -> None:
        """From the next start on, rise to the CoM height `h_m` [m] (a mode handing over
        with the height asked of it: standing up) until the operator asks for another."""
        self._handed_height = h_m

    def start(self, observation: Observation) -> None:
        """Take over from the current state: references where the robot is now, the
        joints' offset from the balanced stance of the CoM height now fading out."""
        x = self.estimator.update(observation)
        self.phi_ref = np.array([x[IDX["phi_left_rad"]], x[IDX["phi_right_rad"]]])
        self.reference.reset(x[IDX["v_mps"]])
        self.yaw_rate_ref = 0.0
        h = float(np.hypot(x[IDX["com_x_m"]], x[IDX["com_z_m"]]))
        self.h_ref = float(np.clip(h, self.config.h_min_m, self.config.h_max_m))
        self.h_target = self.h_ref
        self._h_asked: float | None = None
        self._handed = self._handed_height is not None
        if self._handed:
            self.h_target = self._handed_height
            self._handed_height = None
            self._keep_asked = True
        self._cycle = 0
        self._scissor_h = None
        self._pendulum = self.estimator.dyn.pendulum()
        self._schedule()
        self._support()
        self._error = np.zeros(6)
        self._scissor_mean = self.yaw_lever * x[_SCISSOR]
        q, dq = np.zeros(len(self.kp)), np.zeros(len(self.kp))
        self.stances.write(self.h_ref, 0.0, q, dq)
        self._joint_offset = observation.q[self._body] - q[self._body]
        self._t_start = self._t_last = observation.time_s
        self.com_height.reset()
        self.sway = True
        self._sway_amplitude = self._sway_phase = self._height_offset = 0.0
        path = self.path
        if path is not None and path.balance_refusal is not None and not self._path_refused:
            self._path_refused = True
            self.events.emit(Event(observation.time_s, "refused", "path following refused "
                                     f"while balancing: {path.balance_refusal}; driving on "
                                     "the operator's setpoints", {"request": "path"}))

    def _set_height(self, t: float, h: float) -> None:
        c = self.config
        if not c.h_min_m <= h <= c.h_max_m:
            self.events.emit(Event(
                t, "refused", f"CoM height {h:.3f} m refused: balanced stances span "
                f"{c.h_min_m:.3f}-{c.h_max_m:.3f} m", {"com_height_m": h}))
            return
        self.h_target = h

    def _schedule(self) -> None:
        """Every `schedule_period` cycles: K~ from h, I_theta, I_gamma (12)-(15); the yaw's
        from the model with the legs' scissor, (9)-(10) on it, when h has moved."""
        pend = self._pendulum
        self.h_m, self.I_theta = pend.h_m, pend.I_theta_kgm2
        if self._scissor_h is None or abs(pend.h_m - self._scissor_h) >= REFRESH_H_M:
            self._scissor_h = pend.h_m
            self._scissor_yaw = model = self._scissor()
            self.schedule.scissor(model)
            self.estimator.yaw_model(*model.linearize())
        self.K = self.schedule.update(pend.h_m, pend.I_theta_kgm2, pend.I_gamma_kgm2)
        self.estimator.pendulum_model(pend.h_m, pend.I_theta_kgm2, pend.I_gamma_kgm2)

    def _support(self) -> None:
        """Every `schedule_period` cycles, between gain updates (to spread the work):
        the static torques of the stance on both wheels."""
        self._tau_body = self.estimator.dyn.support_torques(self._feet)[0]

    # -- the loop -------------------------------------------------------------------

    def _follow(self, t: float, command: OperatorCommand) -> tuple[float, float]:
        """Speed [m/s] and yaw rate [rad/s] asked for: by the path while it is being
        followed (the operator's own refused meanwhile), else by the operator."""
        tracker = self.tracker
        if tracker is None or tracker.done:
            return command.v_mps, command.yaw_rate_radps
        if (command.v_mps or command.yaw_rate_radps) and not self._setpoints_refused:
            self._setpoints_refused = True
            self.events.emit(Event(t, "refused", "speed and yaw rate refused: following the "
                                     "path", {"request": "setpoints"}))
        est = self.estimator
        if not est.calibrated:
            return 0.0, 0.0  # standing still while the gyro's bias is learnt
        if not self._following:
            self._following = True
            self.events.emit(Event(t, "info", f"balance: following the path "
                                     f"({tracker.length_m:.1f} m) from the pose estimate",
                                     {"path_length_m": tracker.length_m}))
        x, y = est.on_map()
        v, kappa = tracker.command(x, y, est.x[IDX["heading_rad"]])
        return v, v * kappa

    def step(self, observation: Observation, command: OperatorCommand,
             follow_path: bool = True) -> Command:
        """The balance command; `follow_path` False drives by `command` alone (kneeling
        down lowers the robot standing still)."""
        c, dt = self.config, self.dt
        # A controller that did not run last cycle takes over from the state now.
        if observation.time_s - self._t_last > 1.5 * dt:
            self.start(observation)
        self._t_last = observation.time_s
        x = self.estimator.update(observation)
        if self._keep_asked:  # the height handed over stands until the operator's changes
            self._h_asked, self._keep_asked = command.com_height_m, False
        v_cmd, yaw_cmd = (self._follow(observation.time_s, command) if follow_path
                          else (command.v_mps, command.yaw_rate_radps))
        if command.com_height_m is not None and command.com_height_m != self._h_asked:
            self._h_asked = command.com_height_m
            self._set_height(observation.time_s, command.com_height_m)
        # The schedule's work is spread over the five cycles between gain updates.
        self._cycle += 1
        phase = self._cycle % c.schedule_period
        if phase == 0:
            self._pendulum = self.estimator.dyn.pendulum()
        elif phase == 1:
            self._schedule()
        elif phase == 3:
            self._support()
        moving = self.h_ref != self.h_target
        # The correction moves the stance no faster than a height command does. The
        # identifier pairs the ankle forces with the state of their own instant: the
        # measured one, not the prediction over the delay; it learns from the sway.
        self._height_offset = _toward(
            self._height_offset, self.com_height.update(
                observation, self.estimator.measured, self.estimator.quat,
                self.estimator.attitude.rate, moving, self._sway_amplitude > 0.0),
            c.height_rate_mps * dt)
        still = v_cmd == 0.0 and yaw_cmd == 0.0
        # An operator's height, or the one a stand-up handed over, is one to hold truly.
        asked = self._h_asked is not None or self._handed
        # Not on an attitude still settling: the estimator's calibration comes first.
        learn = (self.sway and asked and still and self.estimator.calibrated
                 and self.com_height.learned_s < c.identify_s)
        target = c.sway_pitch_rad if learn else 0.0
        self._sway_amplitude = _toward(self._sway_amplitude, target,
                                       c.sway_pitch_rad * dt / c.sway_fade_s)
        self._sway_phase = (self._sway_phase + self._sway_w * dt) % (2 * pi)
        theta_ref, dtheta_ref, dphi_s, u_s = self.reference.step(
            v_cmd, self.h_m, self.I_theta,
            (self._sway_amplitude, self._sway_phase, self._sway_w))
        yaw_rate_ref = self.yaw_rate_ref
        self.yaw_rate_ref = _toward(yaw_rate_ref, yaw_cmd, c.yaw_accel_max_radps2 * dt)
        lever = self.yaw_lever
        turn = self.yaw_rate_ref * lever
        # The scissor and the torque with which the yaw model follows the reference.
        c_ref, u_d = self._scissor_yaw.turning(turn,
                                               lever * (self.yaw_rate_ref - yaw_rate_ref) / dt)
        # Wheel-angle references advance at the reference rates; the error the LQR sees
        # is saturated by dragging the reference along.
        e = self._error
        lqr_error(x, self.phi_ref, dphi_s - turn, dphi_s + turn, theta_ref, dtheta_ref, dt,
                  c.wheel_error_max_rad, e)
        u = self.K @ e  # numpy's product: BLAS sums in its own order
        k_c, k_dc = self.schedule.K_scissor
        cmd = self.command
        self._scissor_mean = wheel_torques(x, u, lever, c_ref, k_c, k_dc, u_d, u_s,
                                           self._scissor_gain, self._scissor_mean,
                                           self._tau_body, cmd.tau_ff)
        # Body motion: the stance of the moving height reference, for the model's CoM
        # height that puts the true one there.
        h_prev = self.h_ref
        self.h_ref = _toward(self.h_ref, self.h_target, c.height_rate_mps * dt)
        h_stance = min(max(self.h_ref - self._height_offset, c.h_min_m), c.stance_max_m)
        self.stances.write(h_stance, (self.h_ref - h_prev) / dt, cmd.q_ref, cmd.dq_ref)
        if observation.time_s - self._t_start < c.start_blend_s:
            T = c.start_blend_s
            fade, dfade, _ = min_jerk((observation.time_s - self._t_start) / T)
            cmd.q_ref[self._body] += (1.0 - fade) * self._joint_offset
            cmd.dq_ref[self._body] -= (dfade / T) * self._joint_offset
        return cmd

    balancing = True
    """It drives the wheels in torque on the pendulum model: the estimator predicts
    over the delay with it."""

    def falling(self) -> bool:
        """The CoM tilt is past recovery."""
        return abs(self.estimator.x[IDX["theta_rad"]]) > self.config.fall_theta_rad



@numba.njit(cache=True)
def lqr_error(x: np.ndarray, phi_ref: np.ndarray, dphi_left: float, dphi_right: float,
              theta_ref: float, dtheta_ref: float, dt: float, limit: float,
              e: np.ndarray) -> None:
    """The error x_hat - x_ref of (15) into `e` (the pendulum state's order), from the
    estimate `x` (`ESTIMATE_FIELDS` order): the wheel-angle references `phi_ref` [rad]
    advance at the wheels' reference rates `dphi_*` [rad/s] over `dt` [s], and the
    error the LQR sees is saturated at `limit` [rad] by dragging the reference along (in
    place); the tilt's and its rate's against `theta_ref` [rad], `dtheta_ref` [rad/s].
    `NUMBA_DISABLE_JIT=1` runs it as Python."""
    for k in range(2):
        dphi_k, phi_i, rate_i = ((dphi_left, _PHI_L, _RATE_L) if k == 0
                                 else (dphi_right, _PHI_R, _RATE_R))
        err = x[phi_i] - (phi_ref[k] + dphi_k * dt)
        err = -limit if err < -limit else err  # Python's max(err, -limit), then min
        err = limit if err > limit else err
        phi_ref[k] = x[phi_i] - err
        e[1 + k] = err
        e[4 + k] = x[rate_i] - dphi_k
    e[0] = x[_THETA] - theta_ref
    e[3] = x[_THETA_DOT] - dtheta_ref


@numba.njit(cache=True)
def wheel_torques(x: np.ndarray, u: np.ndarray, lever: float, c_ref: float, k_c: float,
                  k_dc: float, u_d: float, u_s: float, gain: float, mean: float,
                  tau_body: np.ndarray, tau_ff: np.ndarray) -> float:
    """The drives' feed-forward torques [N m] into `tau_ff`: the body's static ones
    `tau_body`, and on the wheels (15) about the reference trajectory, u = K e, with the
    reference's torque `u_s` and the scissor's share of u_d = M_R - M_L on its error in
    wheel-angle units (`lever` [-] per radian: the estimate's scissor against `c_ref`,
    high-passed by the running `mean` with `gain`; gains `k_c`, `k_dc`; the yaw
    model's `u_d` [N m]). Returns the new mean. `NUMBA_DISABLE_JIT=1` runs it as
    Python."""
    e_c = lever * x[_SCISSOR] - c_ref
    mean += gain * (e_c - mean)
    u_c = 0.5 * (k_c * (e_c - mean) + k_dc * lever * x[_SCISSOR_RATE] - u_d)
    tau_ff[:] = tau_body
    tau_ff[_WHEEL_L] = 0.5 * u_s - u[0] + u_c
    tau_ff[_WHEEL_R] = 0.5 * u_s - u[1] - u_c
    return mean
