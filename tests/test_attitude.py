"""The attitude filter (`control/attitude.py`) on synthetic IMU readings: the tilt from
the accelerometer, the gyro bias learnt online (horizontal axes from gravity, the
vertical one from the wheels' yaw rate while straight), the kinematic acceleration."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from wheelleg.control.attitude import AttitudeFilter
from wheelleg.robot.params import GRAVITY_MPS2

DT = 0.001
UP = np.array([0.0, 0.0, GRAVITY_MPS2])


def tilt_error(flt: AttitudeFilter, truth: Rotation) -> float:
    """Angle between the estimated and the true vertical [rad]."""
    est = Rotation.from_quat(flt.quat, scalar_first=True)
    return float(np.arccos(np.clip(est.inv().apply([0, 0, 1]) @ truth.inv().apply([0, 0, 1]),
                                   -1.0, 1.0)))


def test_the_tilt_converges_to_the_accelerometers_and_the_bias_is_learnt():
    """Started level on a robot tilted 0.2 rad, with a gyro bias: the tilt error and the
    horizontal bias go to zero; the bias along the vertical is not seen by gravity."""
    truth = Rotation.from_euler("y", 0.2)
    bias = np.array([0.004, -0.003, 0.0])
    flt = AttitudeFilter()
    flt.reset(UP)
    assert tilt_error(flt, truth) == pytest.approx(0.2, abs=1e-9)
    force = truth.inv().apply(UP)
    for _ in range(20000):
        flt.update(DT, bias.copy(), force)
    assert tilt_error(flt, truth) < 1e-3
    up = truth.inv().apply([0.0, 0.0, 1.0])
    horizontal = bias - (bias @ up) * up
    np.testing.assert_allclose(flt.bias - (np.array(flt.bias) @ up) * up, horizontal, atol=2e-4)


def test_the_vertical_bias_is_learnt_from_the_wheels_while_driving_straight():
    bias = np.array([0.0, 0.0, 0.0015])
    flt = AttitudeFilter()
    flt.reset(UP)
    for _ in range(10000):
        flt.update(DT, bias.copy(), UP, wheel_yaw_rate_radps=0.0)
    assert flt.bias[2] == pytest.approx(0.0015, abs=1e-4)
    assert abs(flt.vertical_rate()) < 1e-4


def test_no_bias_is_learnt_in_a_turn_or_from_a_slip():
    """Turning at 0.5 rad/s (the tyres scrub: the wheels read 3 % more), then standing
    with the wheels reading a 0.05 rad/s spin the gyro does not see: neither moves the
    bias (by more than the 1 % of the part's residual bias that the two rates' decay
    at the turn's end lets through); the heading follows the gyro."""
    flt = AttitudeFilter()
    flt.reset(UP)
    for _ in range(3000):
        flt.update(DT, np.array([0.0, 0.0, 0.5]), UP, wheel_yaw_rate_radps=0.515)
    for _ in range(3000):
        flt.update(DT, np.zeros(3), UP, wheel_yaw_rate_radps=0.05)
    assert np.abs(flt.bias).max() < 1e-5
    heading = Rotation.from_quat(flt.quat, scalar_first=True).as_euler("zyx")[0]
    assert heading == pytest.approx(1.5, abs=1e-4)


def test_the_kinematic_acceleration_keeps_an_accelerating_robot_level():
    """Level, accelerating at 1.5 m/s^2 for 2 s: told that acceleration, the filter
    stays level; not told, it tips toward a / g, as an accelerometer-only filter does."""
    force = np.array([1.5, 0.0, GRAVITY_MPS2])
    told, blind = AttitudeFilter(), AttitudeFilter()
    told.reset(UP)
    blind.reset(UP)
    for _ in range(2000):
        told.update(DT, np.zeros(3), force, accel_world_mps2=(1.5, 0.0, 0.0))
        blind.update(DT, np.zeros(3), force)
    level = Rotation.identity()
    assert tilt_error(told, level) < 1e-6
    assert tilt_error(blind, level) > 0.5 * 1.5 / GRAVITY_MPS2


def test_an_attitude_lost_by_far_is_re_aligned_to_the_accelerometer_at_once():
    """The estimate level, the robot lying on its back (an IMU that froze through the
    fall and came back): within the 50 ms the error must last the tilt is re-aligned,
    where the complementary filter alone would take seconds."""
    lying = Rotation.from_euler("y", -1.4)
    flt = AttitudeFilter()
    flt.reset(UP)
    force = lying.inv().apply(UP)
    for _ in range(60):
        flt.update(DT, np.zeros(3), force)
    assert tilt_error(flt, lying) < 1e-3
    # A 15 deg error is corrected by the filter alone, not re-aligned.
    flt.reset(Rotation.from_euler("y", 0.26).inv().apply(UP))
    for _ in range(60):
        flt.update(DT, np.zeros(3), UP)
    assert tilt_error(flt, Rotation.identity()) > 0.2
