"""Latency in closed loop: with 15 ms of observation latency and 2 ms of command
latency the balancing robot drives and turns on the spot, its yaw loop quiet (it
oscillated at 6 ms and fell at 12 ms before the prediction over the delay and the yaw
loop closed on the torso), and the robot stands up from kneeling; with 20 ms the
legs' scissoring, which the yaw loop closed on the torso alone let ring, dies out.
The latency sweep of every mode is benchmarks/sweep_latency.py."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from closed_loop import scissor_rate
from wheelleg.control.types import Mode
from wheelleg.eval.runner import run_scenario
from wheelleg.eval.telemetry import read_telemetry
from wheelleg.scenarios import load_scenario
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


def test_stands_up_with_15_ms_of_latency(tmp_path: Path):
    """The stand-up of `stand_recovery` with 15 ms of observation and 2 ms of command
    latency, cut a second after it has risen to full height: caught after the lift-off
    with no knee back on the ground and no fall, handed over at the median, and standing
    at the height asked (ground truth). Without the prediction over the delay the catch
    oscillated at 4 Hz and fell back onto its knees; with the CoM height identifier
    learning from the legs' flexing after the rise, it stood at 0.735 m."""
    data = load_scenario("stand_recovery").model_dump(exclude={"name", "source"})
    data.update(duration_s=12.5, expectations=[],
                sensors={"model": "realistic", "latency_ms": 15, "command_latency_ms": 2})
    m = run_scenario(Scenario.model_validate(data), tmp_path, plots=False).metrics
    assert m["completed"] and not m["fell"] and m["body_contacts"] == 0
    assert m["standup_failures"] == 0 and m["modes"][-1]["mode"] == "balance"
    assert abs(m["handoff_com_x_m"]) <= 0.005 and abs(m["handoff_vx_mps"]) <= 0.03
    tel = read_telemetry(tmp_path / "telemetry.parquet")
    up = np.flatnonzero((tel["mode"] == Mode.STANDUP.value) & (tel["contacts_knee"] == 0))
    assert up.size and tel["contacts_knee"][up[0]:].max() == 0
    assert m["knee_recontacts"] == 0
    assert abs(m["com_height_end_m"] - 0.72) <= 0.005


def test_the_legs_scissoring_dies_out_with_20_ms_of_latency(tmp_path: Path):
    """The calves pushed fore and aft in antiphase set the axle yawing against the torso
    (the legs' scissor, 6-8 Hz); with 20 ms of observation and 2 ms of command latency
    the yaw loop damps it: within half a second it is down to a tenth of its first
    swing and stays there. A loop that sees only the torso's yaw let it ring for
    seconds at a damping ratio of 0.04 (MuJoCo) and grow on PyBullet (docs/engines.md)."""
    push = 1.0
    scenario = Scenario.model_validate({
        "description": "scissor", "duration_s": 2.0,
        "robot": {"initial": {"mode": "balance", "pose": "stand"}},
        "sensors": {"latency_ms": 20, "command_latency_ms": 2},
        "disturbances": {"pushes": [
            {"t_s": push, "body": f"{side}_calf", "force_n": [sign * 150.0, 0.0, 0.0],
             "duration_s": 0.02} for side, sign in (("left", -1.0), ("right", 1.0))]},
    })
    m = run_scenario(scenario, tmp_path, plots=False).metrics
    assert m["completed"] and not m["fell"]
    tel = read_telemetry(tmp_path / "telemetry.parquet")
    t, rate = tel["time_s"], np.abs(scissor_rate(tel))
    first = rate[(t > push) & (t < push + 0.2)].max()
    assert first > 0.3  # the pushes did set the legs scissoring
    assert rate[t > push + 0.5].max() < 0.1 * first
