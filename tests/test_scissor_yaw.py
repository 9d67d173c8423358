"""The yaw with the legs' scissor compliance (`models/scissor_yaw.py`): its rigid limit
is the pendulum's yaw block (7); its mode is the one measured; closed on the torso's
yaw alone, the rigid block's gains drive that mode unstable, which the gain solved on
it does not; the balance controller applies that gain on the model's state."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from closed_loop import still_observation
from wheelleg.control.balance import BalanceConfig, BalanceController
from wheelleg.control.estimator import ESTIMATE_FIELDS, IDX, Estimator, yaw_state
from wheelleg.control.joint_hold import joint_gains
from wheelleg.control.lqr import DEFAULT_WEIGHTS, GainSchedule, _yaw_gains
from wheelleg.control.posture import balanced_stance, initial_posture
from wheelleg.control.types import OperatorCommand
from wheelleg.models.scissor_yaw import ScissorModel
from wheelleg.models.wheeled_inverted_pendulum import DecoupledLinearization, WipParams
from wheelleg.robot.dynamics import Dynamics
from wheelleg.robot.joints import WHEELS
from wheelleg.robot.params import DEFAULT

B_F = DEFAULT.joints[3].damping_nms


@pytest.fixture(scope="module", params=[0.5, 0.72])
def stance(request):
    """The model at a balanced stance of CoM height h [m], the pendulum's, and h."""
    dyn = Dynamics(DEFAULT)
    q = balanced_stance(request.param, dyn)
    dyn.update(np.array([1.0, 0.0, 0.0, 0.0]), q)
    kp, kd = joint_gains(DEFAULT)
    kp[list(WHEELS)] = kd[list(WHEELS)] = 0.0
    return ScissorModel(dyn, kp, kd, B_F)(), dyn.pendulum(), request.param


def test_its_rigid_motion_is_the_pendulums_yaw(stance):
    model, pend, _ = stance
    rigid = DecoupledLinearization(WipParams.from_robot(0.0, 0.0, 0.0, DEFAULT, b_f_nms=B_F))
    a, beta = rigid.yaw_coefficients(pend.I_gamma_kgm2)
    assert model.mass[0, 0] == pytest.approx(1.0 / beta, rel=1e-9)
    assert model.damping[0, 0] == pytest.approx(-a / beta, rel=1e-9)
    assert model.input[0] == pytest.approx(1.0)
    assert model.stiffness[0, 0] == model.stiffness[0, 1] == 0.0  # turning stores nothing


def test_its_mode_is_the_legs_scissoring_measured(stance):
    """5.1 Hz at a damping ratio of about 0.37 on MuJoCo with the yaw loop open, 0.72 m
    (docs/engines.md): the model's undamped frequency and ratio are those within the
    model's reach (no tyre, no armature)."""
    model, _, h = stance
    f, zeta = model.mode()
    if h == 0.72:
        assert 5.0 < f < 7.0 and 0.3 < zeta < 0.5
    assert 4.0 < f < 9.0 and 0.2 < zeta < 0.6


def _discrete(model, dt: float = 0.001) -> tuple[np.ndarray, np.ndarray]:
    A, B = model.linearize()
    return np.eye(4) + dt * A + 0.5 * dt * dt * A @ A, (dt * np.eye(4) + 0.5 * dt * dt * A) @ B


def _closed_loop_poles(model, K: np.ndarray, delay_cycles: int, stiffness: float = 1.0
                       ) -> np.ndarray:
    """Discrete poles of the model, its scissor's stiffness scaled by `stiffness`, under
    u_d = -K z, the command acting `delay_cycles` after it is computed from a state
    predicted over the delay by the unscaled model."""
    Am, Bm = _discrete(model)
    Ap, Bp = _discrete(replace(model, stiffness=stiffness * model.stiffness))
    n = 4 + delay_cycles
    F = np.zeros((n, n))
    F[:4, :4], F[:4, 4] = Ap, Bp[:, 0]
    F[4:-1, 5:] = np.eye(delay_cycles - 1)
    power = np.linalg.matrix_power
    F[-1, :4] = -K @ power(Am, delay_cycles)
    for j in range(delay_cycles):
        F[-1, 4 + j] = -K @ power(Am, delay_cycles - 1 - j) @ Bm[:, 0]
    return np.linalg.eigvals(F)


def test_the_torso_only_gain_drives_the_scissor_unstable_and_the_scissor_gain_damps_it(
        stance):
    """At the 0.72 m of `balance_drive`, where it was measured (at 0.5 m the knees'
    damping, larger in the bent legs, holds it); the gain on the model holds at every
    delay the latency sweep asks for, and with the scissor's stiffness off by -30 % and
    +50 % (`LqrWeights.scissor_rate`)."""
    model, pend, h = stance
    rigid = DecoupledLinearization(WipParams.from_robot(0.0, 0.0, 0.0, DEFAULT, b_f_nms=B_F))
    Q_y, r = DEFAULT_WEIGHTS.yaw()
    k1, k2 = _yaw_gains(*rigid.yaw_coefficients(pend.I_gamma_kgm2), Q_y[0, 0], Q_y[1, 1], r)
    torso_only = np.array([k1, 0.0, k2, 0.0])
    if h == 0.72:
        assert np.abs(_closed_loop_poles(model, torso_only, 17)).max() > 1.0
    K = GainSchedule().scissor(model)
    for cycles in (2, 17, 27):
        for stiffness in (0.7, 1.0, 1.5):
            assert np.abs(_closed_loop_poles(model, K, cycles, stiffness)).max() < 0.999


def _differential_torque(scissor_rad: float, scissor_rate_radps: float
                         ) -> tuple[float, np.ndarray]:
    """The balance controller's u_d = M_R - M_L [N m] one cycle after it took over,
    standing still, the estimate then hand-made: the standing robot's with its scissor
    and rate set to these; and the scissor's gains (2,) it had."""
    estimator = Estimator(Dynamics(DEFAULT))
    ctl = BalanceController(estimator)
    q, pitch = initial_posture("stand", Dynamics(DEFAULT))
    ctl.start(still_observation(q, pitch))
    x = estimator.x.copy()
    x[IDX["scissor_rad"]], x[IDX["scissor_rate_radps"]] = scissor_rad, scissor_rate_radps
    estimator.update = lambda observation: x
    tau = ctl.step(still_observation(q, pitch, 1e-3), OperatorCommand()).tau_ff
    return tau[WHEELS[1]] - tau[WHEELS[0]], ctl.schedule.K_scissor.copy()


def test_the_controller_closes_the_scissor_gain_on_the_models_state():
    """The gain is solved on z in wheel-angle units (`yaw_state`: the estimate's scissor
    times L_3 / (2 R_w)), so the controller's torque answers the estimated scissor as
    u_d = -K z: its rate at once, its angle less the high-pass's share of one cycle. (A
    lever of 1 in place of L_3 / (2 R_w) applied 0.77 of both.)"""
    lever = DEFAULT.geometry.wheel_distance / (2 * DEFAULT.geometry.wheel_radius)
    still, (k_c, k_dc) = _differential_torque(0.0, 0.0)
    x = np.zeros(len(ESTIMATE_FIELDS))
    x[IDX["scissor_rad"]], x[IDX["scissor_rate_radps"]] = 0.01, 0.2
    z = np.zeros(4)
    yaw_state(x, lever, z)
    assert _differential_torque(0.0, 0.2)[0] - still == pytest.approx(-k_dc * z[3], rel=1e-3)
    dt, corner_hz = 0.001, BalanceConfig().scissor_corner_hz
    one_cycle = 1.0 - dt / (dt + 1.0 / (2 * np.pi * corner_hz))
    assert _differential_torque(0.01, 0.0)[0] - still == pytest.approx(
        -k_c * one_cycle * z[1], rel=1e-3)
