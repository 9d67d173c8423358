"""The compiled CoM height identifier (`control.com_height.com_height_step`) against
the Python identifier it replaced, kept here as the oracle: shadowing the balance
controller's own on the simulated robot, swaying with a height command and a 1 cm CoM
offset, the same estimate, carried mass, learning flag and time, and band-passed pitch
to 1e-12 in every cycle (the oracle reads Pinocchio's joint placements, the kernel the
kinematics kernel's)."""

from __future__ import annotations

from math import atan2, exp, sqrt

import numpy as np

from wheelleg.control.com_height import ComHeightConfig, band_filters
from wheelleg.control.estimator import IDX
from wheelleg.control.types import Mode, Observation
from wheelleg.eval.runner import prepare
from wheelleg.robot.dynamics import Dynamics
from wheelleg.robot.params import GRAVITY_MPS2
from wheelleg.scenarios.schema import Scenario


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



class ReferenceIdentifier:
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
               gyro_radps: tuple[float, float, float], moving: bool = False,
               swaying: bool = True) -> float:
        """Take this cycle's sensors, the estimate vector `x` (`ESTIMATE_FIELDS`, this
        cycle's), the estimated torso attitude `quat_wxyz` (w, x, y, z, world from torso)
        and bias-corrected gyro rate `gyro_radps` [rad/s] (`control/attitude.py`),
        `moving` when the stance is changing; returns `offset_m`."""
        c, dyn = self.config, self.dyn
        t = observation.time_s
        cos_h, sin_h = dyn.heading
        oMi = dyn.data.oMi
        # The calves' forces on the wheels, Sigma_w x and z.
        fx = fz = 0.0
        for k, jid in enumerate(self._calves):
            R = oMi[jid].rotation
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
        elif swaying and t >= self._hold_until and self._pitch_ms > c.min_pitch_rms_rad**2:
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


def test_the_compiled_identifier_matches_the_python_one_in_closed_loop():
    sc = Scenario.model_validate({
        "description": "t", "duration_s": 5.0,
        "operator": {"timeline": [{"t_s": 0.0, "com_height_m": 0.72}]},
        "robot": {"initial": {"mode": "balance", "pose": "stand", "com_height_m": 0.72},
                  "perturbation": {"com_offset_m": [0.0, 0.0, -0.01]}}})
    loop = prepare(sc)
    identifier = loop.controller.controller(Mode.BALANCE).com_height
    ref = ReferenceIdentifier(identifier.dyn, identifier.config, identifier.dt)
    update = identifier.update
    worst = [0.0]

    def shadowed(observation, x, quat, gyro, moving=False, swaying=True):
        out = update(observation, x, quat, gyro, moving, swaying)
        assert ref.update(observation, x, quat, gyro, moving, swaying) == ref.offset_m
        assert identifier.learning == ref.learning
        for a, b in ((out, ref.offset_m), (identifier.mass_kg, ref.mass_kg),
                     (identifier.learned_s, ref.learned_s),
                     (identifier.pitch_rms_rad, ref.pitch_rms_rad)):
            worst[0] = max(worst[0], abs(a - b) / max(1.0, abs(b)))
        return out

    identifier.update = shadowed
    loop.run(5000)
    assert worst[0] <= 1e-12
    # It learned, and away from zero: the comparison covered the least squares.
    assert ref.learned_s > 0.5 and abs(ref.offset_m) > 1e-3
