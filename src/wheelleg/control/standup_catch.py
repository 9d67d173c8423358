"""Standing recovery, stage two (paper, Section 4.2.2, Figure 9c-d; Figure 17e-f): from
the knees' lift-off to the mechanical median position at rest, in the balanced stance.

Each cycle, on the estimate:

0. The state of (28) is predicted over the loop's delay, from the estimate at the
   readings' sampling time and the torques sent since (`standup_prediction`): everything
   below acts on the state the command will meet, and the estimate's CoM figures are
   moved on by the model's change over the delay (`x`).
1. From that state the CoM deviation from the median is predicted one cycle ahead, as
   (30)'s text says; past `slow_theta_rad` the posture plan (`standup_plan`) slows, past
   `stop_theta_rad` it waits while the CoM is brought back.
2. The reference accelerations of (31): the hips' by (31)'s PD on the plan, kp2
   (q2_ref - q2) + kd2 (dq2_ref - dq2), at `hip_bandwidth_radps`; the legs' and wheels'
   those (28) gives with the hips so and the hub motors' torque of an LQR of (28) with
   the hips held, which balances the robot on its wheels as the balance mode's does. (31)
   has a PD for the underactuated joint too, kp1 (q1 - q1_ref) + kd1 (dq1 - dq1_ref): a
   joint nothing drives cannot be given an acceleration of its own, only the one the
   hips and wheels leave it, so the LQR chooses the wheels' torque and (28) the rest.
   The legs' reference is the median of where the hips are, shifted by the observer's
   CoM error (`standup_observer`). The LQR's gains are computed along the plan's path
   once per robot and interpolated by the hip angle.
3. The QP (30)-(31) (`standup_qp`) turns them into torques within the drives' rate,
   torque and range limits. A failed solve falls back to the same law with the
   inequalities dropped and the torques clipped to the limits, and is counted.

The model is (28) with the wheel joint kept (`models/double_pendulum.py`): held against
the calves the wheels give the hips alone the whole robot to balance, and on this robot
the hips cannot: at constant angular momentum a hip turn moves the CoM 5-34 mm per
radian, so holding the median against a 1 cm error takes the hips over most of their
range (the LQR of the hip-only model, from 1 cm and at rest, runs the hips out of
range). The hub motors supply what the hips cannot, as in balancing. Driven by an LQR of
the whole model instead, the hips' small inertia let it push them to some 500 rad/s,
which a millisecond of delay made unstable: hence their own, slower PD.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_continuous_are

from wheelleg.control.estimator import IDX, Estimator
from wheelleg.control.joint_hold import joint_gains
from wheelleg.control.posture import support_feet
from wheelleg.control.standup_observer import ComErrorObserver
from wheelleg.control.standup_plan import MedianPath, PlanReference, PosturePlan
from wheelleg.control.standup_prediction import StandupPredictor
from wheelleg.control.standup_qp import QpBounds, QpWeights, StandupQp
from wheelleg.control.types import Command, Observation
from wheelleg.models.double_pendulum import S_R, DoublePendulum
from wheelleg.robot.joints import INDEX, WHEELS

_PHI = (IDX["phi_left_rad"], IDX["phi_right_rad"])
_PHI_DOT = (IDX["phi_dot_left_radps"], IDX["phi_dot_right_radps"])
_COM = [IDX[k] for k in ("com_x_m", "com_z_m", "com_vx_mps", "com_vz_mps")]


class PendulumState:
    """q = [q1, q2, q_w] [rad] and their rates [rad/s] of (28) from the estimate at the
    readings' sampling time (this cycle's `wheelleg.control.estimator.Estimator.update`,
    its `measured`): both sides' means. The legs' pitch q1 is the wheels' absolute angle
    less the wheel encoders (the estimator adds the calves' pitch to them), the rates
    likewise, through the estimator's filtered joint rates."""

    def __init__(self, estimator: Estimator) -> None:
        self.estimator = estimator
        m = estimator.dyn.model
        sides = estimator.dyn.params.sides
        self._q = [(m.idx_qs[m.getJointId(f"{s}_hip_pitch")], m.idx_qs[m.getJointId(f"{s}_wheel")])
                   for s in sides]
        self._v = [(m.idx_vs[m.getJointId(f"{s}_hip_pitch")], m.idx_vs[m.getJointId(f"{s}_wheel")])
                   for s in sides]

    def read(self) -> tuple[np.ndarray, np.ndarray]:
        x, dyn = self.estimator.measured, self.estimator.dyn
        q, v = dyn.q, dyn.v
        (hl, wl), (hr, wr) = self._q
        (vhl, vwl), (vhr, vwr) = self._v
        qw, dqw = 0.5 * (q[wl] + q[wr]), 0.5 * (v[vwl] + v[vwr])
        q1 = 0.5 * (x[_PHI[0]] + x[_PHI[1]]) - qw
        dq1 = 0.5 * (x[_PHI_DOT[0]] + x[_PHI_DOT[1]]) - dqw
        return (np.array((q1, 0.5 * (q[hl] + q[hr]), qw)),
                np.array((dq1, 0.5 * (v[vhl] + v[vhr]), dqw)))


@dataclass(frozen=True)
class CatchConfig:
    """Tuning of stage two (assumed values, each with its reason)."""

    posture_s: float = 2.0
    """Duration of the posture plan from lift-off to the balanced stance [s]: the hips
    turn some 100 deg, the legs some 40 deg, well inside the drives' speeds."""
    lqr_theta_rad: float = 0.05
    """LQR (Bryson) excursion of the legs' pitch from the median [rad]: the CoM tilt."""
    lqr_travel_m: float = 0.3
    """... of the axle's travel from the plan [m]."""
    lqr_theta_rate_radps: float = 0.5
    """... of the legs' pitch rate [rad/s]."""
    travel_error_max_m: float = 0.05
    """Largest travel error the LQR sees [m]: after a push the robot comes to rest where
    it can, over the axle, instead of leaning to roll back to where it was (the balance
    mode's `wheel_error_max_rad`)."""
    lqr_travel_rate_mps: float = 0.2
    """... of the axle's speed [m/s]."""
    lqr_wheel_torque_nm: float = 10.0
    """... of both hub motors' torque [N m]. It sets the loop's fastest pole, the wheels'
    spin against the body, and with it the delay the loop takes
    (`benchmarks/standup_margins.py`): at 30 N m that pole lay at 86-110 1/s, the
    crossover at 96-120 rad/s and the delay margin at 12.5-15 ms, less than 15 ms of
    observation and 2 ms of command latency; at 10 N m the pole is at 29-37 1/s, the
    delay margin 29-34 ms, and the balancing poles (8, 1.3 and 0.8 1/s) are unchanged.
    The prediction over the delay removes most of the delay; the margin covers what it
    cannot (the rate filter's 4 ms of lag, the model's error)."""
    hip_bandwidth_radps: float = 20.0
    """Natural frequency of the hips' reference acceleration, (31)'s kp2 = w^2 and
    kd2 = 2 zeta w [rad/s]: a crossover of 38 rad/s with 74 deg of phase margin, a
    delay margin of 34 ms (`benchmarks/standup_margins.py`), twice the 17 ms of the
    campaigns' largest latency (the hips' own inertia would let an LQR push them to
    hundreds of rad/s, which a millisecond of delay makes unstable)."""
    hip_damping: float = 0.9
    """... its damping ratio zeta [-]."""
    gain_points: int = 12
    """Hip angles along the path at which the LQR is solved [-] (interpolated between:
    the closed loop's poles change by under 10 % from one to the next)."""
    weight_rate: float = 1e-3
    """(31)'s rate weights [1/(rad/s)]: a tie-breaker."""
    weight_acceleration: float = 1.0
    """(31)'s acceleration weights [1/(rad/s^2)]: the references are what counts."""
    weight_torque: float = 1e-3
    """(31)'s torque weights [1/(N m)]: a tie-breaker."""
    rate_horizon_s: float = 0.1
    """Braking horizon of the rate bounds [s]."""
    range_horizon_s: float = 0.15
    """Braking horizon of the hip's range bound [s]."""
    torque_fraction: float = 0.95
    """Share of the drives' peak torque the QP may ask for [-]: the rest for the heading
    hold and the torque-speed curve."""
    hip_rate_max_radps: float = 8.0
    """Hip rate bound [rad/s] (two thirds of the drive's no-load speed, where it still
    has a third of its torque)."""
    wheel_rate_max_radps: float = 30.0
    """Wheel rate bound against the calves [rad/s] (3.8 m/s)."""
    slow_theta_rad: float = 0.03
    """Predicted CoM deviation from the median beyond which the posture plan slows [rad]
    (some 8 mm at the stand-up's heights) ..."""
    stop_theta_rad: float = 0.08
    """... and beyond which it waits [rad]."""
    observer_bandwidth_radps: float = 4.0
    """Bandwidth of the momentum observer of the model's CoM error [rad/s]: settles in
    under a second, and turns the gyro's noise (0.1 N m s of angular momentum) into
    well under a millimetre."""
    bias_limit_m: float = 0.02
    """Largest CoM error the observer may report [m]: the model is not farther off (a
    1 cm torso CoM offset moves the body CoM 6-9 mm), and the lift-off's jolt must not
    write itself into the estimate."""
    heading_kp_nmprad: float = 20.0
    """Heading hold on the two wheels' angle difference [N m/rad]: the sagittal model
    does not see yaw."""
    heading_kd_nmsprad: float = 2.0
    """... and its rate [N m s/rad]."""
    support_period: int = 5
    """Control cycles between two updates of the static feed-forward of knees and arms."""


_TABLES: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}


def linearize(model: DoublePendulum, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A (4, 4), B (4, 1) of (28) with the hips held, about the rest state `q` [rad] of
    the mechanical median: the state [q1, q_w, dq1, dq_w], the input the hub motors'
    torque; rows 1 and 3 of (28), by central differences."""
    keep = [0, 2]

    def f(z: np.ndarray, u: float) -> np.ndarray:
        qz, dqz = q.copy(), np.zeros(3)
        qz[keep], dqz[keep] = z[:2], z[2:]
        D, C, G = model.terms(qz, dqz)
        rhs = np.array((0.0, u)) - (C @ dqz)[keep] - G[keep]
        return np.concatenate((z[2:], np.linalg.solve(D[np.ix_(keep, keep)], rhs)))

    z0, eps = np.concatenate((q[keep], np.zeros(2))), 1e-6
    A = np.column_stack([(f(z0 + eps * e, 0.0) - f(z0 - eps * e, 0.0)) / (2 * eps)
                         for e in np.eye(4)])
    B = ((f(z0, eps) - f(z0, -eps)) / (2 * eps))[:, None]
    return A, B


def gain_table(model: DoublePendulum, hip_from: float, hip_to: float, q1_guess: float,
               config: CatchConfig) -> tuple[np.ndarray, np.ndarray]:
    """Hip angles [rad] (n,) along the path and the LQR gains K (n, 4) of the hub motors'
    torque [N m] on [q1, q_w, dq1, dq_w] there, the hips held; solved once per robot and
    path (SciPy's ARE). The weights are on the CoM tilt (q1 from the median), the axle's
    travel R (q1 + q_w) and their rates, as the balance mode's."""
    key = (model.key, hip_from, hip_to, config)
    if key in _TABLES:
        return _TABLES[key]
    c = config
    R = model.wheel_radius_m
    T = np.kron(np.eye(2), np.array(((1.0, 0.0), (R, R))))
    excursions = np.array((c.lqr_theta_rad, c.lqr_travel_m, c.lqr_theta_rate_radps,
                           c.lqr_travel_rate_mps))
    Q = T.T @ np.diag(excursions**-2.0) @ T
    Rm = np.array(((c.lqr_wheel_torque_nm**-2.0,),))
    hips = np.linspace(hip_from, hip_to, c.gain_points)
    gains = []
    for q2 in hips:
        q1_guess = model.median_q1(q2, q1_guess)
        A, B = linearize(model, np.array((q1_guess, q2, 0.0)))
        P = solve_continuous_are(A, B, Q, Rm)
        gains.append(np.linalg.solve(Rm, B.T @ P)[0])
    table = (hips, np.array(gains))
    for a in table:
        a.setflags(write=False)
    _TABLES[key] = table
    return table


class Catch:
    """Stage two; `step(observation) -> Command` after `start` at lift-off, with the
    stand-up's predictor over the delay.

    Statistics for the run log: `solve_us` (each QP solve's duration [us]) and
    `failed_solves` (solves that fell back), `last_failure` (quadprog's message).
    """

    def __init__(self, estimator: Estimator, model: DoublePendulum, q_hold: np.ndarray,
                 hip_end_rad: float, hip_range: tuple[float, float], config: CatchConfig,
                 dt_s: float = 0.001) -> None:
        self.estimator = estimator
        self.model = model
        self.config = c = config
        self.dt = dt_s
        params = estimator.dyn.params
        self.coordinates = PendulumState(estimator)
        self.q_hold = np.asarray(q_hold, dtype=float)
        self.hip_end = hip_end_rad
        self._hips = [INDEX[f"{s}_hip_pitch"] for s in params.sides]
        self._wheels = list(WHEELS)
        kp, kd = joint_gains(params)
        for joint in self._wheels:  # driven in torque by the QP
            kp[joint] = kd[joint] = 0.0
        self.command = Command(kp=kp, kd=kd)
        self._feet = support_feet("stand", params)
        joints = {j.name: j for j in params.joints}
        hip, wheel = joints[f"{params.sides[0]}_hip_pitch"], joints[f"{params.sides[0]}_wheel"]
        tau = c.torque_fraction * 2 * np.array((np.inf, hip.torque_max_nm, wheel.torque_max_nm))
        rate = np.array((np.inf, c.hip_rate_max_radps, c.wheel_rate_max_radps))
        inf = np.inf
        self.bounds = QpBounds(rate_min=-rate, rate_max=rate, torque_min=-tau, torque_max=tau,
                               position_min=np.array((-inf, hip_range[0], -inf)),
                               position_max=np.array((inf, hip_range[1], inf)),
                               rate_horizon_s=c.rate_horizon_s,
                               position_horizon_s=c.range_horizon_s)
        self._tau_max = tau
        n = 3
        weights = QpWeights((c.weight_rate,) * n, (c.weight_acceleration,) * n,
                            (c.weight_torque,) * n)
        self.qp = StandupQp(n, S_R, weights, self.bounds, dt_s)
        self.hips_grid, self.K = gain_table(model, hip_range[1], hip_end_rad, 1.4, config)
        self.median = MedianPath(model, hip_range[1], hip_end_rad)
        self._hip_range = hip_range
        self.plan = PosturePlan(0.0, hip_end_rad, c.posture_s)
        self.reference = PlanReference(self.median, self.plan, 0.0, dt_s)
        self.solve_us: list[float] = []
        self.failed_solves = 0
        self.last_failure = ""
        self.fell_back = False
        """The last solve fell back to the unconstrained law."""
        self.predictor = StandupPredictor(params, 0, dt_s)
        """Carries (28)'s state over the delay (`start` is given the stand-up's)."""
        self.x = np.zeros_like(estimator.measured)
        """The estimate (`wheelleg.control.estimator.ESTIMATE_FIELDS`) for when this
        cycle's command acts: the readings' CoM and tilt moved on by the model's change
        over the delay (the rest as the estimator has it)."""
        self.theta_pred_rad = 0.0
        """The CoM deviation from the median [rad], predicted over the delay and then one
        cycle ahead."""
        self.spin_radps = 0.0
        """The whole robot's angular velocity about the contact, omega of (32) [rad/s]."""
        self.observer = ComErrorObserver(model, c.observer_bandwidth_radps, c.bias_limit_m,
                                         dt_s)
        """The true CoM x less the model's [m] (`error_m`)."""
        self._heading0 = 0.0
        self._cycle = 0

    def start(self, observation: Observation, predictor: StandupPredictor) -> None:
        """Take over at lift-off (the estimator updated this cycle); `predictor` has the
        torques the stand-up sent so far."""
        self.predictor = predictor
        q_m, dq_m = self.coordinates.read()
        self.observer.start(q_m, dq_m)
        q, _, _ = self._predict(q_m, dq_m)
        lo, hi = self._hip_range
        q2 = min(max(float(q[1]), lo), hi)
        self.plan = PosturePlan(q2, self.hip_end, self.config.posture_s)
        self.reference = PlanReference(self.median, self.plan, float(q[0] + q[2]), self.dt)
        x = self.estimator.x
        self._heading0 = float(x[IDX["phi_left_rad"]] - x[IDX["phi_right_rad"]])
        cmd = self.command
        cmd.q_ref[:], cmd.dq_ref[:] = self.q_hold, 0.0
        self.solve_us, self.failed_solves, self.last_failure = [], 0, ""
        self._cycle = 0

    def _gains(self, q2: float) -> np.ndarray:
        grid = self.hips_grid
        u = (q2 - grid[0]) / (grid[1] - grid[0])
        k = min(max(int(u), 0), len(grid) - 2)
        w = min(max(u - k, 0.0), 1.0)
        return (1.0 - w) * self.K[k] + w * self.K[k + 1]

    def _predict(self, q_m: np.ndarray, dq_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, tuple]:
        """(28)'s q [rad], dq [rad/s] and D, C, G for when this cycle's command acts,
        predicted over the delay from the state as read, `q_m`, `dq_m`; `x` moved on
        with them. The
        estimate's CoM (the whole robot's, from the dynamics library) is kept and moved
        by the model's change, so that the model's CoM error does not enter twice (the
        observer's own correction is added where the deviation is judged)."""
        model = self.model
        q, dq = self.predictor.predict(model, q_m, dq_m, self.observer.error_m)
        terms = model.terms(q, dq)
        x = self.x
        x[:] = self.estimator.x
        m = self.estimator.measured
        (px, pz), (vx, vz) = model.com(q), model.com_jacobian(q) @ dq
        (px0, pz0), (vx0, vz0) = model.com(q_m), model.com_jacobian(q_m) @ dq_m
        x[_COM] = m[_COM] + (px - px0, pz - pz0, vx - vx0, vz - vz0)
        px, pz, vx, vz = x[_COM]
        x[IDX["theta_rad"]] = np.arctan2(px, pz)
        x[IDX["theta_dot_radps"]] = (pz * vx - px * vz) / (px * px + pz * pz)
        return q, dq, terms

    def step(self, observation: Observation) -> Command:
        c = self.config
        model = self.model
        # The observer works on the readings as sampled: its momentum balance needs no
        # torque, so it needs no prediction either.
        q_m, dq_m = self.coordinates.read()
        D_m, _, G_m = model.terms(q_m, dq_m)
        error = self.observer.update(q_m, dq_m, D_m, G_m)
        q, dq, (D, C, G) = self._predict(q_m, dq_m)
        x = self.x
        # (30)'s prediction, one cycle ahead of the state the command meets.
        self.theta_pred_rad = float(x[IDX["theta_rad"]] + x[IDX["theta_dot_radps"]] * self.dt)
        slow = (abs(self.theta_pred_rad) - c.slow_theta_rad) / (c.stop_theta_rad - c.slow_theta_rad)
        self.plan.advance(self.dt, min(max(1.0 - slow, 0.0), 1.0))
        self.spin_radps = float(D[0] @ dq / D[0, 0])
        q_ref, dq_ref, ddq_ref = self.reference.step(D, C)
        # The legs' reference is the median of where the hips are, shifted back by the
        # observer's CoM error (the true median lies that far behind the model's).
        # The axle's planned travel R (q1 + q_w) and its rate are kept.
        q1_ref, m1, _ = self.median.at(float(q[1]))
        q1_ref -= error / float(model.com(q)[1])
        q_ref[2] += q_ref[0] - q1_ref
        dq_ref[2] += dq_ref[0] - m1 * dq[1]
        q_ref[0], dq_ref[0] = q1_ref, m1 * dq[1]
        # A travel error past its bound drags the plan's wheels along.
        R, limit = model.wheel_radius_m, c.travel_error_max_m
        travel = R * (q[0] + q[2] - q_ref[0] - q_ref[2])
        if abs(travel) > limit:
            excess = (travel - np.copysign(limit, travel)) / R
            self.reference.drag(excess)
            q_ref[2] += excess
        qdd_ref = self._accelerations(q, dq, q_ref, dq_ref, ddq_ref, D, C, G)
        t0 = time.perf_counter_ns()
        result = self.qp.solve(D, C, G, q, dq, qdd_ref)
        self.solve_us.append((time.perf_counter_ns() - t0) / 1e3)
        self.fell_back = not result.ok
        if result.ok:
            tau = result.torque
        else:
            self.failed_solves += 1
            self.last_failure = result.message
            # The same law with the bounds dropped: (28) solved for the torques that
            # give qdd_ref in the driven rows, clipped to the drives.
            tau = np.clip(D @ qdd_ref + C @ dq + G, -self._tau_max, self._tau_max)
        cmd = self.command
        if self._cycle % c.support_period == 0:
            cmd.tau_ff[:] = self.estimator.dyn.support_torques(self._feet)[0]
        self._cycle += 1
        # The two hips share the QP's torque. Their difference (the legs scissoring, a
        # yaw of the torso the sagittal model does not see) is held at zero by their
        # drives' position gains about the predicted state, which the drives close on
        # their own encoders: closed on the delayed reading, the joints' stiffness made
        # that mode oscillate at some 16 Hz at 15 ms of latency, the hips at their peak
        # torque. About the state the command meets, the gains add nothing to the QP's
        # sum.
        hips = self._hips
        cmd.tau_ff[hips] = 0.5 * tau[1]
        cmd.q_ref[hips], cmd.dq_ref[hips] = q[1], dq[1]
        x = self.estimator.x
        heading = x[IDX["phi_left_rad"]] - x[IDX["phi_right_rad"]]
        rate = x[IDX["phi_dot_left_radps"]] - x[IDX["phi_dot_right_radps"]]
        turn = -c.heading_kp_nmprad * (heading - self._heading0) - c.heading_kd_nmsprad * rate
        left, right = self._wheels
        cmd.tau_ff[left] = 0.5 * tau[2] + turn
        cmd.tau_ff[right] = 0.5 * tau[2] - turn
        return cmd

    def _accelerations(self, q: np.ndarray, dq: np.ndarray, q_ref: np.ndarray,
                       dq_ref: np.ndarray, ddq_ref: np.ndarray, D: np.ndarray, C: np.ndarray,
                       G: np.ndarray) -> np.ndarray:
        """The reference accelerations of (31): the hips' by (31)'s PD on the plan, kp2
        (q2_ref - q2) + kd2 (dq2_ref - dq2) plus the plan's; the legs' and wheels' those
        (28) gives with the hips so and the hub motors' torque of the LQR,
        tau_w = -K [q1, q_w, dq1, dq_w] - their references (rows 1 and 3 solved)."""
        c = self.config
        w = c.hip_bandwidth_radps
        ddq2 = ddq_ref[1] + w * w * (q_ref[1] - q[1]) + 2 * c.hip_damping * w * (dq_ref[1] - dq[1])
        e = np.array((q[0] - q_ref[0], q[2] - q_ref[2], dq[0] - dq_ref[0], dq[2] - dq_ref[2]))
        tau_w = -float(self._gains(float(q[1])) @ e)
        h = C @ dq + G
        # [D11 D13; D31 D33] [ddq1, ddq_w] = [0, tau_w] - h[[0, 2]] - D[[0, 2], 1] ddq2
        a, b, d = D[0, 0], D[0, 2], D[2, 2]
        r0 = -h[0] - D[0, 1] * ddq2
        r1 = tau_w - h[2] - D[2, 1] * ddq2
        det = a * d - b * b
        return np.array(((d * r0 - b * r1) / det, ddq2, (a * r1 - b * r0) / det))

    def com_deviation_m(self) -> float:
        """The CoM's distance ahead of the axle [m], predicted over the delay and then one
        cycle ahead, the observer's correction of the model included."""
        x = self.x
        h = float(np.hypot(x[IDX["com_x_m"]], x[IDX["com_z_m"]]))
        return h * float(np.sin(self.theta_pred_rad)) + self.observer.error_m
