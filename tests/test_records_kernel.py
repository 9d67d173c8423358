"""The compiled telemetry rows (`eval.records.observation_row`, `command_row_into`) and
the command bus against the copies they replaced, kept here as the oracle: the same
bits in every column of a row, the ankle readings as the sensors' strided views, and
the same commands out of the bus at every latency; an observation of another shape is
refused, not read past its end."""

from __future__ import annotations

import numpy as np
import pytest

from wheelleg.control.types import Command, Observation, OperatorCommand
from wheelleg.eval.records import COMMAND_FIELDS, Records
from wheelleg.robot.joints import N_ACTUATED
from wheelleg.sim.sensors import CommandBus, Delay


def reference_rows(obs: Observation, cmd: Command) -> tuple[np.ndarray, np.ndarray]:
    """The observation and command rows as `Records.capture` copied them before."""
    o = np.zeros(49)
    o[0] = obs.time_s
    o[1:4] = obs.imu_gyro_radps
    o[4:7] = obs.imu_accel_mps2
    o[7:21] = obs.q
    o[21:35] = obs.dq
    o[35:41].reshape(2, 3)[:] = obs.ankle_force_n
    o[41:47].reshape(2, 3)[:] = obs.ankle_torque_nm
    o[47] = obs.imu_age_s
    o[48] = obs.latency_s
    return o, np.concatenate([getattr(cmd, f) for f in COMMAND_FIELDS])


def _random(rng: np.random.Generator, k: int) -> tuple[Observation, Command]:
    ft = rng.normal(0.0, 100.0, (2, 2, 3))  # as the sensors hand them: strided views
    obs = Observation(time_s=0.001 * k, imu_gyro_radps=rng.normal(size=3),
                      imu_accel_mps2=rng.normal(size=3), q=rng.normal(size=N_ACTUATED),
                      dq=rng.normal(size=N_ACTUATED), ankle_force_n=ft[:, 0],
                      ankle_torque_nm=ft[:, 1], latency_s=0.002,
                      imu_age_s=0.004 if k % 5 == 0 else 0.0)
    if k % 7 == 0:
        obs.q[3] = np.nan
    cmd = Command(*(rng.normal(size=N_ACTUATED) for _ in COMMAND_FIELDS))
    return obs, cmd


def test_the_compiled_rows_are_the_copies_bit_for_bit():
    rng = np.random.default_rng(19)
    records = Records(200)
    for k in range(200):
        obs, cmd = _random(rng, k)
        records.capture(k, obs, OperatorCommand(), cmd)
        o, c = reference_rows(obs, cmd)
        np.testing.assert_array_equal(records.obs[k].view(np.int64), o.view(np.int64))
        np.testing.assert_array_equal(records.cmd[k].view(np.int64), c.view(np.int64))


def test_an_observation_of_another_shape_is_refused():
    obs, cmd = _random(np.random.default_rng(1), 1)
    obs.q = obs.q[:10]
    with pytest.raises(ValueError, match="another shape"):
        Records(1).capture(0, obs, OperatorCommand(), cmd)


class ReferenceBus:
    """`CommandBus` as it was: the fields concatenated through a `Delay`."""

    def __init__(self, cycles: int) -> None:
        self.cycles = cycles
        self._delay = Delay(cycles)

    def send(self, cmd: Command) -> Command:
        if self.cycles == 0:
            return cmd
        row = self._delay.push(np.concatenate([getattr(cmd, f) for f in COMMAND_FIELDS]))
        n = len(cmd.tau_ff)
        return Command(*(row[k * n:(k + 1) * n] for k in range(len(COMMAND_FIELDS))))


@pytest.mark.parametrize("cycles", [0, 1, 2, 5])
def test_the_bus_delivers_what_it_did(cycles):
    rng = np.random.default_rng(cycles)
    bus, ref = CommandBus(cycles), ReferenceBus(cycles)
    cmd = Command()
    for k in range(40):
        for f in COMMAND_FIELDS:  # one command object, changed in place every cycle
            getattr(cmd, f)[:] = rng.normal(size=N_ACTUATED) + k
        got, want = bus.send(cmd), ref.send(cmd)
        for f in COMMAND_FIELDS:
            np.testing.assert_array_equal(getattr(got, f), getattr(want, f))
        if cycles:
            # Copied on the way: changing what was sent does not change what arrives.
            assert not np.shares_memory(got.tau_ff, cmd.tau_ff)
