"""Telemetry: one row per control cycle, written to Parquet in chunks as the run goes.

`telemetry.parquet` is a Parquet dataset directory of closed part files
(`part-00000.parquet`, ...), each a whole chunk: a run that is killed still leaves
every finished chunk readable (`pyarrow.parquet.read_table(path)` reads the directory
as one table, `read_telemetry` as numpy columns).

A row holds what the run loop knew (time, mode, the operator's command, the estimate,
the observation as delivered and the command sent: `eval/records.py`) and the ground
truth of the robot (`sim.truth.Truth`: the hot loop only copies raw
arrays, the named columns are derived per chunk), so logging costs a few microseconds a
cycle.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from wheelleg.control.estimator import ESTIMATE_FIELDS
from wheelleg.control.types import Mode
from wheelleg.eval.records import Records
from wheelleg.sim.truth import CHUNK_ROWS, Truth

if TYPE_CHECKING:
    from wheelleg.loop import RunLoop

MODES = [m.value for m in Mode]
_MODE_INDEX = {m: MODES.index(m.value) for m in Mode}


class TelemetryWriter:
    """Collects each cycle's row and writes derived, named columns per chunk."""

    def __init__(self, path: Path, truth: Truth) -> None:
        self.path = path
        path.mkdir(parents=True, exist_ok=True)
        self.truth = truth
        n = CHUNK_ROWS
        self._scalars = np.zeros((n, 2))
        """time [s], mode index"""
        self._est = np.zeros((n, len(ESTIMATE_FIELDS)))
        self._records = Records(n)
        self._row = 0
        self._part = 0

    def capture(self, loop: RunLoop) -> None:
        """The run loop's `after_command` hook: record this cycle before the physics
        step, the state at its time, the estimate made from it and the torque applied
        from it."""
        i = self._row
        supervisor = loop.controller
        self._scalars[i] = (loop.robot.time_s, _MODE_INDEX[supervisor.mode])
        self._est[i] = supervisor.estimate
        self._records.capture(i, loop.observation, loop.operator_command, loop.command)
        self.truth.capture(i)
        self._row = i + 1
        if self._row == CHUNK_ROWS:
            self.flush()

    def _derive(self, n: int) -> dict[str, np.ndarray]:
        cols: dict[str, np.ndarray] = {"time_s": self._scalars[:n, 0].copy()}
        cols["mode"] = pa.DictionaryArray.from_arrays(
            pa.array(self._scalars[:n, 1].astype(np.int8)), MODES)
        for k, name in enumerate(ESTIMATE_FIELDS):
            cols[f"est_{name}"] = self._est[:n, k].copy()
        cols.update(self.truth.columns(n))
        cols.update(self._records.columns(n))
        return cols

    def flush(self) -> None:
        """Write the rows gathered so far as one closed part file."""
        n = self._row
        if n == 0:
            return
        table = pa.table(self._derive(n))
        tmp = self.path / f".part-{self._part:05d}.tmp"
        pq.write_table(table, tmp)
        tmp.rename(self.path / f"part-{self._part:05d}.parquet")
        self._part += 1
        self._row = 0


def read_telemetry(path: Path) -> dict[str, np.ndarray]:
    """The whole telemetry of a run as columns."""
    table = pq.read_table(path)
    return {name: table.column(name).to_numpy() if name != "mode"
            else np.asarray(table.column(name).cast(pa.string()).to_pylist())
            for name in table.column_names}
