"""The prediction over the loop's delay (`control/prediction.py`): on the pendulum (7)
itself it gives the state the delayed torques will meet, to the discretisation's
accuracy; with no delay it is the identity."""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from wheelleg.control.prediction import BalancePredictor
from wheelleg.models.scissor_yaw import ScissorYaw
from wheelleg.models.wheeled_inverted_pendulum import WipParams, linearize
from wheelleg.robot.params import DEFAULT

DT = 0.001
POSTURE = (0.72, 30.0, 2.5)
"""h [m], I_theta, I_gamma [kg m^2] of a standing robot."""


def test_the_prediction_is_the_pendulums_own_future_under_the_torques_sent():
    cycles = 17  # 15 ms of readings' latency and 2 ms of commands'
    predictor = BalancePredictor(DEFAULT, DT, cycles)
    predictor.model(*POSTURE)
    A, B = linearize(WipParams.from_robot(*POSTURE, DEFAULT))
    # The exact discretisation, to hold the predictor's third-order one against.
    M = expm(np.block([[A, B], [np.zeros((2, 8))]]) * DT)
    Ad, Bd = M[:6, :6], M[:6, 6:]
    rng = np.random.default_rng(0)
    x = np.array([0.02, 0.1, 0.12, -0.1, 0.5, 0.7])
    history = [x]
    for _ in range(200):
        u = rng.uniform(-20.0, 20.0, 2)
        if len(history) > cycles:
            # The state `cycles` ago, carried over the torques sent since, is now's.
            predicted = predictor.predict(history[-cycles - 1])
            np.testing.assert_allclose(predicted, history[-1], rtol=0, atol=1e-7)
        predictor.sent((u[0], u[1]))
        x = Ad @ x + Bd @ u
        history.append(x)
    # And without the prediction the error would have been large.
    assert np.abs(history[-cycles - 1] - history[-1]).max() > 1e-3


def test_no_delay_no_prediction():
    predictor = BalancePredictor(DEFAULT, DT, 0)
    predictor.model(*POSTURE)
    predictor.sent((5.0, -5.0))
    x = np.arange(6.0)
    np.testing.assert_array_equal(predictor.predict(x), x)


def test_the_yaw_with_the_scissor_is_carried_by_its_own_model():
    """Given the yaw model with the legs' scissor, `predict_yaw` is that model's future
    under the torque differences sent, M_R - M_L; without one it is the identity."""
    cycles = 22
    predictor = BalancePredictor(DEFAULT, DT, cycles)
    z = np.array([0.1, 0.01, 0.5, -0.2])
    np.testing.assert_array_equal(predictor.predict_yaw(z), z)
    # The 0.72 m stance's model (`tests/test_scissor_yaw.py` builds it from the robot).
    model = ScissorYaw(mass=np.array([[0.83, 0.148], [0.148, 0.126]]),
                       stiffness=np.array([[0.0, 0.0], [0.0, 150.0]]),
                       damping=np.array([[0.04, 0.048], [0.048, 3.06]]),
                       input=np.array([1.0, 1.2]))
    A, B = model.linearize()
    predictor.yaw_model(A, B)
    M = expm(np.block([[A, B], [np.zeros((1, 5))]]) * DT)
    Ad, Bd = M[:4, :4], M[:4, 4:]
    rng = np.random.default_rng(1)
    history = [z]
    for _ in range(100):
        u = rng.uniform(-20.0, 20.0, 2)
        if len(history) > cycles:
            # Third order in dt against the scissor's ~40 1/s: 1e-6 over 22 cycles.
            np.testing.assert_allclose(predictor.predict_yaw(history[-cycles - 1]),
                                       history[-1], rtol=0, atol=1e-5)
        predictor.sent((u[0], u[1]))
        z = Ad @ z + Bd[:, 0] * (u[1] - u[0])
        history.append(z)
    assert np.abs(history[-cycles - 1] - history[-1]).max() > 1e-2
