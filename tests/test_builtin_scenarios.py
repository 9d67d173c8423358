"""The foundation's built-in scenarios, run whole, judged on physics."""

from __future__ import annotations

import numpy as np
import pytest

from wheelleg.eval.catalogue import metric_names
from wheelleg.eval.runner import run_scenario
from wheelleg.eval.telemetry import read_telemetry
from wheelleg.scenarios import load_scenario


def test_passive_fall_falls_with_the_pitch_diverging(tmp_path):
    scenario = load_scenario("passive_fall")
    result = run_scenario(scenario, tmp_path, plots=False)
    m = result.metrics
    assert m["completed"] and m["success"] and m["fell"]
    assert set(m) == set(metric_names(scenario))  # what the catalogue knew before the run
    tel = read_telemetry(tmp_path / "telemetry.parquet")
    theta = np.abs(tel["theta_rad"])
    t = tel["time_s"]
    # Tipping from 2 degrees, the tilt grows and keeps growing until the robot is down.
    assert theta[t < 0.05].max() < 0.05
    assert theta[t < m["fall_time_s"]].max() > 0.3
    assert np.all(np.diff(theta[t < 0.25]) > 0)


def test_crawl_rest_stays_put_on_its_four_wheels(tmp_path):
    scenario = load_scenario("crawl_rest")
    result = run_scenario(scenario, tmp_path, plots=False)
    m = result.metrics
    assert m["completed"] and m["success"]
    assert set(m) == set(metric_names(scenario))
    assert not m["fell"] and m["body_contacts"] == 0
    assert m["drift_m"] < 0.01
    assert m["static_support_margin_min_m"] > 0.05
    tel = read_telemetry(tmp_path / "telemetry.parquet")
    touching = {f for f in ("left_wheel", "right_wheel", "left_wrist_wheel", "right_wrist_wheel",
                            "left_knee", "right_knee") if (tel[f"foot_{f}_z_m"] < 5e-3).any()}
    assert touching == {"left_wheel", "right_wheel", "left_wrist_wheel", "right_wrist_wheel"}
    assert tel["contacts_knee"].max() == 0


def test_mission_goes_round_the_mode_cycle_through_the_passage(tmp_path):
    scenario = load_scenario("mission")
    result = run_scenario(scenario, tmp_path, plots=False)
    m = result.metrics
    assert m["completed"] and m["success"], [e for e in m["expectations"] if not e["ok"]]
    assert set(m) == set(metric_names(scenario))
    assert [x["mode"] for x in m["modes"]] == ["balance", "kneel", "kneel_to_crawl", "crawl",
                                               "crawl_to_kneel", "kneel", "standup", "balance"]
    # Drives within their ratings' thermal limits: the crawling elbows (1.5-1.9 times
    # rated) warm towards, not past, the fold-back.
    assert m["drive_foldbacks"] == 0 and 0.5 < m["drive_heat_max"] < 0.9
    # No yaw-rate command: its tracking error does not apply. The passage curves, so a
    # lateral error does, and the crawl keeps the CoM within 0.1 m of the centreline of
    # the 0.8 m wide passage (52 mm on 2026-12-18).
    assert m["yaw_rate_rmse_radps"] is None
    assert 0.0 < m["lateral_error_max_m"] < 0.1
    assert m["passed"] and m["tunnel_contacts"] == 0 and m["body_contacts"] == 0
    assert 0.0 < m["min_clearance_m"] < 0.1  # under a ceiling only 4 cm above its back
    tel = read_telemetry(tmp_path / "telemetry.parquet")
    # It came out of the curve heading 30 deg left, and drove away from the exit balanced
    # at full height.
    end = tel["time_s"] > tel["time_s"][-1] - 0.5
    assert np.degrees(tel["yaw_w_rad"][end].mean()) == pytest.approx(30.0, abs=3.0)
    assert tel["com_z_m"][end].mean() == pytest.approx(0.72, abs=0.005)
    assert abs(m["handoff_com_x_m"]) <= 0.005 and m["knee_recontacts"] == 0
