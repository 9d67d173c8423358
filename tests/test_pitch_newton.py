"""The compiled Newton-Kleinman step of the gain schedule (`control.pitch_newton`)
against the Python and LAPACK one it replaced, kept here as the oracle: the same gain to
1e-12, the same steps and the same refusals, warm-started from gains near and far from
the optimum over random postures."""

from __future__ import annotations

import numpy as np
from scipy.linalg.lapack import dgesv, dpotrf

from as_python import already_python, run_as_python
from wheelleg.control.lqr import _FULL, _LYAP_C, _LYAP_T, _TRIU, DEFAULT_WEIGHTS, lqr
from wheelleg.control.pitch_newton import pitch_newton
from wheelleg.models.wheeled_inverted_pendulum import DecoupledLinearization, WipParams
from wheelleg.robot.params import DEFAULT


def reference_lyapunov(Ac_free, S_triu):
    L = (_LYAP_C + Ac_free.ravel() @ _LYAP_T).reshape(10, 10)
    _, _, p, info = dgesv(L, -S_triu)
    if info != 0:
        return None
    P = p[_FULL].reshape(4, 4)
    _, info = dpotrf(P)
    return P if info == 0 else None


def reference_newton(K, A_free, b, r, q_triu, tol2, max_steps):
    rows, cols = _TRIU
    for step in range(max_steps):
        P = reference_lyapunov(A_free - b[:, None] * K, q_triu + r * K[rows] * K[cols])
        if P is None:
            return None, step + 1
        K_next = (b @ P[2:]) / r
        d = K_next - K
        if d @ d <= tol2 * (K_next @ K_next):
            return K_next, step + 1
        K = K_next
    return None, max_steps


def check(n: int) -> None:
    rng = np.random.default_rng(1)
    model = DecoupledLinearization(WipParams.from_robot(0.0, 0.0, 0.0, DEFAULT))
    Q, r = DEFAULT_WEIGHTS.pitch()
    q_triu = Q[_TRIU]
    rows, cols = _TRIU
    outcomes = set()
    for _ in range(n):
        h, I_theta = rng.uniform(0.3, 0.9), rng.uniform(2.0, 12.0)
        A, B = model.pitch(h, I_theta)
        K_opt = lqr(A, B, Q, np.array([[r]]))[0][0]
        # Warm starts near the optimum (converge), farther (more steps), far off (refused).
        K0 = K_opt * (1.0 + rng.choice((0.01, 0.3, 3.0)) * rng.normal(size=4))
        A_free, b = model.pitch_rows(h, I_theta)
        tol2, steps = 1e-6, int(rng.integers(1, 5))
        K_ref, n_ref = reference_newton(K0, A_free, b, r, q_triu, tol2, steps)
        K = np.empty(4)
        ok, n_k = pitch_newton(K0, A_free, b, r, q_triu, rows, cols, _LYAP_C, _LYAP_T, _FULL,
                               tol2, steps, K)
        assert (ok, n_k) == (K_ref is not None, n_ref)
        if ok:
            assert np.abs(K - K_ref).max() <= 1e-12 * np.abs(K_ref).max()
        outcomes.add((ok, n_k > 1))
    assert outcomes == {(True, False), (True, True), (False, False), (False, True)}


def test_the_compiled_newton_step_matches_the_lapack_one():
    check(600)


@already_python
def test_the_kernel_as_python_matches_the_lapack_one():
    """The kernel's source itself, run as Python (`NUMBA_DISABLE_JIT=1`)."""
    run_as_python("test_pitch_newton", "check(150)")
