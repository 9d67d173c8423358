"""The compiled cycle of the estimator (`control.estimator`'s kernels: the rates'
low-pass, the measurement, the prediction's arithmetic) against the Python cycle they
replaced, kept here as the oracle: bit for bit the same estimate, prediction, pose,
stillness, calibration and IMU acceleration over random readings -- standing still and
driving, the legs swung by the hip rolls, IMU dropouts, the heading across +-pi, with
and without latency, predicted by the pendulum or carried on -- so that a run's
results did not change."""

from __future__ import annotations

from math import asin, atan2, cos, pi, sin

import numpy as np

from as_python import already_python, run_as_python
from wheelleg.control.estimator import _CARRIED, _PENDULUM, Estimator, EstimatorConfig
from wheelleg.control.pose import Pose2D
from wheelleg.control.types import Command, Observation
from wheelleg.robot.dynamics import Dynamics
from wheelleg.robot.joints import INDEX, N_ACTUATED, WHEELS
from wheelleg.robot.params import DEFAULT, GRAVITY_MPS2, SIDE_SIGN


class ReferenceEstimator(Estimator):
    """`Estimator` with its measurement as Python (as it was before the kernels)."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        m = self.dyn.model
        self._knees = [m.getJointId(f"{s}_knee") for s in self.params.sides]
        self._rolls = [(INDEX[f"{s}_hip_roll"], SIDE_SIGN[s]) for s in self.params.sides]
        self._yaw = 0.0
        self._spin = (0.0, 0.0)
        self._v_imu = (0.0, 0.0, 0.0)
        self._a_imu = (0.0, 0.0, 0.0)

    def update(self, obs):
        if obs is self._last:
            return self.x
        first = self._last is None
        self._last = obs
        att = self.attitude
        if first:
            self._start(obs)
        else:
            dt = obs.time_s - self._t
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

    def _predict(self):
        x, m, h = self.x, self.measured, self._ahead
        x[:] = m
        if h <= 0.0:
            return
        if self.balancing and self.predictor is not None:
            x[_PENDULUM] = self.predictor.predict(m[_PENDULUM])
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

    def _wheel_angles(self, obs):
        dyn = self.dyn
        cos_h, sin_h = dyn.heading
        q = obs.q
        out = []
        for k, qi in enumerate(self._wheels):
            zx, zy, zz = dyn.rotation(self._knees[k])[:, 2].tolist()
            out.append(q[qi] + atan2(cos_h * zx + sin_h * zy, zz))
        return out[0], out[1]

    def _measure(self, obs, first):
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
        yaw_rate = ux * gx + uy * gy + uz * gz
        x[6], x[7] = self.wheel_radius * 0.5 * (spin[0] + spin[1]), yaw_rate
        if not first:
            self._yaw += yaw_rate * self.dt
        d, rate_d = self._yaw_lever * self._yaw, self._yaw_lever * yaw_rate
        phi_s, spin_s = 0.5 * (phi[0] + phi[1]), 0.5 * (spin[0] + spin[1])
        x[8], x[9], x[10], x[11] = phi_s - d, phi_s + d, spin_s - rate_d, spin_s + rate_d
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
        wheel_dir = self._wheel_dir(obs)
        swing = sum(sign * obs.q[i] for i, sign in self._rolls) / len(self._rolls)
        swing_rate = sum(sign * self._dq[i] for i, sign in self._rolls) / len(self._rolls)
        c = self.config
        straight = abs(swing) < c.swing_rad and abs(swing_rate) < c.swing_rate_radps
        self._wheel_yaw_rate = (self.wheel_radius * (spin[1] - spin[0]) / self._track
                                if still or straight else None)
        heading = dyn.heading
        r_imu = att.to_world(self._imu_offset)
        if first:
            self.pose.v_mps = x[6]
        else:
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

    def _wheel_dir(self, obs):
        dx = dy = 0.0
        q = obs.q
        for i, sign in self._rolls:
            swing = sign * q[i]
            dx += 0.5 * cos(swing)
            dy -= 0.5 * sin(swing)
        return dx, dy

    def _imu_acceleration(self, heading, r_imu, first):
        c, s = heading
        v = self.pose.v_mps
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


def _bits(a) -> np.ndarray:
    return np.asarray(a, dtype=float).view(np.int64)


def _same(est: Estimator, ref: ReferenceEstimator) -> None:
    np.testing.assert_array_equal(_bits(est.x), _bits(ref.x))
    np.testing.assert_array_equal(_bits(est.measured), _bits(ref.measured))
    np.testing.assert_array_equal(_bits(est._a_imu), _bits(ref._a_imu))
    np.testing.assert_array_equal(_bits(est.attitude.q), _bits(ref.attitude.q))
    p, r = est.pose, ref.pose
    np.testing.assert_array_equal(
        _bits([p.x_m, p.y_m, p.heading_rad, p.v_mps, p.yaw_rate_radps, p.distance_m]),
        _bits([r.x_m, r.y_m, r.heading_rad, r.v_mps, r.yaw_rate_radps, r.distance_m]))
    assert (est.still, est.calibrated, est._still_since, p.slip.slipping) == \
        (ref.still, ref.calibrated, ref._still_since, r.slip.slipping)
    assert (est._wheel_yaw_rate is None and ref._wheel_yaw_rate is None) or \
        est._wheel_yaw_rate == ref._wheel_yaw_rate


def check(cycles: int) -> None:
    """`cycles` random readings per case, compiled against the oracle."""
    rng = np.random.default_rng(19)
    dyn_a, dyn_b = Dynamics(DEFAULT), Dynamics(DEFAULT)
    seen = {"still": 0, "swung": 0, "dropout": 0, "wrapped": 0, "calibrated": 0,
            "no_wheel_yaw": 0}
    for latency, heading, balancing in ((0.0, 0.3, False), (0.004, pi - 0.002, True),
                                        (0.015, -pi + 0.001, True), (0.002, 1.0, False)):
        config = EstimatorConfig(command_latency_s=0.001 if latency else 0.0,
                                 calibration_s=0.05)
        est = Estimator(dyn_a, config, Pose2D(1.0, -2.0, heading), start_pitch_rad=0.1)
        ref = ReferenceEstimator(dyn_b, config, Pose2D(1.0, -2.0, heading),
                                 start_pitch_rad=0.1)
        q = rng.normal(0.0, 0.3, N_ACTUATED)
        for k in range(cycles):
            segment = (k // 60) % 4  # still, driving, swung by the hip rolls, turning
            dq = rng.normal(0.0, 0.5 if segment else 1e-3, N_ACTUATED)
            if segment == 0:
                dq[list(WHEELS)] = rng.normal(0.0, 0.01, 2)
            else:
                dq[list(WHEELS)] = rng.normal(8.0 if segment == 1 else -3.0, 2.0, 2)
            q = q + 0.001 * dq
            if segment == 2:
                q[INDEX["left_hip_roll"]] = 0.05 * sin(0.01 * k)
            obs = Observation(
                time_s=0.001 * k, imu_gyro_radps=rng.normal(0.0, 0.4 if segment == 3 else 0.05, 3),
                imu_accel_mps2=np.array((0.0, 0.0, GRAVITY_MPS2)) + rng.normal(0.0, 0.5, 3),
                q=q.copy(), dq=dq, ankle_force_n=rng.normal(0.0, 50.0, (2, 3)),
                ankle_torque_nm=rng.normal(0.0, 5.0, (2, 3)), latency_s=latency,
                imu_age_s=0.003 if k % 37 == 5 else 0.0)
            est.update(obs)
            ref.update(obs)
            _same(est, ref)
            if balancing and k == 10:
                for e in (est, ref):
                    e.balancing = True
                    e.pendulum_model(0.55, 18.0, 1.2)
                    e.yaw_model(np.eye(4) * -0.3 + 0.01, np.full((4, 1), 0.2))
            cmd = Command(tau_ff=rng.normal(0.0, 5.0, N_ACTUATED),
                          kp=rng.uniform(0.0, 50.0, N_ACTUATED),
                          q_ref=rng.normal(0.0, 0.3, N_ACTUATED),
                          kd=rng.uniform(0.0, 2.0, N_ACTUATED),
                          dq_ref=rng.normal(0.0, 1.0, N_ACTUATED))
            est.sent(cmd, obs)
            ref.sent(cmd, obs)
            seen["still"] += est.still
            seen["swung"] += segment == 2
            seen["dropout"] += obs.imu_age_s > 0.0
            seen["wrapped"] += abs(est.x[14]) > pi
            seen["calibrated"] += est.calibrated
            seen["no_wheel_yaw"] += est._wheel_yaw_rate is None
    # The comparison covered each branch.
    assert all(n > 0 for n in seen.values()), seen


def test_the_compiled_measurement_matches_the_python_one_bit_for_bit():
    check(1500)


@already_python
def test_the_measurement_kernels_as_python_match_the_python_one_bit_for_bit():
    run_as_python("test_estimator_kernel", "check(300)")
