"""The autonomy standing up by itself, and its refusal path: a stand-up of its own
refused or failed ends its mode changes; the robot stays where it is, stopped, and the
event says why. (Its whole way there and back, kneel -> crawl -> kneel -> standup ->
balance, is run in test_builtin_scenarios' tunnels_auto.)"""

from __future__ import annotations

from closed_loop import closed_loop
from wheelleg.control.types import Mode
from wheelleg.scenarios.schema import Scenario


def kneeling_under_open_sky(**timeline) -> Scenario:
    return Scenario.model_validate({
        "description": "t", "duration_s": 2.0, "autonomy": {"enabled": True},
        "sensors": {"rangefinders": [{"part": "urg_04lx"}]},
        "robot": {"initial": {"mode": "kneel", "pose": "kneel"}},
        "operator": {"timeline": [{"t_s": 0.0, "v_mps": 0.5, **timeline}]}})


def test_kneeling_under_open_sky_it_stands_up_by_itself():
    loop, _ = closed_loop(kneeling_under_open_sky(), 1.5)
    supervisor = loop.controller
    assert supervisor.mode is Mode.STANDUP and supervisor.autonomy.halted is None
    asked = [e for e in loop.events if e.kind == "mode" and e.data.get("by") == "autonomy"]
    assert [(e.data["from"], e.data["to"]) for e in asked] == [("kneel", "standup")]
    assert asked[0].t_s >= supervisor.autonomy.config.settle_s


def test_a_stand_up_refused_halts_the_autonomy_kneeling_stopped_and_logged():
    # The operator asks for a CoM height no balanced stance reaches: the stand-up the
    # autonomy asks for with it is refused by the stand-up controller.
    seen = []
    loop, _ = closed_loop(kneeling_under_open_sky(com_height_m=0.9), 2.0,
                          after_command=(lambda lp: seen.append(lp.controller.command),))
    supervisor = loop.controller
    assert supervisor.mode is Mode.KNEEL
    refused = [e for e in loop.events if e.kind == "refused"]
    assert len(refused) == 1 and refused[0].data == {"request": "stand", "mode": "kneel",
                                                     "by": "autonomy"}
    assert "out of reach" in refused[0].message
    halts = [e for e in loop.events if e.kind == "autonomy" and "halted" in e.data]
    assert len(halts) == 1 and "stand refused" in halts[0].message
    assert "staying kneel, stopped" in halts[0].message
    after = [c for c in seen if c.request is None]
    assert all(c.v_mps == 0.0 for c in seen) and len(after) == len(seen) - 1
    assert supervisor.command.request is None and supervisor.autonomy.halted


def test_a_failed_stand_up_halts_it_too():
    """The stand-up's fail-over (back to kneeling) seen as a failure."""
    loop, _ = closed_loop(kneeling_under_open_sky(), 1.5)
    supervisor, autonomy = loop.controller, loop.controller.autonomy
    assert supervisor.mode is Mode.STANDUP
    supervisor._switch(loop.robot.time_s, Mode.KNEEL, "standup failed: test", "warning")
    out = autonomy.step(loop.robot.observe(), loop.operator.at(loop.robot.time_s), supervisor)
    assert autonomy.halted == "the stand-up failed and knelt again"
    assert out.request is None and out.v_mps == 0.0
