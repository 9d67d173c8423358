"""The compiled attitude filter (`control.attitude.attitude_step`) against the Python
filter it replaced, kept here as the oracle: the same attitude, gyro bias and rate to
1e-12 over random sequences of readings -- tilted and turning, accelerating, with the
accelerometer gated out by an impact, the attitude lost and re-aligned, the wheels'
yaw rate known or not, standing still or driving."""

from __future__ import annotations

from math import cos, sqrt

import numpy as np

from as_python import already_python, run_as_python
from wheelleg.control.attitude import AttitudeFilter
from wheelleg.robot.params import GRAVITY_MPS2


class ReferenceAttitude(AttitudeFilter):
    """`AttitudeFilter` with its update as Python (as it was before the kernel)."""

    def __init__(self) -> None:
        super().__init__()
        self._vertical = self._wheel = 0.0
        self._lost_s = 0.0
        self._realign_cos = cos(self.config.realign_rad)
        self._known_s = 0.0
        self.realigned = self.learnt = 0

    def _realign(self, up: tuple[float, float, float]) -> None:
        """Turn the attitude by the least rotation that puts its vertical at `up` (torso
        frame, unit): the tilt re-aligned, the heading kept."""
        ux, uy, uz = self.up()
        fx, fy, fz = up
        # The rotation taking up (now) to the measured up, in the torso frame: q_b.
        w, x, y, z = (1.0 + ux * fx + uy * fy + uz * fz, uy * fz - uz * fy,
                      uz * fx - ux * fz, ux * fy - uy * fx)
        n = sqrt(w * w + x * x + y * y + z * z)
        if n < 1e-9:
            return
        w, x, y, z = w / n, x / n, y / n, z / n
        self.realigned += 1
        # The world-from-torso attitude composed with q_b^-1: the measured up maps to z.
        a, b, c, d = self.q
        self.q = (a * w + b * x + c * y + d * z, -a * x + b * w - c * z + d * y,
                  -a * y + b * z + c * w - d * x, -a * z - b * y + c * x + d * w)
        self._lost_s = 0.0

    def update(self, dt_s: float, gyro_radps: np.ndarray, accel_mps2: np.ndarray,
               accel_world_mps2: tuple[float, float, float] = (0.0, 0.0, 0.0),
               wheel_yaw_rate_radps: float | None = None, still: bool = False) -> None:
        """Integrate one reading over `dt_s` [s]: gyro [rad/s] and accelerometer [m/s^2]
        in the torso frame, the IMU's own acceleration in the world by the kinematics
        [m/s^2], and the yaw rate the wheels measure [rad/s] (None: not known), and
        whether they stand still."""
        c = self.config
        bx, by, bz = self.bias
        gx, gy, gz = gyro_radps.tolist()
        gx, gy, gz = gx - bx, gy - by, gz - bz
        self.rate = (gx, gy, gz)
        ux, uy, uz = self.up()
        # Accelerometer: the specific force less the kinematic acceleration is gravity's
        # reaction, straight up; e = measured x estimated vertical pulls them together.
        ax, ay, az = accel_mps2.tolist()
        kx, ky, kz = self.to_body(accel_world_mps2)
        fx, fy, fz = ax - kx, ay - ky, az - kz
        norm = sqrt(fx * fx + fy * fy + fz * fz)
        ex = ey = ez = 0.0
        if abs(norm - GRAVITY_MPS2) < c.accel_gate_mps2:
            fx, fy, fz = fx / norm, fy / norm, fz / norm
            if fx * ux + fy * uy + fz * uz < self._realign_cos:
                self._lost_s += dt_s
                if self._lost_s >= c.realign_s:
                    self._realign((fx, fy, fz))
                    ux, uy, uz = self.up()
            else:
                self._lost_s = 0.0
            ex, ey, ez = fy * uz - fz * uy, fz * ux - fx * uz, fx * uy - fy * ux
            ki = c.bias_gain_radps2 * dt_s
            bx, by, bz = bx - ki * ex, by - ki * ey, bz - ki * ez
            kp = c.tilt_gain_radps
            ex, ey, ez = kp * ex, kp * ey, kp * ez
        # Both yaw rates low-passed alike before they are compared: the wheels' is noisy
        # (quantised encoders, the legs' scissoring). Compared only once the wheels' has
        # been known for a few time constants of the low-pass; gated on the gyro's rate
        # (gating on a noisy reading biases what it lets by); a difference larger than any
        # bias is a slip or a transient (a turn's start, the tyres' scrub): left out.
        a = dt_s / c.compare_time_s
        self._vertical += a * (ux * gx + uy * gy + uz * gz - self._vertical)
        if wheel_yaw_rate_radps is None:
            self._wheel, self._known_s = self._vertical, 0.0
        else:
            self._wheel += a * (wheel_yaw_rate_radps - self._wheel)
            self._known_s += dt_s
            d = self._vertical - self._wheel
            if self._known_s > 3.0 * c.compare_time_s and \
                    abs(self._vertical) < c.still_rate_radps and abs(d) < c.bias_step_radps:
                k = d * dt_s / (c.still_bias_time_s if still else c.heading_bias_time_s)
                self.learnt += 1
                bx, by, bz = bx + k * ux, by + k * uy, bz + k * uz
        self.bias = [bx, by, bz]
        wx, wy, wz = gx + ex, gy + ey, gz + ez
        # q <- q (x) exp(omega dt / 2), to first order, renormalised.
        h = 0.5 * dt_s
        w, x, y, z = self.q
        w, x, y, z = (w - h * (x * wx + y * wy + z * wz), x + h * (w * wx + y * wz - z * wy),
                      y + h * (w * wy + z * wx - x * wz), z + h * (w * wz + x * wy - y * wx))
        n = sqrt(w * w + x * x + y * y + z * z)
        self.q = (w / n, x / n, y / n, z / n)


def _run(n_steps: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    flt, ref = AttitudeFilter(), ReferenceAttitude()
    up = rng.normal(size=3)
    up = up / np.linalg.norm(up) + np.array((0.0, 0.0, 1.5))
    heading = rng.uniform(-3.0, 3.0)
    for f in (flt, ref):
        f.reset(up)
        f.rotate_heading(heading)
    gravity = GRAVITY_MPS2 * np.array((0.3, -0.2, 0.93))
    for k in range(n_steps):
        phase = (k // 600) % 4  # level, far off (re-aligns), impacts, driving
        gyro = rng.normal(scale=0.05, size=3) + np.array((0.0, 0.0, 0.01 * phase))
        accel = gravity + rng.normal(scale=0.3, size=3)
        if phase == 1:
            accel = GRAVITY_MPS2 * np.array((0.0, 0.9, -0.43))
        elif phase == 2 and k % 7 == 0:
            accel = accel * 1.6
        kin = tuple(rng.normal(scale=0.5, size=3).tolist())
        wheel = None if phase == 2 else float(rng.normal(scale=0.003))
        still = k % 3 == 0
        dt = 0.001 * rng.uniform(0.5, 2.0)
        for f in (flt, ref):
            f.update(dt, gyro, accel, kin, wheel, still)
        for a, b in ((flt.q, ref.q), (flt.bias, ref.bias), (flt.rate, ref.rate)):
            assert np.abs(np.subtract(a, b)).max() <= 1e-12, (k, a, b)
    # The sequence exercised the re-alignment and the bias learnt from the wheels.
    assert ref.realigned > 0 and ref.learnt > 0


def check(n_steps: int) -> None:
    for seed in range(3):
        _run(n_steps, seed)


def test_the_compiled_attitude_filter_matches_the_python_filter():
    check(6000)


@already_python
def test_the_kernel_as_python_matches_the_python_filter():
    """The kernel's source itself, run as Python (`NUMBA_DISABLE_JIT=1`)."""
    run_as_python("test_attitude_kernel", "check(2400)")
