"""The state estimator: IMU and encoders to one estimate of the robot for every mode.

From the IMU's gyro and accelerometer and the joint encoders, through the dynamics
library:

- the torso attitude and the gyro bias (`control/attitude.py`), with the IMU's own
  acceleration from the kinematics handed to the filter;
- the wheeled-inverted-pendulum state x_hat (paper, Section 3.1): the body CoM and its
  velocity in Sigma_w, the CoM tilt theta (the angle of the CoM from the z axis about
  the wheel axis) and its rate, the wheel angles and rates of (7) (their mean from the
  absolute wheel angles, encoder plus the calf's own pitch; their difference from the
  torso's yaw), the forward speed R_w * (wheel spin) and the yaw rate; the axle's yaw
  against the torso's and its rate (the legs' scissor), from the legs' kinematics;
- the planar pose of Sigma_w in the operator's map (`control/pose.py`), carried through
  every mode without a reset.

Every reading arrives `latency_s` after it was sampled, and a command acts
`command_latency_s` after it is sent: the estimate handed to the controllers is for the
time the command made from it will act. While a controller balances, the pendulum
model predicts it from the torques sent (`control/prediction.py`; the yaw by the
controller's model with the legs' scissor, once it has given one); otherwise it is
carried on at the estimated rates. `measured` keeps the estimate at the sampling time.

Rates (gyro, joint velocities) pass a first-order low-pass before use: differentiated
encoders are noisy, and the LQR's rate gains would turn that noise into torque. Angles
are used as measured. Nothing here reads simulator ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from math import asin, atan2, cos, pi, sin

import numba
import numpy as np

from wheelleg.control.attitude import AttitudeConfig, AttitudeFilter
from wheelleg.control.pose import Pose2D, PoseEstimator
from wheelleg.control.prediction import BalancePredictor
from wheelleg.control.types import Command, Observation
from wheelleg.robot.dynamics import Dynamics
from wheelleg.robot.joints import INDEX, WHEELS
from wheelleg.robot.params import SIDE_SIGN
from wheelleg.robot.tree import IMU_SITE, build_tree

ESTIMATE_FIELDS = ("theta_rad", "theta_dot_radps", "com_x_m", "com_z_m", "com_vx_mps",
                   "com_vz_mps", "v_mps", "yaw_rate_radps", "phi_left_rad", "phi_right_rad",
                   "phi_dot_left_radps", "phi_dot_right_radps", "pose_x_m", "pose_y_m",
                   "heading_rad", "torso_roll_rad", "torso_pitch_rad", "scissor_rad",
                   "scissor_rate_radps")
"""Fields of the estimate vector, in order (SI units in each name). The pose is Sigma_w's
(the axle midpoint and its heading) in the map frame; torso roll and pitch are ZYX
angles of the estimated attitude; the scissor is the axle's yaw against the torso's
(the legs' fore-and-aft antiphase, `wheelleg.models.scissor_yaw`), from the legs'
kinematics."""
IDX = {name: i for i, name in enumerate(ESTIMATE_FIELDS)}
_PENDULUM = [IDX[k] for k in ("theta_rad", "phi_left_rad", "phi_right_rad", "theta_dot_radps",
                              "phi_dot_left_radps", "phi_dot_right_radps")]
"""The estimate's entries of the pendulum state x of (7), in its order."""
_CARRIED = np.array([(IDX[a], IDX[b]) for a, b in (
    ("theta_rad", "theta_dot_radps"), ("com_x_m", "com_vx_mps"), ("com_z_m", "com_vz_mps"),
    ("phi_left_rad", "phi_dot_left_radps"), ("phi_right_rad", "phi_dot_right_radps"),
    ("scissor_rad", "scissor_rate_radps"))])
"""(value, rate) pairs carried on at their rate over the delay when no model predicts."""


@dataclass(frozen=True)
class EstimatorConfig:
    """Tuning of the estimator, and the bus timing the robot's driver declares."""

    rate_cutoff_hz: float = 40.0
    """Corner of the rate low-pass [Hz], well above the balance loop's fastest pole (~8 Hz)."""
    accel_cutoff_hz: float = 20.0
    """Corner of the low-pass on the IMU's kinematic acceleration [Hz]: a derivative of
    quantised encoder speeds, wanted only below the attitude filter's 0.2 Hz."""
    swing_rad: float = 0.02
    """The wheels' yaw rate is not used for the gyro bias while the legs are swung by the
    hip rolls more than this [rad] (crawling: the steered wheels scrub round) ..."""
    swing_rate_radps: float = 0.02
    """... or swing faster than this [rad/s] (unless the wheels stand still)."""
    still_spin_radps: float = 0.05
    """The drive wheels stand still while both turn slower than this [rad/s] (6 mm/s at
    the rim), each spin low-passed over `still_time_s` ..."""
    still_time_s: float = 0.2
    """... [s]: a balancing robot's wheels sway back and forth at rest, by up to 0.1 rad/s
    at a few Hz with the real parts' noise; the mean over a fifth of a second is what
    says whether it stands."""
    calibration_s: float = 2.0
    """Standing still this long after the start calibrates the gyro's vertical bias [s]
    (four time constants of
    `wheelleg.control.attitude.AttitudeConfig.still_bias_time_s`), as a robot does at
    power-on before it is sent off."""
    command_latency_s: float = 0.0
    """From a command sent to the drives acting on it [s] (the bus's, declared by the
    robot's driver: one EtherCAT cycle on the real robot)."""
    attitude: AttitudeConfig = field(default_factory=AttitudeConfig)
    """The attitude filter."""


def _lowpass_gain(cutoff_hz: float, dt_s: float) -> float:
    tau = 1.0 / (2 * pi * cutoff_hz)
    return dt_s / (tau + dt_s)


class Estimator:
    """The estimate, updated from one `Observation` per cycle."""

    def __init__(self, dynamics: Dynamics, config: EstimatorConfig | None = None,
                 start: Pose2D | None = None, start_pitch_rad: float = 0.0,
                 dt_s: float = 0.001) -> None:
        """`start`: where the operator puts the robot on the map (torso origin, heading);
        `start_pitch_rad` [rad]: the torso pitch of the pose it is placed in; `dt_s` [s]:
        the control period."""
        self._start_pitch = start_pitch_rad
        self.config = c = config or EstimatorConfig()
        self.dt = dt_s
        self._alpha = _lowpass_gain(c.rate_cutoff_hz, dt_s)
        self._alpha_acc = _lowpass_gain(c.accel_cutoff_hz, dt_s)
        self.dyn = dynamics
        params = dynamics.params
        self.params = params
        self.wheel_radius = params.geometry.wheel_radius
        self._track = params.geometry.wheel_distance
        self.attitude = AttitudeFilter(c.attitude)
        self.pose = PoseEstimator(self.wheel_radius, start or Pose2D(0.0, 0.0, 0.0))
        self.x = np.zeros(len(ESTIMATE_FIELDS))
        """The estimate for when this cycle's command acts (`ESTIMATE_FIELDS` order)."""
        self.measured = np.zeros(len(ESTIMATE_FIELDS))
        """The estimate at the readings' sampling time."""
        self.calibrated = False
        """The robot has stood still for `calibration_s` since the start: the gyro's
        vertical bias is learnt (the path followers wait for it)."""
        self._still_since: float | None = None
        self.still = False
        """The drive wheels stand still (`still_spin_radps`)."""
        self.balancing = False
        """A controller balances on the wheels' torques: the pendulum model predicts."""
        self.predictor: BalancePredictor | None = None
        self._b_f = params.joints[3].damping_nms
        self._gyro: np.ndarray | None = None
        self._dq: np.ndarray | None = None
        self._last: Observation | None = None
        self._t = 0.0
        self._ahead = 0.0
        m = dynamics.model
        self._knee_rotations = [dynamics.rotation(m.getJointId(f"{s}_knee"))
                                for s in params.sides]
        """The knees' world rotations in the dynamics' output (views, kept live)."""
        self._rolls_index = np.array([INDEX[f"{s}_hip_roll"] for s in params.sides])
        self._rolls_sign = np.array([SIDE_SIGN[s] for s in params.sides])
        self._wheels = list(WHEELS)
        self._wheels_index = np.array(self._wheels)
        self._imu_offset = next(tuple(pos) for b in build_tree(params).bodies
                                for name, pos in b.sites if name == IMU_SITE)
        """The IMU in the torso frame [m]."""
        self._yaw_lever = params.geometry.wheel_distance / (2.0 * self.wheel_radius)
        """Wheel half-difference angle per radian of yaw, L_3 / (2 R_w) [-]."""
        self._wheel_yaw_rate: float | None = None
        self._state = np.zeros(_STATE)
        """The measurement's own state (`measure_step`): the torso's yaw integrated from
        the start [rad], the wheels' low-passed spins [rad/s], the IMU's velocity [m/s]
        and low-passed acceleration [m/s^2] in the map."""
        self._a_imu = self._state[6:9]
        self._tuning = np.array((self.dt, self._alpha, self._alpha_acc, self._yaw_lever,
                                 self.wheel_radius, self._track, c.still_time_s,
                                 c.still_spin_radps, c.swing_rad, c.swing_rate_radps,
                                 *self._imu_offset))
        """`measure_step`'s constants, in its order."""
        self._scratch = np.zeros(_SCRATCH)
        self._yaw_z = np.zeros(4)
        """The measured yaw state handed to the prediction (`yaw_state`)."""

    # -- the cycle -------------------------------------------------------------------

    def update(self, obs: Observation) -> np.ndarray:
        """The estimate vector (`ESTIMATE_FIELDS` order) for this observation.

        Computed once per observation: the supervisor and the mode controller may both
        ask in the same cycle.
        """
        if obs is self._last:
            return self.x
        first = self._last is None
        self._last = obs
        att = self.attitude
        if first:
            self._start(obs)
        else:
            dt = obs.time_s - self._t
            # A dropout's held reading is stale (the driver says so): hold the attitude.
            if obs.imu_age_s == 0.0:
                att.update(dt, obs.imu_gyro_radps, obs.imu_accel_mps2,
                           self._a_imu, self._wheel_yaw_rate, self.still)
            gx, gy, gz = att.rate
            lowpass_rates(self._gyro, gx, gy, gz, self._dq, obs.dq, self._alpha)
        self._t = obs.time_s
        self._ahead = obs.latency_s + self.config.command_latency_s
        self._measure(obs, first)
        self._predict()
        return self.x

    def _start(self, obs: Observation) -> None:
        """The first reading: the tilt from the accelerometer, the heading from the
        operator's start pose, the pose placed there."""
        att = self.attitude
        accel = obs.imu_accel_mps2
        # Placed on the ground, the robot may still be settling onto its wheels: a
        # reading that is not gravity alone gives way to the pose's nominal vertical.
        att.reset(accel if att.at_rest(accel) else
                  np.array([-sin(self._start_pitch), 0.0, cos(self._start_pitch)]))
        self._gyro, self._dq = np.zeros(3), obs.dq.copy()
        dyn = self.dyn
        dyn.update(att.quat, obs.q)
        c, s = dyn.heading
        att.rotate_heading(self.pose.start.heading_rad - atan2(s, c))
        dyn.update(att.quat, obs.q)
        tx, ty, _ = dyn.to_wheel_frame((0.0, 0.0, 0.0)).tolist()
        self.pose.reset(dyn.heading, (tx, ty), self._wheel_angles(obs))
        cycles = round((obs.latency_s + self.config.command_latency_s) / self.dt)
        self.predictor = BalancePredictor(self.params, self.dt, cycles, self._b_f)

    def _wheel_angles(self, obs: Observation) -> tuple[float, float]:
        """Absolute wheel angles [rad] (after `dyn.update`): `wheel_angles`."""
        (left, right), (c, s) = self._knee_rotations, self.dyn.heading
        return wheel_angles(left, right, c, s, obs.q, self._wheels_index)

    def _measure(self, obs: Observation, first: bool) -> None:
        dyn, att = self.dyn, self.attitude
        dyn.update(att.quat, obs.q, self._gyro, self._dq)
        x, out = self.measured, self._scratch
        w, qx, qy, qz = att.q
        left, right = self._knee_rotations
        measure_step(dyn.kinematics, left, right, w, qx, qy, qz, self._gyro, obs.q, self._dq,
                     obs.imu_accel_mps2, obs.imu_age_s == 0.0, first, self._wheels_index,
                     self._rolls_index, self._rolls_sign, self._tuning, self._state, x, out)
        phi0, phi1, spin0, spin1, yaw_rate, still, wheel_yaw_rate, dx, dy, a_fwd, imu_fwd = \
            out.tolist()
        self.still = still = still == 1.0
        self._still_since = (self._still_since if still and self._still_since is not None
                             else obs.time_s if still else None)
        if not self.calibrated and self._still_since is not None and \
                obs.time_s - self._still_since >= self.config.calibration_s:
            self.calibrated = True
        self._wheel_yaw_rate = None if wheel_yaw_rate != wheel_yaw_rate else wheel_yaw_rate
        if first:
            self.pose.v_mps = float(x[6])
        else:
            self.pose.update(self.dt, dyn.heading, (phi0, phi1), (spin0, spin1), (dx, dy),
                             yaw_rate, None if a_fwd != a_fwd else a_fwd, imu_fwd)
        x[12], x[13], x[14] = self.pose.x_m, self.pose.y_m, self.pose.heading_rad
        imu_step(dyn.kinematics, w, qx, qy, qz, self._gyro, self.pose.v_mps, first,
                 self._tuning, self._state, x)

    def _predict(self) -> None:
        """The estimate for when this cycle's command acts, `_ahead` from the sampling."""
        x, m, h = self.x, self.measured, self._ahead
        x[:] = m
        if h <= 0.0:
            return
        if self.balancing and self.predictor is not None:
            x[_PENDULUM] = self.predictor.predict(m[_PENDULUM])
            # The yaw with the scissor, z = [phi_t, phi_c, dphi_t, dphi_c] (wheel-angle
            # units), by its own model when the controller has given one.
            z = self._yaw_z
            yaw_state(m, self._yaw_lever, z)
            predicted(x, m, self.predictor.predict_yaw(z), self._yaw_lever, self.wheel_radius)
        else:
            carried(x, m, h, _CARRIED)
        x[12], x[13] = self.pose.point((0.0, 0.0), h)
        x[14] = m[14] + m[7] * h

    def sent(self, cmd: Command, obs: Observation) -> None:
        """Record the command sent this cycle (the wheel torques it asks for, from the
        drives' law on the measured wheel state), for the prediction over the delay."""
        if self.predictor is None:
            return
        # Element by element: numpy's fancy indexing costs ten times the arithmetic.
        tau_ff, kp, q_ref, kd, dq_ref, q, dq = (cmd.tau_ff, cmd.kp, cmd.q_ref, cmd.kd,
                                                cmd.dq_ref, obs.q, obs.dq)
        left, right = (float(tau_ff[i] + kp[i] * (q_ref[i] - q[i]) + kd[i] * (dq_ref[i] - dq[i]))
                       for i in self._wheels)
        self.predictor.sent((left, right))

    # -- what the controllers ask of it -------------------------------------------------

    @property
    def quat(self) -> np.ndarray:
        """Estimated torso attitude (w, x, y, z) in the map frame."""
        return self.attitude.quat

    def on_map(self, frames: tuple[str, ...] = ()) -> tuple[float, float]:
        """Map position [m] of the midpoint of body frames (e.g. the wrist wheels), or
        of the axle midpoint without any, predicted to when this cycle's command acts."""
        if not frames:
            return self.pose.point((0.0, 0.0), self._ahead)
        x = y = 0.0
        for name in frames:
            px, py, _ = self.dyn.frame_position(name).tolist()
            x, y = x + px, y + py
        n = len(frames)
        return self.pose.point((x / n, y / n), self._ahead)

    def pendulum_model(self, h_m: float, I_theta_kgm2: float, I_gamma_kgm2: float) -> None:
        """The balancing posture's pendulum (12)-(14), for the prediction."""
        if self.predictor is not None:
            self.predictor.model(h_m, I_theta_kgm2, I_gamma_kgm2)

    def yaw_model(self, A: np.ndarray, B: np.ndarray) -> None:
        """The balancing posture's yaw with the legs' scissor, for the prediction
        (`wheelleg.models.scissor_yaw.ScissorYaw.linearize`)."""
        if self.predictor is not None:
            self.predictor.yaw_model(A, B)


_STATE = 9
"""Entries of the measurement's state (`measure_step`'s `state`)."""
_SCRATCH = 11
"""Entries of `measure_step`'s outputs for the pose estimator."""


@numba.njit(cache=True)
def lowpass_rates(gyro: np.ndarray, gx: float, gy: float, gz: float, dq: np.ndarray,
                  dq_read: np.ndarray, alpha: float) -> None:
    """One step of the rates' first-order low-pass, in place: `gyro` [rad/s] toward the
    bias-corrected rate (gx, gy, gz), the joint rates `dq` toward `dq_read` [rad/s], by
    the gain `alpha`. `NUMBA_DISABLE_JIT=1` runs it as Python."""
    gyro[0] += alpha * (gx - gyro[0])
    gyro[1] += alpha * (gy - gyro[1])
    gyro[2] += alpha * (gz - gyro[2])
    for i in range(dq.shape[0]):
        dq[i] += alpha * (dq_read[i] - dq[i])


@numba.njit(cache=True)
def carried(x: np.ndarray, m: np.ndarray, ahead_s: float, pairs: np.ndarray) -> None:
    """The estimate `x` carried on from the measured `m` over `ahead_s` [s] at the
    measured rates: x[i] = m[i] + m[j] ahead_s for each (value, rate) pair (i, j) of
    `pairs` (`_CARRIED`). `NUMBA_DISABLE_JIT=1` runs it as Python."""
    for k in range(pairs.shape[0]):
        i, j = pairs[k, 0], pairs[k, 1]
        x[i] = m[i] + m[j] * ahead_s


@numba.njit(cache=True)
def yaw_state(m: np.ndarray, lever: float, z: np.ndarray) -> None:
    """The measured yaw with the scissor, z = [phi_t, phi_c, dphi_t, dphi_c] (wheel-angle
    units, `lever` = L_3 / (2 R_w)), of the estimate `m`, into `z`."""
    z[0] = 0.5 * (m[9] - m[8])
    z[1] = lever * m[17]
    z[2] = 0.5 * (m[11] - m[10])
    z[3] = lever * m[18]


@numba.njit(cache=True)
def predicted(x: np.ndarray, m: np.ndarray, z: np.ndarray, lever: float,
              radius: float) -> None:
    """The prediction's wheel, scissor and CoM entries of `x`, whose pendulum entries
    are predicted already, from the predicted yaw `z` (`yaw_state`'s units) and the
    measured `m`: the wheels' difference by the yaw, their mean speed, and the CoM on
    the predicted tilt at the measured distance from the axle. `NUMBA_DISABLE_JIT=1`
    runs it as Python."""
    phi_s, rate_s = 0.5 * (x[8] + x[9]), 0.5 * (x[10] + x[11])
    x[8], x[9], x[10], x[11] = phi_s - z[0], phi_s + z[0], rate_s - z[2], rate_s + z[2]
    x[17], x[18] = z[1] / lever, z[3] / lever
    x[6] = radius * 0.5 * (x[10] + x[11])
    r = np.hypot(m[2], m[3])
    x[2], x[3] = r * sin(x[0]), r * cos(x[0])
    x[4] = m[4] + (x[1] - m[1]) * m[3]


@numba.njit(cache=True)
def wheel_angles(knee_left: np.ndarray, knee_right: np.ndarray, cos_h: float, sin_h: float,
                 q: np.ndarray, wheels: np.ndarray) -> tuple[float, float]:
    """Absolute wheel angles [rad]: the encoder plus the calf's pitch about the axle,
    atan2 of the Sigma_w x and z components of the calf's z axis (the knees' world
    rotations `knee_*`, Sigma_w's heading (cos_h, sin_h), the joint angles `q` [rad],
    the wheels' entries in it `wheels`)."""
    a = q[wheels[0]] + atan2(cos_h * knee_left[0, 2] + sin_h * knee_left[1, 2],
                             knee_left[2, 2])
    b = q[wheels[1]] + atan2(cos_h * knee_right[0, 2] + sin_h * knee_right[1, 2],
                             knee_right[2, 2])
    return a, b


@numba.njit(cache=True)
def measure_step(kin: np.ndarray, knee_left: np.ndarray, knee_right: np.ndarray, w: float,
                 qx: float, qy: float, qz: float, gyro: np.ndarray, q: np.ndarray,
                 dq: np.ndarray, accel: np.ndarray, imu_fresh: bool, first: bool,
                 wheels: np.ndarray, rolls: np.ndarray, roll_signs: np.ndarray,
                 tuning: np.ndarray, state: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    """The estimator's measurement up to the pose estimator, on the dynamics' output
    `kin` (`wheelleg.robot.dynamics.Dynamics.kinematics`) and the knees' rotations, the
    attitude (w, qx, qy, qz), the low-passed gyro [rad/s] and joint rates `dq` [rad/s],
    the joint angles `q` [rad] and the accelerometer [m/s^2] (`imu_fresh`: not a
    dropout's held reading): the estimate's entries 0-11, 17 and 18 into `x`, the
    measurement's `state` (the torso's integrated yaw [rad], the wheels' low-passed
    spins [rad/s], the IMU's velocity [m/s] and acceleration [m/s^2]) updated, and into
    `out` what the pose estimator is handed: the wheels' absolute angles [rad] and
    spins [rad/s], the yaw rate [rad/s], still (1.0 or 0.0), the wheels' yaw rate
    [rad/s] (NaN: not usable), their mean rolling direction, the IMU's forward
    acceleration [m/s^2] (NaN: none) and its forward position from the axle [m].
    `NUMBA_DISABLE_JIT=1` runs it as Python."""
    dt, alpha, lever, radius, track = tuning[0], tuning[1], tuning[3], tuning[4], tuning[5]
    px, pz, vx, vz = kin[0], kin[2], kin[3], kin[5]
    ox, oy, c_h, s_h, spin0, spin1 = kin[6], kin[7], kin[9], kin[10], kin[14], kin[15]
    x[0] = atan2(px, pz)
    x[1] = (pz * vx - px * vz) / (px * px + pz * pz)
    x[2], x[3], x[4], x[5] = px, pz, vx, vz
    phi0, phi1 = wheel_angles(knee_left, knee_right, c_h, s_h, q, wheels)
    ux, uy, uz = 2.0 * (qx * qz - w * qy), 2.0 * (qy * qz + w * qx), 1.0 - 2.0 * (qx * qx + qy * qy)
    yaw_rate = ux * gyro[0] + uy * gyro[1] + uz * gyro[2]  # about the world vertical
    x[6], x[7] = radius * 0.5 * (spin0 + spin1), yaw_rate
    # The pendulum's wheel angles (7): their mean from the wheels, their difference
    # from the torso's yaw (the heading the operator steers). The wheels' own
    # difference also holds the legs scissoring fore and aft on their joints'
    # stiffness, the axle yawing against the torso (`models/scissor_yaw.py`), which
    # the rigid model has not; the balance controller's yaw model has it, measured
    # apart below.
    if not first:
        state[0] += yaw_rate * dt
    d, rate_d = lever * state[0], lever * yaw_rate
    phi_s, spin_s = 0.5 * (phi0 + phi1), 0.5 * (spin0 + spin1)
    x[8], x[9], x[10], x[11] = phi_s - d, phi_s + d, spin_s - rate_d, spin_s + rate_d
    # That scissor, measured where it is, in the legs' joints: the axle's heading
    # against the torso's (no tyre slip), and its rate through the rates' low-pass.
    torso = atan2(2.0 * (w * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    scissor = (atan2(s_h, c_h) - torso + pi) % (2 * pi) - pi
    if not first:
        step = (scissor - x[17] + pi) % (2 * pi) - pi
        x[18] += alpha * (step / dt - x[18])
    x[17] = scissor
    a = dt / tuning[6]
    lp0 = state[1] + a * (spin0 - state[1])
    lp1 = state[2] + a * (spin1 - state[2])
    state[1], state[2] = lp0, lp1
    a0, a1 = abs(lp0), abs(lp1)
    still = (a1 if a1 > a0 else a0) < tuning[7]  # Python's max(a0, a1)
    # The wheels' yaw rate, for the gyro's vertical bias: rolling along headings
    # swung by the hip roll, they differ in speed by the yaw rate times the track
    # times the cosine of the swing. Mean rolling direction of the drive wheels in
    # Sigma_w: each leg swings about its vertical hip-roll axis by `SIDE_SIGN * q_roll`
    # (to the left for +), which turns its wheel's heading right by as much (crawling;
    # zero when upright).
    dx = dy = 0.0
    for k in range(rolls.shape[0]):
        swing = roll_signs[k] * q[rolls[k]]
        dx += 0.5 * cos(swing)
        dy -= 0.5 * sin(swing)
    # Only with the legs straight below the hips (balancing, or crawling straight on):
    # with the wheels steered by a hip roll, or swinging, they scrub round.
    swing = swing_rate = 0.0
    for k in range(rolls.shape[0]):
        swing += roll_signs[k] * q[rolls[k]]
        swing_rate += roll_signs[k] * dq[rolls[k]]
    swing, swing_rate = swing / rolls.shape[0], swing_rate / rolls.shape[0]
    straight = abs(swing) < tuning[8] and abs(swing_rate) < tuning[9]
    wheel_yaw_rate = radius * (spin1 - spin0) / track if still or straight else np.nan
    # The IMU from the torso origin, world axes (R times its place in the torso).
    r0, r1, _ = _to_world(w, qx, qy, qz, tuning[10], tuning[11], tuning[12])
    a_fwd = np.nan
    imu_fwd = 0.0
    if not first:
        # For the slip watch: the IMU's acceleration along the heading (the specific
        # force in the world; gravity is vertical) and its position ahead of the axle.
        fx, fy, _ = _to_world(w, qx, qy, qz, accel[0], accel[1], accel[2])
        if imu_fresh:
            a_fwd = c_h * fx + s_h * fy
        ddx, ddy = r0 - ox, r1 - oy
        imu_fwd = c_h * ddx + s_h * ddy
    out[0], out[1], out[2], out[3], out[4] = phi0, phi1, spin0, spin1, yaw_rate
    out[5], out[6], out[7], out[8] = 1.0 if still else 0.0, wheel_yaw_rate, dx, dy
    out[9], out[10] = a_fwd, imu_fwd


@numba.njit(cache=True)
def imu_step(kin: np.ndarray, w: float, qx: float, qy: float, qz: float, gyro: np.ndarray,
             v_mps: float, first: bool, tuning: np.ndarray, state: np.ndarray,
             x: np.ndarray) -> None:
    """The estimator's measurement after the pose estimator: the torso's roll and pitch
    (ZYX) into `x`, and the IMU's acceleration in the map [m/s^2], low-passed, into the
    state: the derivative of its velocity, the axle's rolling velocity (`v_mps` [m/s]
    along Sigma_w's x) plus the joint chain from the axle up. `NUMBA_DISABLE_JIT=1` runs
    it as Python."""
    x[15] = atan2(2.0 * (w * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
    p = 2.0 * (w * qy - qz * qx)
    p = -1.0 if p < -1.0 else p  # Python's max(p, -1.0), then min(., 1.0)
    x[16] = asin(1.0 if p > 1.0 else p)
    c, s = kin[9], kin[10]
    # In the dynamics' frame (torso at the origin, world axes) the axle moves at
    # `axle_velocity`; on the ground it rolls at v along Sigma_w's x.
    ax, ay, az = kin[11], kin[12], kin[13]
    wx, wy, wz = _to_world(w, qx, qy, qz, gyro[0], gyro[1], gyro[2])
    rx, ry, rz = _to_world(w, qx, qy, qz, tuning[10], tuning[11], tuning[12])
    vx = c * v_mps - ax + (wy * rz - wz * ry)
    vy = s * v_mps - ay + (wz * rx - wx * rz)
    vz = -az + (wx * ry - wy * rx)
    if not first:
        dt = tuning[0]
        k = tuning[2] / dt
        a0, a1, a2 = state[6], state[7], state[8]
        state[6] = a0 + k * (vx - state[3] - dt * a0)
        state[7] = a1 + k * (vy - state[4] - dt * a1)
        state[8] = a2 + k * (vz - state[5] - dt * a2)
    state[3], state[4], state[5] = vx, vy, vz


@numba.njit(cache=True)
def _to_world(w: float, x: float, y: float, z: float, vx: float, vy: float,
              vz: float) -> tuple[float, float, float]:
    """A torso-frame vector in the world, R v
    (`wheelleg.control.attitude.AttitudeFilter.to_world`)."""
    a, b, c = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
    d, e, f = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
    g, h, i = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
    return (a * vx + b * vy + c * vz, d * vx + e * vy + f * vz, g * vx + h * vy + i * vz)
