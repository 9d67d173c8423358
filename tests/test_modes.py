"""The table of modes (`control/modes.py`): the supervisor reads only it, so a mode is
one controller plus one row; controllers are built when first used."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from closed_loop import closed_loop
from wheelleg.control.modes import MODES, ModeSpec, Transition
from wheelleg.control.types import Command, Mode, Observation, OperatorCommand, Request
from wheelleg.scenarios.schema import Scenario


class StandStill:
    """A stand-in mode controller: zero torque for 0.1 s, then done."""

    def __init__(self) -> None:
        self.done = False
        self._t0: float | None = None

    def start(self, observation: Observation) -> None:
        self._t0 = observation.time_s

    def step(self, observation: Observation, command: OperatorCommand) -> Command:
        self.done = observation.time_s - self._t0 >= 0.1
        return Command()


def test_a_mode_is_one_controller_and_one_row(monkeypatch):
    """A new row (standing recovery's name, a stand-in controller handing over to joint
    hold) and the kneeling row accepting `stand`: the supervisor runs it, unchanged."""
    monkeypatch.setitem(MODES, Mode.STANDUP, ModeSpec(build=lambda c: StandStill(),
                                                      handover=Mode.HOLD))
    kneel = MODES[Mode.KNEEL]
    monkeypatch.setitem(MODES, Mode.KNEEL, replace(kneel, transitions={
        **kneel.transitions, Request.STAND: Transition(Mode.STANDUP)}))
    scenario = Scenario.model_validate({
        "description": "a new mode", "duration_s": 0.5,
        "robot": {"initial": {"mode": "kneel"}},
        "operator": {"timeline": [{"t_s": 0.1, "request": "stand"}]}})
    loop, _ = closed_loop(scenario)
    changes = [(round(e.t_s, 3), e.data["from"], e.data["to"]) for e in loop.events
               if e.kind == "mode"]
    assert changes == [(0.1, "kneel", "standup"), (0.201, "standup", "hold")]
    assert not [e for e in loop.events if e.kind == "refused"]


def test_a_request_the_row_does_not_take_is_refused_with_the_rows_reason(monkeypatch):
    kneel = MODES[Mode.KNEEL]
    monkeypatch.setitem(MODES, Mode.KNEEL, replace(
        kneel, transitions={r: t for r, t in kneel.transitions.items() if r is not Request.STAND},
        refusals={Request.STAND: "not today"}))
    scenario = Scenario.model_validate({
        "description": "no standing recovery", "duration_s": 0.3,
        "robot": {"initial": {"mode": "kneel"}},
        "operator": {"timeline": [{"t_s": 0.1, "request": "stand"}]}})
    loop, _ = closed_loop(scenario)
    refused = [e for e in loop.events if e.kind == "refused"]
    assert [e.message for e in refused] == ["'stand' refused in mode 'kneel': not today"]
    assert loop.controller.mode is Mode.KNEEL


def test_controllers_are_built_when_their_mode_is_first_used():
    scenario = Scenario.model_validate({
        "description": "balance, then kneel", "duration_s": 0.3,
        "robot": {"initial": {"mode": "balance", "pose": "stand"}},
        "operator": {"timeline": [{"t_s": 0.2, "request": "kneel"}]}})
    loop, _ = closed_loop(scenario, 0.1)
    assert set(loop.controller.modes.built) == {Mode.BALANCE}
    loop.run(150)
    assert set(loop.controller.modes.built) == {Mode.BALANCE, Mode.KNEEL}
    # Kneeling down lowers by the balance controller already built, not a second one.
    kneel = loop.controller.controller(Mode.KNEEL)
    assert kneel.balance is loop.controller.controller(Mode.BALANCE)
    assert np.isfinite(loop.command.tau_ff).all()


@pytest.mark.parametrize("mode", list(MODES))
def test_every_row_is_consistent(mode: Mode):
    spec = MODES[mode]
    for transition in spec.transitions.values():
        assert transition.to in MODES
    assert spec.handover is None or spec.handover in MODES
    assert spec.failover is None or spec.failover in MODES
    for transition in spec.transitions.values():
        if transition.then is not None:  # asked again where the first mode hands over
            assert transition.then in MODES[MODES[transition.to].handover].transitions
    assert not set(spec.transitions) & set(spec.refusals)


def test_the_way_to_a_mode_is_read_from_the_table(monkeypatch):
    """What the autonomy follows: the shortest chain of requests (None: a hand-over)."""
    from wheelleg.eval.runner import prepare

    supervisor = prepare(Scenario.model_validate({
        "description": "t", "duration_s": 0.1,
        "robot": {"initial": {"mode": "balance", "pose": "stand"}}})).controller
    assert supervisor.way_to(Mode.BALANCE) == []
    assert supervisor.way_to(Mode.CRAWL) == [Request.KNEEL, Request.KNEEL_TO_CRAWL, None]
    # Back up from crawling: kneel by the motion library, stand up, hand over to balance.
    supervisor.mode = Mode.CRAWL
    assert supervisor.way_to(Mode.BALANCE) == [Request.CRAWL_TO_KNEEL, None, Request.STAND,
                                               None]
    # Without the stand-up's row in the kneeling mode, no way leads back to balancing.
    kneel = MODES[Mode.KNEEL]
    monkeypatch.setitem(MODES, Mode.KNEEL, replace(kneel, transitions={
        r: t for r, t in kneel.transitions.items() if t.to is not Mode.STANDUP}))
    assert supervisor.way_to(Mode.BALANCE) is None
