"""The torso attitude from the IMU's gyro and accelerometer: an explicit complementary
filter (Mahony, Hamel and Pflimlin, 2008) with the gyro bias estimated online.

The gyro, less its estimated bias, is integrated into the attitude quaternion; the
accelerometer pulls the estimate's vertical toward the measured one. On a robot that
accelerates (balancing leans into every speed change), the accelerometer reads gravity
plus the IMU's own acceleration, so the estimator hands in that acceleration as the
kinematics give it (wheel odometry and the joint chain, `Estimator`) and the filter
compares the vertical with what is left. The correction's integral is the gyro bias
about the two horizontal axes. About the vertical, gravity tells nothing and there is
no magnetometer: the heading is the integrated gyro and drifts with its bias and noise.
That bias is learnt, slowly, from the yaw rate the wheels measure while the robot drives
straight or stands (where they measure it well, with no scrub); through a turn the
heading is the gyro's alone.

Conventions: the attitude is world-from-torso, (w, x, y, z); the world here is the
odometry frame, whose heading the caller fixes at the start (`reset`). Plain floats
throughout: this runs every cycle, on three-vectors; the update is one compiled kernel
(`attitude_step`, numba).
"""

from __future__ import annotations

from dataclasses import dataclass
from math import cos, isnan, sqrt

import numba
import numpy as np

from wheelleg.robot.params import GRAVITY_MPS2


@dataclass(frozen=True)
class AttitudeConfig:
    """Tuning of the attitude filter (assumed values, each with its reason)."""

    tilt_gain_radps: float = 1.0
    """k_P: rate at which the accelerometer pulls the tilt [1/s]. The accelerometer's noise
    (0.004 rad a sample as a tilt) then averages to 0.1 mrad, and what the kinematics miss
    of the IMU's acceleration (a few per cent) is filtered over a second."""
    bias_gain_radps2: float = 0.25
    """k_I: the correction's integral, the horizontal gyro bias [1/s^2]: with k_P the tilt
    error settles critically damped, in about 4 s."""
    realign_rad: float = 0.35
    """A tilt error this large (20 deg) between the estimate and a reading of gravity
    alone, held for `realign_s`, re-aligns the tilt to the accelerometer at once: the
    complementary filter would take seconds to turn that far, and such an error is no
    sensor noise but an attitude lost (an IMU that froze and came back)."""
    realign_s: float = 0.05
    """[s]"""
    accel_gate_mps2: float = 1.5
    """The accelerometer is left out of a cycle whose reading, less the kinematic
    acceleration, is this far from g [m/s^2]: an impact or a slip, not gravity."""
    heading_bias_time_s: float = 2.0
    """Time constant of the vertical gyro bias learnt from the wheels' yaw rate [s]: the
    wheels' rate noise (quantised encoders) then averages to 1e-4 rad/s."""
    still_bias_time_s: float = 0.5
    """... and while the wheels stand still [s]: the yaw rate is then zero, exactly, with
    no scrub to err by (the gyro's own noise averages to 2e-4 rad/s)."""
    still_rate_radps: float = 0.02
    """The wheels' yaw rate is trusted for the bias only while the gyro's is below this
    [rad/s]: driving straight or standing (a turn scrubs the tyres)."""
    compare_time_s: float = 0.2
    """Time constant of the low-pass on both yaw rates before they are compared [s]."""
    bias_step_radps: float = 0.005
    """Largest difference of the two rates taken for a bias [rad/s]: three times the
    IMU's residual bias."""


class AttitudeFilter:
    """Torso attitude and gyro bias from the IMU; `update` once per reading."""

    def __init__(self, config: AttitudeConfig | None = None) -> None:
        self.config = c = config or AttitudeConfig()
        self._state = np.zeros(_STATE)
        """The filter's state for the kernel: attitude (4), bias (3), rate (3), the two
        low-passed yaw rates [rad/s], the time the tilt has been lost and the wheels'
        rate known [s]."""
        self._gains = np.array((c.tilt_gain_radps, c.bias_gain_radps2, cos(c.realign_rad),
                                c.realign_s, c.accel_gate_mps2, c.heading_bias_time_s,
                                c.still_bias_time_s, c.still_rate_radps, c.compare_time_s,
                                c.bias_step_radps, GRAVITY_MPS2))
        self.q = (1.0, 0.0, 0.0, 0.0)
        self.bias = [0.0, 0.0, 0.0]
        """Estimated gyro bias, torso frame [rad/s]."""
        self.rate = (0.0, 0.0, 0.0)
        """The last gyro reading less the bias, torso frame [rad/s]."""

    @property
    def q(self) -> tuple[float, float, float, float]:
        """Attitude, world-from-torso (w, x, y, z)."""
        return self._q

    @q.setter
    def q(self, value: tuple[float, float, float, float]) -> None:
        self._q = value
        self._state[:4] = value

    # -- the attitude as a caller reads it --------------------------------------------

    @property
    def quat(self) -> np.ndarray:
        """Attitude (w, x, y, z), world-from-torso."""
        return np.array(self.q)

    def up(self) -> tuple[float, float, float]:
        """The world vertical in the torso frame: R^T z, the third row of R."""
        w, x, y, z = self.q
        return (2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y))

    def matrix(self) -> tuple[tuple[float, float, float], ...]:
        """The rotation matrix R (world-from-torso) of the attitude, by rows."""
        w, x, y, z = self.q
        return ((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
                (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
                (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)))

    def to_body(self, v: tuple[float, float, float]) -> tuple[float, float, float]:
        """A world vector in the torso frame, R^T v."""
        (a, b, c), (d, e, f), (g, h, i) = self.matrix()
        vx, vy, vz = v
        return (a * vx + d * vy + g * vz, b * vx + e * vy + h * vz, c * vx + f * vy + i * vz)

    def to_world(self, v: tuple[float, float, float]) -> tuple[float, float, float]:
        """A torso-frame vector in the world, R v."""
        (a, b, c), (d, e, f), (g, h, i) = self.matrix()
        vx, vy, vz = v
        return (a * vx + b * vy + c * vz, d * vx + e * vy + f * vz, g * vx + h * vy + i * vz)

    def vertical_rate(self) -> float:
        """Rate about the world vertical [rad/s] of the bias-corrected gyro."""
        ux, uy, uz = self.up()
        gx, gy, gz = self.rate
        return ux * gx + uy * gy + uz * gz

    # -- the filter --------------------------------------------------------------------

    def at_rest(self, accel_mps2: np.ndarray) -> bool:
        """The reading [m/s^2] is gravity's reaction alone, as far as its size tells."""
        return abs(float(np.linalg.norm(accel_mps2)) - GRAVITY_MPS2) < self.config.accel_gate_mps2

    def reset(self, up: np.ndarray) -> None:
        """Start with the world vertical at `up` in the torso frame (an accelerometer
        reading at rest, or the pose's nominal vertical), no heading (turn it with
        `rotate_heading`)."""
        fx, fy, fz = _unit(up.tolist())
        # The rotation taking the measured up (torso frame) to the world's z.
        w, x, y = 1.0 + fz, fy, -fx
        n = sqrt(w * w + x * x + y * y)
        self.q = (w / n, x / n, y / n, 0.0) if n > 1e-9 else (0.0, 1.0, 0.0, 0.0)

    def rotate_heading(self, angle_rad: float) -> None:
        """Turn the attitude about the world vertical by `angle_rad` [rad]."""
        c, s = np.cos(0.5 * angle_rad), np.sin(0.5 * angle_rad)
        w, x, y, z = self.q
        self.q = (c * w - s * z, c * x - s * y, c * y + s * x, c * z + s * w)

    def update(self, dt_s: float, gyro_radps: np.ndarray, accel_mps2: np.ndarray,
               accel_world_mps2: tuple[float, float, float] = (0.0, 0.0, 0.0),
               wheel_yaw_rate_radps: float | None = None, still: bool = False) -> None:
        """Integrate one reading over `dt_s` [s]: gyro [rad/s] and accelerometer [m/s^2]
        in the torso frame, the IMU's own acceleration in the world by the kinematics
        [m/s^2], and the yaw rate the wheels measure [rad/s] (None: not known), and
        whether they stand still."""
        st = self._state
        st[4:7] = self.bias
        kx, ky, kz = accel_world_mps2
        attitude_step(dt_s, gyro_radps, accel_mps2, kx, ky, kz,
                      np.nan if wheel_yaw_rate_radps is None else wheel_yaw_rate_radps,
                      still, st, self._gains)
        w, x, y, z, bx, by, bz, gx, gy, gz = st[:10].tolist()
        self._q = (w, x, y, z)
        self.bias = [bx, by, bz]
        self.rate = (gx, gy, gz)


_STATE = 14
"""Entries of the filter's state (the attitude filter's packed state)."""


@numba.njit(cache=True)
def attitude_step(dt_s: float, gyro_radps: np.ndarray, accel_mps2: np.ndarray, kx: float,
                  ky: float, kz: float, wheel_yaw_rate_radps: float, still: bool,
                  state: np.ndarray, gains: np.ndarray) -> None:
    """`AttitudeFilter.update` on its `state` in place (its packed state), the
    config as the filter packs it; (kx, ky, kz) the kinematic acceleration in the
    world [m/s^2], the wheels' yaw rate NaN when not known. `NUMBA_DISABLE_JIT=1` runs
    it as Python."""
    kp, kb, realign_cos, realign_s, gate = gains[0], gains[1], gains[2], gains[3], gains[4]
    heading_tau, still_tau, still_rate, compare_s, step = (gains[5], gains[6], gains[7],
                                                           gains[8], gains[9])
    g = gains[10]
    w, x, y, z = state[0], state[1], state[2], state[3]
    bx, by, bz = state[4], state[5], state[6]
    vertical, wheel, lost_s, known_s = state[10], state[11], state[12], state[13]
    gx, gy, gz = gyro_radps[0] - bx, gyro_radps[1] - by, gyro_radps[2] - bz
    state[7], state[8], state[9] = gx, gy, gz
    ux, uy, uz = 2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)
    # Accelerometer: the specific force less the kinematic acceleration is gravity's
    # reaction, straight up; e = measured x estimated vertical pulls them together. The
    # kinematic acceleration into the torso frame, R^T k.
    r00, r01, r02 = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
    r10, r11, r12 = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
    r20, r21, r22 = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
    fx = accel_mps2[0] - (r00 * kx + r10 * ky + r20 * kz)
    fy = accel_mps2[1] - (r01 * kx + r11 * ky + r21 * kz)
    fz = accel_mps2[2] - (r02 * kx + r12 * ky + r22 * kz)
    norm = sqrt(fx * fx + fy * fy + fz * fz)
    ex = ey = ez = 0.0
    if abs(norm - g) < gate:
        fx, fy, fz = fx / norm, fy / norm, fz / norm
        if fx * ux + fy * uy + fz * uz < realign_cos:
            lost_s += dt_s
            if lost_s >= realign_s:
                # Re-aligned: the attitude turned by the least rotation that puts its
                # vertical at the measured one (q_b, torso frame), the heading kept.
                qw, qx = 1.0 + ux * fx + uy * fy + uz * fz, uy * fz - uz * fy
                qy, qz = uz * fx - ux * fz, ux * fy - uy * fx
                n = sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
                if n >= 1e-9:
                    qw, qx, qy, qz = qw / n, qx / n, qy / n, qz / n
                    # The world-from-torso attitude composed with q_b^-1.
                    w, x, y, z = (w * qw + x * qx + y * qy + z * qz,
                                  -w * qx + x * qw - y * qz + z * qy,
                                  -w * qy + x * qz + y * qw - z * qx,
                                  -w * qz - x * qy + y * qx + z * qw)
                    lost_s = 0.0
                    ux = 2.0 * (x * z - w * y)
                    uy = 2.0 * (y * z + w * x)
                    uz = 1.0 - 2.0 * (x * x + y * y)
        else:
            lost_s = 0.0
        ex, ey, ez = fy * uz - fz * uy, fz * ux - fx * uz, fx * uy - fy * ux
        ki = kb * dt_s
        bx, by, bz = bx - ki * ex, by - ki * ey, bz - ki * ez
        ex, ey, ez = kp * ex, kp * ey, kp * ez
    # Both yaw rates low-passed alike before they are compared: the wheels' is noisy
    # (quantised encoders, the legs' scissoring). Compared only once the wheels' has
    # been known for a few time constants of the low-pass; gated on the gyro's rate
    # (gating on a noisy reading biases what it lets by); a difference larger than any
    # bias is a slip or a transient (a turn's start, the tyres' scrub): left out.
    a = dt_s / compare_s
    vertical += a * (ux * gx + uy * gy + uz * gz - vertical)
    if isnan(wheel_yaw_rate_radps):
        wheel, known_s = vertical, 0.0
    else:
        wheel += a * (wheel_yaw_rate_radps - wheel)
        known_s += dt_s
        d = vertical - wheel
        if known_s > 3.0 * compare_s and abs(vertical) < still_rate and abs(d) < step:
            k = d * dt_s / (still_tau if still else heading_tau)
            bx, by, bz = bx + k * ux, by + k * uy, bz + k * uz
    wx, wy, wz = gx + ex, gy + ey, gz + ez
    # q <- q (x) exp(omega dt / 2), to first order, renormalised.
    h = 0.5 * dt_s
    w, x, y, z = (w - h * (x * wx + y * wy + z * wz), x + h * (w * wx + y * wz - z * wy),
                  y + h * (w * wy + z * wx - x * wz), z + h * (w * wz + x * wy - y * wx))
    n = sqrt(w * w + x * x + y * y + z * z)
    state[0], state[1], state[2], state[3] = w / n, x / n, y / n, z / n
    state[4], state[5], state[6] = bx, by, bz
    state[10], state[11], state[12], state[13] = vertical, wheel, lost_s, known_s


def _unit(v: list[float]) -> tuple[float, float, float]:
    x, y, z = v
    n = sqrt(x * x + y * y + z * z)
    return (x / n, y / n, z / n) if n > 0.0 else (0.0, 0.0, 1.0)
