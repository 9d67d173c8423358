"""The compiled arithmetic of the balance cycle (`control.balance`'s kernels: the flat
reference's step, the LQR's error, the wheels' torques and the stance table's
interpolation) against the Python it replaced, kept here as the oracle: bit for bit
the same references, errors, saturated wheel-angle references, torques, scissor
high-pass and stances over random states -- speeds rate-limited and not, the sway on
and off, wheel errors past the saturation both ways, heights on, between and beyond
the table's -- so that a run's results did not change."""

from __future__ import annotations

from bisect import bisect_right
from math import copysign, cos, sin

import numpy as np

from as_python import already_python, run_as_python
from wheelleg.control.balance import (
    BalanceConfig,
    FlatReference,
    lqr_error,
    stance_write,
    wheel_torques,
)
from wheelleg.control.estimator import ESTIMATE_FIELDS, IDX
from wheelleg.robot.joints import N_ACTUATED, WHEELS
from wheelleg.robot.params import DEFAULT, GRAVITY_MPS2

_THETA, _THETA_DOT = IDX["theta_rad"], IDX["theta_dot_radps"]
_PHI_L, _PHI_R = IDX["phi_left_rad"], IDX["phi_right_rad"]
_RATE_L, _RATE_R = IDX["phi_dot_left_radps"], IDX["phi_dot_right_radps"]
_SCISSOR, _SCISSOR_RATE = IDX["scissor_rad"], IDX["scissor_rate_radps"]


def _toward(value, target, max_step):
    step = target - value
    return target if abs(step) <= max_step else value + copysign(max_step, step)


class ReferenceFlat(FlatReference):
    """`FlatReference` with its step as Python (as it was before the kernel)."""

    def step(self, v_cmd_mps, h_m, I_theta_kgm2, sway=(0.0, 0.0, 0.0)):
        dt, tau = self.dt, self.tau
        self.v_limited = _toward(self.v_limited, v_cmd_mps, self.a_max * dt)
        s1, s2, s3 = self.lags
        k = dt / tau
        s1, s2, s3 = s1 + k * (self.v_limited - s1), s2 + k * (s1 - s2), s3 + k * (s2 - s3)
        self.lags = (s1, s2, s3)
        e0, e1, e2 = self.v_limited - s1, s1 - s2, s2 - s3
        ds = e2 / tau
        dds = (e1 - e2) / tau**2
        ddds = (e0 - 2 * e1 + e2) / tau**3
        m12 = self.M_b * h_m * self.R
        c = (m12 + self.m22) / self.R
        mgh = self.M_b * GRAVITY_MPS2 * h_m
        amplitude, phase, w = sway
        if amplitude:
            A = amplitude * mgh / (c * w)
            sn, cs = sin(phase), cos(phase)
            s3 += A * sn
            ds += A * w * cs
            dds -= A * w * w * sn
            ddds -= A * w**3 * cs
        theta, dtheta, ddtheta = c * ds / mgh, c * dds / mgh, c * ddds / mgh
        lever = I_theta_kgm2 + m12
        dphi = (c * s3 - lever * dtheta) / (m12 + self.m22)
        ddphi = (c * ds - lever * ddtheta) / (m12 + self.m22)
        return theta, dtheta, dphi, m12 * ddtheta + self.m22 * ddphi


def reference_torques(x, phi_ref, e, K, dphi_s, turn, theta_ref, dtheta_ref, dt, lim,
                      lever, c_ref, K_scissor, mean, gain, u_d, u_s, tau_body, tau_ff):
    """`BalanceController.step`'s error and torque lines as they were in Python (the
    scissor's error on `lever`, wheel angle per radian of yaw: the loop's index once
    shadowed it); returns the new scissor mean."""
    for i, (dphi_k, phi_i, rate_i) in enumerate(
            ((dphi_s - turn, _PHI_L, _RATE_L), (dphi_s + turn, _PHI_R, _RATE_R))):
        err = min(max(x[phi_i] - (phi_ref[i] + dphi_k * dt), -lim), lim)
        phi_ref[i] = x[phi_i] - err
        e[1 + i] = err
        e[4 + i] = x[rate_i] - dphi_k
    e[0] = x[_THETA] - theta_ref
    e[3] = x[_THETA_DOT] - dtheta_ref
    u = K @ e
    k_c, k_dc = K_scissor
    e_c = lever * x[_SCISSOR] - c_ref
    mean += gain * (e_c - mean)
    u_c = 0.5 * (k_c * (e_c - mean) + k_dc * lever * x[_SCISSOR_RATE] - u_d)
    tau_ff[:] = tau_body
    tau_ff[WHEELS[0]] = 0.5 * u_s - u[0] + u_c
    tau_ff[WHEELS[1]] = 0.5 * u_s - u[1] - u_c
    return mean


def reference_stance(h_list, step, q, dq, dq_dh, h_m, dh_mps, q_out, dq_out):
    """`StanceTable.write` as it was."""
    k = min(max(bisect_right(h_list, h_m) - 1, 0), len(h_list) - 2)
    np.multiply(dq[k], (h_m - h_list[k]) / step, out=q_out)
    q_out += q[k]
    np.multiply(dq_dh[k], dh_mps, out=dq_out)


def _bits(a) -> np.ndarray:
    return np.asarray(a, dtype=float).view(np.int64)


def check(cycles: int) -> None:
    """`cycles` random cycles, compiled against the oracle."""
    rng = np.random.default_rng(19)
    config = BalanceConfig()
    flat, ref = FlatReference(DEFAULT, config, 0.001), ReferenceFlat(DEFAULT, config, 0.001)
    K = rng.normal(0.0, 30.0, (2, 6))
    phi_a = rng.normal(0.0, 1.0, 2)
    phi_b = phi_a.copy()
    e_a, e_b = np.zeros(6), np.zeros(6)
    tau_a, tau_b = np.zeros(N_ACTUATED), np.zeros(N_ACTUATED)
    mean_a = mean_b = 0.01
    lim = config.wheel_error_max_rad
    lever = DEFAULT.geometry.wheel_distance / (2 * DEFAULT.geometry.wheel_radius)
    limited = swayed = saturated = 0
    for i in range(cycles):
        v_cmd = (0.0, 1.2, -0.8, 0.3)[(i // 200) % 4]
        sway = ((0.003, rng.uniform(0.0, 6.28), 2 * np.pi * 0.8) if (i // 100) % 2
                else (0.0, 0.0, 0.0))
        h, I_theta = rng.uniform(0.35, 0.73), rng.uniform(10.0, 30.0)
        got, want = flat.step(v_cmd, h, I_theta, sway), ref.step(v_cmd, h, I_theta, sway)
        np.testing.assert_array_equal(_bits(got), _bits(want))
        np.testing.assert_array_equal(_bits((flat.v_limited, *flat.lags)),
                                      _bits((ref.v_limited, *ref.lags)))
        limited += flat.v_limited != v_cmd
        swayed += sway[0] > 0.0
        x = rng.normal(0.0, 0.5, len(ESTIMATE_FIELDS))
        x[[_PHI_L, _PHI_R]] = phi_a + rng.normal(0.0, 2.0, 2)  # past the saturation, at times
        theta_ref, dtheta_ref, dphi_s, u_s = got
        turn, c_ref, u_d = rng.normal(0.0, 1.0, 3)
        K_scissor, tau_body = rng.normal(0.0, 10.0, 2), rng.normal(0.0, 20.0, N_ACTUATED)
        lqr_error(x, phi_a, dphi_s - turn, dphi_s + turn, theta_ref, dtheta_ref, 0.001, lim,
                  e_a)
        u = K @ e_a
        mean_a = wheel_torques(x, u, lever, c_ref, *K_scissor, u_d, u_s, 0.006, mean_a,
                               tau_body, tau_a)
        mean_b = reference_torques(x, phi_b, e_b, K, dphi_s, turn, theta_ref, dtheta_ref,
                                   0.001, lim, lever, c_ref, K_scissor, mean_b, 0.006, u_d, u_s,
                                   tau_body, tau_b)
        for a, b in ((e_a, e_b), (phi_a, phi_b), (tau_a, tau_b), (mean_a, mean_b)):
            np.testing.assert_array_equal(_bits(a), _bits(b))
        saturated += bool(np.abs(e_a[1:3]).max() == lim)
    # The comparison covered the rate limit, the sway and the saturation.
    assert limited > cycles // 20 and swayed > cycles // 4 and saturated > cycles // 10
    config = BalanceConfig()
    h = np.arange(config.h_min_m, config.stance_max_m + 1e-9, config.h_step_m)
    q = rng.normal(0.0, 1.0, (len(h), N_ACTUATED))
    q.setflags(write=False)  # as the shared table is
    dq, dq_dh = np.diff(q, axis=0), np.gradient(q, h, axis=0)
    outs = [np.zeros(N_ACTUATED) for _ in range(4)]
    for i in range(cycles):
        # Anywhere in and around the table, on its heights exactly at times.
        h_m = h[rng.integers(len(h))] if i % 5 == 0 else rng.uniform(0.3, 0.78)
        dh = rng.normal(0.0, 0.06)
        stance_write(h, config.h_step_m, q, dq, dq_dh, h_m, dh, outs[0], outs[1])
        reference_stance(h.tolist(), config.h_step_m, q, dq, dq_dh, h_m, dh, outs[2], outs[3])
        np.testing.assert_array_equal(_bits(outs[0]), _bits(outs[2]))
        np.testing.assert_array_equal(_bits(outs[1]), _bits(outs[3]))


def test_the_compiled_balance_arithmetic_matches_the_python_bit_for_bit():
    check(3000)


@already_python
def test_the_balance_kernels_as_python_match_the_python_bit_for_bit():
    run_as_python("test_balance_kernels", "check(400)")
