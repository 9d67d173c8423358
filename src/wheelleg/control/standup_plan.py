"""The stand-up's posture plan (paper, Section 4.2.2): "plan the motion trajectory of the
actuated joint ... to make the robot reach back to the mechanical median position",
re-planned online.

From the knees' lift-off the hips follow a quintic to the balance mode's lowest stance
(knees as kneeling, torso upright). The legs' reference is the mechanical median of the
hip angle (the CoM straight above the axle,
`wheelleg.models.double_pendulum.DoublePendulum.median_q1`), with its rate and
acceleration along the path, and the wheels' reference acceleration is the one (28)
then asks of them, its unactuated row solved for the wheel, integrated: a plan the
model can follow with the CoM on the median all along. The plan's clock runs at a rate
the stand-up sets between 0 (the posture waits) and 1, from how far the CoM is predicted
to be off the median.

Along the median the hips turn at 1 / m'(q2) times the legs' rate: 3.7 at the stance,
14.6 at lift-off, where (33)'s ratio for zero angular momentum about the contact is 3.5
and 4.7. Rising along the median takes angular momentum, and the wheels' planned
acceleration supplies it.
"""

from __future__ import annotations

import numpy as np

from wheelleg.control.time_law import min_jerk
from wheelleg.models.double_pendulum import DoublePendulum


class MedianPath:
    """The mechanical median q1 = m(q2) [rad] over the hip angles [rad] of the plan, with
    m' and m'' [-], [1/rad], tabulated once (this is read every cycle)."""

    STEP_RAD = np.radians(0.25)
    """Spacing of the table [rad]: linear interpolation is then exact to 1e-6 rad in m,
    0.1 % in m'."""

    def __init__(self, model: DoublePendulum, hip_from: float, hip_to: float) -> None:
        n = int(np.ceil(abs(hip_to - hip_from) / self.STEP_RAD)) + 1
        self.q2 = np.linspace(hip_from, hip_to, n)
        q1, guess = np.empty(n), 1.4
        for k, q2 in enumerate(self.q2):
            q1[k] = guess = model.median_q1(q2, guess)
        d1 = np.gradient(q1, self.q2, edge_order=2)
        self.table = np.column_stack((q1, d1, np.gradient(d1, self.q2, edge_order=2)))
        self._x0, self._dx, self._n = float(self.q2[0]), float(self.q2[1] - self.q2[0]), n

    def at(self, q2: float) -> tuple[float, float, float]:
        """m, m', m'' at `q2` [rad] (clamped to the table)."""
        u = (q2 - self._x0) / self._dx
        k = min(max(int(u), 0), self._n - 2)
        w = min(max(u - k, 0.0), 1.0)
        a, b = self.table[k], self.table[k + 1]
        return tuple((a + w * (b - a)).tolist())


class PosturePlan:
    """The hips' quintic from q0 at rest to q_end at rest over `duration_s` [s], on a
    clock whose rate the re-planning sets between 0 (wait) and 1."""

    def __init__(self, q0: float, q_end: float, duration_s: float) -> None:
        self.q0, self.d, self.T = q0, q_end - q0, duration_s
        self.clock_s = 0.0
        """Time along the plan [s]."""
        self.rate = 1.0
        """The clock's rate this cycle [-]."""

    @property
    def done(self) -> bool:
        return self.clock_s >= self.T

    def advance(self, dt_s: float, rate: float) -> None:
        self.rate = rate
        self.clock_s = min(self.clock_s + rate * dt_s, self.T)

    def sample(self) -> tuple[float, float, float]:
        """Hip angle [rad], rate [rad/s] and acceleration [rad/s^2] now (the clock's rate
        scales the derivatives)."""
        u = self.clock_s / self.T
        s, ds, dds = min_jerk(u)
        r = self.rate
        return (self.q0 + self.d * s, self.d * ds / self.T * r,
                self.d * dds / self.T**2 * r * r)


class PlanReference:
    """q, dq, ddq [rad], [rad/s], [rad/s^2] of (28)'s coordinates along the plan, one
    control period `dt_s` [s] at a time."""

    def __init__(self, median: MedianPath, plan: PosturePlan, axle_rad: float,
                 dt_s: float) -> None:
        """`axle_rad`: the wheels' absolute angle q1 + q_w at the start [rad] (the axle's
        place: it starts there, the legs on the median of the hip angle)."""
        self.median, self.plan, self.dt = median, plan, dt_s
        self._wheel = np.array((axle_rad - median.at(plan.q0)[0], 0.0))
        """The planned wheel joint angle [rad] and rate [rad/s]."""

    def drag(self, wheel_rad: float) -> None:
        """Move the wheels' planned angle by `wheel_rad` [rad]: the axle's place is where
        the robot has got to, not where it was (after a push)."""
        self._wheel[0] += wheel_rad

    def step(self, D: np.ndarray, C: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The plan now, the wheels' part advanced by one period; D, C of (28) at the
        estimated state. The legs follow the median m(q2) of the planned hip: dq1 =
        m' dq2, ddq1 = m' ddq2 + m'' dq2^2; the wheels take the acceleration that the
        unactuated row leaves them, gravity being nil on the median: D_13 ddq_w =
        -(D_11 ddq1 + D_12 ddq2 + (C dq)_1)."""
        q2, dq2, ddq2 = self.plan.sample()
        q1, m1, m2 = self.median.at(q2)
        dq1, ddq1 = m1 * dq2, m1 * ddq2 + m2 * dq2 * dq2
        w = self._wheel
        dq = np.array((dq1, dq2, w[1]))
        ddw = -(D[0, 0] * ddq1 + D[0, 1] * ddq2 + C[0] @ dq) / D[0, 2]
        w[1] += ddw * self.dt
        w[0] += w[1] * self.dt
        return np.array((q1, q2, w[0])), np.array((dq1, dq2, w[1])), np.array((ddq1, ddq2, ddw))
