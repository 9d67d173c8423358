"""The compiled sensor readings (`sim.sensors.words`, `sim.sensors.counts`) against the
numpy readings they replaced, kept here as the oracle: bit for bit the same gyro,
accelerometer, encoder counts and speeds over random rates, forces and joint angles --
within range and past the full scale, NaN readings, negative zeros -- so that a run's
results did not change."""

from __future__ import annotations

import numpy as np

from as_python import already_python, run_as_python
from wheelleg.robot.joints import N_ACTUATED
from wheelleg.sim.sensors import BMI088, ENCODER_17BIT, Encoders, Imu


def _quantize(x: np.ndarray, lsb: float, full_scale: float) -> np.ndarray:
    """The output word as numpy made it: rounded to counts, clipped to the range."""
    return np.clip(np.round(x / lsb) * lsb, -full_scale, full_scale)


class ReferenceImu(Imu):
    """`Imu` with its reading as numpy (as it was before the kernel)."""

    def read(self, gyro_radps, accel_mps2):
        p = self.part
        noise = self._rng.standard_normal(6)
        gyro = gyro_radps + self.gyro_bias_radps + self._gyro_std * noise[:3]
        accel = accel_mps2 + self.accel_offset_mps2 + self._accel_std * noise[3:]
        return (_quantize(gyro, p.gyro_lsb_radps, p.gyro_range_radps),
                _quantize(accel, p.accel_lsb_mps2, p.accel_range_mps2))


class ReferenceEncoders(Encoders):
    """`Encoders` with its reading as numpy (as it was before the kernel)."""

    def read(self, q_rad, dq_radps):
        lsb = self.part.resolution_rad
        q = np.round(q_rad / lsb) * lsb
        dq = dq_radps.copy() if self._last is None else (q - self._last) / self._dt
        self._last = q
        return q, dq


def _same(a: np.ndarray, b: np.ndarray) -> None:
    """The same bits (NaN where NaN, the sign of a zero too)."""
    np.testing.assert_array_equal(a.view(np.int64), b.view(np.int64))


def check(cycles: int) -> None:
    """`cycles` readings of each part, compiled against the oracle."""
    rng = np.random.default_rng(19)
    clipped = nan = zero = negative_zero = 0
    for noise_scale in (1.0, 0.0, 3.0):
        imu, ref = (cls(BMI088, np.random.default_rng(7), False, None, noise_scale)
                    for cls in (Imu, ReferenceImu))
        enc, ref_enc = (cls(ENCODER_17BIT, N_ACTUATED, False, 0.001)
                        for cls in (Encoders, ReferenceEncoders))
        for k in range(cycles):
            # Rates and forces up to twice the full scales, some within a count of
            # zero, some NaN.
            rate = rng.normal(0.0, 12.0 if k % 4 else 1e-3, 3)
            force = rng.normal(0.0, 70.0, 3)
            if k % 31 == 0:
                rate[rng.integers(3)] = np.nan
            q = rng.uniform(-40.0, 40.0, N_ACTUATED)  # the wheels count on over turns
            if k % 29 == 0:
                q[rng.integers(N_ACTUATED)] = np.nan
            for got, want in zip(imu.read(rate, force), ref.read(rate, force), strict=True):
                _same(got, want)
                clipped += int((np.abs(want) == BMI088.gyro_range_radps).sum()
                               + (np.abs(want) == BMI088.accel_range_mps2).sum())
                nan += int(np.isnan(want).sum())
                zero += int((want == 0.0).sum())
                negative_zero += int(((want == 0.0) & np.signbit(want)).sum())
            dq = rng.normal(0.0, 20.0, N_ACTUATED)
            for got, want in zip(enc.read(q, dq), ref_enc.read(q, dq), strict=True):
                _same(got, want)
    # The comparison covered readings clipped, NaN, zero and negative zero.
    assert clipped > cycles and nan > cycles // 12 and zero > cycles // 10
    assert negative_zero > cycles // 100


def test_the_compiled_sensor_readings_match_numpys_bit_for_bit():
    check(3000)


@already_python
def test_the_sensor_kernels_as_python_match_numpys_bit_for_bit():
    run_as_python("test_sensor_kernels", "check(300)")
