"""The standing-recovery QP (paper, Section 4.2.2, (30)-(31)), solved by quadprog.

Each control cycle of the stand-up's second stage asks for the joint rates, accelerations
and torques X = [qd, qdd, tau] that follow the reference accelerations as closely as the
weights of (31) say, subject to

- the dynamics (28) of the underactuated model as an equality, C(q, qd_hat) qd +
  D(q) qdd - S_r tau + G(q) = 0;
- qd = qd_hat + dt qdd: the rates in X are those at the end of this control period, so
  that the rate bounds act on where the robot is going and C multiplies a rate the
  solution is consistent with (in (30) qd is a free variable; tied to nothing, the rate
  weights would pull it to zero and drop the Coriolis terms);
- rate bounds qd_min <= qd <= qd_max (S_2 X), torque bounds tau_min <= tau <= tau_max
  (S_3 X), and the joint range q_min <= q <= q_max. The rate and range bounds are put on
  where this cycle's accelerations take the joints within braking horizons, qd_hat +
  T_v qdd and q_hat + T_q qd_hat + T_q^2 qdd / 2: held to one control period they would
  ask a joint moving toward a bound to stop within a millisecond, which no drive can
  (the QP would be infeasible whenever a joint came near a bound at speed).

The cost is (31)'s 1/2 |A X - b|^2 with A = diag(w) and b = w * [0, qdd_ref, 0]: each
entry of X weighed against its reference (rates and torques against zero). (31) prints b
without the weights, which with any acceleration weight but 1 would ask for
qdd = qdd_ref / w; the weights are meant to weigh, so b carries them.

Goldfarb-Idnani's dual method (quadprog) takes min 1/2 x'Gx - a'x subject to C'x >= b,
the first meq rows equalities: here G = A'A (diagonal), a = A'b. quadprog raises
ValueError when the constraints are inconsistent; that is reported, not raised.

What changes each cycle (the dynamics rows, the right-hand sides, the linear term) is
written, and the solution's equalities checked, by two numba kernels: as some twenty
numpy calls on arrays of three to sixteen entries they cost twice quadprog's own solve.
Most of quadprog's call is its Python entry, the same whatever the problem's size (it
copies its inputs, allocates its outputs and workspace, and converts them through
memoryviews): on the stand-up's problem the solver's own work (qpgen2) is some 20 % of
the call.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
import quadprog


@dataclass(frozen=True)
class QpWeights:
    """The weights w of (31), per coordinate [1/(rad/s)], [1/(rad/s^2)], [1/(N m)]: each
    is 1 / (the excursion that costs as much as the others' of weight 1)."""

    rate: tuple[float, ...]
    """Rates against zero: the robot should move no more than it must."""
    acceleration: tuple[float, ...]
    """Accelerations against their references."""
    torque: tuple[float, ...]
    """Torques against zero."""

    def vector(self) -> np.ndarray:
        w = np.concatenate((self.rate, self.acceleration, self.torque)).astype(float)
        if not np.all(np.isfinite(w)) or np.any(w <= 0):
            raise ValueError(f"every weight of (31) must be positive and finite, got {w}")
        return w


@dataclass(frozen=True)
class QpBounds:
    """Inequalities of (30), per coordinate; infinite bounds are left out."""

    rate_min: np.ndarray
    """[rad/s]"""
    rate_max: np.ndarray
    """[rad/s]"""
    torque_min: np.ndarray
    """[N m]"""
    torque_max: np.ndarray
    """[N m]"""
    position_min: np.ndarray
    """Joint range [rad]."""
    position_max: np.ndarray
    """Joint range [rad]."""
    rate_horizon_s: float
    """Braking horizon T_v of the rate bound [s]."""
    position_horizon_s: float
    """Braking horizon T_q of the range bound [s]."""


@dataclass
class QpResult:
    """One solve."""

    ok: bool
    """A solution was found and it satisfies the equalities."""
    rate: np.ndarray
    """qd at the end of the period [rad/s]."""
    acceleration: np.ndarray
    """qdd [rad/s^2]."""
    torque: np.ndarray
    """tau [N m]."""
    message: str = ""
    """Why not, when not ok."""


class StandupQp:
    """(30)-(31) for a model of n coordinates, its bounds and a control period `dt_s` [s].

    The constraint matrix and right-hand side are built once, with a column for every
    finite bound; each `solve` writes only the dynamics rows and the right-hand sides
    of the cycle (this runs every control cycle).
    """

    EQUALITY_TOL = 1e-6
    """Largest residual of the equalities a solution may leave, relative to the largest
    gravity term or 1 [-]."""

    def __init__(self, n: int, selection: np.ndarray, weights: QpWeights, bounds: QpBounds,
                 dt_s: float) -> None:
        self.n = n
        self.bounds = bounds
        S = np.asarray(selection, dtype=float)
        w = weights.vector()
        if w.size != 3 * n:
            raise ValueError(f"(31) needs 3 x {n} weights, got {w.size}")
        self.w2 = w * w
        self.G = np.diag(self.w2)
        self.dt = dt_s
        Tv, Tq = bounds.rate_horizon_s, bounds.position_horizon_s
        cols, at, rows = [], [], []
        # Each bound: sign (offset + scale x_block) >= sign limit, its offset the state's
        # part of where the accelerations take the rate (dq) or the joint (q + T_q dq):
        # offset = a_q q + a_dq dq.
        for block, lo, hi, scale, a_q, a_dq in (
                (1, bounds.rate_min, bounds.rate_max, Tv, 0.0, 1.0),
                (2, bounds.torque_min, bounds.torque_max, 1.0, 0.0, 0.0),
                (1, bounds.position_min, bounds.position_max, 0.5 * Tq * Tq, 1.0, Tq)):
            for sign, bound in ((1.0, lo), (-1.0, hi)):
                for i in np.flatnonzero(np.isfinite(bound)):
                    col = np.zeros(3 * n)
                    col[block * n + i] = sign * scale
                    cols.append(col)
                    at.append(i)
                    rows.append((sign * bound[i], sign, a_q, a_dq))
        # Equalities first, as columns of C (quadprog's C'x >= b): (28), then
        # qd - dt qdd = qd_hat. Column-major, the layout quadprog copies it to.
        C = np.zeros((3 * n, 2 * n + len(cols)), order="F")
        C[2 * n:, :n] = -S.T
        C[:n, n:2 * n] = np.eye(n)
        C[n:2 * n, n:2 * n] = -dt_s * np.eye(n)
        if cols:
            C[:, 2 * n:] = np.column_stack(cols)
        self.C = C
        self.rhs = np.zeros(C.shape[1])
        self._rows_at = np.array(at, dtype=np.int64)
        """Each bound row's coordinate."""
        self._rows = np.array(rows, dtype=float).reshape(len(rows), 4)
        """Each bound row's sign limit, sign, a_q and a_dq."""
        self._a = np.zeros(3 * n)

    def solve(self, D: np.ndarray, C: np.ndarray, G: np.ndarray, q: np.ndarray,
              dq: np.ndarray, qdd_ref: np.ndarray) -> QpResult:
        """X for the state `q` [rad], `dq` [rad/s], the model terms D, C (at `dq`), G of
        (28) and the reference accelerations `qdd_ref` [rad/s^2]."""
        n = self.n
        _write_cycle(self.C, self.rhs, self._a, C, D, G, q, dq, qdd_ref, self.w2,
                     self._rows_at, self._rows)
        try:
            x = quadprog.solve_qp(self.G, self._a, self.C, self.rhs, 2 * n)[0]
        except ValueError as exc:
            return self._failed(f"quadprog: {exc}")
        residual, scale = _equality_residual(self.C, self.rhs, x, 2 * n, G)
        if not residual <= self.EQUALITY_TOL * scale:
            return self._failed(f"the equalities are left {residual:.2g} off")
        return QpResult(True, x[:n], x[n:2 * n], x[2 * n:])

    def _failed(self, message: str) -> QpResult:
        nan = np.full(self.n, np.nan)
        return QpResult(False, nan, nan.copy(), nan.copy(), message)


@numba.njit(cache=True)
def _write_cycle(M, rhs, a, C, D, G, q, dq, qdd_ref, w2, rows_at, rows):
    """The cycle's part of quadprog's problem, in place: the dynamics (28) rows of the
    constraint matrix M (its columns C' and D' over qd and qdd), the equalities'
    right-hand sides -G and qd_hat, each bound's limit less the state's offset (dq for
    a rate bound, q + T_q dq for a range bound), and the linear term w^2 qdd_ref."""
    n = q.size
    for r in range(n):
        for c in range(n):
            M[c, r] = C[r, c]
            M[n + c, r] = D[r, c]
        rhs[r] = -G[r]
        rhs[n + r] = dq[r]
        a[n + r] = w2[n + r] * qdd_ref[r]
    for k in range(rows_at.size):
        i = rows_at[k]
        rhs[2 * n + k] = rows[k, 0] - rows[k, 1] * (rows[k, 2] * q[i] + rows[k, 3] * dq[i])


@numba.njit(cache=True)
def _equality_residual(M, rhs, x, meq, G):
    """The largest residual of the first `meq` constraints (equalities) at x, and the
    scale it is judged against: the largest gravity term, or 1."""
    residual = 0.0
    for j in range(meq):
        r = -rhs[j]
        for i in range(x.size):
            r += M[i, j] * x[i]
        residual = max(residual, abs(r))
    scale = 1.0
    for g in G:
        scale = max(scale, abs(g))
    return residual, scale
