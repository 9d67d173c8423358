"""The robot's sensors as real parts give them, and the bus that delivers them late.

The IMU is a Bosch BMI088 (gyroscope and accelerometer, no magnetometer, no attitude
filter: the attitude is the controllers' own, `control/attitude.py`); the joints and
hub motors carry 17-bit absolute rotary encoders, whose speed the drive reports as the
difference of two readings one cycle apart. Each reading is what the part would give:
white noise of its noise density over the sampled band, its residual bias, its
resolution and its range. The readings reach the controller one EtherCAT cycle or more
late (`Bus`), and so do its commands the drives.

The device errors of a run (the residual biases) are drawn once from the run's random
generator, so a seed gives one physical IMU. With `model: ideal` every reading is exact.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import radians, sqrt

import numba
import numpy as np

from wheelleg.control.types import Command
from wheelleg.robot.params import GRAVITY_MPS2

SAMPLE_RATE_HZ = 1000.0
"""Rate the devices are read at: the 1 kHz control cycle [Hz]."""


@dataclass(frozen=True)
class ImuPart:
    """An IMU's data-sheet figures, in SI units."""

    name: str
    gyro_range_radps: float
    """Full scale of the selected gyro range [rad/s]."""
    gyro_bits: int
    """Output word length [bit]."""
    gyro_noise_density: float
    """Rate noise density [rad/s/sqrt(Hz)]."""
    gyro_residual_bias_radps: float
    """Bias left per axis after the power-on calibration, drawn uniformly within
    +- this [rad/s]."""
    accel_range_mps2: float
    """Full scale of the selected accelerometer range [m/s^2]."""
    accel_bits: int
    """Output word length [bit]."""
    accel_noise_density: float
    """Noise density [m/s^2/sqrt(Hz)]."""
    accel_residual_offset_mps2: float
    """Zero-g offset left per axis after the level calibration, drawn uniformly within
    +- this [m/s^2]."""

    @property
    def gyro_lsb_radps(self) -> float:
        """One count of the gyro output [rad/s]."""
        return 2.0 * self.gyro_range_radps / 2**self.gyro_bits

    @property
    def accel_lsb_mps2(self) -> float:
        """One count of the accelerometer output [m/s^2]."""
        return 2.0 * self.accel_range_mps2 / 2**self.accel_bits


BMI088 = ImuPart(
    name="Bosch BMI088",
    # Data sheet BST-BMI088-DS001 (rev. 1.3), typical figures. Gyro: 16 bit, ranges
    # +-125 to +-2000 deg/s; +-1000 deg/s (17 rad/s) is twice the fastest fall seen.
    gyro_range_radps=radians(1000.0),
    gyro_bits=16,
    gyro_noise_density=radians(0.014),
    # Zero-rate offset +-1 deg/s before calibration; the driver averages it out at
    # power-on with the robot still (after the board's warm-up), and what remains is the
    # offset's temperature drift, 0.015 deg/s/K, over the few kelvin the board's
    # temperature moves in a run (assumed: up to 3 K): +-0.05 deg/s, 3 deg a minute.
    gyro_residual_bias_radps=radians(0.05),
    # Accelerometer: 16 bit, +-3 to +-24 g; +-6 g keeps the kneeling landing in range.
    accel_range_mps2=6.0 * GRAVITY_MPS2,
    accel_bits=16,
    accel_noise_density=175e-6 * GRAVITY_MPS2,
    # Zero-g offset +-20 mg before calibration, calibrated out with the IMU's mounting;
    # what remains is its temperature drift (0.2 mg/K) over the same few kelvin.
    accel_residual_offset_mps2=0.6e-3 * GRAVITY_MPS2,
)
"""The IMU of the realistic sensor model. Not modelled: the sensitivity and cross-axis
errors (+-1 % each before calibration; the turntable calibration at bring-up removes
them), the in-run bias instability (a few deg/h: 0.1 deg in a minute's run), the
internal low-pass filter (its noise is counted over the whole sampled band instead,
the worse case)."""


@dataclass(frozen=True)
class EncoderPart:
    """A rotary encoder's data-sheet figures."""

    name: str
    bits: int
    """Counts per turn, as a power of two [bit]."""

    @property
    def resolution_rad(self) -> float:
        """One count [rad]."""
        return 2.0 * np.pi / 2**self.bits


ENCODER_17BIT = EncoderPart(name="17-bit absolute rotary encoder (e.g. RLS AksIM-2)", bits=17)
"""The encoder on every joint's output and every hub motor: 131072 counts a turn,
0.0027 deg; read over the bus as a count, the wheels' counted on through their turns.
The drive's speed is the difference of two counts a cycle apart (0.048 rad/s a count)."""


def white_noise_std(density: float, rate_hz: float = SAMPLE_RATE_HZ) -> float:
    """Standard deviation of one sample of white noise of `density` [unit/sqrt(Hz)]
    sampled at `rate_hz` [Hz]: the density over the whole band up to Nyquist."""
    return density * sqrt(rate_hz / 2.0)


class Imu:
    """The IMU of a run: true specific force and rate in, the part's readings out."""

    def __init__(self, part: ImuPart, rng: np.random.Generator, ideal: bool,
                 gyro_bias_radps: tuple[float, float, float] | None, noise_scale: float) -> None:
        self.part = part
        self.ideal = ideal
        self._rng = rng
        if gyro_bias_radps is not None:
            self.gyro_bias_radps = np.asarray(gyro_bias_radps, dtype=float)
        elif ideal:
            self.gyro_bias_radps = np.zeros(3)
        else:
            self.gyro_bias_radps = rng.uniform(-1.0, 1.0, 3) * part.gyro_residual_bias_radps
        """This device's gyro bias [rad/s], (3,)."""
        self.accel_offset_mps2 = (np.zeros(3) if ideal else
                                  rng.uniform(-1.0, 1.0, 3) * part.accel_residual_offset_mps2)
        """This device's accelerometer offset [m/s^2], (3,)."""
        self._gyro_std = 0.0 if ideal else noise_scale * white_noise_std(part.gyro_noise_density)
        self._accel_std = 0.0 if ideal else noise_scale * white_noise_std(
            part.accel_noise_density)
        self._gyro_word = (part.gyro_lsb_radps, part.gyro_range_radps)
        self._accel_word = (part.accel_lsb_mps2, part.accel_range_mps2)
        """One count and the full scale of each output word."""

    def read(self, gyro_radps: np.ndarray, accel_mps2: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray]:
        """The readings [rad/s], [m/s^2] of the true rate and specific force."""
        if self.ideal and not self.gyro_bias_radps.any():
            return gyro_radps.copy(), accel_mps2.copy()
        noise = self._rng.standard_normal(6)
        if self.ideal:
            return (gyro_radps + self.gyro_bias_radps + self._gyro_std * noise[:3],
                    accel_mps2 + self.accel_offset_mps2 + self._accel_std * noise[3:])
        out = np.empty(6)
        words(gyro_radps, self.gyro_bias_radps, self._gyro_std, noise[:3], *self._gyro_word,
              out[:3])
        words(accel_mps2, self.accel_offset_mps2, self._accel_std, noise[3:],
              *self._accel_word, out[3:])
        return out[:3], out[3:]


@numba.njit(cache=True)
def words(x: np.ndarray, bias: np.ndarray, std: float, noise: np.ndarray, lsb: float,
          full_scale: float, out: np.ndarray) -> None:
    """The output words of true readings `x` read with the device's `bias` and white
    noise (`std` times the standard normal draws `noise`), into `out`: rounded to counts
    of `lsb`, clipped to +- `full_scale` (NaN stays NaN). Element by element as numpy's
    x + bias + std noise, round, clip did it, so the same bits (`NUMBA_DISABLE_JIT=1`
    runs it as Python)."""
    for i in range(x.shape[0]):
        v = np.rint((x[i] + bias[i] + std * noise[i]) / lsb) * lsb
        if not np.isnan(v):
            v = v if v > -full_scale else -full_scale
            v = v if v < full_scale else full_scale
        out[i] = v


class Encoders:
    """The joint and wheel encoders: true angles in, counts and the drives' speeds out."""

    def __init__(self, part: EncoderPart, n: int, ideal: bool, dt_s: float) -> None:
        self.part = part
        self.ideal = ideal
        self._dt = dt_s
        self._last: np.ndarray | None = None

    def read(self, q_rad: np.ndarray, dq_radps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions [rad] and speeds [rad/s] as read: counts, and their difference over
        the last cycle (the speed is the true one until a first difference exists)."""
        if self.ideal:
            return q_rad.copy(), dq_radps.copy()
        first = self._last is None
        q = np.empty(len(q_rad))
        dq = dq_radps.copy() if first else np.empty(len(q_rad))
        counts(q_rad, self.part.resolution_rad, q if first else self._last, self._dt, first,
               q, dq)
        self._last = q
        return q, dq


@numba.njit(cache=True)
def counts(q_rad: np.ndarray, lsb: float, last: np.ndarray, dt_s: float, first: bool,
           q: np.ndarray, dq: np.ndarray) -> None:
    """Encoder positions `q` [rad], whole counts of `lsb` [rad] of the true `q_rad`, and
    unless `first` their speeds `dq` [rad/s], the difference from the `last` counts over
    `dt_s` [s]; element by element as numpy's round and difference did it, so the same
    bits (`NUMBA_DISABLE_JIT=1` runs it as Python)."""
    for i in range(q_rad.shape[0]):
        q[i] = np.rint(q_rad[i] / lsb) * lsb
        if not first:
            dq[i] = (q[i] - last[i]) / dt_s


class Delay:
    """A fixed delay of whole cycles on a stream of arrays: what goes in now comes out
    `cycles` pushes later (the first one until the pipe is full)."""

    def __init__(self, cycles: int) -> None:
        self.cycles = cycles
        self._ring: list[np.ndarray] = []
        self._k = 0

    def push(self, x: np.ndarray) -> np.ndarray:
        """Store `x` (copied); return the entry of `cycles` pushes ago."""
        if self.cycles == 0:
            return x
        n = self.cycles + 1
        if not self._ring:
            self._ring = [x.copy() for _ in range(n)]
        else:
            self._ring[self._k % n][:] = x
        self._k += 1
        return self._ring[max(self._k - 1 - self.cycles, 0) % n]


class CommandBus:
    """The drives' side of the bus: a command applied `cycles` control cycles after it
    was sent (`Command` arrays copied on the way, so later changes do not leak back)."""

    _FIELDS = ("tau_ff", "q_ref", "dq_ref", "kp", "kd")

    def __init__(self, cycles: int) -> None:
        self.cycles = cycles
        self._delay = Delay(cycles)
        self._row: np.ndarray | None = None
        """The command being sent, one row per field."""
        self._out: dict[int, Command] = {}
        """A command of views of each of the delay's entries, by the entry's id: the
        entries stay the same arrays once the pipe is full."""

    def send(self, cmd: Command) -> Command:
        """Send `cmd`; return the command the drives act on now."""
        if self.cycles == 0:
            return cmd
        if self._row is None:
            self._row = np.zeros((len(self._FIELDS), len(cmd.tau_ff)))
        row = self._row
        for k, f in enumerate(self._FIELDS):
            row[k] = getattr(cmd, f)
        entry = self._delay.push(row)
        out = self._out.get(id(entry))
        if out is None:
            out = self._out[id(entry)] = Command(**dict(zip(self._FIELDS, entry, strict=True)))
        return out
