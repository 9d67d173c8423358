"""The stand-up's second stage in parts, on the model (28): the momentum observer finds a
CoM error the model does not know, the posture plan keeps the CoM on the median and is
one the model can follow, and the LQR along it is stable."""

from __future__ import annotations

import numpy as np
import pytest

from wheelleg.control.posture import pitch_quat
from wheelleg.control.standup_catch import CatchConfig, gain_table, linearize
from wheelleg.control.standup_observer import ComErrorObserver
from wheelleg.control.standup_plan import MedianPath, PlanReference, PosturePlan
from wheelleg.models.double_pendulum import S_R, DoublePendulum
from wheelleg.models.kneel import kneel_target
from wheelleg.robot.dynamics import Dynamics
from wheelleg.robot.params import DEFAULT

KNEEL = kneel_target(DEFAULT)
HIP_TOP, HIP_STANCE = np.radians(29.0), np.radians(-75.6)


@pytest.fixture(scope="module")
def model() -> DoublePendulum:
    dyn = Dynamics()
    dyn.update(pitch_quat(KNEEL.torso_pitch_rad), np.asarray(KNEEL.q_rad))
    return DoublePendulum.from_dynamics(dyn)[0]


def test_the_observer_finds_a_com_error_the_model_does_not_know(model):
    """The true robot's CoM lies 6 mm ahead of the model's: an extra gravity torque M g e
    on the unactuated row. Moving under the model's own balancing law, the robot's
    momentum tells it, to a tenth of a millimetre within a second."""
    e_true, dt = 0.006, 0.001
    observer = ComErrorObserver(model, 4.0, 0.02, dt)
    q1 = model.median_q1(HIP_STANCE, 1.0)
    q, dq = np.array((q1, HIP_STANCE, 0.0)), np.array((0.0, 0.3, -0.2))
    K = gain_table(model, HIP_TOP, HIP_STANCE, 1.4, CatchConfig())[1][-1]
    ref = q.copy()
    observer.start(q, dq)
    extra = np.array((model.mass_kg * model.gravity_mps2 * e_true, 0.0, 0.0))
    for _ in range(1500):
        D, C, G = model.terms(q, dq)
        observer.update(q, dq, D, G)
        # Hips held on their plan, wheels by the LQR about the model's median: the true
        # median lies behind it, so the robot keeps moving and the error shows.
        tau = np.array((0.0, G[1] - 400.0 * (q[1] - ref[1]) - 40.0 * dq[1],
                        -K @ np.array((q[0] - ref[0], q[2] - ref[2], dq[0], dq[2]))))
        ddq = np.linalg.solve(D, S_R @ tau - C @ dq - G + extra)
        dq = dq + ddq * dt
        q = q + dq * dt
    assert observer.error_m == pytest.approx(e_true, abs=1e-4)


def test_the_median_path_puts_the_com_over_the_axle(model):
    median = MedianPath(model, HIP_TOP, HIP_STANCE)
    for q2 in np.linspace(HIP_TOP, HIP_STANCE, 9):
        q1, m1, _ = median.at(float(q2))
        assert model.com(np.array((q1, q2, 0.0)))[0] == pytest.approx(0.0, abs=2e-6)
        # m' by finite differences of the exact median.
        h = 1e-4
        d = (model.median_q1(q2 + h, q1) - model.median_q1(q2 - h, q1)) / (2 * h)
        assert m1 == pytest.approx(d, rel=2e-3)


def test_the_plan_is_one_the_model_can_follow_on_the_median(model):
    """Along the plan, (28)'s unactuated row holds with no torque at the hinge: the
    wheels' planned acceleration is the one it leaves them, and gravity is nil on the
    median, so the reference needs no impossible torque."""
    dt = 0.001
    median = MedianPath(model, HIP_TOP, HIP_STANCE)
    plan = PosturePlan(float(HIP_TOP), float(HIP_STANCE), 2.0)
    ref = PlanReference(median, plan, 1.2, dt)
    worst = 0.0
    while not plan.done:
        plan.advance(dt, 1.0)
        D, C, _ = model.terms(*_at(ref))
        q, dq, ddq = ref.step(D, C)
        D, C, G = model.terms(q, dq)
        worst = max(worst, abs(D[0] @ ddq + C[0] @ dq + G[0]))
    assert worst < 0.05  # N m: rounding of the median's table, against some 300 N m of G
    # Hips and legs end at rest in the stance; rising took the wheels some momentum, and
    # the axle rolls on slowly (the LQR's travel rate brings it to rest).
    assert q[1] == pytest.approx(HIP_STANCE) and np.abs(dq[:2]).max() < 1e-6
    assert abs(dq[2]) * DEFAULT.geometry.wheel_radius < 0.03


def _at(ref: PlanReference) -> tuple[np.ndarray, np.ndarray]:
    q2, dq2, _ = ref.plan.sample()
    q1, m1, _ = ref.median.at(q2)
    return np.array((q1, q2, 0.0)), np.array((m1 * dq2, dq2, 0.0))


def test_a_plan_that_waits_holds_its_posture():
    plan = PosturePlan(0.5, -1.3, 2.0)
    plan.advance(0.5, 1.0)
    q_then = plan.sample()[0]
    for _ in range(100):
        plan.advance(0.01, 0.0)
    q, dq, ddq = plan.sample()
    assert q == q_then and dq == 0.0 and ddq == 0.0
    assert not plan.done


def test_the_lqr_along_the_path_balances_the_model(model):
    hips, K = gain_table(model, HIP_TOP, HIP_STANCE, 1.4, CatchConfig())
    for q2, k in zip(hips, K, strict=True):
        A, B = linearize(model, np.array((model.median_q1(q2, 1.4), q2, 0.0)))
        assert np.linalg.eigvals(A).real.max() > 1.0  # unstable alone, as it should be
        assert np.linalg.eigvals(A - B @ k[None, :]).real.max() < -0.1
