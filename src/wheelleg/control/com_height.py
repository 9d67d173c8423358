"""Online identification of the body CoM height from the ankle force sensors.

The balance controller places the CoM by the nominal model; a real robot whose links
are a little shorter, or whose torso CoM sits lower than the CAD says, stands lower
than asked, and nothing it measures at rest can tell: gravity is vertical, so static
forces and torques only see horizontal lever arms. The height shows when the body
turns: a body pitched by beta moves its CoM forward by h beta. This module measures
that motion by Newton's law and compares it with the model.

What it measures, per control cycle (all in Sigma_w, along x, the robot's forward):

- the body CoM's absolute acceleration, a = -F_x / M_b: F_x is the force of both calves
  on the wheel assemblies (the ankle force sensors, rotated into Sigma_w through the
  calves' attitude), M_b = -F_z / g the body mass they carry (low-passed);
- the axle's position R_l phi (the wheels' absolute angles times their loaded rolling
  radius) and the model's CoM relative to the axle, p_m (the estimator's);
- the body's pitch about the axle, from the IMU's attitude and from its gyro.

Passed through one band-pass filter around the sway frequency (the acceleration
through the same filter divided by s^2, which makes it a position without integrating
any drift), Newton's law for the body reads

    X_com = X_axle + X_m + e_z B,

where X_com is the CoM's position from the force, X_axle + X_m where the model puts it,
B the body's pitch and e_z the true minus the model's CoM height: rigidly turned by
beta, a CoM that is e_z higher than the model's moves e_z beta further. The estimate of
e_z is the least-squares slope of (X_com - X_axle - X_m) on B, exponentially forgetting
over `memory_s`. The attitude's noise would enter both sides with the lever h (the
model's CoM turns with the measured attitude); the model's part is therefore turned
back by the attitude and forward by the gyro's integral, so that only the gyro's
(smaller, in-band) noise remains.

The balance controller provides the motion: a sway of a few millirad at `sway_hz`
(`control/balance.py`), and any driving or push recovery adds to it. A push itself is
an external force that Newton's law here does not see: samples whose residual jumps
are dropped, and the identifier holds for `hold_s`. With too little motion it holds its
estimate instead of forgetting it.

Its noise: in the campaign's worst sensors (gyro noise 0.01 rad/s, 1 kHz) the estimate
scatters by some 2-3 mm (1 sigma) after `memory_s`. Its bias comes from the attitude
estimate (`control/attitude.py`) it reads: with 6.3 mm of true error it learns -7.7 mm
on ideal sensors and -8.5 mm on the real parts after 9 s (2026-12-18); on the
simulator's exact attitude it was within 1.5 mm, bounded by the loaded rolling radius
(0.1 % of it is about 1 mm of height). Its time constant is `memory_s`.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import atan2, exp, pi, sqrt

import numpy as np
from scipy.signal import bilinear_zpk, butter, zpk2sos

from wheelleg.control.estimator import IDX
from wheelleg.control.types import Observation
from wheelleg.robot.dynamics import Dynamics
from wheelleg.robot.params import GRAVITY_MPS2


@dataclass(frozen=True)
class ComHeightConfig:
    """Tuning of the CoM height identifier (assumed values, each with its reason)."""

    sway_hz: float = 3.5
    """Centre of the identification band [Hz], the balance controller's sway frequency:
    above 1 Hz the gyro knows the pitch better than the attitude does (its noise,
    integrated, falls with frequency), below 2 Hz the hub motors sway the body without
    strain."""
    band_ratio: float = 1.5
    """The band is sway_hz / band_ratio .. sway_hz * band_ratio [-]."""
    memory_s: float = 6.0
    """Time constant of the least-squares forgetting at a fixed stance [s]: long enough
    to average the gyro's noise down to millimetres."""
    moving_memory_s: float = 1.5
    """... and while the stance changes [s]: e_z changes with it (by some 2.5 mm from the
    squat to standing when the links are 1 % short), and the estimate follows it."""
    rolling_radius_m: float = 0.12665
    """Loaded rolling radius of the drive wheels [m]: the 0.127 m tyre flattens under
    the robot's weight (measured on the simulated robot: 0.1265-0.1267 m between
    driving and swaying in place)."""
    min_pitch_rms_rad: float = 0.0005
    """Band-passed pitch below which there is too little motion to learn from [rad]
    (the sway gives about 2.5 mrad rms; the gyro's in-band noise is under 0.05 mrad)."""
    residual_max_m: float = 0.0003
    """A residual of Newton's law beyond this is a force it does not model (a push, a
    bump) [m]: the sample is dropped (normal residuals: tens of micrometres)."""
    hold_s: float = 2.0
    """Samples dropped after such a residual [s]: the band-pass rings that long."""
    warmup_s: float = 1.0
    """Samples dropped after a start, while the filters settle [s]."""
    offset_max_m: float = 0.03
    """Largest height correction believed [m]: the model is not 3 cm off."""
    prior_s: float = 0.5
    """Weight of the prior (no offset), in seconds of sway at `min_pitch_rms_rad`
    [s]: the estimate moves off zero only once the sway has spoken."""
    mass_tau_s: float = 1.0
    """Time constant of the carried body mass's low-pass [s]."""


class _Filter:
    """A cascade of second-order sections on plain floats (direct form II transposed):
    a few microseconds per sample, which numpy's per-call cost would be."""

    def __init__(self, sos: np.ndarray) -> None:
        self.sections = [tuple(float(c) for c in row) for row in sos]
        self.state = [[0.0, 0.0] for _ in self.sections]

    def reset(self, x: float) -> None:
        """Start at rest at the constant input `x` (its steady state)."""
        for s, (b0, b1, b2, _, a1, a2) in zip(self.state, self.sections, strict=True):
            y = x * (b0 + b1 + b2) / (1.0 + a1 + a2)
            s[0] = y - b0 * x
            s[1] = b2 * x - a2 * y
            x = y

    def __call__(self, x: float) -> float:
        for s, (b0, b1, b2, _, a1, a2) in zip(self.state, self.sections, strict=True):
            y = b0 * x + s[0]
            s[0] = b1 * x - a1 * y + s[1]
            s[1] = b2 * x - a2 * y
            x = y
        return x


def band_filters(config: ComHeightConfig, dt_s: float) -> tuple[np.ndarray, ...]:
    """Second-order sections of the band-pass H(s) (a 4th-order Butterworth around
    `sway_hz`), of H(s)/s (a rate in, an angle out) and H(s)/s^2 (an acceleration in,
    a position out), discretised by the same bilinear transform."""
    w0 = 2 * pi * config.sway_hz
    z, p, k = butter(2, [w0 / config.band_ratio, w0 * config.band_ratio], btype="band",
                     analog=True, output="zpk")
    assert len(z) == 2 and np.allclose(z, 0.0)  # the band-pass's zeros at the origin
    fs = 1.0 / dt_s
    return tuple(zpk2sos(*bilinear_zpk(z[:n], p, k, fs)) for n in (2, 1, 0))


class ComHeightIdentifier:
    """e_z, the true body CoM height minus the model's at the current posture [m];
    `update` once per control cycle after the estimator's."""

    def __init__(self, dynamics: Dynamics, config: ComHeightConfig | None = None,
                 dt_s: float = 0.001) -> None:
        self.dyn = dynamics
        self.config = c = config or ComHeightConfig()
        self.dt = dt_s
        position, rate, acceleration = band_filters(c, dt_s)
        self._x = _Filter(position)      # axle + model CoM [m]
        self._pitch = _Filter(position)  # pitch from the attitude [rad]
        self._rate = _Filter(rate)       # pitch from the gyro [rad]
        self._acc = _Filter(acceleration)  # CoM from the force [m]
        m = dynamics.model
        self._calves = [m.getJointId(f"{s}_knee") for s in dynamics.params.sides]
        self._lam = exp(-dt_s / c.memory_s)
        self._lam_moving = exp(-dt_s / c.moving_memory_s)
        self._rms_lam = exp(-dt_s / (0.5 / c.sway_hz))
        self._prior = c.prior_s / dt_s * c.min_pitch_rms_rad**2
        self.reset()

    def reset(self) -> None:
        """Forget everything (a new start)."""
        self._started = False
        self._last: tuple[float, float, float, float] | None = None
        self._szz = self._szr = 0.0
        self._pitch_ms = 0.0
        self._hold_until = 0.0
        self.mass_kg = self.dyn.body_mass_kg
        """Body mass carried by the wheels [kg], from the ankle forces."""
        self.offset_m = 0.0
        """The estimate of e_z [m], zero until the sway has informed it."""
        self.learning = False
        """The last sample was used."""
        self.learned_s = 0.0
        """Time the identifier has learned for [s] since the stance last moved."""

    def update(self, observation: Observation, x: np.ndarray, quat_wxyz: np.ndarray,
               gyro_radps: tuple[float, float, float], moving: bool = False) -> float:
        """Take this cycle's sensors, the estimate vector `x` (`ESTIMATE_FIELDS`, this
        cycle's), the estimated torso attitude `quat_wxyz` (w, x, y, z, world from torso)
        and bias-corrected gyro rate `gyro_radps` [rad/s] (`control/attitude.py`),
        `moving` when the stance is changing; returns `offset_m`."""
        c, dyn = self.config, self.dyn
        t = observation.time_s
        cos_h, sin_h = dyn.heading
        # The calves' forces on the wheels, Sigma_w x and z.
        fx = fz = 0.0
        for k, jid in enumerate(self._calves):
            R = dyn.rotation(jid)
            f = R @ observation.ankle_force_n[k]
            fx += cos_h * f[0] + sin_h * f[1]
            fz += f[2]
        # The torso's pitch about Sigma_w's y axis, and its rate from the gyro.
        w, qx, qy, qz = quat_wxyz.tolist()
        zx = 2.0 * (qx * qz + w * qy)
        zy = 2.0 * (qy * qz - w * qx)
        zz = 1.0 - 2.0 * (qx * qx + qy * qy)
        pitch = atan2(cos_h * zx + sin_h * zy, zz)
        gx, gy, gz = gyro_radps
        # World angular velocity R g, then its component about Sigma_w y = (-s, c, 0).
        r00, r01, r02 = 1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - w * qz), 2 * (qx * qz + w * qy)
        r10, r11, r12 = 2 * (qx * qy + w * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - w * qx)
        rate = -sin_h * (r00 * gx + r01 * gy + r02 * gz) + cos_h * (r10 * gx + r11 * gy + r12 * gz)
        axle_m = c.rolling_radius_m * 0.5 * (x[IDX["phi_left_rad"]] + x[IDX["phi_right_rad"]])
        px, pz = float(x[IDX["com_x_m"]]), float(x[IDX["com_z_m"]])
        if -fz > 0.5 * GRAVITY_MPS2 * dyn.body_mass_kg:  # on its wheels
            k = self.dt / c.mass_tau_s
            self.mass_kg += k * (-fz / GRAVITY_MPS2 - self.mass_kg)
        acc = -fx / self.mass_kg
        if not self._started:
            self._started = True
            self._hold_until = t + c.warmup_s
            self._x.reset(axle_m + px)
            self._pitch.reset(pitch)
            self._rate.reset(0.0)
            self._acc.reset(0.0)
        # The force sensors' reading comes from the physics step before the other
        # sensors': pair it with the last cycle's kinematics.
        kin = self._last or (axle_m + px, pitch, rate, pz)
        self._last = (axle_m + px, pitch, rate, pz)
        X_com = self._acc(acc)
        B_att = self._pitch(kin[1])
        B = self._rate(kin[2])
        # Where the model puts the CoM, its turn taken from the gyro, not the attitude.
        X_model = self._x(kin[0]) - (kin[3] + c.rolling_radius_m) * (B_att - B)
        r = X_com - X_model
        self._pitch_ms = self._rms_lam * self._pitch_ms + (1 - self._rms_lam) * B * B
        self.learning = False
        if moving:
            self.learned_s = 0.0
        if abs(r - self.offset_m * B) > c.residual_max_m:
            self._hold_until = t + c.hold_s
        elif t >= self._hold_until and self._pitch_ms > c.min_pitch_rms_rad**2:
            lam = self._lam_moving if moving else self._lam
            self._szz = lam * self._szz + B * B
            self._szr = lam * self._szr + B * r
            e = self._szr / (self._szz + self._prior)
            self.offset_m = min(max(e, -c.offset_max_m), c.offset_max_m)
            self.learning = True
            self.learned_s += self.dt
        return self.offset_m

    @property
    def pitch_rms_rad(self) -> float:
        """RMS of the band-passed pitch, the motion the identifier sees [rad]."""
        return sqrt(self._pitch_ms)
