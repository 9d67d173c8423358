"""Latency in closed loop: with 15 ms of observation latency and 2 ms of command
latency the balancing robot drives and turns on the spot, its yaw loop quiet (it
oscillated at 6 ms and fell at 12 ms before the prediction over the delay and the yaw
loop closed on the torso). The latency sweep of every mode is
benchmarks/sweep_latency.py."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from wheelleg.eval.runner import run_scenario
from wheelleg.eval.telemetry import read_telemetry
from wheelleg.scenarios.schema import Scenario


def test_balance_drives_and_turns_with_15_ms_of_latency(tmp_path: Path):
    scenario = Scenario.model_validate({
        "description": "latency", "duration_s": 7.0,
        "robot": {"initial": {"mode": "balance", "pose": "stand"}},
        "sensors": {"latency_ms": 15, "command_latency_ms": 2},
        "operator": {"timeline": [{"t_s": 0.5, "v_mps": 0.5, "ramp_s": 0.5},
                                  {"t_s": 2.0, "v_mps": 0.0, "ramp_s": 0.5},
                                  {"t_s": 3.5, "yaw_rate_radps": 1.0, "ramp_s": 0.5},
                                  {"t_s": 5.5, "yaw_rate_radps": 0.0, "ramp_s": 0.5}]},
    })
    m = run_scenario(scenario, tmp_path, plots=False).metrics
    assert m["completed"] and not m["fell"]
    assert m["v_rmse_mps"] < 0.05 and m["yaw_rate_rmse_radps"] < 0.1
    tel = read_telemetry(tmp_path / "telemetry.parquet")
    # No yaw chatter: the wheels' speed difference stays near what the turn asks for.
    t = tel["time_s"]
    turning = (t > 4.5) & (t < 5.5)
    diff = tel["wheel_speed_right_radps"] - tel["wheel_speed_left_radps"]
    asked = 1.0 * 0.328 / 0.127
    assert np.abs(diff[turning] - asked).max() < 0.5 * asked
