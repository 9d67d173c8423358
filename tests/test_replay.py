"""Replay (`wheelleg replay`): today's controllers on a recorded run's observations give
the recorded commands bit for bit, a tuning change shows where and by how much they
differ, and a folder that cannot be replayed is refused in one line."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from wheelleg.cli import main
from wheelleg.eval.records import COMMAND_COLUMNS, OBSERVATION_COLUMNS, SCENARIO_FILE
from wheelleg.eval.replay import REPORT_FILE
from wheelleg.eval.runner import run_scenario
from wheelleg.eval.telemetry import read_telemetry
from wheelleg.scenarios.schema import Scenario
from wheelleg.sim.sensors import ENCODER_17BIT

# Balancing on the real parts, their readings and commands 2 ms late: driving off, a
# push, a height change and a turn, so that every part of the balance controller and the
# estimator acts on the commands.
SCENARIO = {
    "description": "replay test: noisy balance with a push", "duration_s": 2.5, "seed": 3,
    "robot": {"initial": {"mode": "balance", "pose": "stand"}},
    "sensors": {"latency_ms": 2, "command_latency_ms": 2},
    "operator": {"timeline": [{"t_s": 0.2, "v_mps": 0.4, "ramp_s": 0.4},
                              {"t_s": 1.0, "com_height_m": 0.68, "yaw_rate_radps": 0.3}]},
    "disturbances": {"pushes": [{"t_s": 1.5, "body": "torso", "force_n": [60.0, 0.0, 0.0],
                                 "duration_s": 0.1}]},
}


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> Path:
    run = tmp_path_factory.mktemp("replay") / "run"
    result = run_scenario(Scenario.model_validate({**SCENARIO, "name": "replay_test"}), run,
                          plots=False)
    assert result.metrics["completed"] and not result.metrics["fell"]
    return run


def test_the_telemetry_records_what_the_controller_saw_and_sent(recorded):
    """The recorded observation is the delivered one (it differs from the true joint
    angles by the 17-bit encoder's rounding to its counts, 2 ms late), and the recorded
    torque command is what the drives turned into the applied torque, 2 ms later, when no
    limit was hit."""
    tel = read_telemetry(recorded / "telemetry.parquet")
    assert set(OBSERVATION_COLUMNS + COMMAND_COLUMNS) <= set(tel)
    assert not any(c.startswith("obs_imu_quat") for c in tel)  # the IMU has no attitude
    lsb = ENCODER_17BIT.resolution_rad
    noise = tel["obs_q_left_knee"] - np.roll(tel["q_left_knee"], 2)  # 2 ms of latency
    assert np.abs(noise[10:]).max() <= 0.5 * lsb * (1 + 1e-9)
    assert 0.2 * lsb < np.std(noise[10:]) < 0.4 * lsb  # uniform rounding: lsb / sqrt(12)
    np.testing.assert_array_equal(tel["obs_latency_s"], 0.002)
    # The hub motors balance in torque: tau = tau_ff (kp = kd = 0) below the 40 N m limit,
    # applied by the drives 2 ms (two cycles) after it was sent.
    sent, applied = tel["cmd_tau_ff_left_wheel"][:-2], tel["tau_left_wheel"][2:]
    free = (np.abs(sent) < 30.0) & (tel["cmd_kd_left_wheel"][:-2] == 0.0)
    assert free.mean() > 0.9
    np.testing.assert_array_equal(applied[free], sent[free])


def test_replay_of_an_unchanged_run_gives_the_recorded_commands_bit_for_bit(recorded, capsys):
    assert main(["replay", str(recorded)]) == 0
    report = json.loads((recorded / REPORT_FILE).read_text())
    assert report["bit_identical"] and report["identical"]
    assert report["cycles"] == report["cycles_recorded"] == 2500
    assert report["first_difference"] is None and report["first_mode_difference_s"] is None
    assert max(v for field in report["max_abs_difference"].values() for v in field.values()) == 0
    assert "identical bit for bit" in capsys.readouterr().out


def test_replay_detects_a_gain_change(recorded, tmp_path, capsys):
    """The LQR's tilt weight doubled through the scenario's `controllers:` key: the
    replay exits 1 and names the wheels' torques, from the first cycle on."""
    scenario = yaml.safe_load((recorded / SCENARIO_FILE).read_text())
    scenario.setdefault("controllers", {})["lqr"] = {"theta": 200.0}
    changed = tmp_path / "changed.yaml"
    changed.write_text(yaml.safe_dump(scenario))
    out = tmp_path / "report.json"
    assert main(["replay", str(recorded), "--scenario", str(changed), "--out", str(out)]) == 1
    report = json.loads(out.read_text())
    assert not report["identical"]
    assert report["first_difference"]["t_s"] == pytest.approx(0.0, abs=1e-9)
    assert {e["column"] for e in report["first_difference"]["entries"]} >= {
        "cmd_tau_ff_left_wheel", "cmd_tau_ff_right_wheel"}
    wheel = report["max_abs_difference"]["tau_ff"]["left_wheel"]
    assert 0.05 < wheel < 40.0  # a real torque difference [N m], within the drive's range
    # The joints held in position are commanded as before.
    assert report["max_abs_difference"]["kp"]["left_elbow"] == 0.0
    assert "DIFFER" in capsys.readouterr().out


def test_replay_refuses_what_it_cannot_replay(recorded, tmp_path, capsys):
    assert main(["replay", str(tmp_path / "nowhere")]) == 2
    assert "no such run folder" in capsys.readouterr().err
    old = tmp_path / "old"
    shutil.copytree(recorded, old)
    (old / SCENARIO_FILE).unlink()
    assert main(["replay", str(old)]) == 2
    assert f"{SCENARIO_FILE}: missing" in capsys.readouterr().err
    bare = tmp_path / "bare"
    shutil.copytree(recorded, bare)
    shutil.rmtree(bare / "telemetry.parquet")
    table = pq.read_table(recorded / "telemetry.parquet").drop_columns(COMMAND_COLUMNS)
    (bare / "telemetry.parquet").mkdir()
    pq.write_table(table, bare / "telemetry.parquet" / "part-00000.parquet")
    assert main(["replay", str(bare)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("wheelleg: ") and "no column cmd_tau_ff_left_hip_roll" in err
    assert len(err.strip().splitlines()) == 1
    assert main(["replay", str(recorded), "--rtol", "x"]) == 2
