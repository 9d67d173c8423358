"""Replay: today's controllers on a recorded run's observations, commands compared.

A run's telemetry records, each cycle, the observation as the controller got it, the
operator's command and the command sent (`eval/records.py`); its folder holds the
scenario as run (`scenario.yaml`). `replay_run` rebuilds the run's supervisor from that
scenario, drives it through the one run loop with a `Replay` robot that delivers the
recorded observations and an operator that repeats the recorded commands, and compares
each command it answers with the recorded one: the regression test a controller change
needs, and the way a log from a real robot would be replayed.

Identical code gives identical commands, bit for bit (Parquet keeps every float64); a
tolerance (`|a - b| <= atol + rtol |a|`) admits a change of float order. A run with
the autonomy on is refused: its decisions stand on the rangefinders' scans (682 readings
each, ten a second), which the telemetry does not record.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq

from wheelleg.control.events import EventList
from wheelleg.control.types import Command, Observation, OperatorCommand
from wheelleg.eval.records import (
    COMMAND_COLUMNS,
    COMMAND_FIELDS,
    OBSERVATION_COLUMNS,
    OPERATOR_COLUMNS,
    SCENARIO_FILE,
    command_row,
    observation,
    operator_command,
)
from wheelleg.eval.scenario_supervisor import supervisor
from wheelleg.interface import Robot, RobotStopped
from wheelleg.loop import RunLoop
from wheelleg.robot.joints import ACTUATED
from wheelleg.scenarios import ScenarioError, load_scenario
from wheelleg.scenarios.schema import Scenario

REPORT_FILE = "replay.json"
"""The replay's report, in the run folder (or where `--out` says)."""
RTOL = 1e-12
"""Default relative tolerance on a command entry [-]."""
ATOL = 1e-12
"""Default absolute tolerance on a command entry (in its unit: N m, rad, rad/s, N m/rad,
N m s/rad)."""


class ReplayError(Exception):
    """The run folder cannot be replayed (one line: the file and the problem)."""


class Replay(Robot):
    """A robot that delivers a recorded run's observations, cycle by cycle, and keeps
    the commands it is sent."""

    def __init__(self, observations: np.ndarray, dt_s: float) -> None:
        """`observations`: the recorded rows (`OBSERVATION_COLUMNS` order)."""
        self._obs = observations
        self.dt_s = dt_s
        self.k = 0
        self.commands = np.zeros((len(observations), len(COMMAND_COLUMNS)))
        """The command of each cycle (`COMMAND_COLUMNS` order)."""

    @property
    def time_s(self) -> float:
        return float(self._obs[min(self.k, len(self._obs) - 1), 0])

    def observe(self) -> Observation:
        return observation(self._obs[self.k])

    def apply(self, command: Command) -> None:
        self.commands[self.k] = command_row(command)

    def step(self) -> None:
        self.k += 1
        if self.k == len(self._obs):
            raise RobotStopped("end of the recording")


class Recorded:
    """The operator of a recorded run: its commands, cycle by cycle."""

    def __init__(self, rows: np.ndarray, robot: Replay) -> None:
        self._rows = rows
        self._robot = robot

    def at(self, t_s: float) -> OperatorCommand:
        return operator_command(self._rows[self._robot.k])


@dataclass
class ReplayResult:
    """What a replay found."""

    report: dict[str, Any]
    path: Path

    @property
    def exit_code(self) -> int:
        """0 the commands are the recorded ones within tolerance, 1 they differ."""
        return 0 if self.report["identical"] else 1


def load_recording(run: Path) -> tuple[Scenario, dict[str, np.ndarray]]:
    """The scenario and the recorded columns of run folder `run`; raises ReplayError."""
    metrics_path, tel_path = run / "metrics.json", run / "telemetry.parquet"
    if not run.is_dir():
        raise ReplayError(f"{run}: no such run folder")
    if not metrics_path.is_file() or not tel_path.exists():
        raise ReplayError(f"{run}: not a run folder (no metrics.json or telemetry.parquet)")
    try:
        name = json.loads(metrics_path.read_text(encoding="utf-8"))["scenario"]
    except (ValueError, KeyError, TypeError):
        raise ReplayError(f"{metrics_path}: not a run's metrics (no scenario name)") from None
    if not (run / SCENARIO_FILE).is_file():
        raise ReplayError(f"{run / SCENARIO_FILE}: missing (the run was written before runs "
                          "recorded their scenario)")
    try:
        scenario = load_scenario(run / SCENARIO_FILE).model_copy(update={"name": name})
    except ScenarioError as e:
        raise ReplayError(str(e)) from None
    if scenario.autonomy.enabled:
        raise ReplayError(f"{run}: an autonomy run (autonomy.enabled): its decisions stand on "
                          "the rangefinders' scans, which the telemetry does not record; "
                          "replay covers the controllers of runs without autonomy")
    try:
        table = pq.read_table(tel_path)
    except Exception as e:  # a damaged dataset: pyarrow's error types vary
        raise ReplayError(f"{tel_path}: unreadable ({type(e).__name__}: {e})") from None
    need = [*OBSERVATION_COLUMNS, *OPERATOR_COLUMNS, *COMMAND_COLUMNS]
    missing = [c for c in need if c not in table.column_names]
    if missing:
        raise ReplayError(f"{tel_path}: no column {missing[0]} (the run was written before "
                          "runs recorded observations and commands)")
    if table.num_rows == 0:
        raise ReplayError(f"{tel_path}: no rows")
    cols = {c: table.column(c).to_numpy() for c in [*need, "mode"] if c in table.column_names}
    cols["mode"] = np.asarray(table.column("mode").cast("string").to_pylist())
    return scenario, cols


def replay_run(run: Path, scenario: Scenario | None = None, out: Path | None = None,
               rtol: float = RTOL, atol: float = ATOL) -> ReplayResult:
    """Replay run folder `run` (with `scenario` instead of the recorded one when given:
    a tuning to try) and write the report to `out` (default `run/replay.json`)."""
    recorded_scenario, cols = load_recording(run)
    scenario = scenario or recorded_scenario
    obs = np.column_stack([cols[c] for c in OBSERVATION_COLUMNS])
    op = np.column_stack([cols[c] for c in OPERATOR_COLUMNS])
    recorded = np.column_stack([cols[c] for c in COMMAND_COLUMNS])
    n = len(obs)
    dt = float(np.median(np.diff(obs[:, 0]))) if n > 1 else 1e-3
    events = EventList()
    robot = Replay(obs, dt)
    loop = RunLoop(robot, supervisor(scenario, events), Recorded(op, robot), events)
    modes: list[str] = []
    loop.after_command.append(lambda lp: modes.append(lp.controller.mode.value))
    done = loop.run(n)
    report = compare(recorded[:done], robot.commands[:done], obs[:done, 0], rtol, atol)
    report.update({"run": str(run), "scenario": scenario.name, "cycles": done,
                   "cycles_recorded": n})
    mode_diff = np.flatnonzero(np.asarray(modes) != cols["mode"][:done])
    report["first_mode_difference_s"] = (float(obs[mode_diff[0], 0]) if mode_diff.size
                                         else None)
    path = out or run / REPORT_FILE
    path.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    return ReplayResult(report, path)


def compare(recorded: np.ndarray, replayed: np.ndarray, time_s: np.ndarray,
            rtol: float, atol: float) -> dict[str, Any]:
    """Where and by how much the replayed commands differ from the recorded ones:
    the first cycle off tolerance, and per command field and joint the largest
    difference (NaN against NaN counts as equal)."""
    both_nan = np.isnan(recorded) & np.isnan(replayed)
    diff = np.where(both_nan, 0.0, np.abs(replayed - recorded))
    diff = np.where(np.isnan(diff), np.inf, diff)
    off = diff > atol + rtol * np.abs(np.nan_to_num(recorded))
    rows = np.flatnonzero(off.any(axis=1))
    worst = diff.max(axis=0) if len(diff) else np.zeros(diff.shape[1])
    per_field = {}
    for k, field in enumerate(COMMAND_FIELDS):
        block = worst[k * len(ACTUATED):(k + 1) * len(ACTUATED)]
        per_field[field] = {j: float(v) if np.isfinite(v) else None  # None: NaN against a number
                            for j, v in zip(ACTUATED, block, strict=True)}
    first = None
    if rows.size:
        i = int(rows[0])
        cols = np.flatnonzero(off[i])
        first = {"t_s": float(time_s[i]), "cycle": i,
                 "entries": [{"column": COMMAND_COLUMNS[c], "recorded": float(recorded[i, c]),
                              "replayed": float(replayed[i, c])} for c in cols[:10]]}
    return {"identical": rows.size == 0, "bit_identical": bool(np.array_equal(
                recorded, replayed, equal_nan=True)),
            "rtol": rtol, "atol": atol, "cycles_differing": int(rows.size),
            "first_difference": first, "max_abs_difference": per_field}
