"""The stand-up QP (30)-(31) on hand-made data: its solution against the closed form of
the equality-constrained least squares, its bounds, an infeasible problem reported
rather than raised, and StandupQp against the QP as (30) states it."""

from __future__ import annotations

import numpy as np
import pytest
import quadprog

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


def full_qp(S, weights: QpWeights, b: QpBounds, dt: float, D, C, G, q, dq, qdd_ref):
    """The QP as (30)-(31) state it, in X = [qd, qdd, tau] with the equalities handed to
    quadprog first, built by plain numpy from the equations: the oracle. Returns (X, the
    number of active inequalities) or the message of quadprog's ValueError."""
    n = len(G)
    w2 = weights.vector() ** 2
    eye = np.eye(n)
    E = np.block([[C, D, -S], [eye, -dt * eye, np.zeros((n, n))]])
    cols, limits = list(E), list(np.concatenate((-G, dq)))
    Tv, Tq = b.rate_horizon_s, b.position_horizon_s
    for block, lo, hi, scale, offset in (
            (1, b.rate_min, b.rate_max, Tv, dq),
            (2, b.torque_min, b.torque_max, 1.0, np.zeros(n)),
            (1, b.position_min, b.position_max, 0.5 * Tq * Tq, q + Tq * dq)):
        for sign, bound in ((1.0, lo), (-1.0, hi)):
            for i in np.flatnonzero(np.isfinite(bound)):
                col = np.zeros(3 * n)
                col[block * n + i] = sign * scale
                cols.append(col)
                limits.append(sign * (bound[i] - offset[i]))
    x_ref = np.concatenate((np.zeros(n), qdd_ref, np.zeros(n)))
    try:
        x, *_, active = quadprog.solve_qp(np.diag(w2), w2 * x_ref, np.column_stack(cols),
                                          np.array(limits), 2 * n)
    except ValueError as exc:
        return str(exc)
    return x, int(np.sum(active > 2 * n))


def random_problem(rng: np.random.Generator):
    """A stand-up-like problem of (28) in three coordinates, the first unactuated: a
    random mass matrix, Coriolis and gravity terms, state and reference, and bounds of
    random widths (some infinite) that in a share of the draws bind or conflict."""
    n = 3
    B = rng.normal(0.0, 1.0, (n, n))
    D = B @ B.T + 0.2 * np.eye(n)
    C = rng.normal(0.0, 0.5, (n, n))
    G = rng.normal(0.0, 30.0, n)
    q, dq = rng.normal(0.0, 0.5, n), rng.normal(0.0, 1.0, n)
    qdd_ref = rng.normal(0.0, 20.0, n)

    def pair(centre, width):
        lo, hi = centre - width, centre + width
        off = rng.random(n) < 0.3
        lo[off], hi[off] = -INF, INF
        return lo, hi

    rate = pair(rng.normal(0.0, 0.5, n), rng.uniform(0.5, 4.0, n))
    torque = pair(np.zeros(n), rng.uniform(5.0, 80.0, n))
    position = pair(q + rng.normal(0.0, 0.1, n), rng.uniform(0.1, 1.0, n))
    b = QpBounds(*rate, *torque, *position, rate_horizon_s=rng.uniform(0.01, 0.2),
                 position_horizon_s=rng.uniform(0.01, 0.3))
    w = QpWeights(tuple(10.0 ** rng.uniform(-4, -1, n)), tuple(10.0 ** rng.uniform(-1, 1, n)),
                  tuple(10.0 ** rng.uniform(-4, -1, n)))
    return w, b, (D, C, G, q, dq, qdd_ref)


def test_the_solution_is_the_qp_of_30_bit_for_bit():
    """StandupQp's cycle (its constant rows laid out once, the state's entries written by
    its kernel) hands quadprog the QP of (30) exactly: over random problems, free, with
    bounds binding and infeasible, the same solution bit for bit (a last-digit change of
    the torques changes a whole stand-up's metrics in their fourth digit), and an
    infeasible problem reported with quadprog's own message (what the stand-up logs as
    its last failure)."""
    rng = np.random.default_rng(13)
    S3 = np.diag([0.0, 1.0, 1.0])
    free = active = infeasible = 0
    for _ in range(600):
        w, b, problem = random_problem(rng)
        expected = full_qp(S3, w, b, DT, *problem)
        r = StandupQp(3, S3, w, b, DT).solve(*problem)
        if isinstance(expected, str):
            infeasible += 1
            assert not r.ok
            assert r.message == f"quadprog: {expected}"
            continue
        x, n_active = expected
        assert r.ok, r.message
        np.testing.assert_array_equal(np.concatenate((r.rate, r.acceleration, r.torque)), x)
        active += n_active > 0
        free += n_active == 0
    # Every kind of case drawn often enough to count.
    assert min(free, active, infeasible) >= 60, (free, active, infeasible)
