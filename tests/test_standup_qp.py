"""The stand-up QP (30)-(31) on hand-made data: its solution against the closed form of
the equality-constrained least squares, its bounds, and an infeasible problem reported
rather than raised."""

from __future__ import annotations

import numpy as np
import pytest

from wheelleg.control.standup_qp import QpBounds, QpWeights, StandupQp

DT = 0.001
S = np.diag([0.0, 1.0])  # an underactuated pair: the first joint has no motor
D = np.array([[9.0, -2.5], [-2.5, 2.1]])
C = np.array([[0.3, -0.1], [0.2, 0.0]])
G = np.array([-30.0, 12.0])
Q = np.array([1.4, 0.2])
DQ = np.array([-0.4, 0.8])
INF = np.inf
WEIGHTS = QpWeights((1e-3, 1e-3), (1.0, 0.5), (1e-3, 1e-3))


def bounds(**kw) -> QpBounds:
    values = dict(rate_min=np.full(2, -INF), rate_max=np.full(2, INF),
                  torque_min=np.full(2, -INF), torque_max=np.full(2, INF),
                  position_min=np.full(2, -INF), position_max=np.full(2, INF),
                  rate_horizon_s=0.1, position_horizon_s=0.15)
    values.update({k: np.asarray(v, dtype=float) if isinstance(v, list | tuple) else v
                   for k, v in kw.items()})
    return QpBounds(**values)


def closed_form(qdd_ref: np.ndarray) -> np.ndarray:
    """min 1/2 |w (X - X_ref)|^2 subject to the equalities of (30), by its KKT system."""
    w = WEIGHTS.vector()
    n = 2
    E = np.zeros((2 * n, 3 * n))
    E[:n, :n], E[:n, n:2 * n], E[:n, 2 * n:] = C, D, -S
    E[n:, :n], E[n:, n:2 * n] = np.eye(n), -DT * np.eye(n)
    e = np.concatenate((-G, DQ))
    x_ref = np.concatenate((np.zeros(n), qdd_ref, np.zeros(n)))
    H = np.diag(w * w)
    K = np.block([[H, E.T], [E, np.zeros((2 * n, 2 * n))]])
    return np.linalg.solve(K, np.concatenate((H @ x_ref, e)))[:3 * n]


def residuals(r) -> np.ndarray:
    x = np.concatenate((r.rate, r.acceleration, r.torque))
    return np.concatenate((C @ x[:2] + D @ x[2:4] - S @ x[4:] + G, x[:2] - DT * x[2:4] - DQ))


def test_without_active_bounds_it_is_the_constrained_least_squares():
    qp = StandupQp(2, S, WEIGHTS, bounds(), DT)
    ref = np.array([-1.0, 4.0])
    r = qp.solve(D, C, G, Q, DQ, ref)
    assert r.ok
    np.testing.assert_allclose(np.concatenate((r.rate, r.acceleration, r.torque)),
                               closed_form(ref), rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(residuals(r), 0.0, atol=1e-9)
    # The unactuated row leaves the accelerations one free direction: the heavier weight
    # on the first joint's reference wins it the closer tracking.
    assert abs(r.acceleration[0] - ref[0]) < abs(r.acceleration[1] - ref[1])
    assert r.torque[0] == pytest.approx(0.0, abs=1e-9)  # no motor, no torque (S_r)


def test_a_torque_bound_holds_and_the_dynamics_still_do():
    free = StandupQp(2, S, WEIGHTS, bounds(), DT).solve(D, C, G, Q, DQ, np.array([-1.0, 4.0]))
    limit = 0.5 * abs(free.torque[1])
    qp = StandupQp(2, S, WEIGHTS, bounds(torque_min=[-INF, -limit], torque_max=[INF, limit]),
                   DT)
    r = qp.solve(D, C, G, Q, DQ, np.array([-1.0, 4.0]))
    assert r.ok
    assert abs(r.torque[1]) == pytest.approx(limit, rel=1e-9)
    np.testing.assert_allclose(residuals(r), 0.0, atol=1e-9)


def test_rate_and_range_bounds_act_over_their_horizons():
    b = bounds(rate_min=[-INF, -1.0], rate_max=[INF, 1.0],
               position_min=[-INF, -INF], position_max=[INF, 0.3])
    qp = StandupQp(2, S, WEIGHTS, b, DT)
    # A large acceleration asked of the second joint, moving at 0.8 rad/s toward a range
    # bound 0.1 rad away: where it is taken within the horizons stays in bounds.
    r = qp.solve(D, C, G, Q, DQ, np.array([0.0, 50.0]))
    assert r.ok
    rate_then = DQ[1] + b.rate_horizon_s * r.acceleration[1]
    T = b.position_horizon_s
    position_then = Q[1] + T * DQ[1] + 0.5 * T * T * r.acceleration[1]
    assert rate_then <= 1.0 + 1e-9
    assert position_then <= 0.3 + 1e-9
    assert r.acceleration[1] < 50.0
    np.testing.assert_allclose(residuals(r), 0.0, atol=1e-9)


def test_an_infeasible_problem_is_reported_not_raised():
    # Gravity asks 12 N m of the driven joint's motor to hold still, the range bound asks
    # it to brake hard, and the torque bound allows 1 N m: nothing satisfies all three.
    b = bounds(torque_min=[-INF, -1.0], torque_max=[INF, 1.0],
               position_min=[-INF, -INF], position_max=[INF, Q[1]])
    r = StandupQp(2, S, WEIGHTS, b, DT).solve(D, C, G, Q, np.array([0.0, 5.0]),
                                                np.zeros(2))
    assert not r.ok
    assert "inconsistent" in r.message
    assert np.isnan(r.torque).all()


def test_weights_must_be_positive():
    with pytest.raises(ValueError, match="positive"):
        StandupQp(2, S, QpWeights((0.0, 1.0), (1.0, 1.0), (1.0, 1.0)), bounds(), DT)
