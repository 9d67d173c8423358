"""Telemetry: one row per control cycle, written to Parquet in chunks as the run goes.

`telemetry.parquet` is a Parquet dataset directory of closed part files
(`part-00000.parquet`, ...), each a whole chunk: a run that is killed still leaves
every finished chunk readable (`pyarrow.parquet.read_table(path)` reads the directory
as one table, `read_telemetry` as numpy columns).

A row holds what the run loop knew (time, mode, the operator's command, the estimate,
the observation as delivered and the command sent: `eval/records.py`) and the ground
truth of the robot (`sim.truth.Truth`). The hot loop only copies raw arrays into
preallocated rows; the named columns are derived per chunk and kept in memory (the
run's metrics are computed from them, not read back), and a writer thread writes each
chunk while the loop goes on. So logging costs a few microseconds a cycle.
"""

from __future__ import annotations

from concurrent.futures import Future, ThreadPoolExecutor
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
_MODE_NAMES = np.array(MODES)


class TelemetryWriter:
    """Collects each cycle's row and derives named columns per chunk, kept in memory
    (`columns`: the whole run, as `read_telemetry` reads it back) and written as Parquet.

    `stream`: each chunk is written as it is complete, by a writer thread (Arrow encodes
    and writes without the interpreter's lock, so the loop goes on meanwhile); else
    nothing is written until `close(write=True)`: a campaign trial's telemetry is kept
    only when the trial fails, and its metrics come from the columns in memory."""

    def __init__(self, path: Path, truth: Truth, stream: bool = True) -> None:
        self.path = path
        self.truth = truth
        self.stream = stream
        if stream:
            path.mkdir(parents=True, exist_ok=True)
        n = CHUNK_ROWS
        self._scalars = np.zeros((n, 2))
        """time [s], mode index"""
        self._est = np.zeros((n, len(ESTIMATE_FIELDS)))
        self._records = Records(n)
        self._row = 0
        self._chunks: list[dict[str, np.ndarray]] = []
        self._writer: ThreadPoolExecutor | None = None
        self._pending: list[Future] = []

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
        cols: dict[str, np.ndarray] = {"time_s": self._scalars[:n, 0].copy(),
                                       "mode": self._scalars[:n, 1].astype(np.int8)}
        for k, name in enumerate(ESTIMATE_FIELDS):
            cols[f"est_{name}"] = self._est[:n, k].copy()
        cols.update(self.truth.columns(n))
        cols.update(self._records.columns(n))
        return cols

    def flush(self) -> None:
        """Derive the rows gathered so far into a chunk (and, streaming, write it)."""
        n = self._row
        if n == 0:
            return
        chunk = self._derive(n)
        self._row = 0
        if self.stream:
            if self._writer is None:
                self._writer = ThreadPoolExecutor(max_workers=1,
                                                  thread_name_prefix="telemetry")
            self._pending.append(self._writer.submit(_write_part, self.path,
                                                     len(self._chunks), chunk))
        self._chunks.append(chunk)

    def close(self) -> None:
        """Flush the last rows and wait until every chunk streamed is written; raises
        what a write raised."""
        self.flush()
        if self._writer is not None:
            self._writer.shutdown(wait=True)
            self._writer = None
        pending, self._pending = self._pending, []
        for future in pending:
            future.result()

    def columns(self) -> dict[str, np.ndarray]:
        """The whole telemetry as columns, as `read_telemetry` gives them (the mode as
        names); after `close`. The chunks are merged into one (so a run's telemetry is
        held once, not twice)."""
        if len(self._chunks) > 1:
            merged = {}
            for name in list(self._chunks[0]):
                merged[name] = np.concatenate([c.pop(name) for c in self._chunks])
            self._chunks = [merged]
        if not self._chunks:
            return {}
        out = dict(self._chunks[0])
        out["mode"] = _MODE_NAMES[out["mode"]]
        return out

    def write(self) -> None:
        """Write the telemetry not streamed (after `close`), in parts of `CHUNK_ROWS`."""
        if self.stream:
            return
        self.path.mkdir(parents=True, exist_ok=True)
        self.columns()
        whole = self._chunks[0] if self._chunks else {}
        rows = len(whole.get("time_s", ()))
        for part, start in enumerate(range(0, rows, CHUNK_ROWS)):
            _write_part(self.path, part, {k: v[start:start + CHUNK_ROWS]
                                          for k, v in whole.items()})


def _write_part(path: Path, part: int, chunk: dict[str, np.ndarray]) -> None:
    """One closed part file of the dataset at `path` (the mode as a dictionary)."""
    cols = dict(chunk)
    cols["mode"] = pa.DictionaryArray.from_arrays(pa.array(cols["mode"]), MODES)
    tmp = path / f".part-{part:05d}.tmp"
    # No statistics, dictionaries for the mode only: a float column gains nothing from
    # either, and they were two fifths of the writing's time.
    pq.write_table(pa.table(cols), tmp, use_dictionary=["mode"], write_statistics=False)
    tmp.rename(path / f"part-{part:05d}.parquet")


def read_telemetry(path: Path) -> dict[str, np.ndarray]:
    """The whole telemetry of a run as columns."""
    table = pq.read_table(path)
    return {name: table.column(name).to_numpy() if name != "mode"
            else np.asarray(table.column(name).cast(pa.string()).to_pylist())
            for name in table.column_names}
