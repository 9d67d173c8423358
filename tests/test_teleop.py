"""The operator at the keyboard: key handling with injected keys and clock, a press
reaching the controller on the next cycle, and the live viewer driven under Xvfb."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from wheelleg.control.types import Mode, Request
from wheelleg.eval.runner import prepare
from wheelleg.operator.teleop import Teleop, TeleopConfig
from wheelleg.scenarios.schema import Scenario

C = TeleopConfig()


def test_a_held_drive_key_commands_until_it_is_released_then_expires():
    op = Teleop()
    assert op.at(0.0).v_mps == 0.0
    op.press("w", 1.0)
    assert op.at(0.999).v_mps == 0.0  # not before it was pressed
    assert op.at(1.0).v_mps == C.speed_mps
    # Auto-repeat while held keeps it alive; released (no more repeats), it expires.
    for t in np.arange(1.2, 3.0, 0.2):
        op.press("W", t)
        assert op.at(t + 0.1).v_mps == C.speed_mps
    last = 2.8
    assert op.at(last + C.hold_s - 1e-3).v_mps == C.speed_mps
    assert op.at(last + C.hold_s + 1e-3).v_mps == 0.0


def test_turn_and_drive_combine_and_opposite_keys_cancel():
    op = Teleop()
    op.press("W", 0.0)
    op.press("A", 0.0)
    cmd = op.at(0.1)
    assert (cmd.v_mps, cmd.yaw_rate_radps) == (C.speed_mps, C.yaw_rate_radps)
    op.press("S", 0.2)
    op.press("D", 0.2)
    cmd = op.at(0.3)
    assert (cmd.v_mps, cmd.yaw_rate_radps) == (0.0, 0.0)


def test_stop_key_zeroes_every_motion_command_at_once():
    op = Teleop()
    op.press("W", 0.0)
    op.press("D", 0.0)
    assert op.at(0.1).v_mps > 0.0
    op.press(" ", 0.2)
    cmd = op.at(0.2)
    assert (cmd.v_mps, cmd.yaw_rate_radps) == (0.0, 0.0)
    assert op.at(0.3).v_mps == 0.0  # the held keys do not come back


def test_mode_keys_request_once_and_heights_step_and_stay():
    op = Teleop()
    op.press("K", 1.0)
    assert op.at(1.0).request is Request.KNEEL
    assert op.at(1.001).request is None
    assert op.at(1.0).com_height_m is None  # untouched heights are left to the mode
    op.press("F", 2.0)
    op.press("F", 2.1)
    op.press("R", 2.2)
    cmd = op.at(2.3)
    assert cmd.com_height_m == pytest.approx(C.com_height_m - C.height_step_m)
    assert cmd.torso_height_m == pytest.approx(C.torso_height_m - C.height_step_m)
    assert op.at(100.0).com_height_m == pytest.approx(C.com_height_m - C.height_step_m)


def test_unknown_keys_are_ignored():
    op = Teleop()
    op.press("W", 0.0)
    before = op.at(0.0)
    for key in "QZ1?\t":
        op.press(key, 0.1)
    after = op.at(0.1)
    assert (after.v_mps, after.request, op.last_key) == (before.v_mps, None, "W")


def test_keys_from_another_thread_all_arrive():
    op = Teleop()
    threads = [threading.Thread(target=lambda: [op.press("R", 0.0) for _ in range(100)])
               for _ in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert op.at(0.0).com_height_m == pytest.approx(C.com_height_m + 400 * C.height_step_m)


def test_a_press_reaches_the_controller_on_the_next_cycle():
    """The run loop with the keyboard in the timeline's place: a key pressed during
    cycle n (between its command and its step) is acted on by the supervisor at n + 1."""
    scenario = Scenario.model_validate({
        "description": "t", "duration_s": 1.0,
        "robot": {"initial": {"mode": "balance", "pose": "stand", "com_height_m": 0.72}}})
    loop = prepare(scenario)
    op = loop.operator = Teleop()
    seen = []

    def after(lp) -> None:
        seen.append((lp.controller.command.v_mps, lp.controller.mode))
        if len(seen) == 200:
            op.press("W", lp.robot.time_s)
        if len(seen) == 400:
            op.press("K", lp.robot.time_s)

    loop.after_command.append(after)
    assert loop.run(600) == 600
    assert seen[199][0] == 0.0 and seen[200][0] == C.speed_mps
    assert seen[399][1] is Mode.BALANCE and seen[400][1] is Mode.KNEEL


XVFB = shutil.which("xvfb-run")


@pytest.mark.skipif(XVFB is None, reason="no xvfb-run on this machine: the viewer needs a "
                                         "display")
def test_viewer_drives_the_robot_from_keys_and_ends_the_run(tmp_path):
    script = Path(__file__).with_name("viewer_drive.py")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    proc = subprocess.run([XVFB, "-a", sys.executable, str(script)], capture_output=True,
                          text=True, timeout=600, env=env, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["done"] == 3000
    # On screen at the end: the mode, the speeds, the refused request with its reason.
    labels = out["labels"]
    assert out["frames"] > 0
    assert "mode balance" in labels[0] and labels[1].startswith("commanded v +0.00")
    assert labels[2].startswith("measured v ")
    assert "'crawl' refused in mode 'balance': kneel first" in labels[3]
    t, v_cmd, v_est = np.asarray(out["trace"]).T
    # Driven while W was held (0.5-1.5 s), stopped hold_s after the last press.
    assert (v_cmd[(t > 0.55) & (t < 1.5)] == C.speed_mps).all()
    assert (v_cmd[t > 1.5 + C.hold_s + 0.01] == 0.0).all()
    assert v_est.max() > 0.2


def test_a_driven_run_writes_the_run_folder_of_wheelleg_run(tmp_path):
    """`wheelleg teleop`'s path without the window: the keyboard in the timeline's place
    through the runner's drive hook."""
    from wheelleg.eval.runner import ARTIFACTS, run_scenario
    from wheelleg.eval.telemetry import read_telemetry

    scenario = Scenario.model_validate({
        "description": "driven", "duration_s": 1.0,
        "robot": {"initial": {"mode": "balance", "pose": "stand", "com_height_m": 0.72}},
        "expectations": [{"metric": "fell", "equals": False}]})
    op = Teleop()

    def drive(loop, cycles: int) -> int:
        loop.operator = op
        op.press("W", 0.2)
        op.press("C", 0.5)  # refused while balancing: logged, not raised
        return loop.run(cycles)

    result = run_scenario(scenario, tmp_path, drive=drive)
    assert result.exit_code == 0 and result.metrics["completed"]
    assert {p.name for p in tmp_path.iterdir()} >= set(ARTIFACTS[:4])
    tel = read_telemetry(tmp_path / "telemetry.parquet")
    t, v = tel["time_s"], tel["v_cmd_mps"]
    assert (v[(t >= 0.2) & (t < 0.2 + C.hold_s)] == C.speed_mps).all()
    assert (v[t >= 0.2 + C.hold_s + 0.002] == 0.0).all()
    events = [json.loads(line) for line in (tmp_path / "events.jsonl").open()]
    assert [e["message"] for e in events if e["kind"] == "refused"] == [
        "'crawl' refused in mode 'balance': kneel first"]
