"""What the controller saw and what it sent, as telemetry columns, and back; and the
scenario the run was made of (`SCENARIO_FILE`).

Each cycle the telemetry records the observation as delivered (with its noise, delay and
injected faults), the operator's command and the command sent to the drives, into
preallocated rows (`Records.capture`: a few slice copies). `wheelleg replay` reads them
back into `Observation`, `OperatorCommand` and `Command` objects, so that today's
controllers can be run on a recorded run and their commands compared with the recorded
ones (`eval/replay.py`), bit for bit: Parquet keeps every float64 exactly.
"""

from __future__ import annotations

import numpy as np

from wheelleg.control.types import Command, Observation, OperatorCommand, Request
from wheelleg.robot.joints import ACTUATED
from wheelleg.robot.params import DEFAULT

SCENARIO_FILE = "scenario.yaml"
"""The scenario of a run, as run (every key resolved), in its run folder."""

_XYZ = ("x", "y", "z")
_ANKLE = tuple(f"{s}_{a}" for s in DEFAULT.sides for a in _XYZ)

OBSERVATION_FIELDS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("time_s", ("",)),
    ("imu_gyro_radps", _XYZ),
    ("imu_accel_mps2", _XYZ),
    ("q", tuple(ACTUATED)),
    ("dq", tuple(ACTUATED)),
    ("ankle_force_n", _ANKLE),
    ("ankle_torque_nm", _ANKLE),
    ("imu_age_s", ("",)),
    ("latency_s", ("",)),
)
"""`Observation` fields in record order, with the suffix of each of their columns."""
COMMAND_FIELDS = ("tau_ff", "q_ref", "dq_ref", "kp", "kd")
"""`Command` fields in record order, one column per actuated joint each."""
REQUESTS = [r.value for r in Request]
"""Operator requests by their recorded index (-1: none)."""


def _name(prefix: str, field: str, suffix: str) -> str:
    return f"{prefix}_{field}_{suffix}" if suffix else f"{prefix}_{field}"


OBSERVATION_COLUMNS = [_name("obs", f, s) for f, sub in OBSERVATION_FIELDS for s in sub]
"""Column names of the recorded observation: `obs_q_left_knee`, `obs_imu_gyro_radps_x`, ..."""
COMMAND_COLUMNS = [f"cmd_{f}_{j}" for f in COMMAND_FIELDS for j in ACTUATED]
"""Column names of the recorded command: `cmd_tau_ff_left_knee`, `cmd_kp_left_knee`, ..."""
OPERATOR_COLUMNS = ["v_cmd_mps", "yaw_rate_cmd_radps", "com_height_cmd_m",
                    "torso_height_cmd_m", "hip_roll_cmd_rad", "request_cmd"]
"""Column names of the recorded operator command (NaN for a setpoint not given, -1 for
no request, else the request's index in `REQUESTS`)."""


def _slices(fields) -> list[tuple[str, slice]]:
    out, k = [], 0
    for f, sub in fields:
        out.append((f, slice(k, k + len(sub))))
        k += len(sub)
    return out


_OBS = _slices(OBSERVATION_FIELDS)
# `Records.capture` writes these slices out by hand (a loop over them costs twice as much).
assert [s for _, s in _OBS] == [slice(0, 1), slice(1, 4), slice(4, 7), slice(7, 21),
                                slice(21, 35), slice(35, 41), slice(41, 47), slice(47, 48),
                                slice(48, 49)]
_CMD = _slices((f, ACTUATED) for f in COMMAND_FIELDS)
_REQUEST_INDEX = {r: REQUESTS.index(r.value) for r in Request}


class Records:
    """Preallocated rows of observations, operator commands and commands."""

    def __init__(self, rows: int) -> None:
        self.obs = np.zeros((rows, len(OBSERVATION_COLUMNS)))
        self.op = np.zeros((rows, len(OPERATOR_COLUMNS)))
        self.cmd = np.zeros((rows, len(COMMAND_COLUMNS)))

    def capture(self, row: int, obs: Observation, op: OperatorCommand, cmd: Command) -> None:
        """Copy this cycle's observation, operator command and command into `row`."""
        o = self.obs[row]
        o[0] = obs.time_s
        o[1:4] = obs.imu_gyro_radps
        o[4:7] = obs.imu_accel_mps2
        o[7:21] = obs.q
        o[21:35] = obs.dq
        o[35:41].reshape(2, 3)[:] = obs.ankle_force_n
        o[41:47].reshape(2, 3)[:] = obs.ankle_torque_nm
        o[47] = obs.imu_age_s
        o[48] = obs.latency_s
        self.op[row] = (op.v_mps, op.yaw_rate_radps, _nan(op.com_height_m),
                        _nan(op.torso_height_m), _nan(op.hip_roll_rad),
                        -1 if op.request is None else _REQUEST_INDEX[op.request])
        c = self.cmd[row]
        for f, s in _CMD:
            c[s] = getattr(cmd, f)

    def columns(self, n: int) -> dict[str, np.ndarray]:
        """The named columns of the first `n` rows."""
        out = {name: self.obs[:n, k].copy() for k, name in enumerate(OBSERVATION_COLUMNS)}
        out.update({name: self.op[:n, k].copy() for k, name in enumerate(OPERATOR_COLUMNS)})
        out.update({name: self.cmd[:n, k].copy() for k, name in enumerate(COMMAND_COLUMNS)})
        return out


def _nan(x: float | None) -> float:
    return np.nan if x is None else x


def _value(x: float) -> float | None:
    return None if np.isnan(x) else float(x)


def observation(row: np.ndarray) -> Observation:
    """The observation of one recorded row (`OBSERVATION_COLUMNS` order)."""
    values = {f: row[s].copy() for f, s in _OBS}
    for f in ("ankle_force_n", "ankle_torque_nm"):
        values[f] = values[f].reshape(2, 3)
    return Observation(time_s=float(values.pop("time_s")[0]),
                       imu_age_s=float(values.pop("imu_age_s")[0]),
                       latency_s=float(values.pop("latency_s")[0]), **values)


def operator_command(row: np.ndarray) -> OperatorCommand:
    """The operator command of one recorded row (`OPERATOR_COLUMNS` order)."""
    v, yaw_rate, h, torso, roll, request = row.tolist()
    return OperatorCommand(v_mps=v, yaw_rate_radps=yaw_rate, com_height_m=_value(h),
                           torso_height_m=_value(torso), hip_roll_rad=_value(roll),
                           request=None if request < 0 else Request(REQUESTS[int(request)]))


def command_row(cmd: Command) -> np.ndarray:
    """A command as one row (`COMMAND_COLUMNS` order)."""
    return np.concatenate([getattr(cmd, f) for f in COMMAND_FIELDS])
