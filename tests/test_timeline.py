"""The scripted operator: setpoints ramp linearly to each entry's value, a setpoint
with no value yet jumps to its first, and a request is given once."""

from __future__ import annotations

from math import radians
from types import SimpleNamespace

import pytest

from wheelleg.control.types import OperatorCommand, Request
from wheelleg.operator.timeline import Timeline


def _entry(t_s: float, ramp_s: float = 0.0, request: str | None = None, **setpoints):
    return SimpleNamespace(t_s=t_s, ramp_s=ramp_s, request=request, **setpoints)


@pytest.fixture
def timeline() -> Timeline:
    return Timeline([
        _entry(1.0, 2.0, v_mps=1.0),
        _entry(2.0, com_height_m=0.6, request="kneel"),
        _entry(4.0, 1.0, v_mps=-0.5, com_height_m=0.5, hip_roll_deg=10.0),
    ])


def test_setpoints_ramp_linearly_and_hold(timeline):
    v = {t: timeline.at(t).v_mps for t in (0.0, 1.0, 1.5, 2.0, 3.0, 3.9, 4.0, 4.5, 5.0, 9.0)}
    assert v == {0.0: 0.0, 1.0: 0.0, 1.5: 0.25, 2.0: 0.5, 3.0: 1.0, 3.9: 1.0,
                 4.0: 1.0, 4.5: 0.25, 5.0: -0.5, 9.0: -0.5}


def test_a_setpoint_without_a_value_jumps_to_its_first_then_ramps(timeline):
    h = [timeline.at(t).com_height_m for t in (1.9, 2.0, 4.0, 4.5, 5.0)]
    assert h[:2] == [None, 0.6]
    assert h[2:] == pytest.approx([0.6, 0.55, 0.5], abs=1e-15)
    # The hip roll's first value comes at 4 s, in radians, with no ramp from nothing.
    assert timeline.at(3.9).hip_roll_rad is None
    assert timeline.at(4.0).hip_roll_rad == radians(10.0)
    assert timeline.at(4.0).yaw_rate_radps == 0.0  # never set: zero, not None


def test_a_request_appears_in_one_command_the_first_at_or_after_its_time(timeline):
    requests = [timeline.at(t * 0.25).request for t in range(24)]
    assert requests.count(Request("kneel")) == 1
    assert requests.index(Request("kneel")) == 8  # at 2.0 s


def test_each_command_is_a_new_object(timeline):
    # The supervisor may write into the command it is given (the autonomy's setpoints).
    first, again = timeline.at(1.5), timeline.at(1.5)
    assert first == again and first is not again


def test_the_initial_command_is_where_the_ramps_start():
    initial = OperatorCommand(v_mps=0.4, com_height_m=0.7)
    tl = Timeline([_entry(1.0, 1.0, v_mps=0.0, com_height_m=0.5)], initial)
    at = tl.at(1.5)
    assert (at.v_mps, at.com_height_m) == pytest.approx((0.2, 0.6), abs=1e-15)
    assert tl.at(0.0).com_height_m == 0.7
