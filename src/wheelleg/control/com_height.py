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
(`control/balance.py`), and the identifier learns only while it sways: Newton's law
above holds for a rigid turn of the body at its stance, which the sway is, and other
motion in the band need not be (with 15 ms of observation latency the balanced robot's
legs flex at 2.7 Hz after a stand-up, 5-11 mrad at the hips and knees against 0.7 mrad
of torso pitch, and the slope of it read -16 mm for a true 0). A push itself is an
external force that Newton's law here does not see: samples whose residual jumps are
dropped, and the identifier holds for `hold_s`. With too little motion, or none of the
sway, it holds its estimate instead of forgetting it.

Its noise: in the campaign's worst sensors (gyro noise 0.01 rad/s, 1 kHz) the estimate
scatters by some 2-3 mm (1 sigma) after `memory_s`. Its bias comes from the attitude
estimate (`control/attitude.py`) it reads: with 6.3 mm of true error it learns -7.7 mm
on ideal sensors and -7.8 mm on the real parts after 9 s, -7.8 mm with 15 ms of latency
(2026-12-18); on the simulator's exact attitude it was within 1.5 mm, bounded by the
loaded rolling radius (0.1 % of it is about 1 mm of height). Its time constant is
`memory_s`. The forces are as old as the readings: the state they are paired with is
the measured one, at the readings' instant, never the prediction over the delay (with
it, the 15 ms case learned -15.7 mm and stood 9 mm too high).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from math import exp, pi, sqrt

import numba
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


def band_filters(config: ComHeightConfig, dt_s: float) -> tuple[np.ndarray, ...]:
    """Second-order sections of the band-pass H(s) (a 4th-order Butterworth around
    `sway_hz`), of H(s)/s (a rate in, an angle out) and H(s)/s^2 (an acceleration in,
    a position out), discretised by the same bilinear transform. Read-only: designed
    once per band and period in a process (`_band_sections`) and shared."""
    return _band_sections(config.sway_hz, config.band_ratio, dt_s)


@cache
def _band_sections(sway_hz: float, band_ratio: float, dt_s: float) -> tuple[np.ndarray, ...]:
    """`band_filters` of the band around `sway_hz` [Hz], `band_ratio` [-] wide each way,
    at the period `dt_s` [s]. SciPy's design was half of a supervisor's set-up, which a
    campaign pays for every trial; the band is tuning, not the (randomized) robot."""
    w0 = 2 * pi * sway_hz
    z, p, k = butter(2, [w0 / band_ratio, w0 * band_ratio], btype="band", analog=True,
                     output="zpk")
    assert len(z) == 2 and np.allclose(z, 0.0)  # the band-pass's zeros at the origin
    fs = 1.0 / dt_s
    sections = tuple(zpk2sos(*bilinear_zpk(z[:n], p, k, fs)) for n in (2, 1, 0))
    for sos in sections:
        sos.flags.writeable = False
    return sections


class ComHeightIdentifier:
    """e_z, the true body CoM height minus the model's at the current posture [m];
    `update` once per control cycle after the estimator's. Each update is one compiled
    kernel (`com_height_step`) on the identifier's packed state."""

    def __init__(self, dynamics: Dynamics, config: ComHeightConfig | None = None,
                 dt_s: float = 0.001) -> None:
        self.dyn = dynamics
        self.config = c = config or ComHeightConfig()
        self.dt = dt_s
        position, rate, acceleration = band_filters(c, dt_s)
        # The four filters' sections, in order: axle + model CoM [m], pitch from the
        # attitude [rad] (both position), pitch from the gyro [rad] (rate), CoM from the
        # force [m] (acceleration); padded with pass-through sections to one length.
        n = max(len(position), len(rate), len(acceleration))
        self._sos = np.tile(np.array((1.0, 0.0, 0.0, 1.0, 0.0, 0.0)), (4, n, 1))
        for k, sos in enumerate((position, position, rate, acceleration)):
            self._sos[k, :len(sos)] = sos
        self._filters = np.zeros((4, n, 2))
        """The filters' states (direct form II transposed)."""
        self._calves = [dynamics.model.getJointId(f"{s}_knee") for s in dynamics.params.sides]
        self._gains = np.array((
            dt_s, c.rolling_radius_m, GRAVITY_MPS2, dynamics.body_mass_kg, c.mass_tau_s,
            c.warmup_s, c.residual_max_m, c.hold_s, c.min_pitch_rms_rad**2,
            exp(-dt_s / c.memory_s), exp(-dt_s / c.moving_memory_s),
            exp(-dt_s / (0.5 / c.sway_hz)), c.prior_s / dt_s * c.min_pitch_rms_rad**2,
            c.offset_max_m, IDX["phi_left_rad"], IDX["phi_right_rad"], IDX["com_x_m"],
            IDX["com_z_m"]))
        self._state = np.zeros(_STATE)
        self._inputs = np.zeros(8)
        self.reset()

    def reset(self) -> None:
        """Forget everything (a new start)."""
        self._state[:] = 0.0
        self._state[_MASS] = self.dyn.body_mass_kg
        self.mass_kg = self.dyn.body_mass_kg
        """Body mass carried by the wheels [kg], from the ankle forces."""
        self.offset_m = 0.0
        """The estimate of e_z [m], zero until the sway has informed it."""
        self.learning = False
        """The last sample was used."""
        self.learned_s = 0.0
        """Time the identifier has learned for [s] since the stance last moved."""

    def update(self, observation: Observation, x: np.ndarray, quat_wxyz: np.ndarray,
               gyro_radps: tuple[float, float, float], moving: bool = False,
               swaying: bool = True) -> float:
        """Take this cycle's sensors, the estimate vector `x` (`ESTIMATE_FIELDS`, this
        cycle's, at the readings' instant as the forces and the attitude are:
        `wheelleg.control.estimator.Estimator.measured`), the estimated torso attitude
        `quat_wxyz` (w, x, y, z, world from torso) and bias-corrected gyro rate
        `gyro_radps` [rad/s] (`control/attitude.py`), `moving` when the stance is
        changing, `swaying` while the balance controller sways the body (it learns only
        then); returns `offset_m`."""
        dyn, inputs, st = self.dyn, self._inputs, self._state
        inputs[0] = observation.time_s
        inputs[1], inputs[2] = dyn.heading
        inputs[3:6] = gyro_radps
        inputs[6] = moving
        inputs[7] = swaying
        left, right = self._calves
        com_height_step(inputs, observation.ankle_force_n, dyn.rotation(left),
                        dyn.rotation(right), quat_wxyz, x, st, self._sos, self._filters,
                        self._gains)
        self.mass_kg, self.offset_m, learning, self.learned_s = st[_MASS:_MASS + 4].tolist()
        self.learning = learning != 0.0
        return self.offset_m

    @property
    def pitch_rms_rad(self) -> float:
        """RMS of the band-passed pitch, the motion the identifier sees [rad]."""
        return sqrt(self._state[_PITCH_MS])


_STATE = 14
"""The identifier's packed state: started, the last cycle's
kinematics known, those kinematics (axle + model CoM [m], pitch [rad], pitch rate
[rad/s], model CoM height [m]), the least-squares sums, the band-passed pitch's mean
square, the time samples are held until [s], then the body mass [kg], the offset [m],
learning and the time learned [s]."""
_PITCH_MS, _MASS = 8, 10


@numba.njit(cache=True)
def _filter(sos: np.ndarray, state: np.ndarray, x: float) -> float:
    """One sample through second-order sections `sos` (n, 6), states `state` (n, 2)."""
    for k in range(sos.shape[0]):
        y = sos[k, 0] * x + state[k, 0]
        state[k, 0] = sos[k, 1] * x - sos[k, 4] * y + state[k, 1]
        state[k, 1] = sos[k, 2] * x - sos[k, 5] * y
        x = y
    return x


@numba.njit(cache=True)
def _filter_reset(sos: np.ndarray, state: np.ndarray, x: float) -> None:
    """Start the sections at rest at the constant input `x` (its steady state)."""
    for k in range(sos.shape[0]):
        b0, b1, b2, a1, a2 = sos[k, 0], sos[k, 1], sos[k, 2], sos[k, 4], sos[k, 5]
        y = x * (b0 + b1 + b2) / (1.0 + a1 + a2)
        state[k, 0] = y - b0 * x
        state[k, 1] = b2 * x - a2 * y
        x = y


@numba.njit(cache=True)
def com_height_step(inputs: np.ndarray, ankle_force_n: np.ndarray, R_left: np.ndarray,
                    R_right: np.ndarray, quat_wxyz: np.ndarray, x: np.ndarray,
                    state: np.ndarray, sos: np.ndarray, filters: np.ndarray,
                    gains: np.ndarray) -> None:
    """`ComHeightIdentifier.update` on its `state` in place: `inputs` the time [s],
    Sigma_w's heading (cos, sin), the gyro rate (3) [rad/s], moving and swaying (0/1); the
    calves'
    rotations `R_left`, `R_right`; `gains` as the identifier packs them.
    `NUMBA_DISABLE_JIT=1` runs it as Python."""
    t, cos_h, sin_h = inputs[0], inputs[1], inputs[2]
    gx, gy, gz, moving = inputs[3], inputs[4], inputs[5], inputs[6] != 0.0
    swaying = inputs[7] != 0.0
    dt, rolling, g, body_mass, mass_tau = gains[0], gains[1], gains[2], gains[3], gains[4]
    warmup, residual_max, hold, min_ms = gains[5], gains[6], gains[7], gains[8]
    lam_fixed, lam_moving, rms_lam, prior, offset_max = (gains[9], gains[10], gains[11],
                                                         gains[12], gains[13])
    # The calves' forces on the wheels, Sigma_w x and z.
    fx = fz = 0.0
    for k in range(2):
        R = R_left if k == 0 else R_right
        a, b, c = ankle_force_n[k, 0], ankle_force_n[k, 1], ankle_force_n[k, 2]
        fx += cos_h * (R[0, 0] * a + R[0, 1] * b + R[0, 2] * c) + sin_h * (
            R[1, 0] * a + R[1, 1] * b + R[1, 2] * c)
        fz += R[2, 0] * a + R[2, 1] * b + R[2, 2] * c
    # The torso's pitch about Sigma_w's y axis, and its rate from the gyro.
    w, qx, qy, qz = quat_wxyz[0], quat_wxyz[1], quat_wxyz[2], quat_wxyz[3]
    zx = 2.0 * (qx * qz + w * qy)
    zy = 2.0 * (qy * qz - w * qx)
    zz = 1.0 - 2.0 * (qx * qx + qy * qy)
    pitch = np.arctan2(cos_h * zx + sin_h * zy, zz)
    # World angular velocity R g, then its component about Sigma_w y = (-s, c, 0).
    r00, r01, r02 = 1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - w * qz), 2 * (qx * qz + w * qy)
    r10, r11, r12 = 2 * (qx * qy + w * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - w * qx)
    rate = -sin_h * (r00 * gx + r01 * gy + r02 * gz) + cos_h * (r10 * gx + r11 * gy + r12 * gz)
    axle_m = rolling * 0.5 * (x[int(gains[14])] + x[int(gains[15])])
    px, pz = x[int(gains[16])], x[int(gains[17])]
    mass = state[10]
    if -fz > 0.5 * g * body_mass:  # on its wheels
        mass += dt / mass_tau * (-fz / g - mass)
    acc = -fx / mass
    if state[0] == 0.0:
        state[0] = 1.0
        state[9] = t + warmup
        _filter_reset(sos[0], filters[0], axle_m + px)
        _filter_reset(sos[1], filters[1], pitch)
        _filter_reset(sos[2], filters[2], 0.0)
        _filter_reset(sos[3], filters[3], 0.0)
    # The force sensors' reading comes from the physics step before the other
    # sensors': pair it with the last cycle's kinematics.
    if state[1] == 0.0:
        k0, k1, k2, k3 = axle_m + px, pitch, rate, pz
    else:
        k0, k1, k2, k3 = state[2], state[3], state[4], state[5]
    state[1], state[2], state[3], state[4], state[5] = 1.0, axle_m + px, pitch, rate, pz
    X_com = _filter(sos[3], filters[3], acc)
    B_att = _filter(sos[1], filters[1], k1)
    B = _filter(sos[2], filters[2], k2)
    # Where the model puts the CoM, its turn taken from the gyro, not the attitude.
    X_model = _filter(sos[0], filters[0], k0) - (k3 + rolling) * (B_att - B)
    r = X_com - X_model
    pitch_ms = rms_lam * state[8] + (1 - rms_lam) * B * B
    offset, learning, learned = state[11], 0.0, state[13]
    if moving:
        learned = 0.0
    if abs(r - offset * B) > residual_max:
        state[9] = t + hold
    elif swaying and t >= state[9] and pitch_ms > min_ms:
        lam = lam_moving if moving else lam_fixed
        state[6] = lam * state[6] + B * B
        state[7] = lam * state[7] + B * r
        e = state[7] / (state[6] + prior)
        offset = min(max(e, -offset_max), offset_max)
        learning = 1.0
        learned += dt
    state[8], state[10], state[11], state[12], state[13] = pitch_ms, mass, offset, learning, learned
