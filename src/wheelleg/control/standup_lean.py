"""Standing recovery, stage one (paper, Section 4.2.2, Figure 9a-b; Figure 17a-d): the
upper body leans back along a planned CoM trajectory until the knees leave the ground.

From kneeling, the CoM lies some 0.11 m ahead of the wheel axis, between the wheels and
the knee pads. Leaning back with the knees down cannot bring it over the axle on this
robot: with the hips at their 30 degree limit and the knees at their 135 degree limit,
the furthest back it gets is some 5 cm ahead of the axle (the knee pads sit 0.34 m ahead
of it). So the lean is a swing, as the paper describes the whole stand-up ("similar to
swinging up ... a second-order inverted pendulum"): the torso first winds up forward,
then leans back quickly and stops. While it turns back the knees carry the reaction;
when it stops, its angular momentum passes to the whole robot, which tips back about
the wheels: the knees leave the ground and the robot rotates back over the axle "with a
certain angular velocity", which stage two takes over.

The plan is a CoM trajectory: P_CoM_x in Sigma_w along minimum-jerk segments (wind up
forward, settle, lean back), mapped to the hip joints through the CoM Jacobian (29)
every cycle, with the legs held by the ground (so the torso turns back with the hips):
the hips' rate is (dx_ref + k (x_ref - x_hat)) / (dx/dq_hip). Knees and arms hold the
kneeling posture, the wheels are braked against the calves. The lean's speed sets the
swing: its peak hip acceleration is kept low enough that the reaction on the legs does
not rock the robot onto its knees and lift the wheels (above some 130 N m the legs pivot
about the pads).

Lift-off is detected from the estimate and the sensors, never from ground truth: the
knee pads' estimated clearance (attitude and joints) above `lift_clearance_m`, and the
ankle force sensors carrying at least `lift_load_fraction` of the body weight (with the
knees down they carry some 70 %), both for `lift_cycles` cycles in a row.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import radians

import numpy as np

from wheelleg.control.estimator import IDX, Estimator
from wheelleg.control.joint_hold import joint_gains
from wheelleg.control.posture import knee_clearance, support_feet
from wheelleg.control.time_law import min_jerk
from wheelleg.control.types import Command, Observation
from wheelleg.robot.joints import INDEX, WHEELS
from wheelleg.robot.params import GRAVITY_MPS2


@dataclass(frozen=True)
class LeanConfig:
    """Tuning of stage one (assumed values, each with its reason)."""

    wind_com_x_m: float = 0.185
    """CoM x the torso winds up to, forward, before the lean [m] (hips near -30 deg):
    the swing's travel. 0.17 m falls a little short of lifting the knees well."""
    wind_s: float = 1.5
    """Duration of the wind-up [s]: slow, the knees stay loaded."""
    settle_s: float = 0.2
    """Rest at the wound-up posture before the lean [s]."""
    lean_com_x_m: float = 0.10
    """CoM x at the lean's end, knees down [m]: the hips then stand a degree or two short
    of their 30 degree limit."""
    lean_s: float = 0.55
    """Duration of the lean back [s]. It sets the swing's momentum (0.45 s: the robot
    comes off its knees at -2.8 rad/s of CoM tilt rate) and the hips' peak
    acceleration, some 20 rad/s^2 here: faster, the legs' reaction rocks the robot onto
    its knees and lifts the wheels."""
    com_gain_per_s: float = 5.0
    """Feedback of the CoM error in the (29) mapping [1/s]: the plan is met to a few
    millimetres without fighting the swing."""
    hip_margin_rad: float = radians(1.0)
    """The hip reference stays this far inside the joint range [rad]."""
    wheel_kp_nmprad: float = 300.0
    """Position gain of the wheels braked against the calves [N m/rad] (the kneel's)."""
    wheel_kd_nmsprad: float = 6.0
    """Their speed gain [N m s/rad]."""
    lift_clearance_m: float = 0.004
    """Estimated knee pad clearance that says the knees are up [m]: above the pads'
    and tyres' compression and the estimate's noise."""
    lift_load_fraction: float = 0.9
    """Share of the body weight the ankle sensors must carry for lift-off [-]."""
    lift_cycles: int = 3
    """Cycles both must hold in a row [-]."""
    timeout_s: float = 1.0
    """No lift-off this long after the plan's end is a failed stand-up [s]."""
    support_period: int = 5
    """Control cycles between two updates of the static feed-forward and of the CoM
    Jacobian [-]: the posture moves a fraction of a degree in between."""

    @property
    def duration_s(self) -> float:
        """The plan's length [s]."""
        return self.wind_s + self.settle_s + self.lean_s


class LeanPlan:
    """The planned CoM trajectory x(t) [m] of stage one, from `x0_m`."""

    def __init__(self, x0_m: float, config: LeanConfig) -> None:
        c = config
        self.segments = ((c.wind_s, x0_m, c.wind_com_x_m), (c.settle_s, c.wind_com_x_m,
                                                             c.wind_com_x_m),
                         (c.lean_s, c.wind_com_x_m, c.lean_com_x_m))

    def at(self, t_s: float) -> tuple[float, float]:
        """x [m] and dx/dt [m/s] at `t_s` [s] from the start (held after the end)."""
        for duration, a, b in self.segments:
            if t_s < duration:
                s, ds, _ = min_jerk(t_s / duration)
                return a + (b - a) * s, (b - a) * ds / duration
            t_s -= duration
        return self.segments[-1][2], 0.0


def wheel_load_n(estimator: Estimator, observation: Observation) -> float:
    """Vertical load the calves put on both wheel assemblies [N], from the ankle force
    sensors turned into Sigma_w by the calves' estimated attitude (the sensor frames
    are the calves'): with the knees up it is the body's weight (and inertia)."""
    dyn = estimator.dyn
    R_w, oMi = dyn.R_w, dyn.data.oMi
    load = 0.0
    for k, side in enumerate(dyn.params.sides):
        R = oMi[dyn.model.getJointId(f"{side}_knee")].rotation
        load -= float((R_w[:, 2] @ R) @ observation.ankle_force_n[k])
    return load


class Lean:
    """Stage one; `step(observation) -> Command`. `lifted` once the knees are up."""

    def __init__(self, estimator: Estimator, q_kneel: np.ndarray, config: LeanConfig,
                 dt_s: float = 0.001) -> None:
        self.estimator = estimator
        self.dt = dt_s
        self.config = c = config
        params = estimator.dyn.params
        self.q_kneel = np.asarray(q_kneel, dtype=float)
        self._hips = [INDEX[f"{s}_hip_pitch"] for s in params.sides]
        self._wheels = list(WHEELS)
        lo, hi = next(j.range_rad for j in params.joints if j.name == "left_hip_pitch")
        self._hip_range = (lo + c.hip_margin_rad, hi - c.hip_margin_rad)
        kp, kd = joint_gains(params)
        kp[self._wheels], kd[self._wheels] = c.wheel_kp_nmprad, c.wheel_kd_nmsprad
        self.command = Command(kp=kp, kd=kd)
        self._feet = support_feet("kneel", params)
        self._weight_n = estimator.dyn.body_mass_kg * GRAVITY_MPS2
        self.plan = LeanPlan(0.0, c)
        self.lifted = False
        self.clearance_m = 0.0
        """The knee pads' estimated clearance this cycle [m]."""
        self._t0 = self._elapsed = 0.0
        self._hip_ref = 0.0
        self._dx_dhip = 1.0
        self._cycle = 0
        self._count = 0

    def start(self, observation: Observation) -> None:
        """Begin from the kneeling posture the robot holds now (the estimator updated)."""
        x = self.estimator.x
        self.plan = LeanPlan(float(x[IDX["com_x_m"]]), self.config)
        self._t0 = observation.time_s
        self._hip_ref = float(np.mean(observation.q[self._hips]))
        cmd = self.command
        cmd.q_ref[:], cmd.dq_ref[:] = self.q_kneel, 0.0
        cmd.q_ref[self._wheels] = observation.q[self._wheels]
        self.lifted = False
        self._elapsed = 0.0
        self._cycle = self._count = 0

    @property
    def timed_out(self) -> bool:
        """No lift-off by `timeout_s` after the plan's end."""
        return self._elapsed > self.config.duration_s + self.config.timeout_s

    def step(self, observation: Observation) -> Command:
        c, dt = self.config, self.dt
        dyn = self.estimator.dyn
        x = self.estimator.x
        self._elapsed = observation.time_s - self._t0
        x_ref, dx_ref = self.plan.at(self._elapsed)
        cmd = self.command
        if self._cycle % c.support_period == 0:
            # (29): with the legs held by the ground, turning the hips by d turns the torso
            # by -d about its y axis (the Jacobian's torso columns are in the torso frame).
            J = dyn.com_jacobian()
            self._dx_dhip = float(J[0, 3 + np.array(self._hips)].sum() - J[0, 1])
            cmd.tau_ff[:] = dyn.support_torques(self._feet)[0]
            cmd.tau_ff[self._wheels] = 0.0
        self._cycle += 1
        rate = (dx_ref + c.com_gain_per_s * (x_ref - x[IDX["com_x_m"]])) / self._dx_dhip
        lo, hi = self._hip_range
        self._hip_ref = min(max(self._hip_ref + rate * dt, lo), hi)
        if self._hip_ref in (lo, hi):
            rate = 0.0
        cmd.q_ref[self._hips], cmd.dq_ref[self._hips] = self._hip_ref, rate
        self.clearance_m = knee_clearance(dyn)
        up = (self.clearance_m > c.lift_clearance_m
              and wheel_load_n(self.estimator, observation) > c.lift_load_fraction * self._weight_n)
        self._count = self._count + 1 if up else 0
        self.lifted = self._count >= c.lift_cycles
        return cmd
