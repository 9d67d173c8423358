"""The sensor path every simulated backend shares: raw readings in, an `Observation` out.

A physics engine supplies, once a cycle, the true readings of the robot's sensors in one
flat vector of the layout below (`RAW`); this module turns them into what the real
parts would deliver (`sim.sensors`: the BMI088's gyro and accelerometer, the 17-bit
encoders, the bus's latency) and packs the `Observation`; it also carries the commands
back over the bus. So the sensors are the same whatever engine computed the readings:
only the vector comes from the engine. The vector's attitude slot is the engine's true
frame quaternion, kept for the truth: it never reaches an `Observation`.
The rangefinders likewise (`ScanModel`): the engine casts the beams when a scan is due
and gives the true distances; the part's noise, resolution and range are added here, and
the scan reaches the controller the part's delivery time later (exact distances at once
with ideal sensors).
"""

from __future__ import annotations

from math import inf

import numpy as np

from wheelleg.control.types import Command, Observation, RangeScan
from wheelleg.robot.joints import N_ACTUATED
from wheelleg.robot.rangefinders import RangefinderMount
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

    def observe(self, raw: np.ndarray, time_s: float,
                scans: tuple[RangeScan, ...] = ()) -> Observation:
        """The observation at `time_s` [s] from this cycle's raw readings `raw` (`RAW`
        layout; may be a view of the engine's own buffer: it is not written into), with
        the rangefinders' latest `scans` (`ScanModel.scans`)."""
        raw = self._readings.push(raw)
        gyro, acc = self.imu.read(raw[RAW["imu_gyro"]], raw[RAW["imu_accel"]])
        q, dq = self.encoders.read(raw[RAW["q"]], raw[RAW["dq"]])
        ft = raw[RAW["ankle_ft"]].reshape(2, 2, 3).copy()
        return Observation(time_s=time_s, imu_gyro_radps=gyro, imu_accel_mps2=acc,
                           q=q, dq=dq, ankle_force_n=ft[:, 0], ankle_torque_nm=ft[:, 1],
                           latency_s=self.latency_s, range_scans=scans)

    def send(self, cmd: Command) -> Command:
        """Send `cmd` over the bus; return the command the drives act on now."""
        return self._commands.send(cmd)


SCAN_TIME_TOL_S = 1e-9
"""Slack on a scan's due time [s]: an engine's clock sums its steps."""


class ScanModel:
    """The rangefinders' scans: when each is due (every `scan_period_s` of its part), and
    the readings from the true distances the engine casts, with the part's noise (its
    datasheet's, `RangefinderPart.sigma_m`, times `noise_scale`), resolution and
    readable range: NaN where a beam found nothing within it; each scan is delivered
    `RangefinderPart.delivery_s` after its instant, stamped with that instant. `ideal`:
    the exact distance within the readable range, no noise, no rounding, at once."""

    def __init__(self, mounts: tuple[RangefinderMount, ...], rng: np.random.Generator,
                 ideal: bool = False, noise_scale: float = 1.0) -> None:
        self.mounts = mounts
        self.rng = rng
        self.ideal = ideal
        self.noise_scale = noise_scale
        self._next_s = [0.0] * len(mounts)
        self._sent: list[tuple[float, int, RangeScan]] = []
        """Scans on their way: when each arrives [s], whose it is, the scan."""
        self.scans: tuple[RangeScan, ...] = tuple(
            RangeScan(-inf, np.full(m.part.beams, np.nan)) for m in mounts)
        """The latest scan of each rangefinder to have arrived, in the order of `mounts`."""

    def delivered(self, time_s: float) -> tuple[RangeScan, ...]:
        """The latest scan of each rangefinder to have arrived by `time_s` [s]."""
        if self._sent and self._sent[0][0] <= time_s + SCAN_TIME_TOL_S:
            scans = list(self.scans)
            while self._sent and self._sent[0][0] <= time_s + SCAN_TIME_TOL_S:
                _, k, scan = self._sent.pop(0)
                scans[k] = scan
            self.scans = tuple(scans)
        return self.scans

    def due(self, time_s: float) -> list[int]:
        """The rangefinders whose scan is due at `time_s` [s] (the engine casts their
        beams and hands the distances to `take`)."""
        return [k for k, t in enumerate(self._next_s) if time_s + SCAN_TIME_TOL_S >= t]

    def take(self, k: int, time_s: float, true_m: np.ndarray) -> None:
        """Rangefinder `k`'s scan at `time_s` [s] from the true distance along each beam
        `true_m` [m] (NaN: no surface along it)."""
        part = self.mounts[k].part
        r = true_m
        if not self.ideal:
            sigma = self.noise_scale * part.sigma_m(np.nan_to_num(true_m))
            r = r + sigma * self.rng.standard_normal(part.beams)
            r = np.round(r / part.resolution_m) * part.resolution_m
        r = np.where((r >= part.min_range_m) & (r <= part.max_range_m), r, np.nan)
        self._next_s[k] += part.scan_period_s
        arrives = time_s + (0.0 if self.ideal else part.delivery_s)
        self._sent.append((arrives, k, RangeScan(float(time_s), r)))
        self._sent.sort(key=lambda sent: sent[0])
