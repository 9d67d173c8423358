"""Wheeled inverted pendulum (1)-(4), (7), LQR (8)-(11) and its gain schedule (12)-(15).

Posture range. h spans 0.45-0.75 m (squat to straight legs: 0.48 and 0.735 m in
`wheelleg.robot.params.MassModel`). The dynamics library at balanced stances of the
nominal robot gives I_CoMy = 2.4-3.2 kg m^2 and I_gamma = 1.2-1.5 kg m^2 with the arms
down, up to 5.3 and 2.1 kg m^2 with the arms held straight forward; the test box,
I_CoMy in [1.5, 5.5] and I_gamma in [0.8, 2.5] kg m^2, adds room below for a lighter
robot (mass scaled to 0.7).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.linalg import solve_continuous_lyapunov

from wheelleg.control.lqr import (
    _FULL,
    _LYAP_C,
    _LYAP_T,
    DEFAULT_WEIGHTS,
    GainSchedule,
    LqrWeights,
    assemble_gain,
    exact_gain,
    lqr,
    yaw_gain,
)
from wheelleg.control.pitch_newton import pitch_lyapunov
from wheelleg.models.wheeled_inverted_pendulum import (
    INPUT_SPLIT,
    SPLIT,
    DecoupledLinearization,
    WipParams,
    bias,
    energy,
    forward_dynamics,
    generalized_force,
    linearize,
    mass_matrix,
    rolling_velocity,
)
from wheelleg.robot.params import DEFAULT

M_B = DEFAULT.masses.body_kg
H_RANGE = (0.45, 0.75)
"""CoM distance from the wheel axis [m]."""
I_COMY_RANGE = (1.5, 5.5)
"""Body pitch inertia about its CoM [kg m^2]."""
I_GAMMA_RANGE = (0.8, 2.5)
"""Body yaw inertia [kg m^2]."""
GAIN_TOL = 5e-3
"""Required accuracy of the scheduled gain: relative Frobenius error."""


def wip(h: float, I_comy: float = 3.0, I_gamma: float = 1.5, **kw) -> WipParams:
    return WipParams.from_robot(h, I_comy + M_B * h * h, I_gamma, **kw)


def rel_err(K: np.ndarray, K_ref: np.ndarray) -> float:
    return float(np.linalg.norm(K - K_ref) / np.linalg.norm(K_ref))


def significant_entry_err(K: np.ndarray, K_ref: np.ndarray) -> float:
    """Largest relative error over the entries above 1 % of the largest one."""
    big = np.abs(K_ref) > 0.01 * np.abs(K_ref).max()
    return float(np.max(np.abs(K - K_ref)[big] / np.abs(K_ref)[big]))


H_SWEEP = 13
"""Values of h in each sweep of the posture grid (25 mm apart)."""


def posture_grid() -> list[tuple[float, float, float]]:
    """(h, I_theta, I_gamma) over the test box, h varying fastest as in a squat."""
    return [(h, c + M_B * h * h, g)
            for c in np.linspace(*I_COMY_RANGE, 5) for g in np.linspace(*I_GAMMA_RANGE, 4)
            for h in np.linspace(*H_RANGE, H_SWEEP)]


# --- The model, checked against an independent derivation -------------------------------

def _rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rot_y(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


class PlanarRobot:
    """The same robot written directly in world coordinates q = (X, Y, gamma, theta,
    phi_L, phi_R), its Lagrangian built from point velocities, the rolling constraints
    imposed on the contact points and projected out (Lagrange-d'Alembert). Derivatives
    by complex step (velocities, exact) and central differences (of the mass matrix)."""

    def __init__(self, p: WipParams):
        self.p = p
        self.I_body = np.diag([p.I_x_kgm2, p.I_theta_kgm2 - p.M_b_kg * p.h_m**2,
                               p.I_gamma_kgm2])

    @staticmethod
    def _axle(q):
        """Direction of the wheel axle, +y of the heading frame."""
        return _rot_z(q[2]) @ np.array([0.0, 1.0, 0.0])

    def points(self, q):
        """Body CoM, left and right wheel centres (left at +y) [m]."""
        p = self.p
        base = np.array([q[0], q[1], p.R_w_m + 0j * q[0]])
        Rz = _rot_z(q[2])
        com = base + Rz @ np.array([p.h_m * np.sin(q[3]), 0.0, p.h_m * np.cos(q[3])])
        left = base + Rz @ np.array([0.0, p.L_3_m / 2, 0.0])
        right = base + Rz @ np.array([0.0, -p.L_3_m / 2, 0.0])
        return [com, left, right]

    def point_jacobians(self, q):
        eps = 1e-30
        cols = [[np.imag(x) / eps for x in self.points(q + 1j * eps * e)] for e in np.eye(6)]
        return [np.column_stack([c[i] for c in cols]) for i in range(3)]

    def angular_jacobians(self, q):
        """Body, left wheel, right wheel: omega = J_w qdot."""
        a = self._axle(q)
        z = np.array([0.0, 0.0, 1.0])
        out = []
        for k in (3, 4, 5):
            J = np.zeros((3, 6))
            J[:, 2] = z
            J[:, k] = a
            out.append(J)
        return out

    def mass_matrix(self, q):
        p = self.p
        a = self._axle(q)
        R_b = _rot_z(q[2]) @ _rot_y(q[3])
        inertias = [R_b @ self.I_body @ R_b.T]
        inertias += [p.I_wd_kgm2 * (np.eye(3) - np.outer(a, a)) + p.I_w_kgm2 * np.outer(a, a)] * 2
        masses = [p.M_b_kg, p.M_w_kg, p.M_w_kg]
        M = np.zeros((6, 6))
        for m, Jv, Jw, inertia in zip(masses, self.point_jacobians(q), self.angular_jacobians(q),
                                      inertias, strict=True):
            M += m * Jv.T @ Jv + Jw.T @ inertia @ Jw
        return M

    def constraint_map(self, q):
        """S (6, 3): qdot = S nu for nu = (dtheta, dphi_L, dphi_R), from zero velocity of
        both wheels' contact points."""
        p = self.p
        Jv = self.point_jacobians(q)[1:]
        Jw = self.angular_jacobians(q)[1:]
        down = np.array([0.0, 0.0, -p.R_w_m])
        # Contact velocity = v_centre + omega x r, linear in qdot: rows of C qdot = 0.
        C = np.vstack([(Jv_i - np.cross(down, Jw_i, axisb=0, axisc=0))[:2]
                       for Jv_i, Jw_i in zip(Jv, Jw, strict=True)])
        S = np.zeros((6, 3))
        S[3:] = np.eye(3)
        S[:3] = np.linalg.lstsq(C[:, :3], -C[:, 3:], rcond=None)[0]
        assert np.allclose(C @ S, 0.0, atol=1e-12)
        return S

    def projected(self, q, nu):
        """(D, bias) of the constrained equations D dnu + bias = tau."""
        p = self.p
        S = self.constraint_map(q)
        qd = S @ nu
        step = 1e-6
        dM = [(self.mass_matrix(q + step * e) - self.mass_matrix(q - step * e)) / (2 * step)
              for e in np.eye(6)]
        M = self.mass_matrix(q)
        Mdot = sum(dM[k] * qd[k] for k in range(6))
        dT = np.array([0.5 * qd @ dM[k] @ qd for k in range(6)])
        dV = np.zeros(6)
        dV[3] = -p.M_b_kg * p.g_mps2 * p.h_m * np.sin(q[3])
        Sdot = (self.constraint_map(q + step * qd)
                - self.constraint_map(q - step * qd)) / (2 * step)
        h = Mdot @ qd - dT + dV
        return S.T @ M @ S, S.T @ (M @ Sdot @ nu + h)


@pytest.mark.parametrize("h,I_comy,I_gamma", [(0.48, 2.5, 1.5), (0.72, 5.0, 0.9)])
def test_equations_of_motion_match_the_constrained_lagrangian(h, I_comy, I_gamma):
    p = wip(h, I_comy, I_gamma, I_x_kgm2=3.7)
    ref = PlanarRobot(p)
    rng = np.random.default_rng(1)
    for _ in range(4):
        q = np.concatenate((rng.normal(size=3), rng.uniform(-1.0, 1.0, 1), rng.normal(size=2)))
        nu = rng.normal(scale=3.0, size=3)
        D_ref, bias_ref = ref.projected(q, nu)
        np.testing.assert_allclose(mass_matrix(p, q[3:]), D_ref, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(bias(p, q[3:], nu), bias_ref, rtol=1e-6, atol=1e-6)


def test_rolling_constraint_conventions():
    """The constraint of the independent model: the axle midpoint moves forward at the
    mean rim speed, and the right wheel rolling faster turns the robot left (+yaw)."""
    p = wip(0.6)
    ref = PlanarRobot(p)
    q = np.zeros(6)
    for dphi in ([0.0, 2.0, 2.0], [0.0, -1.0, 1.0], [0.3, 0.5, 4.0]):
        qd = ref.constraint_map(q) @ np.array(dphi)
        v, omega = rolling_velocity(p, np.array(dphi))
        assert qd[0] == pytest.approx(v) and qd[1] == pytest.approx(0.0, abs=1e-12)
        assert qd[2] == pytest.approx(omega)
    assert rolling_velocity(p, np.array([0.0, -1.0, 1.0]))[1] > 0.0


def test_generalized_force_is_the_virtual_power_of_motors_and_friction():
    """tau_w . dphi = sum_i (M_i + M_f,i) (dphi_i - dtheta): the motors and the bearing
    friction act between each wheel and the body."""
    p = wip(0.6, b_f_nms=0.3)
    rng = np.random.default_rng(2)
    for _ in range(5):
        dphi, tau = rng.normal(size=3), rng.normal(scale=20.0, size=2)
        relative = dphi[1:] - dphi[0]
        power = tau @ relative - p.b_f_nms * relative @ relative
        assert generalized_force(p, dphi, tau) @ dphi == pytest.approx(power)


@pytest.mark.parametrize("h", np.linspace(*H_RANGE, 4))
def test_mass_matrix_is_symmetric_positive_definite(h):
    for I_comy in I_COMY_RANGE:
        p = wip(h, I_comy)
        for theta in np.linspace(-1.5, 1.5, 7):
            D = mass_matrix(p, np.array([theta, 0.3, -2.0]))
            np.testing.assert_array_equal(D, D.T)
            assert np.linalg.eigvalsh(D).min() > 0.0


def _rk4(p, phi, dphi, tau, dt):
    def f(y):
        return np.concatenate((y[3:], forward_dynamics(p, y[:3], y[3:], tau)))

    y = np.concatenate((phi, dphi))
    k1 = f(y)
    k2 = f(y + dt / 2 * k1)
    k3 = f(y + dt / 2 * k2)
    k4 = f(y + dt * k3)
    y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return y[:3], y[3:]


def test_energy_is_conserved_without_input_and_friction():
    """Falling, rolling and turning at once: every gyroscopic term at work."""
    p = wip(0.6, 2.0, 1.2, I_x_kgm2=3.0)
    phi, dphi = np.array([0.2, 0.0, 0.0]), np.array([0.5, 3.0, -2.0])
    E0 = energy(p, phi, dphi)
    swing = 0.0
    for _ in range(2000):
        phi, dphi = _rk4(p, phi, dphi, np.zeros(2), 1e-3)
        swing = max(swing, abs(phi[0]))
    assert swing > 1.0  # the body fell a long way: the test covered large angles
    assert energy(p, phi, dphi) == pytest.approx(E0, rel=1e-7)  # RK4 truncation only


def test_power_balance_with_input_and_friction():
    """dE/dt along forward_dynamics equals the motors' power minus the friction loss."""
    p = wip(0.5, b_f_nms=0.2)
    rng = np.random.default_rng(3)
    for _ in range(5):
        phi, dphi = rng.uniform(-0.8, 0.8, 3), rng.normal(scale=2.0, size=3)
        tau = rng.normal(scale=10.0, size=2)
        dt = 1e-6
        phi2, dphi2 = _rk4(p, phi, dphi, tau, dt)
        phi0, dphi0 = _rk4(p, phi, dphi, tau, -dt)
        dE = (energy(p, phi2, dphi2) - energy(p, phi0, dphi0)) / (2 * dt)
        relative = dphi[1:] - dphi[0]
        assert dE == pytest.approx(tau @ relative - p.b_f_nms * relative @ relative, rel=1e-5)


@pytest.mark.parametrize("b_f", [0.0, 0.5])
def test_linearization_matches_finite_differences(b_f):
    p = wip(0.55, 2.2, 1.3, b_f_nms=b_f)
    A, B = linearize(p)
    x0 = np.array([0.0, 1.3, -0.4, 0.0, 0.0, 0.0])

    def xdot(x, u):
        return np.concatenate((x[3:], forward_dynamics(p, x[:3], x[3:], u)))

    eps = 1e-6
    A_fd = np.column_stack([(xdot(x0 + eps * e, np.zeros(2)) - xdot(x0 - eps * e, np.zeros(2)))
                            / (2 * eps) for e in np.eye(6)])
    B_fd = np.column_stack([(xdot(x0, eps * e) - xdot(x0, -eps * e)) / (2 * eps)
                            for e in np.eye(2)])
    np.testing.assert_allclose(A, A_fd, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(B, B_fd, rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize("b_f", [0.0, 0.5])
def test_linear_model_splits_into_pitch_and_yaw_blocks(b_f):
    p = wip(0.7, 4.0, 2.2, b_f_nms=b_f)
    A, B = linearize(p)
    A_z = SPLIT @ A @ np.linalg.inv(SPLIT)
    B_z = SPLIT @ B @ np.linalg.inv(INPUT_SPLIT)
    blocks = DecoupledLinearization(p)
    A_p, B_p = blocks.pitch(p.h_m, p.I_theta_kgm2)
    A_y, B_y = blocks.yaw(p.I_gamma_kgm2)
    A_ref = np.zeros((6, 6))
    A_ref[:4, :4], A_ref[4:, 4:] = A_p, A_y
    B_ref = np.zeros((6, 2))
    B_ref[:4, :1], B_ref[4:, 1:] = B_p, B_y
    np.testing.assert_allclose(A_z, A_ref, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(B_z, B_ref, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("h", np.linspace(*H_RANGE, 7))
def test_upright_is_unstable_open_loop_and_stable_closed_loop(h):
    for I_comy in I_COMY_RANGE:
        for I_gamma in I_GAMMA_RANGE:
            p = wip(h, I_comy, I_gamma)
            A, B = linearize(p)
            # With the wheels free the body falls at rate sqrt(M_b g h / I_eff), where
            # I_eff = I_theta - (M_b h R_w)^2 / (M R_w^2 + 2 I_w): the wheels roll back.
            d22 = p.total_mass_kg * p.R_w_m**2 + 2 * p.I_w_kgm2
            I_eff = p.I_theta_kgm2 - (M_B * h * p.R_w_m) ** 2 / d22
            fall = np.sqrt(M_B * p.g_mps2 * h / I_eff)
            assert np.linalg.eigvals(A).real.max() == pytest.approx(fall)
            K = exact_gain(p)
            poles = np.linalg.eigvals(A - B @ K)
            assert poles.real.max() < -1.0
            assert np.min(-poles.real / np.abs(poles)) > 0.9  # well damped
            # A 0.1 rad tilt error asks less than the 40 N m peak of a hub motor.
            assert np.abs(K[:, 0]).max() * 0.1 < 40.0
            # Leaning forward drives both wheels forward, under the CoM.
            assert np.all(-K[:, 0] > 0.0)


# --- LQR and the gain schedule --------------------------------------------------------

def test_weights_split_with_the_model():
    """x'Qx + u'Ru is the same cost in (x, u) and in the pitch/yaw coordinates."""
    w = LqrWeights(theta=3.0, wheel_angle=0.2, theta_rate=1.5, wheel_rate=0.7, torque=0.01)
    rng = np.random.default_rng(4)
    x, u = rng.normal(size=6), rng.normal(size=2)
    z, v = SPLIT @ x, INPUT_SPLIT @ u
    (Q_p, r_p), (Q_y, r_y) = w.pitch(), w.yaw()
    assert x @ w.q_matrix() @ x + u @ w.r_matrix() @ u == pytest.approx(
        z[:4] @ Q_p @ z[:4] + z[4:] @ Q_y @ z[4:] + r_p * v[0] ** 2 + r_y * v[1] ** 2)


@pytest.mark.parametrize("b_f", [0.0, 0.5])
def test_yaw_gain_closed_form_matches_scipy(b_f):
    Q_y, r_y = DEFAULT_WEIGHTS.yaw()
    for I_gamma in np.linspace(*I_GAMMA_RANGE, 5):
        A_y, B_y = DecoupledLinearization(wip(0.6, b_f_nms=b_f)).yaw(I_gamma)
        K_ref = lqr(A_y, B_y, Q_y, np.array([[r_y]]))[0]
        np.testing.assert_allclose(yaw_gain(A_y, B_y, Q_y, r_y), K_ref, rtol=1e-9)


@pytest.mark.parametrize("b_f", [0.0, 0.5])
def test_full_exact_gain_equals_the_block_assembled_gain(b_f):
    for h in (0.45, 0.6, 0.75):
        p = wip(h, 2.0, 2.0, b_f_nms=b_f)
        blocks = DecoupledLinearization(p)
        (Q_p, r_p), (Q_y, r_y) = DEFAULT_WEIGHTS.pitch(), DEFAULT_WEIGHTS.yaw()
        K_p = lqr(*blocks.pitch(p.h_m, p.I_theta_kgm2), Q_p, np.array([[r_p]]))[0]
        A_y, B_y = blocks.yaw(p.I_gamma_kgm2)
        K = assemble_gain(K_p, yaw_gain(A_y, B_y, Q_y, r_y))
        assert rel_err(K, exact_gain(p)) < 1e-9


def test_lqr_solves_the_continuous_riccati_equation():
    p = wip(0.6)
    A, B = linearize(p)
    Q, R = DEFAULT_WEIGHTS.q_matrix(), DEFAULT_WEIGHTS.r_matrix()
    K, P = lqr(A, B, Q, R)
    residual = A.T @ P + P @ A - P @ B @ np.linalg.solve(R, B.T @ P) + Q
    assert np.abs(residual).max() < 1e-8 * np.abs(P).max()
    np.testing.assert_allclose(K, np.linalg.solve(R, B.T @ P))


def _pitch_lyapunov(Ac_free: np.ndarray, S_triu: np.ndarray) -> np.ndarray | None:
    P = np.empty((4, 4))
    try:
        ok = pitch_lyapunov(np.ascontiguousarray(Ac_free), S_triu, _LYAP_C, _LYAP_T, _FULL, P)
    except np.linalg.LinAlgError:  # singular: no unique P
        return None
    return P if ok else None


def test_pitch_lyapunov_solves_and_certifies_stability():
    p = wip(0.6)
    A, B = DecoupledLinearization(p).pitch(p.h_m, p.I_theta_kgm2)
    Q_p, r_p = DEFAULT_WEIGHTS.pitch()
    K = lqr(A, B, Q_p, np.array([[r_p]]))[0]
    S = np.diag([1.0, 2.0, 3.0, 4.0]) + 0.1
    triu = S[np.triu_indices(4)]
    P = _pitch_lyapunov((A - B @ K)[2:], triu)
    np.testing.assert_allclose(P, solve_continuous_lyapunov((A - B @ K).T, -S), rtol=1e-9)
    # Open loop the upright is unstable: no positive definite P exists.
    assert _pitch_lyapunov(A[2:], triu) is None


def test_schedule_matches_scipy_over_the_posture_range():
    """Warm path along h sweeps, cold path at each jump of the inertias."""
    schedule = GainSchedule()
    worst_fro, worst_entry, methods = 0.0, 0.0, []
    for h, I_theta, I_gamma in posture_grid():
        K = schedule.update(h, I_theta, I_gamma)
        methods.append(schedule.last_method)
        K_ref = exact_gain(WipParams.from_robot(h, I_theta, I_gamma))
        worst_fro = max(worst_fro, rel_err(K, K_ref))
        worst_entry = max(worst_entry, significant_entry_err(K, K_ref))
    assert worst_fro < GAIN_TOL and worst_entry < GAIN_TOL
    # Only the jump back to h = 0.45 m at the start of a sweep may need the exact solve.
    assert all(m == "newton" for i, m in enumerate(methods) if i % H_SWEEP)


def test_schedule_survives_random_jumps():
    """Jumps anywhere in the box: Newton from far away, or the exact fallback."""
    rng = np.random.default_rng(5)
    schedule = GainSchedule()
    for _ in range(60):
        h = rng.uniform(*H_RANGE)
        I_theta = rng.uniform(*I_COMY_RANGE) + M_B * h * h
        I_gamma = rng.uniform(*I_GAMMA_RANGE)
        K = schedule.update(h, I_theta, I_gamma)
        assert rel_err(K, exact_gain(WipParams.from_robot(h, I_theta, I_gamma))) < GAIN_TOL


def test_warm_path_takes_one_newton_step_per_update_of_a_squat():
    """h ramping at 0.05 m/s, updated every 5 ms: one Lyapunov solve per update."""
    schedule = GainSchedule()
    schedule.update(0.60, 3.0 + M_B * 0.36, 1.4)
    assert schedule.last_method == "exact" and schedule.last_steps == 0
    for h in 0.60 + 0.00025 * np.arange(1, 40):
        I_theta = 3.0 + M_B * h * h
        K = schedule.update(h, I_theta, 1.4)
        assert (schedule.last_method, schedule.last_steps) == ("newton", 1)
        assert rel_err(K, exact_gain(WipParams.from_robot(h, I_theta, 1.4))) < 1e-6


def test_cold_path_solves_exactly():
    schedule = GainSchedule(max_newton=1)
    posture = (0.45, 1.5 + M_B * 0.45**2, 0.8)
    K = schedule.update(*posture)
    assert schedule.last_method == "exact"
    assert rel_err(K, exact_gain(WipParams.from_robot(*posture))) < 1e-9
    # A jump across the whole range: one Newton step is not enough, so it solves exactly.
    far = (0.75, 5.5 + M_B * 0.75**2, 2.5)
    K = schedule.update(*far)
    assert (schedule.last_method, schedule.last_steps) == ("exact", 1)
    assert rel_err(K, exact_gain(WipParams.from_robot(*far))) < 1e-9
    schedule.reset()
    schedule.update(*far)
    assert (schedule.last_method, schedule.last_steps) == ("exact", 0)


def test_schedule_models_friction_and_a_perturbed_robot():
    heavy = replace(DEFAULT, masses=replace(DEFAULT.masses, body_kg=60.0))
    schedule = GainSchedule(robot=heavy, b_f_nms=0.3)
    for h in np.linspace(0.5, 0.7, 9):
        I_theta = 3.0 + 60.0 * h * h
        K = schedule.update(h, I_theta, 1.5)
        ref = WipParams.from_robot(h, I_theta, 1.5, robot=heavy, b_f_nms=0.3)
        # 25 mm steps of h: the accepted Newton step leaves an error ~ step_tol^2.
        assert rel_err(K, exact_gain(ref)) < 1e-5
