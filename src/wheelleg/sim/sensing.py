"""The sensor path every simulated backend shares: raw readings in, an `Observation` out.

A physics engine supplies, once a cycle, the true readings of the robot's sensors in one
flat vector of the layout below (`RAW`); this module adds what the scenario says the
real parts add (noise, bias, latency) and packs the `Observation`. So the sensors are
the same whatever engine computed the readings: only the vector comes from the engine.
"""

from __future__ import annotations

import numpy as np

from wheelleg.control.types import Observation
from wheelleg.robot.joints import N_ACTUATED
from wheelleg.robot.rotations import quat_multiply
from wheelleg.scenarios.schema import Sensors


def _layout() -> dict[str, slice]:
    sizes = (("imu_quat", 4), ("imu_gyro", 3), ("imu_accel", 3), ("q", N_ACTUATED),
             ("dq", N_ACTUATED), ("ankle_ft", 12))
    out, k = {}, 0
    for name, n in sizes:
        out[name] = slice(k, k + n)
        k += n
    return out


RAW = _layout()
"""Slices of the raw reading vector: IMU attitude (w, x, y, z, world from torso), gyro
[rad/s] and specific force [m/s^2] in the torso frame; actuated joint positions [rad]
and velocities [rad/s]; at each ankle (left, right) the force [N] then the torque [N m]
of the calf on the wheel assembly, in the ankle frame."""
RAW_SIZE = RAW["ankle_ft"].stop
"""Length of the raw reading vector."""


class SensorModel:
    """The scenario's sensors: noise, bias and latency on the raw readings."""

    def __init__(self, cfg: Sensors, rng: np.random.Generator) -> None:
        self.cfg = cfg
        self.rng = rng
        self.latency = cfg.latency_ms
        self._ring = np.zeros((self.latency + 1, RAW_SIZE))
        self._k = 0
        self._bias = np.asarray(cfg.imu_gyro_bias_radps, dtype=float)
        self.noisy = any((cfg.imu_attitude_noise_rad, cfg.imu_gyro_noise_radps,
                          cfg.imu_accel_noise_mps2, cfg.encoder_noise_rad,
                          cfg.encoder_velocity_noise_radps, any(cfg.imu_gyro_bias_radps)))

    def _delay(self, raw: np.ndarray) -> np.ndarray:
        """Store this cycle's reading; return the one the controller sees now."""
        if self.latency == 0:
            return raw
        self._ring[self._k % (self.latency + 1)] = raw
        self._k += 1
        # Until the pipe fills, the oldest reading is the first one.
        return self._ring[max(self._k - 1 - self.latency, 0) % (self.latency + 1)]

    def observe(self, raw: np.ndarray, time_s: float) -> Observation:
        """The observation at `time_s` [s] from this cycle's raw readings `raw` (`RAW`
        layout; may be a view of the engine's own buffer: it is not written into)."""
        raw = self._delay(raw)
        quat, gyro, acc = raw[RAW["imu_quat"]], raw[RAW["imu_gyro"]], raw[RAW["imu_accel"]]
        q, dq = raw[RAW["q"]], raw[RAW["dq"]]
        if self.noisy:
            cfg, rng = self.cfg, self.rng
            small = 0.5 * cfg.imu_attitude_noise_rad * rng.standard_normal(3)
            noisy_quat = quat_multiply(quat, (1.0, *small))
            quat = noisy_quat / np.linalg.norm(noisy_quat)
            gyro = gyro + self._bias + cfg.imu_gyro_noise_radps * rng.standard_normal(3)
            acc = acc + cfg.imu_accel_noise_mps2 * rng.standard_normal(3)
            q = q + cfg.encoder_noise_rad * rng.standard_normal(N_ACTUATED)
            dq = dq + cfg.encoder_velocity_noise_radps * rng.standard_normal(N_ACTUATED)
        ft = raw[RAW["ankle_ft"]].reshape(2, 2, 3)
        return Observation(time_s=time_s, imu_quat=quat, imu_gyro_radps=gyro,
                           imu_accel_mps2=acc, q=q, dq=dq, ankle_force_n=ft[:, 0],
                           ankle_torque_nm=ft[:, 1])
