"""The gain schedule's warm Newton-Kleinman step on the pitch ARE (`control/lqr.py`,
`GainSchedule`) as one compiled kernel (numba): the 10x10 Lyapunov solve in the upper
triangle of P, the certificate that P is positive definite, and the gain update, each
Newton step without numpy's or LAPACK's per-call cost."""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def pitch_lyapunov(Ac_free: np.ndarray, S_triu: np.ndarray, C: np.ndarray, T: np.ndarray,
                   full: np.ndarray, P: np.ndarray) -> bool:
    """P (4, 4) into `P` solving Ac^T P + P Ac + S = 0 for the pitch closed loop whose
    rows 2, 3 are `Ac_free` (2, 4), S given by its upper triangle `S_triu` (10,); the
    equation's operator is C + Ac[2:].ravel() @ T (`lqr._LYAP_C`, `_LYAP_T`), `full` the
    index into p of each entry of P.ravel(). False unless P is positive definite,
    which (S being positive definite) holds exactly when Ac is Hurwitz. A singular
    equation raises `numpy.linalg.LinAlgError` (no unique P: not certified)."""
    L = C.copy()
    for k in range(8):
        L += Ac_free[k // 4, k % 4] * T[k]
    p = np.linalg.solve(L.reshape((10, 10)), -S_triu)  # LAPACK's dgesv
    for k in range(16):
        P[k // 4, k % 4] = p[full[k]]
    # Positive definite: Cholesky's pivots all positive (LAPACK's dpotrf test).
    G = np.zeros((4, 4))
    for j in range(4):
        d = P[j, j]
        for k in range(j):
            d -= G[j, k] * G[j, k]
        if not d > 0.0:
            return False
        G[j, j] = np.sqrt(d)
        for i in range(j + 1, 4):
            acc = P[i, j]
            for k in range(j):
                acc -= G[i, k] * G[j, k]
            G[i, j] = acc / G[j, j]
    return True


@numba.njit(cache=True)
def pitch_newton(K0: np.ndarray, A_free: np.ndarray, b: np.ndarray, r: float,
                 q_triu: np.ndarray, rows: np.ndarray, cols: np.ndarray, C: np.ndarray,
                 T: np.ndarray, full: np.ndarray, tol2: float, max_steps: int,
                 K_out: np.ndarray) -> tuple[bool, int]:
    """Warm Newton-Kleinman from the gain `K0` (4,) on the pitch ARE of rows 2, 3 of A
    `A_free` (2, 4) and B `b` (2,), input weight `r`, Q's upper triangle `q_triu`
    (`rows`, `cols` its indices): each step solves the Lyapunov equation of
    A - B K_k with S = Q + K_k^T r K_k (`pitch_lyapunov`) and sets K_{k+1} = B^T P / r,
    accepted once |K_{k+1} - K_k|^2 <= tol2 |K_{k+1}|^2. Returns (converged: the gain
    in `K_out`, steps tried); not converged when P does not certify or after
    `max_steps`. `NUMBA_DISABLE_JIT=1` runs it as Python."""
    K = K0.copy()
    Ac = np.empty((2, 4))
    S = np.empty(10)
    P = np.empty((4, 4))
    for step in range(max_steps):
        for i in range(2):
            for j in range(4):
                Ac[i, j] = A_free[i, j] - b[i] * K[j]
        for k in range(10):
            S[k] = q_triu[k] + r * K[rows[k]] * K[cols[k]]
        if not pitch_lyapunov(Ac, S, C, T, full, P):
            return False, step + 1
        d2 = n2 = 0.0
        for j in range(4):
            k_next = (b[0] * P[2, j] + b[1] * P[3, j]) / r
            d2 += (k_next - K[j]) ** 2
            n2 += k_next * k_next
            K_out[j] = k_next
        if d2 <= tol2 * n2:
            return True, step + 1
        K[:] = K_out
    return False, max_steps
