"""The sensor path every simulated backend shares: raw readings in, an `Observation` out.

A physics engine supplies, once a cycle, the true readings of the robot's sensors in one
flat vector of the layout below (`RAW`); this module turns them into what the real
parts would deliver (`sim.sensors`: the BMI088's gyro and accelerometer, the 17-bit
encoders, the bus's latency) and packs the `Observation`; it also carries the commands
back over the bus. So the sensors are the same whatever engine computed the readings:
only the vector comes from the engine. The vector's attitude slot is the engine's true
frame quaternion, kept for the truth: it never reaches an `Observation`.
"""

from __future__ import annotations

import numpy as np

from wheelleg.control.types import Command, Observation
from wheelleg.robot.joints import N_ACTUATED
from wheelleg.scenarios.schema import Sensors
from wheelleg.sim.sensors import BMI088, ENCODER_17BIT, CommandBus, Delay, Encoders, Imu


def _layout() -> dict[str, slice]:
    sizes = (("imu_quat", 4), ("imu_gyro", 3), ("imu_accel", 3), ("q", N_ACTUATED),
             ("dq", N_ACTUATED), ("ankle_ft", 12))
    out, k = {}, 0
    for name, n in sizes:
        out[name] = slice(k, k + n)
        k += n
    return out


RAW = _layout()
"""Slices of the raw reading vector: the true attitude (w, x, y, z, world from torso;
for the truth only), gyro [rad/s] and specific force [m/s^2] in the torso frame;
actuated joint positions [rad] and velocities [rad/s]; at each ankle (left, right) the
force [N] then the torque [N m] of the calf on the wheel assembly, in the ankle frame."""
RAW_SIZE = RAW["ankle_ft"].stop
"""Length of the raw reading vector."""


class SensorModel:
    """The scenario's sensors and bus: the parts' readings of the raw vector, one
    observation latency late, and the commands one command latency late."""

    def __init__(self, cfg: Sensors, rng: np.random.Generator, dt_s: float) -> None:
        ideal = cfg.model == "ideal"
        self.imu = Imu(BMI088, rng, ideal, cfg.gyro_bias_radps, cfg.noise_scale)
        self.encoders = Encoders(ENCODER_17BIT, N_ACTUATED, ideal, dt_s)
        self.latency_s = cfg.latency_ms * 1e-3
        """Observation latency [s]: the readings are this old when the controller gets them."""
        self.command_latency_s = cfg.command_latency_ms * 1e-3
        """Command latency [s]: the drives act on a command this long after it was sent."""
        self._readings = Delay(cfg.latency_ms)
        self._commands = CommandBus(cfg.command_latency_ms)

    def observe(self, raw: np.ndarray, time_s: float) -> Observation:
        """The observation at `time_s` [s] from this cycle's raw readings `raw` (`RAW`
        layout; may be a view of the engine's own buffer: it is not written into)."""
        raw = self._readings.push(raw)
        gyro, acc = self.imu.read(raw[RAW["imu_gyro"]], raw[RAW["imu_accel"]])
        q, dq = self.encoders.read(raw[RAW["q"]], raw[RAW["dq"]])
        ft = raw[RAW["ankle_ft"]].reshape(2, 2, 3).copy()
        return Observation(time_s=time_s, imu_gyro_radps=gyro, imu_accel_mps2=acc,
                           q=q, dq=dq, ankle_force_n=ft[:, 0], ankle_torque_nm=ft[:, 1],
                           latency_s=self.latency_s)

    def send(self, cmd: Command) -> Command:
        """Send `cmd` over the bus; return the command the drives act on now."""
        return self._commands.send(cmd)
