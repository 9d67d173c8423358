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
_CARRIED = [(IDX[a], IDX[b]) for a, b in (
    ("theta_rad", "theta_dot_radps"), ("com_x_m", "com_vx_mps"), ("com_z_m", "com_vz_mps"),
    ("phi_left_rad", "phi_dot_left_radps"), ("phi_right_rad", "phi_dot_right_radps"),
    ("scissor_rad", "scissor_rate_radps"))]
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
        self._spin = (0.0, 0.0)
        """The wheels' spins, low-passed over `still_time_s` [rad/s]."""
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
        self._knees = [m.getJointId(f"{s}_knee") for s in params.sides]
        self._rolls = [(INDEX[f"{s}_hip_roll"], SIDE_SIGN[s]) for s in params.sides]
        self._wheels = list(WHEELS)
        self._imu_offset = next(tuple(pos) for b in build_tree(params).bodies
                                for name, pos in b.sites if name == IMU_SITE)
        """The IMU in the torso frame [m]."""
        self._yaw = 0.0
        """The torso's yaw, integrated from the start [rad]."""
        self._yaw_lever = params.geometry.wheel_distance / (2.0 * self.wheel_radius)
        """Wheel half-difference angle per radian of yaw, L_3 / (2 R_w) [-]."""
        self._v_imu = (0.0, 0.0, 0.0)
        self._a_imu = (0.0, 0.0, 0.0)
        self._wheel_yaw_rate: float | None = None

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
            self._gyro += self._alpha * (np.array(att.rate) - self._gyro)
            self._dq += self._alpha * (obs.dq - self._dq)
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
        """Absolute wheel angles [rad]: the encoder plus the calf's pitch about the axle,
        atan2 of the Sigma_w x and z components of the calf's z axis (after `dyn.update`)."""
        dyn = self.dyn
        cos_h, sin_h = dyn.heading
        q = obs.q
        out = []
        for k, qi in enumerate(self._wheels):
            zx, zy, zz = dyn.rotation(self._knees[k])[:, 2].tolist()
            out.append(q[qi] + atan2(cos_h * zx + sin_h * zy, zz))
        return out[0], out[1]

    def _measure(self, obs: Observation, first: bool) -> None:
        dyn, att = self.dyn, self.attitude
        dyn.update(att.quat, obs.q, self._gyro, self._dq)
        px, _, pz = dyn.body_com().tolist()
        vx, _, vz = dyn.body_com_velocity().tolist()
        x = self.measured
        x[0] = atan2(px, pz)
        x[1] = (pz * vx - px * vz) / (px * px + pz * pz)
        x[2], x[3], x[4], x[5] = px, pz, vx, vz
        phi = self._wheel_angles(obs)
        spin = dyn.wheel_spin
        ux, uy, uz = att.up()
        gx, gy, gz = self._gyro.tolist()
        yaw_rate = ux * gx + uy * gy + uz * gz  # about the world vertical
        x[6], x[7] = self.wheel_radius * 0.5 * (spin[0] + spin[1]), yaw_rate
        # The pendulum's wheel angles (7): their mean from the wheels, their difference
        # from the torso's yaw (the heading the operator steers). The wheels' own
        # difference also holds the legs scissoring fore and aft on their joints'
        # stiffness, the axle yawing against the torso (`models/scissor_yaw.py`), which
        # the rigid model has not; the balance controller's yaw model has it, measured
        # apart below.
        if not first:
            self._yaw += yaw_rate * self.dt
        d, rate_d = self._yaw_lever * self._yaw, self._yaw_lever * yaw_rate
        phi_s, spin_s = 0.5 * (phi[0] + phi[1]), 0.5 * (spin[0] + spin[1])
        x[8], x[9], x[10], x[11] = phi_s - d, phi_s + d, spin_s - rate_d, spin_s + rate_d
        # That scissor, measured where it is, in the legs' joints: the axle's heading
        # against the torso's (no tyre slip), and its rate through the rates' low-pass.
        c_h, s_h = dyn.heading
        w, qx, qy, qz = att.q
        torso = atan2(2.0 * (w * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        scissor = (atan2(s_h, c_h) - torso + pi) % (2 * pi) - pi
        if not first:
            step = (scissor - x[17] + pi) % (2 * pi) - pi
            x[18] += self._alpha * (step / self.dt - x[18])
        x[17] = scissor
        a = self.dt / self.config.still_time_s
        self._spin = lp = (self._spin[0] + a * (spin[0] - self._spin[0]),
                           self._spin[1] + a * (spin[1] - self._spin[1]))
        self.still = still = max(abs(lp[0]), abs(lp[1])) < self.config.still_spin_radps
        self._still_since = (self._still_since if still and self._still_since is not None
                             else obs.time_s if still else None)
        if not self.calibrated and self._still_since is not None and \
                obs.time_s - self._still_since >= self.config.calibration_s:
            self.calibrated = True
        # The wheels' yaw rate, for the gyro's vertical bias: rolling along headings
        # swung by the hip roll, they differ in speed by the yaw rate times the track
        # times the cosine of the swing.
        wheel_dir = self._wheel_dir(obs)
        # Only with the legs straight below the hips (balancing, or crawling straight on):
        # with the wheels steered by a hip roll, or swinging, they scrub round.
        swing = sum(sign * obs.q[i] for i, sign in self._rolls) / len(self._rolls)
        swing_rate = sum(sign * self._dq[i] for i, sign in self._rolls) / len(self._rolls)
        c = self.config
        straight = abs(swing) < c.swing_rad and abs(swing_rate) < c.swing_rate_radps
        self._wheel_yaw_rate = (self.wheel_radius * (spin[1] - spin[0]) / self._track
                                if still or straight else None)
        heading = dyn.heading
        r_imu = att.to_world(self._imu_offset)  # the IMU from the torso origin, world axes
        if first:
            self.pose.v_mps = x[6]
        else:
            # For the slip watch: the IMU's acceleration along the heading (the specific
            # force in the world; gravity is vertical) and its position ahead of the axle.
            fx, fy, _ = att.to_world(tuple(obs.imu_accel_mps2.tolist()))
            a_fwd = heading[0] * fx + heading[1] * fy if obs.imu_age_s == 0.0 else None
            imu = dyn.to_wheel_frame(r_imu)
            self.pose.update(self.dt, heading, phi, spin, wheel_dir, yaw_rate, a_fwd,
                             float(imu[0]))
        x[12], x[13], x[14] = self.pose.x_m, self.pose.y_m, self.pose.heading_rad
        w, qx, qy, qz = att.q
        x[15] = atan2(2.0 * (w * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
        x[16] = asin(min(max(2.0 * (w * qy - qz * qx), -1.0), 1.0))
        self._imu_acceleration(heading, r_imu, first)

    def _wheel_dir(self, obs: Observation) -> tuple[float, float]:
        """Mean rolling direction of the drive wheels in Sigma_w: each leg swings about
        its vertical hip-roll axis by `SIDE_SIGN * q_roll` (to the left for +), which
        turns its wheel's heading right by as much (crawling; zero when upright)."""
        dx = dy = 0.0
        q = obs.q
        for i, sign in self._rolls:
            swing = sign * q[i]
            dx += 0.5 * cos(swing)
            dy -= 0.5 * sin(swing)
        return dx, dy

    def _imu_acceleration(self, heading: tuple[float, float],
                          r_imu: tuple[float, float, float], first: bool) -> None:
        """The IMU's acceleration in the map [m/s^2], low-passed: the derivative of its
        velocity, the axle's rolling velocity plus the joint chain from the axle up
        (`r_imu`: the IMU from the torso origin in world axes [m])."""
        c, s = heading
        v = self.pose.v_mps
        # In the dynamics' frame (torso at the origin, world axes) the axle moves at
        # `axle_velocity`; on the ground it rolls at v along Sigma_w's x.
        ax, ay, az = self.dyn.axle_velocity
        wx, wy, wz = self.attitude.to_world(tuple(self._gyro.tolist()))
        rx, ry, rz = r_imu
        vx = c * v - ax + (wy * rz - wz * ry)
        vy = s * v - ay + (wz * rx - wx * rz)
        vz = -az + (wx * ry - wy * rx)
        if not first:
            a, k = self._a_imu, self._alpha_acc / self.dt
            px, py, pz = self._v_imu
            self._a_imu = (a[0] + k * (vx - px - self.dt * a[0]),
                           a[1] + k * (vy - py - self.dt * a[1]),
                           a[2] + k * (vz - pz - self.dt * a[2]))
        self._v_imu = (vx, vy, vz)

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
            k = self._yaw_lever
            z = self.predictor.predict_yaw(np.array((
                0.5 * (m[9] - m[8]), k * m[17], 0.5 * (m[11] - m[10]), k * m[18])))
            phi_s, rate_s = 0.5 * (x[8] + x[9]), 0.5 * (x[10] + x[11])
            x[8], x[9], x[10], x[11] = phi_s - z[0], phi_s + z[0], rate_s - z[2], rate_s + z[2]
            x[17], x[18] = z[1] / k, z[3] / k
            x[6] = self.wheel_radius * 0.5 * (x[10] + x[11])
            r = np.hypot(m[2], m[3])
            x[2], x[3] = r * sin(x[0]), r * cos(x[0])
            x[4] = m[4] + (x[1] - m[1]) * m[3]
        else:
            for i, j in _CARRIED:
                x[i] = m[i] + m[j] * h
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
