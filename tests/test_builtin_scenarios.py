"""The foundation's built-in scenarios, run whole, judged on physics."""

from __future__ import annotations

import json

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


def test_tunnels_auto_crawls_through_two_stands_up_between_and_stops_before_the_low_one(
        tmp_path):
    result = run_scenario(load_scenario("tunnels_auto"), tmp_path, plots=False)
    m = result.metrics
    assert m["completed"] and m["success"], [e for e in m["expectations"] if not e["ok"]]
    assert not m["fell"] and m["body_contacts"] == 0 and m["tunnel_contacts"] == 0
    # The robot changed mode by itself: down well before the first tunnel's mouth, and
    # back up (crawl -> kneel -> standup -> balance) once the whole robot was out of the
    # second, clear of its exit by the stand-up's swing; crawling under the clearance at
    # least 0.3 m before every mouth it entered.
    switches = m["autonomous_switches"]
    assert [(s["from"], s["to"]) for s in switches] == [
        ("balance", "kneel"), ("kneel", "kneel_to_crawl"), ("crawl", "crawl_to_kneel"),
        ("kneel", "standup")]
    assert all(s["tunnel"] == 0 and s["before_mouth_m"] > 0.3 for s in switches[:2])
    assert all(s["exited_tunnel"] == 1 and s["past_exit_m"] > 0.3 for s in switches[2:])
    assert m["ready_before_mouth_m"] >= 0.3 and m["tunnels_passed"] == 2
    assert m["standup_failures"] == 0 and abs(m["handoff_com_x_m"]) <= 0.005
    # The 0.36 m passage (below the lowest crawl, 0.39 m) never entered: stopped in front.
    assert 0.0 < m["stopped_before_m"] < 1.0
    tel = read_telemetry(tmp_path / "telemetry.parquet")
    assert (tel["tunnel2_entered_m"] < 0.0).all()
    # The torso went lower for the 0.43 m tunnel than for the 0.50 m one (commanded 0.323
    # against 0.35 m from the undersides measured; the 90th percentile of the top leaves
    # out the last tenth, where the torso rises again as the robot comes out), and
    # cleared both.
    tops = []
    for k, clearance in ((0, 0.50), (1, 0.43)):
        under = (tel[f"tunnel{k}_entered_m"] > 0.0) & (tel[f"tunnel{k}_exited_m"] <= 0.0)
        assert tel["robot_top_z_m"][under].max() < clearance
        tops.append(np.percentile(tel["robot_top_z_m"][under], 90))
    assert tops[1] < tops[0] - 0.02
    assert 0.0 < m["min_clearance_m"] < 0.06
    # Between the tunnels it drove balanced at full height.
    between = (tel["tunnel1_exited_m"] > 0.0) & (tel["tunnel2_entered_m"] < -1.0) & \
        (tel["mode"] == "balance")
    assert between.sum() > 3000 and (tel["com_z_m"][between][-1000:] > 0.70).all()
    events = [json.loads(line) for line in (tmp_path / "events.jsonl").open()]
    stops = [e for e in events if e["kind"] == "autonomy" and "stopped" in e["message"]]
    assert stops and "too low" in stops[-1]["message"]
    assert stops[-1]["data"]["clearance_upper_m"] < 0.39
