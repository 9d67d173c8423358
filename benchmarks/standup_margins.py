"""Delay margins of the stand-up's stage-two loops (control/standup_catch.py), from the
linear models: the hub motors' LQR on (28) with the hips held, along the posture plan
(loop broken at the wheel torque), and the hips' PD of (31) on the inverse dynamics,
L(s) = (kd s + kp) / s^2. The margin is the phase margin over the crossover frequency:
the delay the loop takes before it oscillates. Prints them for the LQR's torque
weight as configured and as it was (30 N m).

    .venv/bin/python benchmarks/standup_margins.py
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from wheelleg.control.balance import BalanceController
from wheelleg.control.estimator import Estimator
from wheelleg.control.standup import StandupController
from wheelleg.control.standup_catch import gain_table, linearize
from wheelleg.robot.dynamics import Dynamics

W = np.logspace(-1, 3, 40000)
"""Frequencies searched for the crossover [rad/s]."""


def margin(L: np.ndarray) -> tuple[float, float, float]:
    """Crossover [rad/s], phase margin [deg] and delay margin [ms] of the loop gain L(W),
    negative feedback, at its last crossing of 1."""
    j = np.flatnonzero(np.diff(np.sign(np.abs(L) - 1)))[-1]
    pm = (np.angle(L[j]) + 2 * np.pi) % (2 * np.pi) - np.pi
    return float(W[j]), float(np.degrees(pm)), float(1e3 * pm / W[j])


def main() -> None:
    est = Estimator(Dynamics())
    standup = StandupController(est, BalanceController(est))
    catch, model = standup.catch, standup.model
    for torque in sorted({catch.config.lqr_wheel_torque_nm, 30.0}):
        c = replace(catch.config, lqr_wheel_torque_nm=torque)
        hips, K = gain_table(model, catch._hip_range[1], catch.hip_end, 1.4, c)
        rows = []
        for q2, k in zip(hips, K, strict=True):
            A, B = linearize(model, np.array((model.median_q1(q2, 1.4), q2, 0.0)))
            L = np.array([(k @ np.linalg.solve(1j * w * np.eye(4) - A, B))[0] for w in W])
            poles = np.sort(np.linalg.eigvals(A - B @ k[None]).real)
            rows.append((*margin(L), poles[0], poles[1]))
        r = np.array(rows)
        print(f"wheel LQR, torque excursion {torque:g} N m, hips {hips[0]:.2f} to "
              f"{hips[-1]:.2f} rad: crossover {r[:, 0].min():.0f}-{r[:, 0].max():.0f} rad/s, "
              f"phase margin {r[:, 1].min():.0f}-{r[:, 1].max():.0f} deg, delay margin "
              f"{r[:, 2].min():.1f}-{r[:, 2].max():.1f} ms; fastest pole "
              f"{r[:, 3].min():.0f} to {r[:, 3].max():.0f} 1/s, next {r[:, 4].min():.1f} to "
              f"{r[:, 4].max():.1f} 1/s")
    wn, z = catch.config.hip_bandwidth_radps, catch.config.hip_damping
    s = 1j * W
    w, pm, dm = margin((2 * z * wn * s + wn * wn) / (s * s))
    print(f"hips' PD, {wn:g} rad/s, damping {z:g}: crossover {w:.0f} rad/s, phase margin "
          f"{pm:.0f} deg, delay margin {dm:.0f} ms")


if __name__ == "__main__":
    main()
