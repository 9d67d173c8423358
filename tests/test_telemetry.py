"""The telemetry kept in memory is the telemetry written: the run's metrics come from the
columns in memory, a campaign trial that succeeds writes none, and what is written
(streamed chunk by chunk from a writer thread, or all at once) reads back the same."""

from __future__ import annotations

import json

import numpy as np

from wheelleg.eval.runner import prepare, run_scenario
from wheelleg.eval.telemetry import TelemetryWriter, read_telemetry
from wheelleg.scenarios import Scenario
from wheelleg.sim.truth import CHUNK_ROWS

HOLD = {"description": "crawling posture held", "duration_s": 2.5,
        "robot": {"initial": {"mode": "hold", "pose": "crawl"}},
        "expectations": [{"metric": "fell", "equals": False},
                         {"metric": "drift_m", "max": 0.01}]}
"""2.5 s: two whole chunks and a part one."""
TIMING = ("wall_time_s", "realtime_factor", "control_cycle_us")


def _same(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    assert list(a) == list(b)
    for name in a:
        assert a[name].shape == b[name].shape, name
        if a[name].dtype.kind == "f":
            np.testing.assert_array_equal(a[name], b[name], err_msg=name)
        else:
            assert (a[name] == b[name]).all(), name


def test_the_columns_in_memory_are_the_ones_written(tmp_path):
    scenario = Scenario.model_validate(HOLD)
    loop = prepare(scenario)
    streamed = TelemetryWriter(tmp_path / "streamed", loop.robot.truth())
    loop.after_command.append(streamed.capture)
    cycles = round(scenario.duration_s / loop.robot.dt_s)
    assert loop.run(cycles) == cycles
    streamed.close()
    tel = streamed.columns()
    assert len(tel["time_s"]) == cycles > 2 * CHUNK_ROWS
    parts = sorted(p.name for p in (tmp_path / "streamed").iterdir())
    assert parts == [f"part-{k:05d}.parquet" for k in range(3)]
    _same(tel, read_telemetry(tmp_path / "streamed"))
    # The robot held its crawling posture (CoM 17 cm up): a real run's columns, not zeros.
    assert np.ptp(tel["time_s"]) > 2.4 and tel["com_height_m"].min() > 0.15
    assert np.ptp(tel["com_height_m"]) < 0.005
    assert set(tel["mode"]) == {"hold"}


def test_a_trial_writes_its_telemetry_only_when_it_fails(tmp_path):
    kept = run_scenario(Scenario.model_validate(HOLD), tmp_path / "kept", plots=False)
    held = run_scenario(Scenario.model_validate(HOLD), tmp_path / "held", plots=False,
                        telemetry=False)
    assert kept.exit_code == held.exit_code == 0
    assert (tmp_path / "kept" / "telemetry.parquet").is_dir()
    assert not (tmp_path / "held" / "telemetry.parquet").exists()
    a, b = (json.loads((tmp_path / d / "metrics.json").read_text()) for d in ("kept", "held"))
    assert {k: v for k, v in a.items() if k not in TIMING} == \
        {k: v for k, v in b.items() if k not in TIMING}
    # Pushed off its posture, the trial fails its drift bound: its telemetry is written,
    # all at once at the end, and reads back as the streamed one of the same run.
    pushed = {**HOLD, "disturbances": {"pushes": [
        {"t_s": 0.5, "force_n": [2000.0, 0.0, 0.0], "duration_s": 0.05}]}}
    for name, stream in (("failed_streamed", True), ("failed", False)):
        result = run_scenario(Scenario.model_validate(pushed), tmp_path / name, plots=False,
                              telemetry=stream)
        assert result.exit_code == 1 and result.metrics["drift_m"] > 0.01
    _same(read_telemetry(tmp_path / "failed" / "telemetry.parquet"),
          read_telemetry(tmp_path / "failed_streamed" / "telemetry.parquet"))
