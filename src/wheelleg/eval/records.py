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

import numba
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
# `observation_row` writes these slices out by hand.
assert [s for _, s in _OBS] == [slice(0, 1), slice(1, 4), slice(4, 7), slice(7, 21),
                                slice(21, 35), slice(35, 41), slice(41, 47), slice(47, 48),
                                slice(48, 49)]
_REQUEST_INDEX = {r: REQUESTS.index(r.value) for r in Request}


class Records:
    """Preallocated rows of observations, operator commands and commands."""

    def __init__(self, rows: int) -> None:
        self.obs = np.zeros((rows, len(OBSERVATION_COLUMNS)))
        self.op = np.zeros((rows, len(OPERATOR_COLUMNS)))
        self.cmd = np.zeros((rows, len(COMMAND_COLUMNS)))

    def capture(self, row: int, obs: Observation, op: OperatorCommand, cmd: Command) -> None:
        """Copy this cycle's observation, operator command and command into `row`."""
        observation_row(self.obs[row], obs.time_s, obs.imu_gyro_radps, obs.imu_accel_mps2,
                        obs.q, obs.dq, obs.ankle_force_n, obs.ankle_torque_nm,
                        obs.imu_age_s, obs.latency_s)
        self.op[row] = (op.v_mps, op.yaw_rate_radps, _nan(op.com_height_m),
                        _nan(op.torso_height_m), _nan(op.hip_roll_rad),
                        -1 if op.request is None else _REQUEST_INDEX[op.request])
        command_row_into(self.cmd[row], cmd.tau_ff, cmd.q_ref, cmd.dq_ref, cmd.kp, cmd.kd)

    def columns(self, n: int) -> dict[str, np.ndarray]:
        """The named columns of the first `n` rows."""
        out = {name: self.obs[:n, k].copy() for k, name in enumerate(OBSERVATION_COLUMNS)}
        out.update({name: self.op[:n, k].copy() for k, name in enumerate(OPERATOR_COLUMNS)})
        out.update({name: self.cmd[:n, k].copy() for k, name in enumerate(COMMAND_COLUMNS)})
        return out


@numba.njit(cache=True)
def observation_row(o: np.ndarray, time_s: float, gyro: np.ndarray, accel: np.ndarray,
                    q: np.ndarray, dq: np.ndarray, force: np.ndarray, torque: np.ndarray,
                    imu_age_s: float, latency_s: float) -> None:
    """An observation's fields copied into its row `o` (`OBSERVATION_COLUMNS` order):
    one call instead of nine slice copies."""
    if q.shape[0] != 14 or dq.shape[0] != 14 or force.shape != (2, 3) or \
            torque.shape != (2, 3) or gyro.shape[0] != 3 or accel.shape[0] != 3:
        raise ValueError("Records.capture: an observation of another shape")
    o[0] = time_s
    for i in range(3):
        o[1 + i] = gyro[i]
        o[4 + i] = accel[i]
    for i in range(14):
        o[7 + i] = q[i]
        o[21 + i] = dq[i]
    for i in range(2):
        for j in range(3):
            o[35 + 3 * i + j] = force[i, j]
            o[41 + 3 * i + j] = torque[i, j]
    o[47] = imu_age_s
    o[48] = latency_s


@numba.njit(cache=True)
def command_row_into(c: np.ndarray, tau_ff: np.ndarray, q_ref: np.ndarray,
                     dq_ref: np.ndarray, kp: np.ndarray, kd: np.ndarray) -> None:
    """A command's fields copied into its row `c` (`COMMAND_COLUMNS` order)."""
    n = tau_ff.shape[0]
    if 5 * n != c.shape[0] or q_ref.shape[0] != n or dq_ref.shape[0] != n or \
            kp.shape[0] != n or kd.shape[0] != n:
        raise ValueError("Records.capture: a command of another shape")
    for i in range(n):
        c[i] = tau_ff[i]
        c[n + i] = q_ref[i]
        c[2 * n + i] = dq_ref[i]
        c[3 * n + i] = kp[i]
        c[4 * n + i] = kd[i]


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
