"""The model's CoM error during the stand-up's second stage, estimated online from the
motion: a generalized-momentum observer on the unactuated row of (28).

The model's CoM can be off the robot's by millimetres (masses, lengths, a torso CoM
offset: a 1 cm offset moves the body CoM 6-9 mm), and the mechanical median it balances
at with it. With the knees up nothing but gravity turns the robot about its wheel
contact, so the momentum conjugate to the legs' pitch, p = D[0] dq (the angular
momentum about the contact of (32), I1 omega1 + I2 omega2), obeys

    dp/dt = dT/dq1 - G_1(q) + M g e,

e the true CoM's distance ahead of the model's. The observer integrates the model's
part and feeds back the residual r = K (p - p_hat), which converges to M g e with
bandwidth K, without differentiating a rate. The stand-up shifts the legs' reference by
e, and so comes to rest with its true CoM over the axle, where the wheels need no
torque.
"""

from __future__ import annotations

import numpy as np

from wheelleg.models.double_pendulum import DoublePendulum


class ComErrorObserver:
    """`error_m` [m] after each `update`."""

    def __init__(self, model: DoublePendulum, bandwidth_radps: float, limit_m: float,
                 dt_s: float) -> None:
        """`bandwidth_radps` [rad/s]: K; `limit_m` [m]: the largest error reported (the
        lift-off's jolt must not write itself into it); `dt_s` [s]: the period."""
        self.model, self.K, self.limit, self.dt = model, bandwidth_radps, limit_m, dt_s
        self._p_hat = self._residual = 0.0
        self.error_m = 0.0

    def start(self, q: np.ndarray, dq: np.ndarray) -> None:
        """From the state [rad], [rad/s] now, with no error known."""
        self._p_hat = float(self.model.mass_matrix(q)[0] @ dq)
        self._residual = self.error_m = 0.0

    def update(self, q: np.ndarray, dq: np.ndarray, D: np.ndarray, G: np.ndarray) -> float:
        """One period, D and G of (28) at `q`; the error [m]."""
        model = self.model
        p = float(D[0] @ dq)
        self._p_hat += (model.kinetic_gradient(q, dq) - float(G[0]) + self._residual) * self.dt
        self._residual = self.K * (p - self._p_hat)
        error = self._residual / (model.mass_kg * model.gravity_mps2)
        self.error_m = min(max(error, -self.limit), self.limit)
        return self.error_m
