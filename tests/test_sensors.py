"""The sensor devices of the simulation (`sim/sensors.py`): the BMI088's noise, bias,
resolution and range, the encoders' counts and speeds, and the bus's delays."""

from __future__ import annotations

from math import radians

import numpy as np
import pytest

from wheelleg.control.types import Command
from wheelleg.robot.joints import N_ACTUATED
from wheelleg.robot.params import GRAVITY_MPS2
from wheelleg.scenarios.schema import Scenario
from wheelleg.sim.sensors import (
    BMI088,
    ENCODER_17BIT,
    CommandBus,
    Delay,
    Encoders,
    Imu,
    white_noise_std,
)
from wheelleg.sim.simulation import Simulation


def test_the_imu_reads_with_the_parts_noise_bias_and_resolution():
    imu = Imu(BMI088, np.random.default_rng(3), ideal=False, gyro_bias_radps=None,
              noise_scale=1.0)
    # A residual bias within the part's, the same on every reading.
    assert np.all(np.abs(imu.gyro_bias_radps) <= BMI088.gyro_residual_bias_radps)
    rate, force = np.array([0.3, -0.2, 0.1]), np.array([0.0, 0.0, GRAVITY_MPS2])
    reads = [imu.read(rate, force) for _ in range(20000)]
    gyro = np.array([g for g, _ in reads])
    accel = np.array([a for _, a in reads])
    # 0.014 deg/s/sqrt(Hz) over the 500 Hz band: 0.31 deg/s a sample.
    assert white_noise_std(BMI088.gyro_noise_density) == pytest.approx(radians(0.313), rel=0.01)
    np.testing.assert_allclose(gyro.std(0), white_noise_std(BMI088.gyro_noise_density),
                               rtol=0.05)
    np.testing.assert_allclose(gyro.mean(0), rate + imu.gyro_bias_radps, atol=1e-4)
    np.testing.assert_allclose(accel.std(0), white_noise_std(BMI088.accel_noise_density),
                               rtol=0.05)
    # Every reading is a whole number of counts of its 16-bit word.
    counts = gyro / BMI088.gyro_lsb_radps
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
    assert BMI088.gyro_lsb_radps == pytest.approx(radians(2000.0) / 2**16)
    # And it clips at the range: a 30 rad/s spin reads the full scale.
    gyro, _ = imu.read(np.array([30.0, 0.0, 0.0]), force)
    assert gyro[0] == pytest.approx(BMI088.gyro_range_radps)


def test_ideal_sensors_read_the_truth_unless_given_a_bias():
    rate, force = np.array([0.3, -0.2, 0.1]), np.array([0.1, 0.0, GRAVITY_MPS2])
    imu = Imu(BMI088, np.random.default_rng(3), ideal=True, gyro_bias_radps=None,
              noise_scale=1.0)
    gyro, accel = imu.read(rate, force)
    np.testing.assert_array_equal(gyro, rate)
    np.testing.assert_array_equal(accel, force)
    biased = Imu(BMI088, np.random.default_rng(3), ideal=True,
                 gyro_bias_radps=(0.01, 0.0, -0.01), noise_scale=1.0)
    np.testing.assert_array_equal(biased.read(rate, force)[0], rate + np.array([0.01, 0.0, -0.01]))


def test_encoders_count_and_their_speed_is_the_difference_of_counts():
    enc = Encoders(ENCODER_17BIT, N_ACTUATED, ideal=False, dt_s=0.001)
    lsb = ENCODER_17BIT.resolution_rad
    assert lsb == pytest.approx(2 * np.pi / 131072)
    q0 = np.linspace(-1.0, 1.0, N_ACTUATED)
    q, dq = enc.read(q0, np.full(N_ACTUATED, 5.0))
    np.testing.assert_allclose(q / lsb, np.round(q / lsb), atol=1e-6)
    assert np.abs(q - q0).max() <= lsb / 2 + 1e-12
    np.testing.assert_array_equal(dq, 5.0)  # no difference yet: the drive's own speed
    q1, dq1 = enc.read(q0 + 0.01, np.zeros(N_ACTUATED))
    np.testing.assert_allclose(dq1, (q1 - q) / 0.001)
    assert np.abs(dq1 - 10.0).max() <= lsb / 0.001 + 1e-9


def test_the_bus_delays_readings_and_commands_by_whole_cycles():
    delay = Delay(3)
    out = [delay.push(np.array([float(k)]))[0] for k in range(8)]
    assert out == [0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 4.0]
    bus = CommandBus(2)
    sent = []
    for k in range(6):
        cmd = Command()
        cmd.tau_ff[:] = k
        sent.append(bus.send(cmd).tau_ff[0])
        cmd.tau_ff[:] = -1.0  # a controller reusing its command does not leak through
    assert sent == [0.0, 0.0, 0.0, 1.0, 2.0, 3.0]


def test_the_simulation_delivers_readings_one_latency_old():
    scenario = Scenario.model_validate({"description": "t", "duration_s": 1.0,
                                        "robot": {"initial": {"mode": "passive"}},
                                        "sensors": {"model": "ideal", "latency_ms": 3}})
    sim = Simulation(scenario)
    sim.place(np.zeros(N_ACTUATED), 0.0)
    truth, seen = [], []
    for _ in range(20):
        truth.append(sim.data.sensordata[sim._q].copy())
        obs = sim.observe()
        assert obs.latency_s == pytest.approx(0.003)
        seen.append(obs.q.copy())
        sim.apply(Command())
        sim.step()
    np.testing.assert_array_equal(seen[3:], truth[:-3])


def test_realistic_sensors_are_the_default_and_ideal_ones_are_asked_for():
    default = Scenario.model_validate({"description": "t", "duration_s": 1.0}).sensors
    assert (default.model, default.latency_ms, default.command_latency_ms) == ("realistic", 1, 1)
    ideal = Scenario.model_validate({"description": "t", "duration_s": 1.0,
                                     "sensors": {"model": "ideal"}}).sensors
    assert (ideal.latency_ms, ideal.command_latency_ms) == (0, 0)
