"""Standing recovery (paper, Section 4.2; Experiment 5.4): the supervisor's `stand` and its
refusals, and the stand-up in closed loop on the simulated robot, judged on ground
truth."""

from __future__ import annotations

import json

import numpy as np
import pytest

from closed_loop import still_observation
from wheelleg.control.posture import initial_posture
from wheelleg.control.supervisor import Supervisor
from wheelleg.control.types import Mode, OperatorCommand, Request
from wheelleg.eval.runner import run_scenario
from wheelleg.eval.telemetry import read_telemetry
from wheelleg.models.kneel import kneel_target
from wheelleg.robot.dynamics import Dynamics
from wheelleg.robot.params import DEFAULT
from wheelleg.scenarios import load_scenario
from wheelleg.scenarios.schema import Scenario

KNEEL = kneel_target(DEFAULT)


def supervisor(mode: Mode, pose: str) -> tuple[Supervisor, np.ndarray, float]:
    q, pitch = initial_posture(pose, Dynamics())
    return Supervisor(mode, pose, q, pitch), q, pitch


def ask(sup: Supervisor, q: np.ndarray, pitch: float, t: float, **command) -> list:
    """One cycle with a request; the events it logged."""
    sup.events.clear()
    sup.step(still_observation(q, pitch, t), OperatorCommand(**command))
    return [e for e in sup.events if e.kind == "refused"]


@pytest.mark.parametrize("mode, pose", [(Mode.SAFE, "kneel"), (Mode.PASSIVE, "stand"),
                                        (Mode.HOLD, "crawl")])
def test_stand_with_nothing_to_stand_from_is_refused(mode, pose):
    sup, q, pitch = supervisor(mode, pose)
    refused = ask(sup, q, pitch, 0.0, request=Request.STAND)
    assert len(refused) == 1 and "nothing to stand from" in refused[0].message
    assert sup.mode is mode


def test_stand_while_still_kneeling_down_or_mid_motion_is_refused():
    sup, q, pitch = supervisor(Mode.KNEEL, "kneel")
    # The kneeling hold is not settled on its first cycle.
    refused = ask(sup, q, pitch, 0.0, request=Request.STAND)
    assert len(refused) == 1 and "still kneeling down" in refused[0].message
    assert sup.mode is Mode.KNEEL
    sup, q, pitch = supervisor(Mode.CRAWL, "crawl")
    ask(sup, q, pitch, 0.0, request=Request.CRAWL_TO_KNEEL)
    assert sup.mode is Mode.CRAWL_TO_KNEEL
    refused = ask(sup, q, pitch, 0.001, request=Request.STAND)
    assert len(refused) == 1 and "mid-motion" in refused[0].message
    assert sup.mode is Mode.CRAWL_TO_KNEEL


def test_stand_to_a_height_out_of_reach_is_refused():
    sup, q, pitch = supervisor(Mode.KNEEL, "kneel")
    t = 0.0
    while not sup.controller(Mode.KNEEL).done:  # settle into the kneeling hold
        sup.step(still_observation(q, pitch, t), OperatorCommand())
        t += 0.001
    refused = ask(sup, q, pitch, t, request=Request.STAND, com_height_m=0.95)
    assert len(refused) == 1 and "out of reach" in refused[0].message
    assert "0.340-0.730" in refused[0].message
    assert sup.mode is Mode.KNEEL
    # With a height it can reach, the same request starts the stand-up.
    assert not ask(sup, q, pitch, t + 0.001, request=Request.STAND, com_height_m=0.6)
    assert sup.mode is Mode.STANDUP and sup.controller(Mode.STANDUP).target_height_m == 0.6


def test_stand_from_crawling_kneels_first():
    sup, q, pitch = supervisor(Mode.CRAWL, "crawl")
    assert not ask(sup, q, pitch, 0.0, request=Request.STAND)
    assert sup.mode is Mode.CRAWL_TO_KNEEL
    messages = [e.message for e in sup.events if e.kind == "mode"]
    assert "(crawl_to_kneel first)" in messages[0]
    # Once the motion library has the robot kneeling and still, the stand-up follows.
    sup.controller(Mode.CRAWL_TO_KNEEL).done = True
    q_kneel, t = np.asarray(KNEEL.q_rad), 0.001
    while sup.mode is not Mode.STANDUP and t < 2.0:
        sup.step(still_observation(q_kneel, KNEEL.torso_pitch_rad, t), OperatorCommand())
        t += 0.001
    assert sup.mode is Mode.STANDUP
    modes = [e.data["to"] for e in sup.events if e.kind == "mode"]
    assert modes[-2:] == ["kneel", "standup"]


def test_stands_up_from_kneeling_to_full_height(tmp_path):
    """Experiment 5.4 on the nominal robot, from the `stand_recovery` scenario, cut at
    full height: the hand-over from ground truth, no knee back on the ground after it
    left, no fall, and the CoM raised to 0.72 m over the axle."""
    data = load_scenario("stand_recovery").model_dump(exclude={"name", "source"})
    data["duration_s"] = 12.5
    scenario = Scenario.model_validate(data)
    result = run_scenario(scenario, tmp_path, plots=False)
    m = result.metrics
    assert m["completed"] and not m["fell"] and m["body_contacts"] == 0
    assert abs(m["handoff_com_x_m"]) <= 0.005 and abs(m["handoff_vx_mps"]) <= 0.03
    assert m["knee_recontacts"] == 0 and m["standup_failures"] == 0
    assert m["qp_infeasible_count"] == 0
    tel = read_telemetry(tmp_path / "telemetry.parquet")
    t, mode = tel["time_s"], tel["mode"]
    standing = mode == Mode.BALANCE.value
    handover = t[np.flatnonzero(standing)[0]]
    # The knees left the ground in the stand-up and never touched it again.
    up = np.flatnonzero((mode == Mode.STANDUP.value) & (tel["contacts_knee"] == 0))
    assert up.size and tel["contacts_knee"][up[0]:].max() == 0
    # Balanced from the hand-over on, the CoM over the axle, rising to 0.72 m.
    assert np.abs(tel["com_x_m"][standing]).max() < 0.005
    assert tel["com_z_m"][-1] == pytest.approx(0.72, abs=0.003)
    assert tel["com_z_m"][t < handover].max() < 0.36  # it stood up in the lowest stance
    stages = [json.loads(line)["message"] for line in
              (tmp_path / "events.jsonl").read_text().splitlines()]
    assert any("knees up" in s for s in stages) and any("mechanical median" in s for s in stages)


def test_a_failed_stand_up_returns_to_a_safe_kneel_and_may_be_tried_again(tmp_path):
    """Just after lift-off the hips drop to a tenth of their torque: the stand-up fails
    (on ideal sensors the knees come back down at once; on the real parts it catches
    itself but cannot bring the CoM to the median, and gives up after its time), and the
    robot is brought into its kneeling posture with the reason logged. A later `stand`
    is taken."""
    weak = [{"kind": "joint_weak", "t_s": 2.7, "duration_s": 8.0, "joint": f"{s}_hip_pitch",
             "torque_scale": 0.1} for s in DEFAULT.sides]
    scenario = Scenario.model_validate({
        "description": "a stand-up that fails", "duration_s": 13.6,
        "robot": {"initial": {"mode": "kneel"}},
        "operator": {"timeline": [{"t_s": 0.5, "request": "stand"},
                                  {"t_s": 13.5, "request": "stand"}]},
        "disturbances": {"faults": weak}})
    m = run_scenario(scenario, tmp_path, plots=False).metrics
    assert m["completed"] and not m["fell"] and m["body_contacts"] == 0
    assert m["standup_failures"] == 1
    assert [x["mode"] for x in m["modes"]] == ["kneel", "standup", "kneel", "standup"]
    events = [json.loads(line) for line in (tmp_path / "events.jsonl").read_text().splitlines()]
    failed = [e for e in events if e["kind"] == "warning" and "standup failed" in e["message"]]
    assert len(failed) == 1
    assert any(why in failed[0]["message"] for why in ("knees came back down",
                                                       "did not settle at the median"))
    tel = read_telemetry(tmp_path / "telemetry.parquet")
    # Back on wheels and knee pads, in the kneeling posture and still, before the retry.
    before = (tel["time_s"] > 12.5) & (tel["time_s"] < 13.5)
    assert (tel["contacts_knee"][before] > 0).all()
    assert np.abs(tel["com_x_m"][before] - KNEEL.com_m[0]).max() < 0.01
    assert np.abs(tel["com_vx_mps"][before]).max() < 0.01
